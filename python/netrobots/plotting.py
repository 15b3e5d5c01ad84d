"""The standard plots of a run, redrawing the dissertation figure named by the preset's ``figure``.

matplotlib is imported here only (Agg backend). Joint-space runs (Chapter 2): joint angles with
q_d, tracking errors q_i − q_d, synchronization errors q_j − q_i per edge, parameter estimates.
Task-space runs (Chapter 3): tip paths with X_d, tip coordinates against time, synchronization
errors per axis (Figs 3.6, 3.7), joint angles of the redundant agents (Fig 3.3), manipulability of
the agents with a manipulability sub-task (Fig 3.4), estimates. Every run: the control torques
(Fig 3.9b shows only their synchronizing part, which is not recorded separately) and the storage
function.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from netrobots.errors import require
from netrobots.result import Result

__all__ = ["plot_result"]


def _plt() -> Any:
    matplotlib: Any = require("matplotlib", "netrobots.plotting")
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _title(result: Result, what: str) -> str:
    fig = result.scenario.figure
    head = f"{fig} — " if fig else ""
    return f"{head}{result.scenario.name}: {what}"


def _axes(plt: Any, rows: int, *, width: float = 7.0, height: float = 2.0) -> tuple[Any, Any]:
    fig, axes = plt.subplots(rows, 1, figsize=(width, 0.8 + height * rows), sharex=True, squeeze=False)
    return fig, axes[:, 0]


def _save(plt: Any, fig: Any, out: Path, name: str, saved: list[Path]) -> None:
    path = out / name
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    saved.append(path)


def plot_result(result: Result, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write the standard PNG plots of ``result`` into ``out_dir``; returns their paths."""
    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    saved: list[Path] = []
    if result.scenario.space == "task":
        _task_plots(plt, result, out, saved)
    else:
        _joint_plots(plt, result, out, saved)
    _estimates(plt, result, out, saved)
    _torques(plt, result, out, saved)
    _storage(plt, result, out, saved)
    return saved


def _edge_label(j: int, i: int) -> str:
    return f"{j + 1}→{i + 1}"


def _joint_plots(plt: Any, r: Result, out: Path, saved: list[Path]) -> None:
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


def _task_plots(plt: Any, r: Result, out: Path, saved: list[Path]) -> None:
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
    names = "xyz"
    for k, ax in enumerate(axes):
        for i, x in enumerate(tips):
            ax.plot(t, x[:, k], lw=1, label=f"agent {i + 1}")
        ax.plot(t, xd[:, k], "k--", lw=1, label="$X_d$")
        ax.set_ylabel(f"{names[k]} [{unit}]")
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
            ax.set_ylabel(f"{names[k]}-axis [{unit}]")
        axes[0].legend(ncol=min(6, len(edges)), fontsize=7, loc="upper right")
        axes[-1].set_xlabel("t [s]")
        axes[0].set_title(_title(r, "synchronization errors per axis"), fontsize=9)
        _save(plt, fig, out, "sync.png", saved)

    for i in range(r.n_robots):
        q = r.signal("q", robot=i)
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
            w = np.array([model.manipulability(qq) for qq in q])
            fig, ax = plt.subplots(figsize=(7.0, 3.0))
            ax.plot(t, w, lw=1)
            ax.set_xlabel("t [s]")
            ax.set_ylabel(f"$\\sqrt{{\\det J_{i + 1} J_{i + 1}^T}}$")
            ax.set_title(_title(r, f"manipulability of agent {i + 1}"), fontsize=9)
            _save(plt, fig, out, f"manipulability_agent{i + 1}.png", saved)


def _estimates(plt: Any, r: Result, out: Path, saved: list[Path]) -> None:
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


def _torques(plt: Any, r: Result, out: Path, saved: list[Path]) -> None:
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


def _storage(plt: Any, r: Result, out: Path, saved: list[Path]) -> None:
    fig, ax = plt.subplots(figsize=(7.0, 3.0))
    ax.plot(r.t, r.storage, lw=1)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r.storage_name or "V")
    ax.set_title(_title(r, f"storage function {r.storage_name}"), fontsize=9)
    _save(plt, fig, out, "storage.png", saved)
