"""The standard plots of a run, redrawing the dissertation figure named by the preset's ``figure``.

matplotlib is imported here only (Agg backend). Joint-space runs (Chapter 2): joint angles with
q_d, tracking errors q_i − q_d, synchronization errors q_j − q_i per edge, parameter estimates.
Task-space runs (Chapter 3): tip paths with X_d, tip coordinates against time, synchronization
errors per axis (Figs 3.6, 3.7), joint angles of the redundant agents (Fig 3.3), manipulability of
the agents with a manipulability sub-task (Fig 3.4), estimates. Every run: the control torques
(Fig 3.9b shows only their synchronizing part, which is not recorded separately) and the storage
function. A run over packet links (issue 19) adds ``links.png``: the received signal against the
sent one (its steps), the age of the value in use, the packet counts and the storage function.
A pose task (x, y, φ) (``controller.task = "pose"``, ``teleop.task = "pose"``) adds the
orientation error: ``orientation.png`` with φ_i − φ_d (Chapter 3) or φ_1, φ_2 and |φ_2 − φ_1|
(Chapter 4), φ in rad.
Set-point runs (Chapter 5, Figs 5.7–5.10): the configuration q against the set point q_d (with the
controller state x_c), the torque τ_s applied to the robot, and the storage functional with the
energy the channels hold and the dissipation ∫K1|u_c|² of (5.8).

Networks of more than ``BIG`` robots (Chapters 2–3) are summarised instead of drawn robot by
robot: each panel shows the median over the robots, the band they span (10–90 % darker,
min–max lighter) and the ``WORST`` robots (or edges) by name; per-robot figures (joints of a
redundant agent, manipulability) are drawn for those robots only. Time series are thinned to at
most ``MAX_POINTS`` samples per line, and no figure exceeds ``MAX_FIGSIZE`` inches (at 110 dpi).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from netrobots.errors import require

__all__ = ["plot_result", "BIG", "WORST", "MAX_POINTS", "MAX_FIGSIZE"]

BIG = 12  # more robots than this: summarise
WORST = 3  # robots / edges named in a summary
MAX_POINTS = 4000  # samples per plotted line
MAX_FIGSIZE = (12.0, 16.0)  # inches (1320 × 1760 px at 110 dpi)
_DPI = 110
_WORST_COLORS = ("tab:red", "tab:orange", "tab:green", "tab:brown", "tab:pink")


def _plt() -> Any:
    matplotlib: Any = require("matplotlib", "netrobots.plotting")
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


# --- reading a result (the one Result of every chapter) ---------------------------------------


def _kind(r: Any) -> str:
    return str(r.kind)


def _sig(r: Any, name: str, robot: int | None = None) -> np.ndarray:
    """``r.signal(name, robot)`` as an array."""
    return np.asarray(r.signal(name, robot=robot))


def _per_robot(r: Any, name: str) -> list[np.ndarray]:
    return [_sig(r, name, i) for i in range(r.n_robots)]


def _is_pose(r: Any) -> bool:
    """Whether the run's task is the end-effector pose (x, y, φ) (``controller.task`` /
    ``teleop.task = "pose"``, issue 17 part 3): its third task coordinate is φ in rad."""
    if _kind(r) == "teleop":
        return (r.scenario.get("teleop").get("task") or "position") == "pose"
    if _kind(r) != "network" or r.scenario.space != "task":
        return False
    return any((r.scenario.get(f"robots.{i}.controller").get("task") or "position") == "pose"
               for i in range(r.n_robots))


def _title(result: Any, what: str) -> str:
    fig = result.scenario.figure
    head = f"{fig} — " if fig else ""
    return f"{head}{result.scenario.name}: {what}"


def _axes(plt: Any, rows: int, *, width: float = 7.0, height: float = 2.0) -> tuple[Any, Any]:
    """``rows`` panels sharing t; the figure is capped at MAX_FIGSIZE (panels shrink)."""
    rows = max(1, rows)
    width = min(width, MAX_FIGSIZE[0])
    total = min(0.8 + height * rows, MAX_FIGSIZE[1])
    fig, axes = plt.subplots(rows, 1, figsize=(width, total), sharex=True, squeeze=False)
    return fig, axes[:, 0]


def _save(plt: Any, fig: Any, out: Path, name: str, saved: list[Path]) -> None:
    path = out / name
    w, h = fig.get_size_inches()
    fig.set_size_inches(min(w, MAX_FIGSIZE[0]), min(h, MAX_FIGSIZE[1]))
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)
    saved.append(path)


def _stride(t: np.ndarray) -> int:
    return max(1, math.ceil(t.size / MAX_POINTS))


def _band(ax: Any, t: np.ndarray, ys: np.ndarray, names: list[str], worst: list[int], *,
          color: str = "tab:blue") -> None:
    """Summary of many series ``ys`` (rows, T) over ``t``: median, 10–90 % and min–max bands,
    and the rows ``worst`` drawn and named."""
    step = _stride(t)
    tt, yy = t[::step], ys[:, ::step]
    lo, p10, med, p90, hi = np.nanpercentile(yy, [0, 10, 50, 90, 100], axis=0)
    ax.fill_between(tt, lo, hi, color=color, alpha=0.15, lw=0, label=f"min–max of {ys.shape[0]}")
    ax.fill_between(tt, p10, p90, color=color, alpha=0.3, lw=0, label="10–90 %")
    ax.plot(tt, med, color="navy", lw=1.2, label="median")
    for w, c in zip(worst, _WORST_COLORS):
        ax.plot(tt, yy[w], color=c, lw=0.8, label=names[w])


def _worst(score: np.ndarray, k: int = WORST) -> list[int]:
    """Indices of the ``k`` largest scores (NaN / inf first: a diverged robot is the worst)."""
    s = np.where(np.isfinite(score), score, np.inf)
    return [int(i) for i in np.argsort(-s, kind="stable")[:k]]


def _rms(x: np.ndarray) -> np.ndarray:
    """RMS over time (axis 1) of the norm over the last axis, per row."""
    x = x.reshape(x.shape[0], x.shape[1], -1)
    with np.errstate(over="ignore", invalid="ignore"):
        return np.asarray(np.sqrt(np.nanmean(np.sum(x * x, axis=2), axis=1)), dtype=float)


def _stack(r: Any, name: str) -> np.ndarray | None:
    """(N, T, k) of a robot signal, or None when the robots' sizes differ."""
    arrays = [a.reshape(a.shape[0], -1) for a in _per_robot(r, name)]
    if len({a.shape for a in arrays}) != 1:
        return None
    return np.stack(arrays)


class _Saved(list[Path]):
    """The figures written so far; ``progress(path)`` hears of each as it is written."""

    def __init__(self, progress: Callable[[Path], object] | None) -> None:
        super().__init__()
        self._progress = progress

    def append(self, path: Path) -> None:
        super().append(path)
        if self._progress is not None:
            self._progress(path)


def plot_result(result: Any, out_dir: str | os.PathLike[str], *,
                progress: Callable[[Path], object] | None = None) -> list[Path]:
    """Write the standard PNG plots of ``result`` into ``out_dir``; returns their paths.
    Networks of more than BIG robots get summary figures (median, band, the WORST named).
    ``progress(path)`` is called as each figure is written."""
    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    saved: list[Path] = _Saved(progress)
    kind = _kind(result)
    if kind == "setpoint":
        _setpoint_plots(plt, result, out, saved)
    elif kind == "teleop":  # Chapter 4
        _teleop_plots(plt, result, out, saved)
    else:
        _network_plots(plt, result, out, saved)
    if result.info.get("links"):
        _link_plots(plt, result, out, saved)
    return saved


def _network_plots(plt: Any, result: Any, out: Path, saved: list[Path]) -> None:
    """Chapters 2–3: the joint- or task-space figures, estimates, torques, storage."""
    big = result.n_robots > BIG
    if result.scenario.space == "task":
        (_task_summary if big else _task_plots)(plt, result, out, saved)
    else:
        (_joint_summary if big else _joint_plots)(plt, result, out, saved)
    if big:
        _norm_summary(plt, result, out, saved, "theta_hat", "parameter estimates ‖Θ̂_i‖", "‖Θ̂_i‖", "estimates.png")
        _norm_summary(plt, result, out, saved, "tau", "control torques ‖τ_i‖", "‖τ_i‖", "torques.png")
    else:
        _estimates(plt, result, out, saved)
        _torques(plt, result, out, saved)
    _storage(plt, result, out, saved)


# --- large networks: summaries -----------------------------------------------------------------


def _agents(n: int) -> list[str]:
    return [f"agent {i + 1}" for i in range(n)]


def _joint_summary(plt: Any, r: Any, out: Path, saved: list[Path]) -> None:
    t, qd = r.t, np.asarray(r.desired())
    q = _stack(r, "q")
    if q is None:  # pragma: no cover - joint-space networks share the DOF
        raise ValueError("joint-space robots of different DOF")
    err = q - qd[None, :, :]
    worst = _worst(_rms(err))
    names = _agents(r.n_robots)
    n = qd.shape[1]
    fig, axes = _axes(plt, n)
    step = _stride(t)
    for k, ax in enumerate(axes):
        _band(ax, t, q[:, :, k], names, worst)
        ax.plot(t[::step], qd[::step, k], "k--", lw=1, label="$q_d$")
        ax.set_ylabel(f"$q_{k + 1}$ [rad]")
    axes[0].legend(ncol=4, fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(_title(r, f"joint configuration of {r.n_robots} agents (largest tracking errors named)"),
                      fontsize=9)
    _save(plt, fig, out, "joints.png", saved)

    fig, axes = _axes(plt, n)
    for k, ax in enumerate(axes):
        _band(ax, t, err[:, :, k], names, worst)
        ax.set_ylabel(f"$q_{{i,{k + 1}}} - q_{{d,{k + 1}}}$ [rad]")
    axes[0].legend(ncol=4, fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(_title(r, "(a) tracking errors"), fontsize=9)
    _save(plt, fig, out, "tracking.png", saved)
    _edge_summary(plt, r, q, "joint {k} [rad]", "(b) synchronization errors", out, saved)


def _edge_summary(plt: Any, r: Any, y: np.ndarray, ylabel: str, title: str, out: Path, saved: list[Path]) -> None:
    """Band of y_j − y_i over the edges j → i, the WORST edges named."""
    edges = r.scenario.edges()
    if not edges:
        return
    step = _stride(r.t)
    js = np.array([j for j, _ in edges])
    is_ = np.array([i for _, i in edges])
    diff = y[js, ::step] - y[is_, ::step]  # (E, T', k)
    names = [f"{j + 1}→{i + 1}" for j, i in edges]
    worst = _worst(_rms(diff))
    t = r.t[::step]
    fig, axes = _axes(plt, y.shape[2])
    for k, ax in enumerate(axes):
        _band(ax, t, diff[:, :, k], names, worst, color="tab:purple")
        ax.set_ylabel(ylabel.format(k=k + 1, axis="xyz"[k] if k < 3 else k + 1))
    axes[0].legend(ncol=4, fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(_title(r, f"{title} over {len(edges)} edges (largest named)"), fontsize=9)
    _save(plt, fig, out, "sync.png", saved)


def _task_summary(plt: Any, r: Any, out: Path, saved: list[Path]) -> None:
    from matplotlib.collections import LineCollection

    t, xd = r.t, np.asarray(r.desired())
    m = xd.shape[1]
    scale = float(r.scenario.get("robots.0.controller").get("task_scale", 1.0))
    unit = "mm" if scale == 1000.0 else ("m" if scale == 1.0 else f"m/{scale:g}")
    x = _stack(r, "X")
    assert x is not None  # the task space is shared
    err = x - xd[None, :, :]
    worst = _worst(_rms(err))
    names = _agents(r.n_robots)
    step = max(1, math.ceil(t.size / 300))  # paths: 300 points per agent
    fig, ax = plt.subplots(figsize=(6.0, 5.0))
    ax.add_collection(LineCollection(list(x[:, ::step, :2]), colors="tab:blue", linewidths=0.4, alpha=0.25,
                                     label=f"{r.n_robots} agents"))
    ax.plot(x[:, 0, 0], x[:, 0, 1], ".", ms=1.5, color="tab:blue")
    for w, c in zip(worst, _WORST_COLORS):
        ax.plot(x[w, ::step, 0], x[w, ::step, 1], color=c, lw=1, label=names[w])
    ax.plot(xd[:, 0], xd[:, 1], "k--", lw=1, label="$X_d$")
    ax.autoscale()
    ax.set_xlabel(f"x [{unit}]")
    ax.set_ylabel(f"y [{unit}]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7)
    ax.set_title(_title(r, "trajectory of the end-effectors (largest tracking errors named)"), fontsize=9)
    _save(plt, fig, out, "paths.png", saved)

    fig, axes = _axes(plt, m)
    st = _stride(t)
    for k, ax in enumerate(axes):
        _band(ax, t, x[:, :, k], names, worst)
        ax.plot(t[::st], xd[::st, k], "k--", lw=1, label="$X_d$")
        ax.set_ylabel(f"{'xyz'[k]} [{unit}]")
    axes[0].legend(ncol=4, fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(_title(r, "end-effector coordinates"), fontsize=9)
    _save(plt, fig, out, "task.png", saved)
    _edge_summary(plt, r, x, "{axis}-axis [" + unit + "]", "synchronization errors per axis", out, saved)
    _redundant_agents(plt, r, out, saved, worst)


def _norm_summary(plt: Any, r: Any, out: Path, saved: list[Path], name: str, what: str, ylabel: str,
                  file: str) -> None:
    """Band of the norm of a robot signal over the robots (their sizes may differ)."""
    norms = np.stack([np.linalg.norm(a.reshape(a.shape[0], -1), axis=1) for a in _per_robot(r, name)])
    with np.errstate(invalid="ignore"):
        worst = _worst(np.nanmax(np.abs(norms), axis=1))
    fig, axes = _axes(plt, 1, height=2.6)
    _band(axes[0], r.t, norms, _agents(r.n_robots), worst)
    axes[0].set_ylabel(ylabel)
    axes[0].set_xlabel("t [s]")
    axes[0].legend(ncol=3, fontsize=7, loc="upper right")
    axes[0].set_title(_title(r, f"{what} of {r.n_robots} agents (largest peaks named)"), fontsize=9)
    _save(plt, fig, out, file, saved)


def _edge_label(j: int, i: int) -> str:
    return f"{j + 1}→{i + 1}"


def _joint_plots(plt: Any, r: Any, out: Path, saved: list[Path]) -> None:
    t, qd = r.t, r.desired()
    n = qd.shape[1]
    fig, axes = _axes(plt, n)
    for k, ax in enumerate(axes):
        for i in range(r.n_robots):
            ax.plot(t, r.signal("q", robot=i)[:, k], lw=1, label=f"agent {i + 1}")
        ax.plot(t, qd[:, k], "k--", lw=1, label="$q_d$")
        ax.set_ylabel(f"$q_{k + 1}$ [rad]")
    axes[0].legend(ncol=min(6, r.n_robots + 1), fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(_title(r, "joint configuration"), fontsize=9)
    _save(plt, fig, out, "joints.png", saved)

    fig, axes = _axes(plt, n)
    for k, ax in enumerate(axes):
        for i in range(r.n_robots):
            ax.plot(t, r.signal("q", robot=i)[:, k] - qd[:, k], lw=1, label=f"agent {i + 1}")
        ax.set_ylabel(f"$q_{{i,{k + 1}}} - q_{{d,{k + 1}}}$ [rad]")
    axes[0].legend(ncol=min(6, r.n_robots), fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(_title(r, "(a) tracking errors"), fontsize=9)
    _save(plt, fig, out, "tracking.png", saved)

    edges = r.scenario.edges()
    if edges:
        fig, axes = _axes(plt, n)
        for k, ax in enumerate(axes):
            for j, i in edges:
                err = r.signal("q", robot=j)[:, k] - r.signal("q", robot=i)[:, k]
                ax.plot(t, err, lw=1, label=f"$q_{{{j + 1}}} - q_{{{i + 1}}}$")
            ax.set_ylabel(f"joint {k + 1} [rad]")
        axes[0].legend(ncol=min(7, len(edges)), fontsize=7, loc="upper right")
        axes[-1].set_xlabel("t [s]")
        axes[0].set_title(_title(r, "(b) synchronization errors"), fontsize=9)
        _save(plt, fig, out, "sync.png", saved)


def _task_plots(plt: Any, r: Any, out: Path, saved: list[Path]) -> None:
    t, xd = r.t, r.desired()
    m = xd.shape[1]
    scale = float(r.scenario.get("robots.0.controller").get("task_scale", 1.0))
    unit = "mm" if scale == 1000.0 else ("m" if scale == 1.0 else f"m/{scale:g}")
    tips = [r.signal("X", robot=i) for i in range(r.n_robots)]  # controller units (task_scale × tip)

    fig, ax = plt.subplots(figsize=(6.0, 5.0))
    for i, x in enumerate(tips):
        ax.plot(x[:, 0], x[:, 1], lw=1, label=f"agent {i + 1}")
        ax.plot(x[0, 0], x[0, 1], "o", ms=4, color=ax.lines[-1].get_color())
    ax.plot(xd[:, 0], xd[:, 1], "k--", lw=1, label="$X_d$")
    ax.set_xlabel(f"x [{unit}]")
    ax.set_ylabel(f"y [{unit}]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7)
    ax.set_title(_title(r, "trajectory of the end-effectors"), fontsize=9)
    _save(plt, fig, out, "paths.png", saved)

    fig, axes = _axes(plt, m)
    pose = _is_pose(r)
    names = ["x", "y", "φ" if pose else "z"]
    units = [unit, unit, "rad" if pose else unit]
    for k, ax in enumerate(axes):
        for i, x in enumerate(tips):
            ax.plot(t, x[:, k], lw=1, label=f"agent {i + 1}")
        ax.plot(t, xd[:, k], "k--", lw=1, label="$X_d$")
        ax.set_ylabel(f"{names[k]} [{units[k]}]")
    axes[0].legend(ncol=min(6, r.n_robots + 1), fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(_title(r, "end-effector coordinates"), fontsize=9)
    _save(plt, fig, out, "task.png", saved)

    edges = r.scenario.edges()
    if edges:
        fig, axes = _axes(plt, m)
        for k, ax in enumerate(axes):
            for j, i in edges:
                ax.plot(t, tips[j][:, k] - tips[i][:, k], lw=1, label=f"$X_{{{j + 1}}} - X_{{{i + 1}}}$")
            ax.set_ylabel(f"{names[k]}-axis [{units[k]}]")
        axes[0].legend(ncol=min(6, len(edges)), fontsize=7, loc="upper right")
        axes[-1].set_xlabel("t [s]")
        axes[0].set_title(_title(r, "synchronization errors per axis"), fontsize=9)
        _save(plt, fig, out, "sync.png", saved)

    if pose:  # the orientation error φ_i − φ_d, linear and logarithmic
        fig, axes = _axes(plt, 2)
        for i, x in enumerate(tips):
            if x.shape[1] == 3:
                axes[0].plot(t, x[:, 2] - xd[:, 2], lw=1, label=f"agent {i + 1}")
                axes[1].semilogy(t, np.maximum(np.abs(x[:, 2] - xd[:, 2]), 1e-16), lw=1)
        axes[0].set_ylabel("$φ_i - φ_d$ [rad]")
        axes[1].set_ylabel("$|φ_i - φ_d|$ [rad]")
        axes[0].legend(ncol=min(6, r.n_robots), fontsize=7, loc="upper right")
        axes[-1].set_xlabel("t [s]")
        axes[0].set_title(_title(r, "orientation error φ − φ_d (φ = Σ q)"), fontsize=9)
        _save(plt, fig, out, "orientation.png", saved)

    _redundant_agents(plt, r, out, saved, range(r.n_robots))


def _redundant_agents(plt: Any, r: Any, out: Path, saved: list[Path], robots: Any) -> None:
    """Joint angles (and manipulability, with that sub-task) of the redundant agents in ``robots``."""
    t, m = r.t, np.asarray(r.desired()).shape[1]
    for i in robots:
        q = _sig(r, "q", i)
        if q.shape[1] <= m:
            continue  # not redundant
        fig, axes = _axes(plt, q.shape[1])
        sub = r.scenario.get(f"robots.{i}.controller").get("subtask") or {}
        for k, ax in enumerate(axes):
            ax.plot(t, q[:, k], lw=1)
            if sub.get("kind") == "joint_target" and k in sub.get("joints", []):
                target = sub["target"][sub["joints"].index(k)]
                ax.axhline(target, color="k", ls="--", lw=0.8)
            ax.set_ylabel(f"$q_{{{i + 1}{k + 1}}}$ [rad]")
        axes[-1].set_xlabel("t [s]")
        axes[0].set_title(_title(r, f"joint angles of agent {i + 1}"), fontsize=9)
        _save(plt, fig, out, f"joints_agent{i + 1}.png", saved)

        if sub.get("kind") in ("manipulability", "det_jjt"):
            model = r.scenario.model(i)
            step = _stride(t)
            w = np.array([model.manipulability(qq) for qq in q[::step]])
            fig, ax = plt.subplots(figsize=(7.0, 3.0))
            ax.plot(t[::step], w, lw=1)
            ax.set_xlabel("t [s]")
            ax.set_ylabel(f"$\\sqrt{{\\det J_{i + 1} J_{i + 1}^T}}$")
            ax.set_title(_title(r, f"manipulability of agent {i + 1}"), fontsize=9)
            _save(plt, fig, out, f"manipulability_agent{i + 1}.png", saved)


def _estimates(plt: Any, r: Any, out: Path, saved: list[Path]) -> None:
    fig, axes = _axes(plt, r.n_robots, height=1.6)
    for i, ax in enumerate(axes):
        th = r.signal("theta_hat", robot=i)
        for k in range(th.shape[1]):
            ax.plot(r.t, th[:, k], lw=1, label=f"$\\hat\\Theta_{{{k + 1}}}$")
        ax.set_ylabel(f"agent {i + 1}")
    axes[0].legend(ncol=9, fontsize=6, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(_title(r, "parameter estimates"), fontsize=9)
    _save(plt, fig, out, "estimates.png", saved)


def _torques(plt: Any, r: Any, out: Path, saved: list[Path]) -> None:
    # Fig 3.9b plots the synchronizing part J^T τ_s; the result records the whole control torque
    unit = "mN·m" if r.scenario.get("robots.0.model.kind") == "omni" else "N·m"
    fig, axes = _axes(plt, r.n_robots, height=1.6)
    for i, ax in enumerate(axes):
        tau = r.signal("tau", robot=i)
        for k in range(tau.shape[1]):
            ax.plot(r.t, tau[:, k], lw=1, label=f"$\\tau_{{{k + 1}}}$")
        ax.set_ylabel(f"agent {i + 1} [{unit}]")
    axes[0].legend(ncol=6, fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(_title(r, "control torques τ_i"), fontsize=9)
    _save(plt, fig, out, "torques.png", saved)


def _storage(plt: Any, r: Any, out: Path, saved: list[Path]) -> None:
    fig, ax = plt.subplots(figsize=(7.0, 3.0))
    ax.plot(r.t, r.storage, lw=1)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r.storage_name or "V")
    ax.set_title(_title(r, f"storage function {r.storage_name}"), fontsize=9)
    _save(plt, fig, out, "storage.png", saved)


# --- packet links (issue 19) -------------------------------------------------------------------

_LOG_STEPS = 40  # value changes drawn in the received-against-sent panel


def _link_robot(r: Any, name: str) -> int | None:
    robots = r.signal_info(name)["robots"]
    return None if robots is None else int(robots[0])


def _channel_delay(r: Any, key: str, t: np.ndarray) -> np.ndarray | None:
    """The continuous channel's delay T(t) of link ``key``, s (None when unknown)."""
    sc = r.scenario
    kind = _kind(r)
    if kind == "setpoint" and key in ("forward", "backward"):
        return np.asarray(sc.setpoint_delays(t)[0 if key == "forward" else 1], float)
    if kind == "teleop" and key in ("master_to_slave", "slave_to_master"):
        from netrobots.scenario import delay_value

        return np.asarray(delay_value(sc.get("teleop").get(f"delay_{key}"), t), float)
    if kind == "network" and "->" in key:
        j, i = (int(x) - 1 for x in key.split("->"))
        return np.asarray(sc.delay(j, i, t), float)
    return None


def _link_plots(plt: Any, r: Any, out: Path, saved: list[Path]) -> None:
    """``links.png``: (a) over the first changes of the value in use of the channel that lost
    most (``info["links"][key]["log"]``), the received signal (steps, a dot at each change)
    against the sent one through the continuous channel, x_sent(t − T(t)) interpolated from the
    recording, (b) the age of the value in use per channel, (c) each channel's packet counts,
    (d) the storage function."""
    links: dict[str, Any] = r.info["links"]
    keys = sorted(links, key=lambda k: (-links[k]["lost"] - links[k]["dropped"], k))
    fig, axes = plt.subplots(4, 1, figsize=(7.0, 9.5))
    key = keys[0]
    ax = axes[0]
    log = links[key].get("log") or {}
    lt = np.asarray(log.get("t", []), float)
    lv = np.asarray(log.get("value", []), float).reshape(lt.size, -1)
    if lt.size:
        n = min(lt.size, _LOG_STEPS)
        lo = lt[0]
        hi = lt[n] if n < lt.size else lt[-1] + (lt[-1] - lt[0]) / max(n - 1, 1)
        name = f"link.{key}.sent"
        sent = np.asarray(r.signal(name, robot=_link_robot(r, name)), float)
        sent = sent.reshape(sent.shape[0], -1)[:, 0]
        tt = np.linspace(lo, hi, 400)
        delay = _channel_delay(r, key, tt)
        if delay is not None:
            ax.plot(tt, np.interp(tt - delay, r.t, sent), "-", color="tab:blue", lw=1,
                    label="sent, through the continuous channel: x(t − T(t))")
        ax.step(np.append(lt[:n], hi), np.append(lv[:n, 0], lv[n - 1, 0]), where="post",
                color="tab:red", lw=1, label="received (value in use)")
        ax.plot(lt[:n], lv[:n, 0], "o", ms=2.5, color="tab:red", label="arrivals / expiries")
        ax.set_xlim(lo, hi)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("component 0")
    ax.legend(fontsize=7, loc="best")
    ax.set_title(_title(r, f"channel {key}: received against sent (its first value changes)"), fontsize=9)
    ax = axes[1]
    for k in keys[:8]:
        name = f"link.{k}.age"
        age = np.asarray(r.signal(name, robot=_link_robot(r, name)), float)
        step = _stride(r.t)
        ax.plot(r.t[::step], age[::step] * 1e3, lw=0.8, label=k)
    ax.set_ylabel("age of the value in use [ms]")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=6, ncol=4, loc="upper right")
    ax = axes[2]
    what = ("sent", "delivered", "lost", "dropped", "reordered")
    x = np.arange(len(keys))
    width = 0.8 / len(what)
    for j, w in enumerate(what):
        ax.bar(x + (j - 2) * width, [links[k][w] for k in keys], width, label=w)
    ax.set_xticks(x, keys, fontsize=7)
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_ylabel("packets")
    ax.legend(fontsize=6, ncol=5, loc="upper right")
    ax = axes[3]
    ax.plot(r.t, r.storage, lw=1)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r.storage_name or "V")
    _save(plt, fig, out, "links.png", saved)


def _setpoint_plots(plt: Any, r: Any, out: Path, saved: list[Path]) -> None:
    """Figs 5.7–5.10: (a) configuration q with q_d, (b) the torque applied to the robot."""
    t, q, qd = r.t, _sig(r, "q", 0), np.asarray(r.desired())
    n = q.shape[1]
    unit = "mN·m" if r.scenario.get("robots.0.model.kind") == "omni" else "N·m"
    status = "" if r.diverged_at is None else f" (diverged at {r.diverged_at:.3g} s)"
    if r.status == "cancelled":
        status = " (interrupted)"
    fig, axes = _axes(plt, n)
    for k, ax in enumerate(axes):
        ax.plot(t, q[:, k], lw=1.2, label=f"$q_{k + 1}$")
        ax.plot(t, _sig(r, "x_c")[:, k], ":", lw=1, label=f"$x_{{c,{k + 1}}}$")
        ax.plot(t, qd[:, k], "k--", lw=1, label=f"$q_{{d,{k + 1}}}$")
        ax.set_ylabel(f"joint {k + 1} [rad]")
        ax.legend(ncol=3, fontsize=7, loc="lower right")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(_title(r, f"(a) configuration, {r.architecture}{status}"), fontsize=9)
    _save(plt, fig, out, "configuration.png", saved)

    fig, axes = _axes(plt, n)
    tau = _sig(r, "tau", 0)
    for k, ax in enumerate(axes):
        ax.plot(t, tau[:, k], lw=1)
        ax.set_ylabel(f"$\\tau_{{s,{k + 1}}}$ [{unit}]")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(_title(r, "(b) torque applied to the robot"), fontsize=9)
    _save(plt, fig, out, "torque.png", saved)

    fig, ax = plt.subplots(figsize=(7.0, 3.2))
    ax.plot(t, _sig(r, "storage"), lw=1.2, label=f"S ({r.storage_name})")
    ax.plot(t, _sig(r, "storage.channel"), lw=1, label="channels")
    ax.plot(t, _sig(r, "storage.dissipated_control"), lw=1, label="$\\int K_1 |u_c|^2$")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=7)
    ax.set_title(_title(r, "storage functional and dissipation"), fontsize=9)
    _save(plt, fig, out, "storage.png", saved)


# --- Chapter 4: teleoperation ---------------------------------------------------------------------


def _teleop_links(r: Any, robot: int, q: np.ndarray) -> np.ndarray:
    """The joint positions (base, joints, tip) of ``robots.<robot>`` at ``q``, world frame, (n+1, 2)."""
    model = r.scenario.model(robot)
    base = np.asarray(r.scenario.get(f"robots.{robot}.base"), dtype=float)[:2]  # a pose's base: (x, y, φ)
    pts = [base]
    for k, length in enumerate(model.link_lengths):
        pts.append(base + np.asarray(model.fk(q, link=k, at=length), dtype=float)[:2])
    return np.array(pts)


def _teleop_scene(ax: Any, r: Any) -> None:
    """Walls (hatched on the closed side), obstacles (R dashed, r filled), set-points (×)."""
    tp = r.scenario.get("teleop")
    env = tp.get("environment", {})
    lim = 3.2
    for w in env.get("walls", []) if env.get("kind") == "walls" else []:
        p, n = np.asarray(w["point"], float), np.asarray(w["normal"], float)
        n = n / np.linalg.norm(n)
        d = np.array([-n[1], n[0]])
        a, b = p - lim * d, p + lim * d
        ax.plot([a[0], b[0]], [a[1], b[1]], "k-", lw=1.5)
        ax.fill([a[0], b[0], b[0] - 0.15 * n[0], a[0] - 0.15 * n[0]],
                [a[1], b[1], b[1] - 0.15 * n[1], a[1] - 0.15 * n[1]], color="0.8", hatch="//", lw=0)
    for i in range(2):
        for st in r.scenario.get(f"robots.{i}.subtasks") or []:
            if st.get("kind") != "collision":
                continue
            for o in st["obstacles"]:
                c = o["center"]
                ax.add_patch(_circle(c, o["R"], fill=False, ls="--", color="tab:red", lw=0.8))
                ax.add_patch(_circle(c, o["r"], fill=True, color="tab:red", alpha=0.25))
    human = tp.get("human", {})
    for k, sp in enumerate(human.get("schedule", []) if human.get("kind") == "spring_damper" else []):
        ax.plot(*sp["target"][:2], "kx", ms=7)
        ax.annotate(f"X*{k + 1}", sp["target"][:2], fontsize=7, xytext=(3, 3), textcoords="offset points")


def _circle(center: Any, radius: float, **kw: Any) -> Any:
    from matplotlib.patches import Circle

    return Circle(tuple(center), radius, **kw)


def _teleop_obstacles_of(r: Any) -> list[dict[str, Any]]:
    out = []
    for st in r.scenario.get("robots.1.subtasks") or []:
        if st.get("kind") == "collision":
            out += st["obstacles"]
    return out


def _task_vector_panels(plt: Any, r: Any, names: tuple[tuple[str, int], ...], labels: tuple[str, ...], title: str,
                        height: float, out: Path, file: str, saved: list[Path]) -> None:
    """One panel per task-space signal, its components as x, y, z lines over time."""
    fig, axes = _axes(plt, len(names), height=height)
    for ax, (name, robot), label in zip(axes, names, labels):
        sig = _sig(r, name, robot)
        axes_names = ("x", "y", "φ") if _is_pose(r) else ("x", "y", "z")
        for k in range(sig.shape[1]):
            ax.plot(r.t, sig[:, k], lw=1, label=axes_names[k])
        ax.set_ylabel(label)
    axes[0].legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(_title(r, title), fontsize=9)
    _save(plt, fig, out, file, saved)


def _teleop_plots(plt: Any, r: Any, out: Path, saved: list[Path]) -> None:
    """Figs 4.3–4.7: (a) tip paths with walls / obstacles / set-points and arm snapshots,
    (b) errors e_i and ė_i, (c) slave joint angles with their limits, manipulability, forces,
    storage functionals."""
    t = r.t
    x1, x2 = _sig(r, "X", 0), _sig(r, "X", 1)
    # (a) paths of the tips in the plane, the scene, and snapshots of the arms (Fig 4.5b / 4.6b)
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 5.0))
    ax = axes[0]
    _teleop_scene(ax, r)
    ax.plot(x1[:, 0], x1[:, 1], lw=1.2, label="master $X_1$")
    ax.plot(x2[:, 0], x2[:, 1], lw=1.2, label="slave $X_2$")
    ax.plot(x1[0, 0], x1[0, 1], "o", ms=4, color="tab:blue")
    ax.plot(x2[0, 0], x2[0, 1], "o", ms=4, color="tab:orange")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=7)
    ax.set_title(_title(r, "(a) tip paths"), fontsize=9)
    ax = axes[1]
    _teleop_scene(ax, r)
    picks = np.unique(np.linspace(0, t.size - 1, 9).round().astype(int))
    cmap = plt.get_cmap("viridis")
    for j, k in enumerate(picks):
        color = cmap(j / max(1, len(picks) - 1))
        pts = _teleop_links(r, 1, _sig(r, "q", 1)[k])
        ax.plot(pts[:, 0], pts[:, 1], "-o", ms=2.5, lw=1.2, color=color, label=f"t = {t[k]:.0f} s")
        mp = _teleop_links(r, 0, _sig(r, "q", 0)[k])
        ax.plot(mp[:, 0], mp[:, 1], ":", lw=0.8, color=color)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.legend(fontsize=6, ncol=2, loc="lower left")
    ax.set_title("(b) slave (solid) and master (dotted) configurations over time", fontsize=9)
    _save(plt, fig, out, "paths.png", saved)

    if _is_pose(r):  # the orientations and the slave's orientation error φ_2 − φ_1
        fig, axes = _axes(plt, 2)
        axes[0].plot(t, x1[:, 2], lw=1, label="master $φ_1$")
        axes[0].plot(t, x2[:, 2], lw=1, label="slave $φ_2$")
        axes[0].set_ylabel("φ [rad]")
        axes[0].legend(fontsize=7, loc="upper right")
        axes[1].semilogy(t, np.maximum(np.abs(x2[:, 2] - x1[:, 2]), 1e-16), lw=1, color="k")
        axes[1].set_ylabel("$|φ_2 - φ_1|$ [rad]")
        axes[-1].set_xlabel("t [s]")
        axes[0].set_title(_title(r, "orientation (φ = Σ q) and the orientation error"), fontsize=9)
        _save(plt, fig, out, "orientation.png", saved)

    # errors (4.3): components of e_i and ė_i (Figs 4.3a, 4.4a)
    _task_vector_panels(plt, r, (("e", 0), ("e", 1), ("ed", 0), ("ed", 1)),
                        ("$e_1$ [m]", "$e_2$ [m]", "$\\dot e_1$ [m/s]", "$\\dot e_2$ [m/s]"),
                        "position and velocity errors (4.3)", 1.5, out, "errors.png", saved)

    # joint angles with limits (Fig 4.3b, c)
    q2 = _sig(r, "q", 1)
    limits: dict[int, tuple[float, float]] = {}
    for st in r.scenario.get("robots.1.subtasks") or []:
        if st.get("kind") == "joint_limits":
            limits.update({lim["joint"]: (lim["min"], lim["max"]) for lim in st["limits"]})
    fig, axes = _axes(plt, q2.shape[1] + 1, height=1.4)
    q1 = _sig(r, "q", 0)
    for k in range(q1.shape[1]):
        axes[0].plot(t, q1[:, k], lw=1, label=f"$q_{{1{k + 1}}}$")
    axes[0].set_ylabel("master [rad]")
    axes[0].legend(fontsize=7, loc="upper right")
    for k, ax in enumerate(axes[1:]):
        ax.plot(t, q2[:, k], lw=1)
        if k in limits:
            for v in limits[k]:
                ax.axhline(v, color="k", ls="--", lw=0.8)
        ax.set_ylabel(f"$q_{{2{k + 1}}}$ [rad]")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(_title(r, "joint angles (dashed: limits of (4.40))"), fontsize=9)
    _save(plt, fig, out, "joints.png", saved)

    # manipulability (Fig 4.7) and clearance to the obstacles
    rows = 2 if _teleop_obstacles_of(r) else 1
    fig, axes = _axes(plt, rows, height=2.0)
    axes[0].plot(t, _sig(r, "manipulability", 1), lw=1, label="slave")
    axes[0].plot(t, _sig(r, "manipulability", 0), lw=1, label="master")
    axes[0].set_ylabel("$\\sqrt{\\det J J^T}$")
    axes[0].legend(fontsize=7)
    if rows == 2:
        axes[1].plot(t, _sig(r, "min_clearance", 1), lw=1)
        axes[1].axhline(0.0, color="k", ls="--", lw=0.8)
        axes[1].set_ylabel("min $d - r$ [m]")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(_title(r, "manipulability"), fontsize=9)
    _save(plt, fig, out, "manipulability.png", saved)

    # forces: human F1 and environment F2 (force reflection, (4.36))
    _task_vector_panels(plt, r, (("F", 0), ("F", 1)), ("human $F_1$ [N]", "environment $F_2$ [N]"),
                        "forces", 1.8, out, "forces.png", saved)

    # storage functionals of Theorems 4.1–4.3
    fig, ax = plt.subplots(figsize=(7.0, 3.0))
    for key in ("thm_4_1", "thm_4_2", "thm_4_3"):
        ax.plot(t, _sig(r, f"storage.{key}"), lw=1.6 if key == r.storage_name else 0.8,
                label=key.replace("thm_", "Theorem ").replace("_", ".") + (" (applies)" if key == r.storage_name else ""))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("V")
    ax.legend(fontsize=7)
    ax.set_title(_title(r, "storage functionals"), fontsize=9)
    _save(plt, fig, out, "storage.png", saved)
