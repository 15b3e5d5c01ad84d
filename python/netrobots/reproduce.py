"""``netrobots reproduce``: every preset run, its figure redrawn, its "must show" claim measured.

``reproduce(out="out/reproduce", only=None)`` runs every preset of ``netrobots.list_presets()``,
redraws its figure (``netrobots.plotting.plot_result``: every plot's title starts with the
preset's ``figure``), evaluates the preset's "must show" claim of ``SCENARIOS.md`` as a measured
criterion (:data:`CLAIMS`: the criteria of ``tests/test_presets_ch*.py``), draws four stability
maps (:data:`MAPS`: sweeps with the analytic bound over them, :mod:`netrobots.stability`) and
writes ``DIR/report.md`` and ``DIR/index.html`` (per preset: the claim, the measured figure,
pass/fail, the plots and the run time; per map: the picture and its two shares), plus
``DIR/summary.json``. Presets and maps run in parallel, one process per core.

A failed claim is reported as ``FAIL`` and is not an error; only a crash (an exception while
running a preset or a map) makes :func:`reproduce` report ``crashed`` and the command exit 1.

``only``: a shell pattern (or several, comma-separated) matched against preset names and the map
names (``map.thm_5_3``, ``map.cor_5_1``, ``map.thm_4_2``, ``map.eq_3_21``), e.g.
``"ch5.*"``, ``"ch5.direct*,map.thm_5_3"``, ``"map.*"``.
"""

from __future__ import annotations

import concurrent.futures as cf
import datetime as _dt
import fnmatch
import html
import json
import math
import multiprocessing
import os
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from netrobots import stability as st
from netrobots.errors import InvalidInput

__all__ = ["CLAIMS", "MAPS", "Claim", "MapSpec", "reproduce"]


# --- helpers for the criteria -------------------------------------------------------------


def _peak(res: Any, x: np.ndarray, start: float, stop: float | None = None) -> float:
    return float(np.nanmax(x[..., res.window(start, stop)]))


def _mean(res: Any, x: np.ndarray, start: float, stop: float | None = None) -> float:
    return float(np.nanmean(x[..., res.window(start, stop)]))


def _norms(res: Any, name: str) -> np.ndarray:
    return np.linalg.norm(res.signal(name), axis=1)


def _rise(v: np.ndarray) -> float:
    return float(np.max(v - np.minimum.accumulate(v)))


class _Context:
    """Auxiliary runs a criterion compares against (other presets, variants), cached per process."""

    _cache: dict[Any, Any] = {}

    def __init__(self, name: str, result: Any) -> None:
        self._cache[(name, ())] = result

    def run(self, name: str, changes: Mapping[str, Any] | None = None, *, drop_subtask: int | None = None) -> Any:
        import netrobots

        key: tuple[Any, ...] = (name, tuple(sorted((k, json.dumps(v)) for k, v in (changes or {}).items())))
        if drop_subtask is not None:
            key += (drop_subtask,)
        if key not in self._cache:
            sc = netrobots.preset(name)
            if drop_subtask is not None:
                data = sc.to_dict()
                del data["robots"][drop_subtask]["controller"]["subtask"]
                data["name"] = f"{name} without the sub-task of agent {drop_subtask + 1}"
                sc = netrobots.Scenario(data)
            if changes:
                sc = sc.update(dict(changes))
            self._cache[key] = netrobots.simulate(sc)
        return self._cache[key]


Check = Callable[[Any, _Context], tuple[str, bool]]


@dataclass(frozen=True)
class Claim:
    """A preset's "must show" (``SCENARIOS.md``) and its measured criterion:
    ``check(result, ctx) → (measured text, passed)``."""

    text: str
    check: Check


def _verdict(parts: Sequence[tuple[str, bool]]) -> tuple[str, bool]:
    """Join ``(text, ok)`` parts; failing parts are marked ✗."""
    text = "; ".join(t if ok else f"✗ {t}" for t, ok in parts)
    return text, all(ok for _, ok in parts)


def _finished(res: Any) -> tuple[str, bool]:
    if res.status == "finished":
        return "finished", True
    return f"{res.status} at t = {res.diverged_at:.3g} s ({res.reason})", False


# Chapter 2 -----------------------------------------------------------------------------------


def _omni_sync(res: Any, ctx: _Context) -> tuple[str, bool]:
    e = res.sync_error()
    theta0 = np.array(res.scenario.get("robots.0.controller.theta0"))
    th = max(float(np.max(np.abs(res.signal("theta_hat", robot=i)))) for i in range(res.n_robots))
    p5, p25 = _peak(res, e, 5.0), _peak(res, e, 25.0)
    return _verdict([
        _finished(res),
        (f"sync error {e[0]:.3f} rad at t = 0", e[0] > 0.3),
        (f"peak after 5 s {p5:.2e} = {p5 / e[0]:.2%} of it (< 5 %)", p5 < 0.05 * e[0]),
        (f"after 25 s {p25:.2e} = {p25 / e[0]:.2%} (< 2 %)", p25 < 0.02 * e[0]),
        (f"max |Θ̂| {th:.1f} < 2 max |Θ̂(0)| = {2 * np.max(np.abs(theta0)):.0f}", th < 2.0 * np.max(np.abs(theta0))),
    ])


def _omni_sync_delay(res: Any, ctx: _Context) -> tuple[str, bool]:
    free = ctx.run("ch2.omni_sync")
    e, e_free = res.sync_error(), free.sync_error()
    ratios = [_peak(res, e, a, a + 5.0) / _peak(free, e_free, a, a + 5.0) for a in (5.0, 10.0, 15.0, 20.0, 25.0)]
    p5 = _peak(res, e, 5.0)
    return _verdict([
        _finished(res),
        (f"peak sync error after 5 s {p5:.2e} = {p5 / e[0]:.2%} of the start (< 1 %)", p5 < 0.01 * e[0]),
        ("5-s window peaks / delay-free run: " + ", ".join(f"{r:.2f}" for r in ratios) + " (all in [0.8, 1.25])",
         all(0.8 < r < 1.25 for r in ratios)),
    ])


def _omni_human(res: Any, ctx: _Context) -> tuple[str, bool]:
    track = res.tracking_error()
    before = [_mean(res, track[i], 6.0, 10.0) for i in range(3)]
    during = [_mean(res, track[i], 11.0, 15.0) for i in range(3)]
    after = [_mean(res, track[i], 21.0, 25.0) for i in range(3)]
    push = res.window(11.0, 15.0)
    dev = [float((res.signal("q", robot=i)[push, 0] - res.desired()[push, 0]).mean()) for i in range(3)]
    same = np.sign(dev[2]) == np.sign(dev[0]) == np.sign(dev[1]) and min(abs(dev[0]), abs(dev[1])) > 0.2 * abs(dev[2])
    e = res.sync_error()
    return _verdict([
        _finished(res),
        ("mean tracking error before/during/after the push: "
         + ", ".join(f"agent {i + 1} {before[i]:.3f}/{during[i]:.3f}/{after[i]:.3f}" for i in range(3))
         + " rad (during > 3× before, after < 1.5× before)",
         all(during[i] > 3.0 * before[i] and after[i] < 1.5 * before[i] for i in range(3))),
        ("joint-1 deviations while pushed " + ", ".join(f"{d:+.3f}" for d in dev) + " rad (same sign, each ≥ 20 % of agent 3's)",
         bool(same)),
        (f"max tracking error {track.max():.3f}, max sync error {e.max():.3f} rad (< 0.5)", track.max() < 0.5 and e.max() < 0.5),
        (f"sync error after 21 s {_peak(res, e, 21.0):.2e} rad (≤ 2 × {_peak(res, e, 5.0, 10.0):.2e} before the push + 1e-3)",
         _peak(res, e, 21.0) < 2.0 * _peak(res, e, 5.0, 10.0) + 1e-3),
    ])


def _planar5_pair(res: Any, ctx: _Context, *, coupled: bool) -> tuple[str, bool]:
    other = ctx.run("ch2.planar5_nosync" if coupled else "ch2.planar5_sync")
    alone, sync = (other, res) if coupled else (res, other)
    m0, m1 = alone.metrics, sync.metrics
    tr = m1["tracking_error_peak_after_transient"] / m0["tracking_error_peak_after_transient"]
    sy = m1["sync_error_peak_after_transient"] / m0["sync_error_peak_after_transient"]
    text = (f"after 5 s, peaks without/with coupling: tracking {m0['tracking_error_peak_after_transient']:.3f}/"
            f"{m1['tracking_error_peak_after_transient']:.3f} rad (ratio {tr:.2f}), sync "
            f"{m0['sync_error_peak_after_transient']:.3f}/{m1['sync_error_peak_after_transient']:.3f} rad (ratio {sy:.2f}); "
            "the coupled run at most half")
    return _verdict([_finished(res), (text, tr <= 0.5 and sy <= 0.5)])


def _planar5_sync_delay(res: Any, ctx: _Context) -> tuple[str, bool]:
    e = res.sync_error(delayed=True)
    peaks = [_peak(res, e, a, a + 5.0) for a in (5.0, 10.0, 15.0, 20.0, 25.0)]
    q = res.sync_error()
    late, early = _peak(res, q, 25.0), _peak(res, q, 0.0, 5.0)
    return _verdict([
        _finished(res),
        ("delay-output sync error (2.18), 5-s window peaks from 5 s: " + ", ".join(f"{p:.2e}" for p in peaks)
         + " (decreasing, last < 20 % of first)", all(b < a for a, b in zip(peaks, peaks[1:])) and peaks[-1] < 0.2 * peaks[0]),
        (f"sync error of q after 25 s {late:.2e} = {late / early:.1%} of its first-5-s peak (< 20 %)", late < 0.2 * early),
    ])


# Chapter 3 -----------------------------------------------------------------------------------


def _planar4_nosync(res: Any, ctx: _Context) -> tuple[str, bool]:
    track = res.tracking_error()
    peaks = [_peak(res, track[i], 10.0) for i in range(4)]
    return _verdict([
        _finished(res),
        (f"start errors ≥ {track[:, 0].min():.2f} m; tracking-error peaks after 10 s "
         + ", ".join(f"{p * 1000:.3g}" for p in peaks) + " mm (< 10 mm each)",
         all(p < 0.01 for p in peaks) and bool(track[:, 0].min() > 0.1)),
    ])


def _planar4_sync(res: Any, ctx: _Context) -> tuple[str, bool]:
    alone = ctx.run("ch3.planar4_nosync")
    sync, track = res.sync_error(), res.tracking_error().max(axis=0)
    t_sync, t_track = float(res.t[np.argmax(sync < 0.05)]), float(res.t[np.argmax(track < 0.05)])
    t_alone = float(alone.t[np.argmax(alone.sync_error() < 0.05)])
    no1 = ctx.run("ch3.planar4_sync", drop_subtask=0)
    no4 = ctx.run("ch3.planar4_sync", drop_subtask=3)
    q11, q11_free = _mean(res, res.signal("q", robot=0)[:, 0], 20.0), _mean(no1, no1.signal("q", robot=0)[:, 0], 20.0)
    arm = res.scenario.model(3)
    w = np.array([arm.manipulability(q) for q in res.signal("q", robot=3)])
    w_free = np.array([arm.manipulability(q) for q in no4.signal("q", robot=3)])
    m, m_free = _mean(res, w, 10.0), _mean(no4, w_free, 10.0)
    return _verdict([
        _finished(res),
        (f"after 10 s sync {_peak(res, sync, 10.0) * 1000:.3g} mm, tracking {_peak(res, track, 10.0) * 1000:.3g} mm (< 10 mm)",
         _peak(res, sync, 10.0) < 0.01 and _peak(res, track, 10.0) < 0.01),
        (f"below 5 cm: sync at {t_sync:.2f} s, before tracking at {t_track:.2f} s and before the uncoupled sync at {t_alone:.2f} s",
         t_sync < t_track and t_sync < t_alone),
        (f"q_11 mean after 20 s {q11:.3f} rad (within 0.1 of 1), without ψ1 {q11_free:.3f} (> 0.3 away)",
         abs(q11 - 1.0) < 0.1 and abs(q11_free - 1.0) > 0.3),
        (f"agent 4 manipulability mean after 10 s {m:.4f} vs {m_free:.4f} without ψ4 (> 1.05×)", m > 1.05 * m_free),
    ])


def _tv_pair(tv: Any, naive: Any) -> list[tuple[str, bool]]:
    e_naive, e_tv = naive.sync_error(), tv.sync_error()

    def axis_peak(res: Any, k: int) -> float:
        x = [res.signal("X", robot=i)[:, k] for i in range(4)]
        errs = np.abs(np.array([x[j] - x[i] for j, i in res.scenario.edges()]))
        return _peak(res, errs.max(axis=0), 10.0)

    axes = [(axis_peak(tv, k), axis_peak(naive, k)) for k in range(2)]
    return [
        (f"sync-error peak after 10 s: (3.22) {_peak(tv, e_tv, 10.0) * 1000:.3g} mm < naive (3.15) "
         f"{_peak(naive, e_naive, 10.0) * 1000:.3g} mm", _peak(tv, e_tv, 10.0) < _peak(naive, e_naive, 10.0)),
        ("per axis x, y (Figs 3.6, 3.7): " + ", ".join(f"{a * 1000:.3g} < {b * 1000:.3g} mm" for a, b in axes),
         all(a < b for a, b in axes)),
    ]


def _planar4_tv_naive(res: Any, ctx: _Context) -> tuple[str, bool]:
    return _verdict([_finished(res), *_tv_pair(ctx.run("ch3.planar4_tv"), res)])


def _planar4_tv(res: Any, ctx: _Context) -> tuple[str, bool]:
    e = res.sync_error()
    late, mid = _peak(res, e, 20.0), _peak(res, e, 10.0, 20.0)
    return _verdict([
        _finished(res), *_tv_pair(res, ctx.run("ch3.planar4_tv_naive")),
        (f"keeps shrinking: peak after 20 s {late * 1000:.3g} mm < 10-20 s {mid * 1000:.3g} mm", late < mid),
    ])


def _omni3_tv(res: Any, ctx: _Context) -> tuple[str, bool]:
    e = res.sync_error()
    laps = [_peak(res, e, a, a + 10.0) for a in (0.0, 10.0, 20.0, 30.0)]
    tau = max(float(np.max(np.abs(res.signal("tau", robot=i)[res.window(10.0)]))) for i in range(3))
    drift = max(
        float(np.max(np.abs(res.signal("theta_hat", robot=i) - np.array(res.scenario.get(f"robots.{i}.controller.theta0"))))
              / np.max(np.abs(res.scenario.get(f"robots.{i}.controller.theta0"))))
        for i in range(3)
    )
    return _verdict([
        _finished(res),
        ("sync-error peak per 10-s lap " + ", ".join(f"{p:.3g}" for p in laps) + " mm (first > 50, second < 1 % of it, decreasing)",
         laps[0] > 50.0 and laps[1] < 0.01 * laps[0] and all(b < a for a, b in zip(laps, laps[1:]))),
        (f"max |τ| after 10 s {tau:.1f} mN·m (< 1000)", tau < 1000.0),
        (f"max |Θ̂ − Θ̂(0)| / max |Θ̂(0)| = {drift:.3f} (< 0.5)", drift < 0.5),
    ])


# Chapter 4 -----------------------------------------------------------------------------------

_FINAL = ("e1", "e2", "ed1", "ed2")


def _finals(res: Any, limit: float) -> tuple[str, bool]:
    f = {s: float(_norms(res, s)[-1]) for s in _FINAL}
    text = "at the end " + ", ".join(f"|{s}| {v:.1e}" for s, v in f.items()) + f" (< {limit:g})"
    return text, all(v < limit for v in f.values())


def _teleop_damping(res: Any, ctx: _Context) -> tuple[str, bool]:
    v = res.signal("storage")
    g = res.gains["theorem_4_2"]
    k_d = float(res.scenario.get("teleop.human.k_d"))
    k_r, lam = float(res.scenario.get("teleop.k_r")), float(res.scenario.get("teleop.lambda"))
    t_bar = float(res.gains["t_bar"])
    up, lo = st.lambda_upper(k_d, k_r, t_bar), st.lambda_lower(k_d, k_r)
    return _verdict([
        _finished(res), _finals(res, 1e-3),
        (f"V ≤ V(0): max V / V(0) = {v.max() / v[0]:.9f} ({res.storage_name})", bool(v.max() <= v[0] * (1 + 1e-9))),
        (f"Theorem 4.2: Λ = {up:.4f} > λ = {lam:g} > k_d/(2k_r) = {lo:.3f} (engine: {g['lambda_upper']:.4f}, {g['lambda_lower']:.3f})",
         bool(st.theorem_4_2(lam, k_d, k_r, t_bar)) and bool(g["satisfied"]) and math.isclose(up, g["lambda_upper"], rel_tol=1e-9)),
    ])


def _teleop_joint_limits(res: Any, ctx: _Context) -> tuple[str, bool]:
    q2 = res.signal("q2")[res.window(5.0)]
    lo, hi = q2.min(axis=0), q2.max(axis=0)
    return _verdict([
        _finished(res),
        (f"t ≥ 5 s: q21 ∈ [{lo[0]:.3f}, {hi[0]:.3f}] ⊂ [−0.5, 0.5], q22 ∈ [{lo[1]:.3f}, {hi[1]:.3f}] ⊂ [−1, 0.5]",
         bool(-0.5 < lo[0] and hi[0] < 0.5 and -1.0 < lo[1] and hi[1] < 0.5)),
        _finals(res, 1e-3),
    ])


def _clearance(res: Any) -> np.ndarray:
    """min over the protected points (far ends of slave links 1 and 2) of |X_k − X_o| − r, from q2
    (obstacle of SCENARIOS.md: X_o = [0.1, 0.9], r = 0.35)."""
    model = res.scenario.model(1)
    centre, r = np.array([0.1, 0.9]), 0.35
    out = np.empty(res.t.size)
    for i, q in enumerate(res.signal("q2")):
        pts = [np.asarray(model.fk(q, link=k, at=model.link_lengths[k])) for k in (0, 1)]
        out[i] = min(np.linalg.norm(p - centre) for p in pts) - r
    return out


def _teleop_obstacle(res: Any, ctx: _Context, *, avoid: bool) -> tuple[str, bool]:
    c = _clearance(res)
    e_end = max(_norms(res, "e1")[-1], _norms(res, "e2")[-1])
    where = f"min d − r = {c.min() * 100:+.1f} cm at t = {res.t[c.argmin()]:.1f} s"
    return _verdict([
        _finished(res),
        (where + (" (> 0: outside r)" if avoid else " (< 0: a link enters the safe circle)"),
         bool(c.min() > 0.0) if avoid else bool(c.min() < 0.0)),
        (f"tracking kept: max(|e1|, |e2|) at the end {e_end:.1e} m (< 0.1)", e_end < 0.1),
    ])


def _teleop_wall(res: Any, ctx: _Context) -> tuple[str, bool]:
    x2 = res.signal("x2")
    contact = float(res.t[np.argmax(x2[:, 0] < 0.0)])
    pull = res.window(22.0, 29.98)
    x1, f1, f2 = res.signal("x1")[pull], res.signal("f1")[pull], res.signal("f2")[pull]
    emax = max(_norms(res, "e1").max(), _norms(res, "e2").max())
    e0 = _norms(res, "e1")[0]
    off = ctx.run("ch4.teleop_wall", {"robots.1.subtasks": []})
    m_on = float(res.signal("manipulability_slave")[res.window(15.0)].mean())
    m_off = float(off.signal("manipulability_slave")[off.window(15.0)].mean())
    return _verdict([
        _finished(res),
        (f"first contact at t = {contact:.2f} s (18-20.5)", bool(x2[:, 0].min() < 0.0 and 18.0 <= contact <= 20.5)),
        (f"t ∈ [22, 30): master x1 ≥ {x1[:, 0].min():.3f} m (held back, > −0.42), F1x ≤ {f1[:, 0].max():.2f} N (< −3), "
         f"F2x ≤ {f2[:, 0].max():.2f} N (< −2)",
         bool(x1[:, 0].min() > -0.42 and f1[:, 0].max() < -3.0 and f2[:, 0].max() < -2.0)),
        (f"bounded: max |e_i| {emax:.3f} ≤ |e1(0)| {e0:.3f}; |e1|, |e2| at the end {_norms(res, 'e1')[-1]:.1e}, "
         f"{_norms(res, 'e2')[-1]:.1e} (< 5e-3)",
         bool(emax <= e0 * (1 + 1e-9) and _norms(res, "e1")[-1] < 5e-3 and _norms(res, "e2")[-1] < 5e-3)),
        (f"slave manipulability mean after 15 s {m_on:.3f} with (4.39) vs {m_off:.3f} without (> +0.05)", m_on > m_off + 0.05),
    ])


# Chapter 5 -----------------------------------------------------------------------------------

_Q_D = np.array([0.4, 0.5, 0.3])


def _final_error(res: Any) -> float:
    return float(np.max(np.abs(res.signal("q")[-1] - res.q_d)))


def _direct(res: Any, ctx: _Context) -> tuple[str, bool]:
    if res.status != "diverged":
        return f"{res.status}: peak error {res.metrics['peak_error']:.3g} rad (expected to diverge)", False
    return f"diverged at t = {res.diverged_at:.3g} s ({res.reason}) (< 5 s)", bool(res.diverged_at < 5.0)


def _scattering(res: Any, ctx: _Context) -> tuple[str, bool]:
    x_c0 = [0.1, -0.1, 0.2]
    off = ctx.run("ch5.scattering", {"setpoint.x_c0": x_c0, "t_final": 80.0, "record_every": 100})
    want = np.asarray(res.scenario.get("robots.0.q0"), float) + res.q_d - np.array(x_c0)
    dev = float(np.max(np.abs(off.signal("q")[-1] - want)))
    return _verdict([
        _finished(res),
        (f"final max_j |q_j − q_d,j| = {_final_error(res):.1e} rad (< 1e-3)", _final_error(res) < 1e-3),
        (f"x_c(0) = {x_c0}: final q within {dev:.1e} rad of (5.22)'s q(0) + q_d − x_c(0) (< 1e-4, 80 s)",
         off.status == "finished" and dev < 1e-4),
    ])


def _scaled(res: Any, ctx: _Context) -> tuple[str, bool]:
    pf = ctx.run("ch5.position_feedback")
    err, err_p = _final_error(res), _final_error(pf)
    peak = float(np.max(np.abs(res.signal("q") - res.q_d)))
    return _verdict([
        _finished(res),
        (f"bounded: peak |q − q_d| {peak:.3f} rad (< 1)", peak < 1.0),
        (f"not regulated: final error {err:.3e} rad (> 1e-2, > 100× position feedback's {err_p:.1e})",
         err > 1e-2 and err > 100 * err_p),
    ])


def _position_feedback(res: Any, ctx: _Context) -> tuple[str, bool]:
    err = _final_error(res)
    tail = float(np.max(np.abs(res.signal("q")[res.window(res.t[-1] - 2.0)] - res.q_d)))
    return _verdict([
        _finished(res),
        (f"final error {err:.1e} rad (< 1e-3), over the last 2 s {tail:.1e} (< 2e-3)", err < 1e-3 and tail < 2e-3),
    ])


CLAIMS: dict[str, Claim] = {
    "ch2.omni_sync": Claim("sync and bounded estimates (Fig 2.2, 2.3)", _omni_sync),
    "ch2.omni_sync_delay": Claim("sync independent of delay (Fig 2.4–2.6)", _omni_sync_delay),
    "ch2.omni_human": Claim("all agents leave the trajectory together while the human acts, return after (Fig 2.7)",
                            _omni_human),
    "ch2.omni_human_delay": Claim("bounded sync errors (Fig 2.8, 2.9); the agents move together under the push",
                                  _omni_human),
    "ch2.planar5_nosync": Claim("tracking errors notable, sync errors large (Fig 2.11)",
                                lambda r, c: _planar5_pair(r, c, coupled=False)),
    "ch2.planar5_sync": Claim("tracking and sync both better (Fig 2.12)", lambda r, c: _planar5_pair(r, c, coupled=True)),
    "ch2.planar5_sync_delay": Claim("stable, sync errors → 0 (Fig 2.13)", _planar5_sync_delay),
    "ch3.planar4_nosync": Claim("each tip tracks alone (Fig 3.2a)", _planar4_nosync),
    "ch3.planar4_sync": Claim("tips synchronize, then track (Fig 3.2b); q_11 → 1 rad (Fig 3.3b); manipulability of "
                              "agent 4 rises (Fig 3.4)", _planar4_sync),
    "ch3.planar4_tv_naive": Claim("abnormal oscillations (Fig 3.5a): worse synchronization than (3.22)", _planar4_tv_naive),
    "ch3.planar4_tv": Claim("sync without the oscillations, faster (Fig 3.5b, 3.6, 3.7)", _planar4_tv),
    "ch3.omni3_tv": Claim("bounded torques and estimates, sync errors → 0 (Fig 3.8b–3.10)", _omni3_tv),
    "ch4.teleop_damping": Claim("e_i, ė_i → 0 (Fig 4.3a, 4.4a); gains satisfy Theorem 4.2", _teleop_damping),
    "ch4.teleop_joint_limits": Claim("tracking kept, joints stay in range (Fig 4.3b, c, 4.4b)", _teleop_joint_limits),
    "ch4.teleop_obstacle_off": Claim("the slave's links enter the safe circle (Fig 4.5)",
                                     lambda r, c: _teleop_obstacle(r, c, avoid=False)),
    "ch4.teleop_obstacle": Claim("links stay outside r, tracking kept (Fig 4.6)", lambda r, c: _teleop_obstacle(r, c, avoid=True)),
    "ch4.teleop_wall": Claim("contact near t = 19, force reflected, bounded errors, manipulability higher than without "
                             "the sub-task (Fig 4.7)", _teleop_wall),
    "ch5.direct": Claim("unstable (the text, citing [7])", _direct),
    "ch5.scattering": Claim("q → q_d (Fig 5.7); with x_c(0) ≠ q(0) the offset of (5.22)", _scattering),
    "ch5.scaled": Claim("stable, not regulated to q_d (Fig 5.8)", _scaled),
    "ch5.position_feedback": Claim("regulated (Fig 5.9)", _position_feedback),
    "ch5.position_feedback_fast": Claim("regulated even as dT/dt → 1 (Fig 5.10)", _position_feedback),
}


# --- stability maps -----------------------------------------------------------------------


@dataclass(frozen=True)
class MapSpec:
    """A stability map: ``table()`` runs its sweep(s) and returns the table with the ``x`` and
    ``y`` columns; ``bound(x, y)`` is the analytic region."""

    title: str
    bound_label: str
    x: str
    y: str
    settings: str
    table: Callable[[], Any]
    bound: Callable[[Any, Any], Any]


def _sweep_along(scenario: Any, column: str, values: Sequence[float], changes: Callable[[float], Mapping[str, Any]],
                 space: Mapping[str, Any]) -> Any:
    """``netrobots.sweep`` of ``space`` once per value of a derived quantity (``column``) that
    changes several fields together (``changes(value)``), concatenated with ``column`` added."""
    import netrobots
    import pandas as pd

    parts = []
    for v in values:
        df = netrobots.sweep(scenario.update(dict(changes(v))), space, workers=1, verbose=False)
        df.insert(1, column, float(v))
        parts.append(df)
    out = pd.concat(parts, ignore_index=True)
    out["run"] = np.arange(len(out))
    out.attrs["sweep"] = parts[0].attrs.get("sweep", {}) | {"along": column}
    return out


# (5.40) scaled by c: T1 = c (0.15 + 0.10 sin(2πt/3)), T2 = c (0.15 − 0.10 sin(2πt/3)); T1 + T2 = 0.3 c
_C_540 = [0.1, 0.2, 0.35, 0.5, 0.7, 0.85, 1.0, 1.25, 1.5, 2.0]
_K2 = [40.0, 60.0, 90.0, 130.0, 180.0, 250.0, 370.0, 550.0, 800.0, 1200.0]
_MAP5_T = 20.0


def _ch5_changes(t_m: float) -> dict[str, Any]:
    c = t_m / 0.3
    return {"setpoint.delay_forward.mean": 0.15 * c, "setpoint.delay_forward.amplitude": 0.10 * c,
            "setpoint.delay_backward.mean": 0.15 * c, "setpoint.delay_backward.amplitude": -0.10 * c}


def _ch5_table(b_n: float) -> Callable[[], Any]:
    def run() -> Any:
        import netrobots

        sc = netrobots.preset("ch5.position_feedback").update({"t_final": _MAP5_T, "record_every": 100,
                                                               "setpoint.B_n": b_n})
        return _sweep_along(sc, "T_M", [0.3 * c for c in _C_540], _ch5_changes, {"setpoint.K2": _K2})

    return run


# ch4.teleop_damping with T1 = 0.3 c, T2 = 0.4 c, T̄ = 0.7 c
_TBAR = [0.1, 0.3, 0.7, 1.2, 1.9, 2.8]
_LAMBDA = [0.1, 0.2, 0.4, 0.8, 1.2, 1.7, 2.4, 3.4]
_MAP4_T, _MAP4_DT = 12.0, 1e-3


def _ch4_table() -> Any:
    import netrobots

    sc = netrobots.preset("ch4.teleop_damping").update({"t_final": _MAP4_T, "dt": _MAP4_DT, "record_every": 100})
    return _sweep_along(
        sc, "T_bar", _TBAR,
        lambda tb: {"teleop.delay_master_to_slave.value": 0.3 * tb / 0.7, "teleop.delay_slave_to_master.value": 0.4 * tb / 0.7},
        {"teleop.lambda": _LAMBDA},
    )


# ch3.planar4_tv: every edge's delay frequency ω (max dT/dt = 0.5 ω on edges 1->2, 2->3) and one d
_OMEGA = [0.2, 0.8, 1.4, 1.8, 1.96]
_D = [0.3, 0.6, 0.85, 1.0, 1.15, 1.4]
_MAP3_T, _MAP3_TRANSIENT, _MAP3_DT = 8.0, 4.0, 2e-3


def _ch3_table() -> Any:
    import netrobots

    sc = netrobots.preset("ch3.planar4_tv").update({"t_final": _MAP3_T, "transient": _MAP3_TRANSIENT, "dt": _MAP3_DT,
                                                    "record_every": 50,
                                                    "coupling.allow_d_violation": True})
    df = netrobots.sweep(sc, {"edges.*.delay.omega": _OMEGA, "edges.*.d": _D}, workers=1, verbose=False)
    delays = [sc.get(p.rsplit(".", 1)[0]) for p in df.attrs["sweep"]["paths"]["edges.*.delay.omega"]]
    rates = {w: max(st.max_delay_rate(d | {"omega": w}) for d in delays) for w in _OMEGA}
    df.insert(1, "max dT/dt", df["edges.*.delay.omega"].map(rates).astype(float))
    return df


MAPS: dict[str, MapSpec] = {
    "map.thm_5_3": MapSpec(
        "Theorem 5.3 over (T_M, K2): ch5.position_feedback, B_n = 0", "Theorem 5.3: K2 < K1/T_M", "T_M", "setpoint.K2",
        f"ch5.position_feedback with B_n = 0, t_final = {_MAP5_T:g} s; delays (5.40) scaled by c: T1 = c(0.15 + 0.10 sin 2πt/3), "
        f"T2 = c(0.15 − 0.10 sin 2πt/3), so T_M = max(T1 + T2) = 0.3c ∈ [{0.3 * _C_540[0]:.2g}, {0.3 * _C_540[-1]:.2g}] s "
        f"({len(_C_540)} values); K2 the same on all three joints, {len(_K2)} values in [{_K2[0]:g}, {_K2[-1]:g}] mN·m/rad; "
        "K1 = b = 50.",
        _ch5_table(0.0), lambda tm, k2: st.theorem_5_3(50.0, k2, tm)),
    "map.cor_5_1": MapSpec(
        "Corollary 5.1 over (T_M, K2): ch5.position_feedback, B_n = 40", "Corollary 5.1: K2 < (K1 + B_n)/T_M", "T_M",
        "setpoint.K2",
        f"as map.thm_5_3 with the preset's natural damping B_n = 40 mN·m·s/rad.",
        _ch5_table(40.0), lambda tm, k2: st.corollary_5_1(50.0, k2, tm, 40.0)),
    "map.thm_4_2": MapSpec(
        "Theorem 4.2 over (λ, T̄): ch4.teleop_damping", "Theorem 4.2: Λ(k_d, k_r, T̄) > λ > k_d/(2k_r)", "teleop.lambda", "T_bar",
        f"ch4.teleop_damping (k_d = 12, k_r = 8), t_final = {_MAP4_T:g} s, dt = {_MAP4_DT:g} s (the preset's 2 ms "
        "diverges within 3 steps from λ ≈ 2.4: a step-size limit); T1 = 0.3c, T2 = 0.4c so T̄ = T1 + T2 = 0.7c ∈ "
        f"[{_TBAR[0]:g}, {_TBAR[-1]:g}] s ({len(_TBAR)} values); λ: {len(_LAMBDA)} values in [{_LAMBDA[0]:g}, {_LAMBDA[-1]:g}].",
        _ch4_table, lambda lam, tb: st.theorem_4_2(lam, 12.0, 8.0, tb)),
    "map.eq_3_21": MapSpec(
        "(3.21) over (max dT/dt, d): ch3.planar4_tv", "(3.21): d² ≤ 1 − max dT/dt", "max dT/dt", "edges.*.d",
        f"ch3.planar4_tv with coupling.allow_d_violation = true, t_final = {_MAP3_T:g} s, transient = {_MAP3_TRANSIENT:g} s, "
        f"dt = {_MAP3_DT:g} s; "
        f"every edge's delay frequency ω ∈ {_OMEGA} (max dT/dt = 0.5ω, edges 1->2 and 2->3), one d on every edge ∈ {_D}.",
        _ch3_table, lambda rate, d: st.condition_3_21(d, rate)),
}


# --- jobs (run in worker processes) -------------------------------------------------------


def _preset_job(name: str, out: str) -> dict[str, Any]:
    t0, c0 = time.perf_counter(), time.process_time()
    row: dict[str, Any] = {"kind": "preset", "name": name, "figure": "", "claim": "", "measured": "", "passed": None,
                           "plots": [], "error": None}
    try:
        import netrobots
        from netrobots.plotting import plot_result

        sc = netrobots.preset(name)
        row["figure"] = sc.figure
        claim = CLAIMS.get(name)
        row["claim"] = claim.text if claim else "(no criterion for this preset in netrobots/reproduce.py)"
        res = _Context._cache.get((name, ()))  # a grouped partner's criterion may have run it
        if res is None:
            res = netrobots.simulate(sc)
        row["sim_time"] = float(res.wall_time)
        row["status"] = res.status
        row["warnings"] = list(res.warnings)
        if claim is not None:
            t1 = time.perf_counter()
            measured, passed = claim.check(res, _Context(name, res))
            row.update(measured=measured, passed=bool(passed), check_time=time.perf_counter() - t1)
        folder = Path(out) / "presets" / name
        row["plots"] = [str(p.relative_to(out)) for p in plot_result(res, folder)]
    except Exception:  # noqa: BLE001 - reported as a crash of this preset
        row["error"] = traceback.format_exc()
    row["time"], row["cpu_time"] = time.perf_counter() - t0, time.process_time() - c0
    return row


def _group_job(names: Sequence[str], out: str) -> list[dict[str, Any]]:
    """Presets whose criteria compare with each other, run in one process (their runs are shared)."""
    return [_preset_job(n, out) for n in names]


def _map_job(key: str, out: str) -> dict[str, Any]:
    t0, c0 = time.perf_counter(), time.process_time()
    spec = MAPS[key]
    row: dict[str, Any] = {"kind": "map", "name": key, "title": spec.title, "bound_label": spec.bound_label,
                           "settings": spec.settings, "plots": [], "error": None}
    try:
        table = spec.table()
        row["sweep_time"] = time.perf_counter() - t0
        folder = Path(out) / "maps"
        folder.mkdir(parents=True, exist_ok=True)
        png = folder / f"{key}.png"
        shares = st.stability_map(table, spec.x, spec.y, bound=spec.bound, bound_label=spec.bound_label, out=png,
                                  title=spec.title)
        keep = [c for c in table.columns if c not in ("seed", "warnings")]
        table[keep].to_csv(folder / f"{key}.csv", index=False)
        cats = st.classify(table)
        row.update(
            bound_stable=shares.bound_stable, stable_missed=shares.stable_missed, runs=len(table),
            counts={str(k): int(v) for k, v in cats.value_counts().items()},
            inside=int(np.sum(np.asarray(spec.bound(table[spec.x].to_numpy(float), table[spec.y].to_numpy(float)), bool))),
            plots=[str(png.relative_to(out)), str((folder / f"{key}.csv").relative_to(out))],
        )
    except Exception:  # noqa: BLE001
        row["error"] = traceback.format_exc()
    row["time"], row["cpu_time"] = time.perf_counter() - t0, time.process_time() - c0
    return row


# --- the driver ---------------------------------------------------------------------------

# presets whose criteria use each other's runs: one job each group, so nothing runs twice
_GROUPS = [("ch2.omni_sync", "ch2.omni_sync_delay"), ("ch2.planar5_nosync", "ch2.planar5_sync"),
           ("ch3.planar4_nosync", "ch3.planar4_sync"), ("ch3.planar4_tv", "ch3.planar4_tv_naive"),
           ("ch5.position_feedback", "ch5.scaled")]  # fmt: skip
# rough CPU cost of each job in seconds (for scheduling the longest first)
_COST = {"map.thm_4_2": 14, "map.thm_5_3": 9, "map.cor_5_1": 9, "map.eq_3_21": 9, "ch3.planar4_nosync": 22,
         "ch3.planar4_tv": 18, "ch2.planar5_nosync": 14, "ch2.omni_sync": 11}  # fmt: skip


def _jobs(presets: Sequence[str], maps: Sequence[str]) -> list[tuple[str, Any]]:
    jobs: list[tuple[str, Any]] = [("map", k) for k in maps]
    left = list(presets)
    for group in _GROUPS:
        members = tuple(n for n in group if n in left)
        if len(members) > 1:
            jobs.append(("group", members))
            left = [n for n in left if n not in members]
    jobs += [("preset", n) for n in left]
    jobs.sort(key=lambda j: -_COST.get(j[1] if j[0] != "group" else j[1][0], 6))
    return jobs


def _lost(kind: str, what: Any, why: str) -> list[dict[str, Any]]:
    """Rows for a job whose worker process failed."""
    names = [what] if isinstance(what, str) else list(what)
    return [{"kind": "map" if kind == "map" else "preset", "name": n, "figure": "", "claim": "", "measured": "",
             "passed": None, "plots": [], "title": n, "bound_label": "", "settings": "", "time": 0.0, "cpu_time": 0.0,
             "error": f"the worker process running {', '.join(names)} failed: {why}"} for n in names]


def _call(kind: str, what: Any, out: str) -> list[dict[str, Any]]:
    if kind == "map":
        return [_map_job(what, out)]
    if kind == "group":
        return _group_job(what, out)
    return [_preset_job(what, out)]


def _select(only: str | Sequence[str] | None) -> tuple[list[str], list[str]]:
    import netrobots

    presets, maps = list(netrobots.list_presets()), list(MAPS)
    if only is None:
        return presets, maps
    patterns = [p.strip() for p in (only.split(",") if isinstance(only, str) else only) if p.strip()]
    if not patterns:
        raise InvalidInput(f"only: {only!r}: expected a pattern such as 'ch5.*' or 'map.*'")
    pick = lambda names: [n for n in names if any(fnmatch.fnmatchcase(n, p) for p in patterns)]  # noqa: E731
    chosen = pick(presets), pick(maps)
    if not chosen[0] and not chosen[1]:
        raise InvalidInput(f"only: {only!r} matches no preset (netrobots list) and no map ({', '.join(maps)})")
    return chosen


def reproduce(out: str | os.PathLike[str] = "out/reproduce", only: str | Sequence[str] | None = None,
              verbose: bool = True, workers: int | None = None) -> dict[str, Any]:
    """Run the presets and maps (``only``: shell patterns, module docs), write ``out/report.md``,
    ``out/index.html`` and ``out/summary.json``; returns the summary (``presets``, ``maps``,
    ``wall_time``, ``crashed``). ``workers``: processes (default: one per core)."""
    t0 = time.perf_counter()
    presets, maps = _select(only)
    _Context._cache.clear()  # runs of an earlier call in this process (worker processes start empty)
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    jobs = _jobs(presets, maps)
    nproc = max(1, min(workers or os.cpu_count() or 1, len(jobs)))
    bar = _bar(len(presets) + len(maps), verbose)
    rows: list[dict[str, Any]] = []

    def done(row: dict[str, Any]) -> None:
        rows.append(row)
        if bar is not None:
            mark = "CRASH" if row["error"] else ("map" if row["kind"] == "map" else
                                                 {True: "pass", False: "FAIL", None: "n/a"}[row["passed"]])
            bar.write(f"  {mark:<5} {row['name']:<28} {row['time']:6.1f} s")
            bar.set_postfix_str(f"done {row['name']}")
            bar.update(1)

    try:
        if nproc == 1:
            for kind, what in jobs:
                if bar is not None:
                    bar.set_postfix_str(f"running {what if isinstance(what, str) else ', '.join(what)}")
                for row in _call(kind, what, str(root)):
                    done(row)
        else:
            ctx = multiprocessing.get_context("spawn")
            with cf.ProcessPoolExecutor(max_workers=nproc, mp_context=ctx) as pool:
                futs = {pool.submit(_call, kind, what, str(root)): (kind, what) for kind, what in jobs}
                if bar is not None:
                    bar.set_postfix_str(f"running {len(futs)} jobs on {nproc} processes")
                for fut in cf.as_completed(futs):
                    try:
                        got = fut.result()
                    except Exception as err:  # noqa: BLE001 - a worker died (e.g. a segfault): report it
                        got = _lost(*futs[fut], f"{type(err).__name__}: {err}")
                    for row in got:
                        done(row)
    finally:
        if bar is not None:
            bar.close()
    order = {n: i for i, n in enumerate(presets + maps)}
    rows.sort(key=lambda r: order[r["name"]])
    summary: dict[str, Any] = {
        "generated": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "wall_time": time.perf_counter() - t0,
        "processes": nproc,
        "cpu_time_jobs": 0.0,
        "presets": [r for r in rows if r["kind"] == "preset"],
        "maps": [r for r in rows if r["kind"] == "map"],
    }
    summary["crashed"] = any(r["error"] for r in rows)
    summary["cpu_time_jobs"] = float(sum(r.get("cpu_time", 0.0) for r in rows))
    _write_reports(root, summary)
    summary["wall_time"] = time.perf_counter() - t0
    (root / "summary.json").write_text(json.dumps(summary, indent=1, default=_json_default, allow_nan=True) + "\n",
                                       encoding="utf-8")
    if verbose:
        p = summary["presets"]
        npass = sum(1 for r in p if r["passed"] is True)
        print(f"reproduce: {npass}/{len(p)} claims pass, {len(summary['maps'])} maps, "
              f"{sum(1 for r in rows if r['error'])} crashed; {summary['wall_time']:.1f} s; wrote {root / 'report.md'}, "
              f"{root / 'index.html'}")
    return summary


def _json_default(v: Any) -> Any:
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating,)):
        return float(v)
    if isinstance(v, np.bool_):
        return bool(v)
    return str(v)


def _bar(total: int, verbose: bool) -> Any:
    if not verbose:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover
        return None
    return tqdm(total=total, unit="item", desc="reproduce")


# --- the reports --------------------------------------------------------------------------


def _result_word(r: dict[str, Any]) -> str:
    if r["error"]:
        return "CRASH"
    return {True: "PASS", False: "FAIL", None: "n/a"}[r["passed"]]


def _pct(v: Any) -> str:
    return "n/a" if v is None or not math.isfinite(v) else f"{100 * v:.0f} %"


def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _write_reports(root: Path, s: dict[str, Any]) -> None:
    import netrobots

    presets, maps = s["presets"], s["maps"]
    npass = sum(1 for r in presets if r["passed"] is True)
    nfail = sum(1 for r in presets if r["passed"] is False)
    head = (f"Generated {s['generated']} by `netrobots reproduce` (netrobots {netrobots.__version__}) in "
            f"{s['wall_time']:.1f} s with {s['processes']} process(es) ({s['cpu_time_jobs']:.0f} CPU-seconds in the jobs). Presets: {len(presets)} — {npass} pass, {nfail} fail"
            f"{', ' + str(sum(1 for r in presets if r['error'])) + ' crashed' if any(r['error'] for r in presets) else ''}. "
            f"Stability maps: {len(maps)}.")
    stable_rule = (f"A run counts as *stable* when it finished and its late error is below {st.STABLE_THRESHOLD:g}× its peak "
                   "error: Chapter 5 `error_after_half / peak_error`, Chapter 4 `max(e1,e2,ė1,ė2 at the end) / max(e1,e2 peak)`, "
                   "Chapter 3 `sync_error_peak_after_transient / sync_error_peak` (netrobots.stability.classify). "
                   "Finished runs that do not meet it are *not converged* (their error grew or had not settled).")
    md = ["# netrobots reproduce", "", head, ""]
    md += ["## Presets", "", "| preset | figure | claim | measured | result | run time |", "|---|---|---|---|---|---|"]
    for r in presets:
        t = f"{r.get('sim_time', math.nan):.2f} s sim, {r['time']:.1f} s total"
        md.append(f"| [{r['name']}](#{_anchor(r['name'])}) | {_md_cell(r['figure'])} | {_md_cell(r['claim'])} | "
                  f"{_md_cell(r['measured'] or _last_line(r['error']))} | "
                  f"**{_result_word(r)}** | {t} |")
    if maps:
        md += ["", "## Stability maps", "", stable_rule, "",
               "| map | bound | runs | bound region stable | stable region the bound misses | time |", "|---|---|---|---|---|---|"]
        for r in maps:
            md.append(f"| [{r['name']}](#{_anchor(r['name'])}) | {_md_cell(r['bound_label'])} | {r.get('runs', '—')} | "
                      f"{_pct(r.get('bound_stable'))} | {_pct(r.get('stable_missed'))} | {r['time']:.1f} s |")
    for r in presets:
        md += ["", f"### {r['name']}", "", f"{r['figure']} — **{_result_word(r)}**", "", f"- claim: {r['claim']}",
               f"- measured: {r['measured'] or '—'}",
               f"- run time: simulation {r.get('sim_time', math.nan):.2f} s; criterion "
               f"{r.get('check_time', 0.0):.2f} s (with its comparison runs); total with plots {r['time']:.1f} s"]
        if r.get("warnings"):
            md.append("- warnings: " + "; ".join(r["warnings"]))
        if r["error"]:
            md += ["", "```", r["error"].rstrip(), "```"]
        md.append("")
        md += [f"![{r['figure']} — {Path(p).stem}]({p})" for p in r["plots"]]
    for r in maps:
        md += ["", f"### {r['name']}", "", f"**{r['title']}** — bound: {r['bound_label']}", "", f"- settings: {r['settings']}"]
        if not r["error"]:
            md += [f"- runs: {r['runs']} ({', '.join(f'{v} {k}' for k, v in r['counts'].items())}); inside the bound: {r['inside']}",
                   f"- **share of the bound's region that is stable: {_pct(r['bound_stable'])}**",
                   f"- **share of the stable region the bound misses: {_pct(r['stable_missed'])}**",
                   f"- time: {r['time']:.1f} s (sweep {r.get('sweep_time', math.nan):.1f} s); table: [{Path(r['plots'][1]).name}]({r['plots'][1]})",
                   "", f"![{r['title']}]({r['plots'][0]})"]
        else:
            md += ["", "```", r["error"].rstrip(), "```"]
    (root / "report.md").write_text("\n".join(md) + "\n", encoding="utf-8")

    e = html.escape
    css = ("body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}table{border-collapse:collapse;font-size:90%}"
           "td,th{border:1px solid #ccc;padding:4px;vertical-align:top}.PASS{color:#2e7d32;font-weight:bold}"
           ".FAIL,.CRASH{color:#c62828;font-weight:bold}img{max-width:560px;margin:4px;border:1px solid #eee}")
    h = [f"<!doctype html><html><head><meta charset='utf-8'><title>netrobots reproduce</title><style>{css}</style></head><body>",
         "<h1>netrobots reproduce</h1>", f"<p>{e(head)}</p>", "<h2>Presets</h2>",
         "<table><tr><th>preset</th><th>figure</th><th>claim</th><th>measured</th><th>result</th><th>run time</th></tr>"]
    for r in presets:
        w = _result_word(r)
        h.append(f"<tr><td><a href='#{_anchor(r['name'])}'>{e(r['name'])}</a></td><td>{e(r['figure'])}</td><td>{e(r['claim'])}</td>"
                 f"<td>{e(r['measured'])}</td><td class='{w}'>{w}</td>"
                 f"<td>{r.get('sim_time', math.nan):.2f}&nbsp;s&nbsp;sim, {r['time']:.1f}&nbsp;s&nbsp;total</td></tr>")
    h.append("</table>")
    if maps:
        h += ["<h2>Stability maps</h2>", f"<p>{e(stable_rule)}</p>",
              "<table><tr><th>map</th><th>bound</th><th>runs</th><th>bound region stable</th>"
              "<th>stable region the bound misses</th><th>time</th></tr>"]
        for r in maps:
            h.append(f"<tr><td><a href='#{_anchor(r['name'])}'>{e(r['name'])}</a></td><td>{e(r['bound_label'])}</td>"
                     f"<td>{r.get('runs', '—')}</td><td>{_pct(r.get('bound_stable'))}</td><td>{_pct(r.get('stable_missed'))}</td>"
                     f"<td>{r['time']:.1f} s</td></tr>")
        h.append("</table>")
    for r in presets:
        w = _result_word(r)
        h += [f"<h3 id='{_anchor(r['name'])}'>{e(r['name'])} — {e(r['figure'])} <span class='{w}'>{w}</span></h3>",
              f"<p><b>Claim:</b> {e(r['claim'])}<br><b>Measured:</b> {e(r['measured'] or '—')}<br>"
              f"<b>Run time:</b> simulation {r.get('sim_time', math.nan):.2f} s, total with criterion and plots {r['time']:.1f} s</p>"]
        if r.get("warnings"):
            h.append(f"<p><b>Warnings:</b> {e('; '.join(r['warnings']))}</p>")
        if r["error"]:
            h.append(f"<pre>{e(r['error'])}</pre>")
        h += [f"<a href='{e(p)}'><img src='{e(p)}' alt='{e(r['figure'])} {e(Path(p).stem)}' "
              f"title='{e(r['figure'])} — {e(Path(p).stem)}'></a>" for p in r["plots"]]
    for r in maps:
        h += [f"<h3 id='{_anchor(r['name'])}'>{e(r['name'])}: {e(r['title'])}</h3>", f"<p>{e(r['settings'])}</p>"]
        if not r["error"]:
            h += [f"<p>Runs: {r['runs']} ({e(', '.join(f'{v} {k}' for k, v in r['counts'].items()))}); inside the bound: {r['inside']}."
                  f"<br><b>Share of the bound's region that is stable: {_pct(r['bound_stable'])}</b>"
                  f"<br><b>Share of the stable region the bound misses: {_pct(r['stable_missed'])}</b>"
                  f"<br>Time {r['time']:.1f} s; table <a href='{e(r['plots'][1])}'>{e(Path(r['plots'][1]).name)}</a></p>",
                  f"<img src='{e(r['plots'][0])}' alt='{e(r['title'])}' style='max-width:720px'>"]
        else:
            h.append(f"<pre>{e(r['error'])}</pre>")
    h.append("</body></html>")
    (root / "index.html").write_text("\n".join(h) + "\n", encoding="utf-8")


def _last_line(text: str | None) -> str:
    lines = (text or "").strip().splitlines()
    return lines[-1] if lines else ""


def _anchor(name: str) -> str:
    return name.replace(".", "-").replace("_", "-").lower()


# --- the command line ---------------------------------------------------------------------


def _cli_add(sub: Any) -> None:
    p = sub.add_parser("reproduce", help="run every preset, redraw its figure, check its claim; stability maps; a report")
    p.add_argument("--out", default="out/reproduce", metavar="DIR", help="output directory (default out/reproduce)")
    p.add_argument("--only", metavar="PATTERN",
                   help="shell pattern(s), comma-separated, over preset and map names, e.g. 'ch5.*' or 'map.*'")
    p.add_argument("--workers", type=int, help="processes (default: one per core)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _cli_run(args: Any) -> int:
    summary = reproduce(out=args.out, only=args.only, verbose=not args.quiet, workers=args.workers)
    if args.quiet:
        p = summary["presets"]
        print(f"reproduce: {sum(1 for r in p if r['passed'] is True)}/{len(p)} claims pass; "
              f"{summary['wall_time']:.1f} s; wrote {Path(args.out) / 'report.md'}")
    return 1 if summary["crashed"] else 0
