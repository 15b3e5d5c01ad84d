"""Each preset's "must show" claim (``SCENARIOS.md``) as a measured criterion.

:data:`CLAIMS` maps a preset name to a :class:`Claim`: the claim's text (with the figure or
theorem of the dissertation it comes from) and its check, ``check(result, ctx) → (measured
text, passed)``. The criteria are those of ``tests/test_presets_ch*.py``. A check that needs
another run (a second preset, the same preset with a field changed or a sub-task removed) asks
its :class:`Context`, which caches every run per process so a group of presets that compare
with each other runs each simulation once (:mod:`netrobots.reproduce.pool` keeps such groups in
one job).

The checks read the one ``netrobots.Result`` of every chapter: robot signals by
``signal(name, robot=i)`` (robots counted from 0; in Chapter 4 the master is robot 0 and the
slave robot 1, so the text's e1, q2, F2 are ``signal("e", robot=0)``, ``signal("q", robot=1)``,
``signal("F", robot=1)``), signals of the whole run (``storage``, Chapter 5's controller and
channel) without a robot, and the chapter extras (``sync_error``, ``tracking_error``,
``desired`` on networks; ``gains``, ``norm`` on teleoperation; ``q_d`` on set points).

The measured text joins one part per condition; a part that fails is marked ✗
(:func:`_verdict`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from netrobots import stability as st

__all__ = ["CLAIMS", "Check", "Claim", "Context"]


class Context:
    """Auxiliary runs a criterion compares against (other presets, variants), cached per process."""

    _cache: dict[Any, Any] = {}

    def __init__(self, name: str, result: Any) -> None:
        self._cache[(name, ())] = result

    @classmethod
    def cached(cls, name: str) -> Any:
        """The run of preset ``name`` as given, if a criterion already ran it in this process."""
        return cls._cache.get((name, ()))

    @classmethod
    def clear(cls) -> None:
        """Forget every cached run (a new :func:`netrobots.reproduce.reproduce` call)."""
        cls._cache.clear()

    def run(self, name: str, changes: Mapping[str, Any] | None = None, *, drop_subtask: int | None = None) -> Any:
        """Preset ``name``, with the sub-task of robot ``drop_subtask`` removed and then ``changes``
        (field path → value) applied, simulated once per process."""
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


Check = Callable[[Any, Context], tuple[str, bool]]


@dataclass(frozen=True)
class Claim:
    """A preset's "must show" (``SCENARIOS.md``) and its measured criterion:
    ``check(result, ctx) → (measured text, passed)``."""

    text: str
    check: Check


# --- helpers ---------------------------------------------------------------------------------


def _peak(res: Any, x: np.ndarray, start: float, stop: float | None = None) -> float:
    """Largest value of ``x`` (last axis: time) over ``start ≤ t ≤ stop``."""
    return float(np.nanmax(x[..., res.window(start, stop)]))


def _mean(res: Any, x: np.ndarray, start: float, stop: float | None = None) -> float:
    """Mean of ``x`` (last axis: time) over ``start ≤ t ≤ stop``."""
    return float(np.nanmean(x[..., res.window(start, stop)]))


def _verdict(parts: Sequence[tuple[str, bool]]) -> tuple[str, bool]:
    """Join ``(text, ok)`` parts; failing parts are marked ✗."""
    text = "; ".join(t if ok else f"✗ {t}" for t, ok in parts)
    return text, all(ok for _, ok in parts)


def _finished(res: Any) -> tuple[str, bool]:
    """The run reached t_final."""
    if res.status == "finished":
        return "finished", True
    return f"{res.status} at t = {res.diverged_at:.3g} s ({res.reason})", False


# --- Chapter 2: joint-space synchronization (coupling (2.9)/(2.17), storage (2.21)) --------------


def _omni_sync(res: Any, ctx: Context) -> tuple[str, bool]:
    """Figs 2.2, 2.3: the sync error falls below 5 % of its start within 5 s and 2 % by 25 s;
    the estimates Θ̂ stay bounded (within twice their start)."""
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


def _omni_sync_delay(res: Any, ctx: Context) -> tuple[str, bool]:
    """Figs 2.4–2.6: with delays the sync error converges as without them — every 5-s window
    peak within [0.8, 1.25] of the delay-free run's (``ch2.omni_sync``)."""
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


def _omni_human(res: Any, ctx: Context) -> tuple[str, bool]:
    """Figs 2.7–2.9: while the human pushes agent 3 (11–15 s) every agent leaves the trajectory
    in the same direction, and all return after; sync errors stay bounded."""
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


def _planar5_pair(res: Any, ctx: Context, *, coupled: bool) -> tuple[str, bool]:
    """Figs 2.11, 2.12: after the transient the coupled run's tracking and sync error peaks are at
    most half the uncoupled run's (the same measurement for either preset of the pair)."""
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


def _planar5_sync_delay(res: Any, ctx: Context) -> tuple[str, bool]:
    """Fig 2.13: under delays the delayed-output sync error (2.18) decreases window by window
    and the sync error of q falls below 20 % of its early peak."""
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


def _sampled_gap(res: Any, cont: Any) -> tuple[float, float]:
    """max |q − q_cont| (rad, over every robot and sample) between a sampled run and its continuous
    preset, and the largest |q| of the continuous run (its scale)."""
    n = res.n_robots
    gap = max(float(np.max(np.abs(res.signal("q", robot=i) - cont.signal("q", robot=i)))) for i in range(n))
    return gap, max(float(np.max(np.abs(cont.signal("q", robot=i)))) for i in range(n))


def _planar5_sync_delay_1khz(res: Any, ctx: Context) -> tuple[str, bool]:
    """Fig 2.13 with every controller sampled at 1 kHz (torque and Θ̂ rate held): Theorem 2.6's
    conclusion still holds (the criteria of ``ch2.planar5_sync_delay``), and the run stays within
    1 % of the continuous one's scale."""
    gap, scale = _sampled_gap(res, ctx.run("ch2.planar5_sync_delay"))
    text, ok = _planar5_sync_delay(res, ctx)
    return _verdict([
        (text, ok),
        (f"sampled at 1 kHz: max |q − q_cont| = {gap:.2e} rad over the run (< 1 % of max |q| = {scale:.2f} rad)",
         gap < 0.01 * scale),
    ])


# --- Chapter 3: task-space synchronization (couplings (3.15), (3.22)) ---------------------------


def _planar4_nosync(res: Any, ctx: Context) -> tuple[str, bool]:
    """Fig 3.2a: without coupling each tip still tracks X_d alone (errors < 10 mm after 10 s)."""
    track = res.tracking_error()
    peaks = [_peak(res, track[i], 10.0) for i in range(4)]
    return _verdict([
        _finished(res),
        (f"start errors ≥ {track[:, 0].min():.2f} m; tracking-error peaks after 10 s "
         + ", ".join(f"{p * 1000:.3g}" for p in peaks) + " mm (< 10 mm each)",
         all(p < 0.01 for p in peaks) and bool(track[:, 0].min() > 0.1)),
    ])


def _planar4_sync(res: Any, ctx: Context) -> tuple[str, bool]:
    """Figs 3.2b, 3.3b, 3.4: the tips synchronize before they track (and sooner than uncoupled);
    the sub-task ψ1 = −20 (q_11 − 1) of agent 1 keeps q_11 within 0.96–1.17 rad after the
    transient — it oscillates about its target 1 rad with the trajectory, it is not driven to 1 —
    while without ψ1 q_11 stays below that band; ψ4 raises agent 4's manipulability."""
    alone = ctx.run("ch3.planar4_nosync")
    sync, track = res.sync_error(), res.tracking_error().max(axis=0)
    t_sync, t_track = float(res.t[np.argmax(sync < 0.05)]), float(res.t[np.argmax(track < 0.05)])
    t_alone = float(alone.t[np.argmax(alone.sync_error() < 0.05)])
    no1 = ctx.run("ch3.planar4_sync", drop_subtask=0)
    no4 = ctx.run("ch3.planar4_sync", drop_subtask=3)
    q11, q11_free = res.signal("q", robot=0)[res.window(10.0), 0], no1.signal("q", robot=0)[no1.window(10.0), 0]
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
        (f"t ≥ 10 s: q_11 ∈ [{q11.min():.3f}, {q11.max():.3f}] ⊂ [0.96, 1.17] rad; without ψ1 "
         f"[{q11_free.min():.3f}, {q11_free.max():.3f}] (outside it)",
         bool(0.96 <= q11.min() and q11.max() <= 1.17 and (q11_free.max() < 0.96 or q11_free.min() > 1.17))),
        (f"agent 4 manipulability mean after 10 s {m:.4f} vs {m_free:.4f} without ψ4 (> 1.05×)", m > 1.05 * m_free),
    ])


def _tv_pair(tv: Any, naive: Any) -> list[tuple[str, bool]]:
    """Figs 3.5–3.7: under time-varying delays (3.22) synchronizes better than the naive (3.15),
    in the sync-error norm and on each task axis."""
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


def _planar4_tv_naive(res: Any, ctx: Context) -> tuple[str, bool]:
    """Fig 3.5a: the naive coupling (3.15) synchronizes worse than (3.22) (``ch3.planar4_tv``)."""
    return _verdict([_finished(res), *_tv_pair(ctx.run("ch3.planar4_tv"), res)])


def _planar4_tv(res: Any, ctx: Context) -> tuple[str, bool]:
    """Figs 3.5b, 3.6, 3.7: (3.22) beats the naive coupling and its sync error keeps shrinking."""
    e = res.sync_error()
    late, mid = _peak(res, e, 20.0), _peak(res, e, 10.0, 20.0)
    return _verdict([
        _finished(res), *_tv_pair(res, ctx.run("ch3.planar4_tv_naive")),
        (f"keeps shrinking: peak after 20 s {late * 1000:.3g} mm < 10-20 s {mid * 1000:.3g} mm", late < mid),
    ])


def _planar4_tv_1khz(res: Any, ctx: Context) -> tuple[str, bool]:
    """Figs 3.5b–3.7 with every controller sampled at 1 kHz (T_s = dt): (3.22) still beats the
    continuous naive coupling on every axis, but Theorem 3.2's asymptotic synchronization becomes
    ultimate boundedness: after 20 s the sync error holds a residual of order T_s (halved at
    T_s = 0.5 ms) where the continuous run goes to ~1e-10 m."""
    cont = ctx.run("ch3.planar4_tv")
    gap, scale = _sampled_gap(res, cont)
    half = ctx.run("ch3.planar4_tv_1khz", {"dt": 5e-4, **{f"robots.{i}.controller.sample_period": 5e-4
                                                          for i in range(res.n_robots)}})
    late, late_half, late_cont = (_peak(r, r.sync_error(), 20.0) for r in (res, half, cont))
    ratio = late / late_half
    return _verdict([
        _finished(res), *_tv_pair(res, ctx.run("ch3.planar4_tv_naive")),
        (f"sync-error residual after 20 s: {late * 1000:.3g} mm at T_s = 1 ms, {late_half * 1000:.3g} mm at 0.5 ms "
         f"(ratio {ratio:.2f}: O(T_s)); continuous {late_cont * 1000:.2g} mm", late < 1e-4 and 1.8 < ratio < 2.2),
        (f"sampled at 1 kHz: max |q − q_cont| = {gap:.2e} rad over the run (< 1 % of max |q| = {scale:.2f} rad)",
         gap < 0.01 * scale),
    ])


def _omni3_tv(res: Any, ctx: Context) -> tuple[str, bool]:
    """Figs 3.8b–3.10: three Omnis under time-varying delays — sync error decreasing lap by lap,
    bounded torques, estimates that stay near their start."""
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


# --- Chapter 4: bilateral teleoperation (master robot 0, slave robot 1) -------------------------

# the errors (4.3) as the text names them: e1, ė1 on the master (robot 0), e2, ė2 on the slave
_FINAL = {"e1": ("e", 0), "e2": ("e", 1), "ed1": ("ed", 0), "ed2": ("ed", 1)}


def _finals(res: Any, limit: float) -> tuple[str, bool]:
    """The errors (4.3) e_i, ė_i of both robots at the end are below ``limit``."""
    f = {label: float(res.norm(name, robot=robot)[-1]) for label, (name, robot) in _FINAL.items()}
    text = "at the end " + ", ".join(f"|{s}| {v:.1e}" for s, v in f.items()) + f" (< {limit:g})"
    return text, all(v < limit for v in f.values())


def _teleop_damping(res: Any, ctx: Context) -> tuple[str, bool]:
    """Figs 4.3a, 4.4a and Theorem 4.2: e_i, ė_i → 0, the storage never exceeds its start, and
    the gains satisfy Λ(k_d, k_r, T̄) > λ > k_d/(2k_r) (checked here and by the engine)."""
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


def _teleop_damping_1khz(res: Any, ctx: Context) -> tuple[str, bool]:
    """Issue 16 on Fig 4.3a / Theorem 4.2: both arms' laws sampled at 1 kHz (torque and adaptation
    rate held) stay close to the continuous law on the same 1 ms grid, and the theorem's conclusion
    still holds: e_i, ė_i → 0 and the storage does not rise above its start."""
    cont = ctx.run("ch4.teleop_damping", {"dt": 1e-3, "record_every": 20})
    late = res.window(5.0)
    gap = [np.abs(res.signal("q", robot=i) - cont.signal("q", robot=i)).max(axis=1) for i in (0, 1)]
    dq, dq_late = max(float(g.max()) for g in gap), max(float(g[late].max()) for g in gap)
    v = res.signal("storage")
    return _verdict([
        _finished(res), _finals(res, 1e-3),
        (f"sampled at 1 kHz: max |q − q_cont| = {dq:.1e} rad (< 2e-2; the first 0.1 s's fast transient), "
         f"{dq_late:.1e} rad after 5 s (< 2e-3)",
         bool(res.t.shape == cont.t.shape and dq < 2e-2 and dq_late < 2e-3)),
        (f"V ≤ V(0): max V / V(0) = {v.max() / v[0]:.9f} ({res.storage_name})", bool(v.max() <= v[0] * (1 + 1e-9))),
    ])


def _teleop_joint_limits(res: Any, ctx: Context) -> tuple[str, bool]:
    """Figs 4.3b, c, 4.4b: with the joint-limit sub-task the slave's joints stay in range after
    5 s and tracking is kept."""
    q2 = res.signal("q", robot=1)[res.window(5.0)]
    lo, hi = q2.min(axis=0), q2.max(axis=0)
    return _verdict([
        _finished(res),
        (f"t ≥ 5 s: q21 ∈ [{lo[0]:.3f}, {hi[0]:.3f}] ⊂ [−0.5, 0.5], q22 ∈ [{lo[1]:.3f}, {hi[1]:.3f}] ⊂ [−1, 0.5]",
         bool(-0.5 < lo[0] and hi[0] < 0.5 and -1.0 < lo[1] and hi[1] < 0.5)),
        _finals(res, 1e-3),
    ])


def _clearance(res: Any) -> np.ndarray:
    """min over the protected points (far ends of slave links 1 and 2) of |X_k − X_o| − r, from the
    slave's q (obstacle of SCENARIOS.md: X_o = [0.1, 0.9], r = 0.35). Computed here rather than
    read from the run (``min_clearance``) because the run without the collision sub-task has no
    obstacle to measure against."""
    model = res.scenario.model(1)
    centre, r = np.array([0.1, 0.9]), 0.35
    out = np.empty(res.t.size)
    for i, q in enumerate(res.signal("q", robot=1)):
        pts = [np.asarray(model.fk(q, link=k, at=model.link_lengths[k])) for k in (0, 1)]
        out[i] = min(np.linalg.norm(p - centre) for p in pts) - r
    return out


def _teleop_obstacle(res: Any, ctx: Context, *, avoid: bool) -> tuple[str, bool]:
    """Figs 4.5, 4.6: without the collision sub-task a slave link enters the safe circle; with it
    the links stay outside r, and tracking is kept either way."""
    c = _clearance(res)
    e_end = max(res.norm("e", robot=0)[-1], res.norm("e", robot=1)[-1])
    where = f"min d − r = {c.min() * 100:+.1f} cm at t = {res.t[c.argmin()]:.1f} s"
    return _verdict([
        _finished(res),
        (where + (" (> 0: outside r)" if avoid else " (< 0: a link enters the safe circle)"),
         bool(c.min() > 0.0) if avoid else bool(c.min() < 0.0)),
        (f"tracking kept: max(|e1|, |e2|) at the end {e_end:.1e} m (< 0.1)", e_end < 0.1),
    ])


def _teleop_wall(res: Any, ctx: Context) -> tuple[str, bool]:
    """Fig 4.7: the slave touches the wall near t = 19 s, the contact force is reflected to the
    master (held back, pushed against), errors stay bounded, and the manipulability sub-task (4.39)
    keeps the slave's manipulability above the run without it."""
    x2 = res.signal("X", robot=1)
    contact = float(res.t[np.argmax(x2[:, 0] < 0.0)])
    pull = res.window(22.0, 29.98)
    x1, f1, f2 = res.signal("X", robot=0)[pull], res.signal("F", robot=0)[pull], res.signal("F", robot=1)[pull]
    e1, e2 = res.norm("e", robot=0), res.norm("e", robot=1)
    emax, e0 = max(e1.max(), e2.max()), e1[0]
    off = ctx.run("ch4.teleop_wall", {"robots.1.subtasks": []})
    m_on = float(res.signal("manipulability", robot=1)[res.window(15.0)].mean())
    m_off = float(off.signal("manipulability", robot=1)[off.window(15.0)].mean())
    return _verdict([
        _finished(res),
        (f"first contact at t = {contact:.2f} s (18-20.5)", bool(x2[:, 0].min() < 0.0 and 18.0 <= contact <= 20.5)),
        (f"t ∈ [22, 30): master x1 ≥ {x1[:, 0].min():.3f} m (held back, > −0.42), F1x ≤ {f1[:, 0].max():.2f} N (< −3), "
         f"F2x ≤ {f2[:, 0].max():.2f} N (< −2)",
         bool(x1[:, 0].min() > -0.42 and f1[:, 0].max() < -3.0 and f2[:, 0].max() < -2.0)),
        (f"bounded: max |e_i| {emax:.3f} ≤ |e1(0)| {e0:.3f}; |e1|, |e2| at the end {e1[-1]:.1e}, {e2[-1]:.1e} (< 5e-3)",
         bool(emax <= e0 * (1 + 1e-9) and e1[-1] < 5e-3 and e2[-1] < 5e-3)),
        (f"slave manipulability mean after 15 s {m_on:.3f} with (4.39) vs {m_off:.3f} without (> +0.05)", m_on > m_off + 0.05),
    ])


# --- Chapter 5: set-point regulation through wave variables (robot 0) ---------------------------


def _final_error(res: Any) -> float:
    """max_j |q_j − q_d,j| at the end."""
    return float(np.max(np.abs(res.signal("q", robot=0)[-1] - res.q_d)))


def _direct(res: Any, ctx: Context) -> tuple[str, bool]:
    """The text (citing [7]): sending positions directly through the delay is unstable — the run
    diverges within 5 s."""
    if res.status != "diverged":
        return f"{res.status}: peak error {res.metrics['peak_error']:.3g} rad (expected to diverge)", False
    return f"diverged at t = {res.diverged_at:.3g} s ({res.reason}) (< 5 s)", bool(res.diverged_at < 5.0)


def _scattering(res: Any, ctx: Context) -> tuple[str, bool]:
    """Fig 5.7 and (5.22): with scattering q → q_d; started from x_c(0) ≠ q(0) it settles at
    (5.22)'s offset q(0) + q_d − x_c(0)."""
    x_c0 = [0.1, -0.1, 0.2]
    off = ctx.run("ch5.scattering", {"setpoint.x_c0": x_c0, "t_final": 80.0, "record_every": 100})
    want = np.asarray(res.scenario.get("robots.0.q0"), float) + res.q_d - np.array(x_c0)
    dev = float(np.max(np.abs(off.signal("q", robot=0)[-1] - want)))
    return _verdict([
        _finished(res),
        (f"final max_j |q_j − q_d,j| = {_final_error(res):.1e} rad (< 1e-3)", _final_error(res) < 1e-3),
        (f"x_c(0) = {x_c0}: final q within {dev:.1e} rad of (5.22)'s q(0) + q_d − x_c(0) (< 1e-4, 80 s)",
         off.status == "finished" and dev < 1e-4),
    ])


def _scaled(res: Any, ctx: Context) -> tuple[str, bool]:
    """Fig 5.8: scaled wave variables keep the loop stable but do not regulate q to q_d (the final
    error over 100× position feedback's, ``ch5.position_feedback``)."""
    pf = ctx.run("ch5.position_feedback")
    err, err_p = _final_error(res), _final_error(pf)
    peak = float(np.max(np.abs(res.signal("q", robot=0) - res.q_d)))
    return _verdict([
        _finished(res),
        (f"bounded: peak |q − q_d| {peak:.3f} rad (< 1)", peak < 1.0),
        (f"not regulated: final error {err:.3e} rad (> 1e-2, > 100× position feedback's {err_p:.1e})",
         err > 1e-2 and err > 100 * err_p),
    ])


def _position_feedback(res: Any, ctx: Context) -> tuple[str, bool]:
    """Figs 5.9, 5.10 (Theorem 5.3): position feedback regulates q to q_d, and stays there."""
    err = _final_error(res)
    tail = float(np.max(np.abs(res.signal("q", robot=0)[res.window(res.t[-1] - 2.0)] - res.q_d)))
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
    "ch2.planar5_sync_delay_1khz": Claim("sampled at 1 kHz: still stable, sync errors → 0 (Fig 2.13, Theorem 2.6), "
                                         "close to the continuous run", _planar5_sync_delay_1khz),
    "ch3.planar4_nosync": Claim("each tip tracks alone (Fig 3.2a)", _planar4_nosync),
    "ch3.planar4_sync": Claim("tips synchronize, then track (Fig 3.2b); q_11 stays within 0.96–1.17 rad, about the "
                              "sub-task's target 1 rad (Fig 3.3b); manipulability of agent 4 rises (Fig 3.4)",
                              _planar4_sync),
    "ch3.planar4_tv_naive": Claim("abnormal oscillations (Fig 3.5a): worse synchronization than (3.22)", _planar4_tv_naive),
    "ch3.planar4_tv": Claim("sync without the oscillations, faster (Fig 3.5b, 3.6, 3.7)", _planar4_tv),
    "ch3.planar4_tv_1khz": Claim("sampled at 1 kHz: (3.22) still beats the naive coupling (Fig 3.5b–3.7), but "
                                 "Theorem 3.2's sync error → 0 becomes a residual of order T_s", _planar4_tv_1khz),
    "ch3.omni3_tv": Claim("bounded torques and estimates, sync errors → 0 (Fig 3.8b–3.10)", _omni3_tv),
    "ch4.teleop_damping": Claim("e_i, ė_i → 0 (Fig 4.3a, 4.4a); gains satisfy Theorem 4.2", _teleop_damping),
    "ch4.teleop_damping_1khz": Claim("sampled at 1 kHz (issue 16): the run of Fig 4.3a within 2e-2 rad of the continuous one, "
                                     "e_i, ė_i → 0 and V ≤ V(0) still (Theorem 4.2's conclusion)", _teleop_damping_1khz),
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
"""Preset name → its claim; every preset of ``netrobots.list_presets()`` has one."""
