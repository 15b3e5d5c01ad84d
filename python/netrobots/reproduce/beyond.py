"""Beyond the dissertation: measured, no theorem claimed — the ``beyond.*`` presets' claims and the
``map.beyond_*`` maps of ``netrobots reproduce`` (issue 17, the future work of Chapter 6).

A claim here is what the run shows, with its numbers; where a published result applies its
condition is checked and named (Theorem 4.2 for the mean and for the largest delays), never
claimed to cover the run.

- ``beyond.scattering_tracking``, ``beyond.position_feedback_tracking`` (Section 6.3: Chapter 5
  "considered only set-point control"): the Chapter 5 loops with a moving reference ``q_d(t)``
  (``setpoint.q_d = {offset, amplitude, omega, phase}``): the late tracking error against the
  amplitude, and the storage audit (5.8) with the reference's work ``W_r`` as a second supply
  (``storage.reference_work``; for scattering with constant delays an identity, so its residual
  measures the integration).
- ``beyond.teleop_tv_delay`` (Section 6.2: Chapter 4 assumed constant delays): ``ch4.teleop_damping``
  with sinusoidal ``T1``, ``T2``: tracking, force reflection, the storage bound.
- ``beyond.planar4_pose``, ``beyond.teleop_pose`` (Section 6.2: "algorithms for end-effector attitude
  tracking"): the task (x, y, φ), φ the sum of the joint angles (``controller.task = "pose"``,
  ``teleop.task = "pose"``): two 4-link arms of Chapter 3, each with one degree of redundancy for its
  sub-task, and Chapter 4's teleoperation with a 3-link master: the orientation error, the position
  error and the storage (no map: the delays and gains are those of Chapters 3 and 4).
- ``map.beyond_tracking``: delay (``T_M`` of (5.40) scaled) × the reference's frequency on
  ``beyond.position_feedback_tracking``, coloured by the late tracking error, with Corollary 5.1's
  set-point condition overlaid.
- ``beyond.leader_subset_1``, ``_2``, ``_5`` (Section 6.1: "only a subset of the robots ... can
  receive the desired trajectory ... subjected to time delays"): Fig 2.13's network with a
  ``[reference]`` table (crates/network/src/leader.rs): each robot's lag behind ``q_d`` against the
  lag its path's delays predict, the tracking and sync errors, the storage with ``q̃`` against each
  robot's own reference.
- ``map.beyond_leader``: the number of informed robots × their delay from the reference on
  ``beyond.leader_subset_1``, coloured by the tracking and sync errors and the lag prediction's
  residual.
- ``map.beyond_teleop_tv``: the delays' amplitude × their rate (max dT/dt) on
  ``beyond.teleop_tv_delay``, coloured by the tracking error, the force-reflection error and
  max V/V(0), with Theorem 4.2's constant-delay condition at the mean delay overlaid.
- ``map.beyond_teleop_tv_packets``: ``map.beyond_teleop_tv`` with both channels over packet links
  (100 Hz, jitter up to 5 ms, 2 % loss, the newest packet held): the delays' variation with packets,
  the overlay at the mean delay plus the largest packet age without loss.
- ``map.beyond_teleop_packets``: the same teleoperation (``ch4.teleop_damping``: human damping, free
  space, T1 = 0.3 s, T2 = 0.4 s) over packet links on both channels (issues 17 part 2 and 19), over
  the link's sample period T_s × its Bernoulli loss p, with uniform jitter of up to one period,
  the newest packet held. These axes, not the delays' amplitude × rate at one T_s: what a packet
  link adds to a continuous delay is the age of the value in use — up to T_s + jitter beyond T
  without loss, one more T_s per consecutive loss — so T_s and p set how far the channel is from
  the one Theorem 4.2 covers, while the delays' variation is already mapped over the continuous
  channel (``map.beyond_teleop_tv``) and a fixed fast link would redraw that map. Coloured like
  it (tracking error at the end, force-reflection error; the storage (4.22) by its largest rise, since
  its maximum stays V(0) on the whole grid), with Theorem 4.2's
  constant-delay condition overlaid at T̄ = T1 + T2 + 2 (T_s + jitter), the largest ages without
  loss (losses are not in it: no theorem covers them).

The set-point parts read the signals ``q_d`` and ``storage.reference_work`` and the metric
``error_rms_after_half`` that ``crates/waves`` records for a moving reference. The grids are
module constants (``_TM``, ``_OMEGA_QD``, ``_AMP``, ``_RATE``), read when a map runs, so a test can
shrink them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from netrobots import stability as st
from netrobots.reproduce.claims import Claim, Context, _finished, _verdict
from netrobots.reproduce.maps import MapSpec, _ch5_changes

__all__ = ["CLAIMS", "MAPS", "SECTION"]

SECTION = "Beyond the dissertation: measured, no theorem claimed"
"""The heading of this part of the report."""


def is_beyond(name: str) -> bool:
    """Whether a preset or map belongs to this section."""
    return name.startswith("beyond.") or name.startswith("map.beyond_")


# --- Chapter 5 with a moving reference (Section 6.3) ---------------------------------------------


def _tracking_error(res: Any) -> np.ndarray:
    """max_j |q_j(t) − q_d,j(t)| per sample, against the recorded reference."""
    return np.asarray(np.max(np.abs(res.signal("q", robot=0) - res.signal("q_d")), axis=1))


def _tracking(res: Any, ctx: Context, *, limit: float) -> tuple[str, bool]:
    """The late tracking error (t ≥ t_end/2) is below ``limit`` × the amplitude; the storage
    audit with the reference's work: an identity for scattering (residual < 1e-6), reported for
    position feedback (whose Theorem 5.3 storage is not a balance)."""
    amp = float(np.max(np.abs(res.scenario.get("setpoint.q_d.amplitude"))))
    omega = float(np.max(res.scenario.get("setpoint.q_d.omega")))
    half = float(res.t[-1]) / 2.0
    e = _tracking_error(res)
    late = float(np.max(e[res.window(half)]))
    m = res.metrics
    w_r = float(res.signal("storage.reference_work")[-1])
    parts = [
        _finished(res),
        (f"q_d = offset + {amp:g} sin({omega:g} t) rad: max_j |q_j − q_d,j| over t ≥ {half:g} s {late:.2e} rad = "
         f"{late / amp:.1%} of the amplitude (< {limit:.0%}); RMS |q − q_d| {m['error_rms_after_half']:.2e} rad",
         late < limit * amp),
    ]
    if res.architecture == "scattering":
        parts.append((f"storage audit (5.8) + W_r: max |S − S(0) + D_c + D_n − W_e − W_r| / scale = "
                      f"{m['energy_balance_residual']:.1e} (< 1e-6) with the reference's work W_r = {w_r:.3g}",
                      m["energy_balance_residual"] < 1e-6))
    else:
        parts.append((f"storage audit (Theorem 5.3's storage, not a balance): max |balance| / scale = "
                      f"{m['energy_balance_residual']:.2f}, W_r = {w_r:.3g} (measured)",
                      bool(np.isfinite(m["energy_balance_residual"]))))
    return _verdict(parts)


# --- Chapter 4 under time-varying delays (Section 6.2) -------------------------------------------


def _force_reflection_error(res: Any, start: float) -> float:
    """max over t ≥ ``start`` of |F1 − F2| (Remark 4.3: static force reflection F1 → F2), N."""
    f1, f2 = res.signal("F", robot=0), res.signal("F", robot=1)
    return float(np.max(np.linalg.norm(f1 - f2, axis=1)[res.window(start)]))


def _delay_means(sc: Any) -> tuple[float, float]:
    """T̄ at the mean delays and at the largest ones (sinusoids: mean, mean + |amplitude|), s."""
    means, maxima = 0.0, 0.0
    for path in ("teleop.delay_master_to_slave", "teleop.delay_slave_to_master"):
        d = sc.get(path)
        mean = float(d.get("mean", d.get("value", 0.0)))
        means += mean
        maxima += mean + abs(float(d.get("amplitude", 0.0)))
    return means, maxima


def _teleop_tv(res: Any, ctx: Context) -> tuple[str, bool]:
    """Under sinusoidal delays: e_i, ė_i → 0 (at the end < 1e-3), V ≤ V(0), the force-reflection
    error of the second half and the constant-delay run's numbers beside; Theorem 4.2 checked at
    the mean T̄ and at the largest T1 + T2 (a condition for constant delays: not claimed to cover
    the run)."""
    const = ctx.run("ch4.teleop_damping")
    k_d = float(res.scenario.get("teleop.human.k_d"))
    k_r, lam = float(res.scenario.get("teleop.k_r")), float(res.scenario.get("teleop.lambda"))
    mean, largest = _delay_means(res.scenario)
    v = res.signal("storage")
    ends = {k: float(res.metrics[k]) for k in ("e1_final", "e2_final", "ed1_final", "ed2_final")}
    ends_c = max(float(const.metrics[k]) for k in ends)
    half = float(res.t[-1]) / 2.0
    fr, fr_c = _force_reflection_error(res, half), _force_reflection_error(const, half)
    return _verdict([
        _finished(res),
        ("at the end " + ", ".join(f"|{k[:-6]}| {x:.1e}" for k, x in ends.items())
         + f" (< 1e-3; constant delays: max {ends_c:.1e})", max(ends.values()) < 1e-3),
        (f"V ≤ V(0): max V / V(0) = {v.max() / v[0]:.9f} ({res.storage_name})", bool(v.max() <= v[0] * (1 + 1e-9))),
        (f"force-reflection error max |F1 − F2| over t ≥ {half:g} s {fr:.2e} N (constant delays {fr_c:.2e} N; free space: "
         "the operator's damping force)", bool(np.isfinite(fr))),
        (f"Theorem 4.2 (constant delays) at the mean T̄ = {mean:g} s: Λ = {st.lambda_upper(k_d, k_r, mean):.3f} > λ = {lam:g} "
         f"> k_d/(2k_r) = {st.lambda_lower(k_d, k_r):.3f}; at the largest T1 + T2 = {largest:g} s Λ = "
         f"{st.lambda_upper(k_d, k_r, largest):.3f} (engine T̄ = {float(res.gains['t_bar']):g} s)",
         bool(st.theorem_4_2(lam, k_d, k_r, mean))),
    ])


# --- only some robots know the trajectory (Section 6.1) ----------------------------------------


def _q_d(sc: Any, t: np.ndarray) -> np.ndarray:
    """The scenario's joint trajectory ``offset + Σ a sin(ω t + φ)`` at the times ``t``, one row each."""
    traj = sc.to_dict(filled=True)["trajectory"]
    out = np.tile(np.asarray(traj["offset"], float), (len(t), 1))
    for term in traj.get("terms", []):
        a, w, ph = (np.asarray(term[k], float) for k in ("amplitude", "omega", "phase"))
        out += a * np.sin(np.outer(t, w) + ph)
    return out


def _constant(delay: Any) -> float:
    """A constant delay's value (0 for ``{kind = "none"}``), s."""
    kind = delay.get("kind", "none") if delay else "none"
    if kind == "none":
        return 0.0
    if kind != "constant":
        raise ValueError(f"the lag prediction needs constant delays, not {kind!r}")
    return float(delay["value"])


def path_lags(sc: Any) -> list[float] | None:
    """Each robot's predicted lag behind q_d (crates/network/src/leader.rs): T_i0 for an informed
    robot, L_j + T_ji for an uninformed one with a single in-neighbour j; None when some uninformed
    robot averages several neighbours (no pure lag) or a delay is not constant."""
    d = sc.to_dict(filled=True)
    ref = d["reference"]
    n = len(d["robots"])
    delays = ref.get("delays") or [ref.get("delay")] * len(ref["informed"])
    lag = {a - 1: _constant(dl) for a, dl in zip(ref["informed"], delays)}
    into: dict[int, list[tuple[int, float]]] = {}
    for key, e in d.get("edges", {}).items():
        j, i = (int(x) - 1 for x in key.split("->"))
        into.setdefault(i, []).append((j, _constant(e.get("delay"))))
    for _ in range(n):  # along the chains, one hop per pass
        for i in range(n):
            if i not in lag and len(into.get(i, [])) == 1 and into[i][0][0] in lag:
                j, t = into[i][0]
                lag[i] = lag[j] + t
    return [lag[i] for i in range(n)] if len(lag) == n else None


def _lag_residuals(res: Any, lags: Sequence[float], start: float) -> list[tuple[float, float]]:
    """Per robot over t ≥ ``start``: (max |q_i(t) − q_d(t − L_i)|, max |q_d(t) − q_d(t − L_i)|), rad:
    the residual of the lag prediction and the size of the lag itself."""
    w = res.window(start)
    t = np.asarray(res.t)[w]
    q_d = _q_d(res.scenario, t)
    out = []
    for i, lag in enumerate(lags):
        late = _q_d(res.scenario, t - lag)
        out.append((float(np.max(np.linalg.norm(res.signal("q", robot=i)[w] - late, axis=1))),
                    float(np.max(np.linalg.norm(q_d - late, axis=1)))))
    return out


def _lag_residual(res: Any, lags: Sequence[float], start: float) -> float:
    """max over robots and t ≥ ``start`` of |q_i(t) − q_d(t − L_i)|, rad."""
    return max(r for r, _ in _lag_residuals(res, lags, start))


_LAG_SHARE = 0.15
"""The claim: each robot's residual is below this share of its own lag (measured at most 11 %)."""


def _leader_subset(res: Any, ctx: Context) -> tuple[str, bool]:
    """Each robot settles onto q_d delayed by its path's total delay from the reference (the limit
    leader.rs derives: s_i → 0 against each robot's own reference): over t ≥ transient
    |q_i(t) − q_d(t − L_i)| is below 15 % of the lag's own size |q_d(t) − q_d(t − L_i)|; the tracking
    error vs q_d(t) of the informed and the uninformed robots and the sync error reported; the storage
    (Theorem 2.6's functional, q̃ against each robot's own reference) nonincreasing (the derivation's,
    constant delays)."""
    m = res.metrics
    lags = path_lags(res.scenario)
    start = float(res.scenario.get("transient"))
    v = res.signal("storage")
    parts = [_finished(res)]
    if lags is not None:
        per = _lag_residuals(res, lags, start)
        share = max(r / s for r, s in per)
        parts.append((f"lags behind q_d predicted from the paths L = [{', '.join(f'{x:g}' for x in lags)}] s: over "
                      f"t ≥ {start:g} s |q_i(t) − q_d(t − L_i)| = [{', '.join(f'{r:.1e}' for r, _ in per)}] rad against "
                      f"the lags |q_d(t) − q_d(t − L_i)| = [{', '.join(f'{s:.3f}' for _, s in per)}] rad: at most "
                      f"{share:.0%} (< {_LAG_SHARE:.0%})", share < _LAG_SHARE))
    parts += [
        (f"|q_i − q_d(t)| over t ≥ {start:g} s: informed max {m['tracking_error_informed_peak_after_transient']:.3f} rad, "
         f"uninformed max {m['tracking_error_uninformed_peak_after_transient']:.3f} rad; sync error max "
         f"{m['sync_error_peak_after_transient']:.3f} rad (measured)", bool(np.isfinite(m["tracking_error_peak_after_transient"]))),
        (f"storage {res.storage_name} (q̃ against each robot's own reference; leader.rs's derivation for constant "
         f"delays, no published theorem) max rise {m['storage_max_increase']:.1e} of V(0) = {v[0]:.3g}",
         m["storage_max_increase"] <= 1e-9 * float(v[0])),
    ]
    return _verdict(parts)


# --- End-effector orientation (Section 6.2: "algorithms for end-effector attitude tracking") ------


def _pose_net(res: Any, ctx: Context) -> tuple[str, bool]:
    """Chapter 3 on the pose (x, y, φ): past the transient |φ_i − φ_d| < 1e-3 rad and |p_i − p_d| <
    1e-3 m; (3.16) never rises (Theorem 3.1's argument, which does not use the task dimension);
    the sub-tasks in the 1-D null space measured (agent 1's q_1 against its target)."""
    tr = float(res.scenario.get("transient"))
    late = res.window(tr)
    xd = res.desired()
    pos = max(float(np.max(np.linalg.norm(res.signal("X", robot=i)[:, :2] - xd[:, :2], axis=1)[late]))
              for i in range(res.n_robots))
    phi0 = max(abs(float(res.signal("X", robot=i)[0, 2] - xd[0, 2])) for i in range(res.n_robots))
    m = res.metrics
    orient = float(m["orientation_error_peak_after_transient"])
    v = res.signal("storage")
    target = float(res.scenario.get("robots.0.controller.subtask.target")[0])
    q1 = res.signal("q", robot=0)[late, 0]
    return _verdict([
        _finished(res),
        (f"orientation: max_i |φ_i − φ_d| over t ≥ {tr:g} s {orient:.1e} rad (< 1e-3; {phi0:.2f} rad at t = 0), "
         f"{float(m['orientation_error_final']):.1e} rad at the end", orient < 1e-3),
        (f"position: max_i |p_i − p_d| over t ≥ {tr:g} s {pos:.1e} m (< 1e-3)", pos < 1e-3),
        (f"storage (3.16) never rises: largest rise {float(m['storage_max_increase']):.1e} (V(0) = {v[0]:.3g} J)",
         bool(m["storage_max_increase"] <= 1e-9 * v[0])),
        (f"sub-task in the 1-D null space: agent 1's q_1 over t ≥ {tr:g} s spans [{q1.min():.3f}, {q1.max():.3f}] rad "
         f"around its target {target:g} rad (the moving pose sweeps the self-motion line; measured)",
         bool(np.all(np.isfinite(q1)))),
    ])


def _teleop_pose(res: Any, ctx: Context) -> tuple[str, bool]:
    """Chapter 4 on the pose (x, y, φ): |φ_2 − φ_1| from 1 rad to < 1e-3 rad at the end, e_i, ė_i <
    1e-3, V ≤ V(0); Theorem 4.2's condition checked (its bounds do not involve the task dimension)."""
    k_d = float(res.scenario.get("teleop.human.k_d"))
    k_r, lam = float(res.scenario.get("teleop.k_r")), float(res.scenario.get("teleop.lambda"))
    t_bar = float(res.scenario.get("teleop.delay_master_to_slave.value")) + float(
        res.scenario.get("teleop.delay_slave_to_master.value"))
    m = res.metrics
    v = res.signal("storage")
    ends = {k: float(m[k]) for k in ("e1_final", "e2_final", "ed1_final", "ed2_final")}
    x1, x2 = res.signal("X", robot=0), res.signal("X", robot=1)
    return _verdict([
        _finished(res),
        (f"orientation: |φ_2 − φ_1| {float(m['orientation_error_peak']):.2f} rad at its peak, "
         f"{float(m['orientation_error_final']):.1e} rad at the end (< 1e-3), both at φ = {x1[-1, 2]:.4f}, "
         f"{x2[-1, 2]:.4f} rad", float(m["orientation_error_final"]) < 1e-3),
        ("at the end " + ", ".join(f"|{k[:-6]}| {x:.1e}" for k, x in ends.items()) + " (< 1e-3, m and rad)",
         max(ends.values()) < 1e-3),
        (f"V ≤ V(0): max V / V(0) = {v.max() / v[0]:.9f} ({res.storage_name})", bool(v.max() <= v[0] * (1 + 1e-9))),
        (f"Theorem 4.2's condition at T̄ = {t_bar:g} s: Λ = {st.lambda_upper(k_d, k_r, t_bar):.3f} > λ = {lam:g} > "
         f"k_d/(2k_r) = {st.lambda_lower(k_d, k_r):.3f} (its proof does not use the task dimension)",
         bool(st.theorem_4_2(lam, k_d, k_r, t_bar))),
    ])


CLAIMS: dict[str, Claim] = {
    "beyond.scattering_tracking": Claim(
        "beyond the dissertation (the text's Section 6.3: only set-point control): scattering (Fig 5.4) tracks a "
        "sinusoidal q_d(t) with a small lag; the storage audit (5.8) closes with the reference's work — measured, no "
        "theorem claimed", lambda r, c: _tracking(r, c, limit=0.2)),
    "beyond.position_feedback_tracking": Claim(
        "beyond the dissertation (the text's Section 6.3): position feedback (Fig 5.6) under (5.40) tracks a sinusoidal "
        "q_d(t) — measured, no theorem claimed", lambda r, c: _tracking(r, c, limit=0.3)),
    "beyond.teleop_tv_delay": Claim(
        "beyond the dissertation (the text's Section 6.2): Fig 4.3a's teleoperation under sinusoidal delays keeps "
        "e_i, ė_i → 0 and V ≤ V(0); Theorem 4.2's constant-delay condition checked at the mean delay — measured, no "
        "theorem claimed", _teleop_tv),
    **{f"beyond.leader_subset_{k}": Claim(
        f"beyond the dissertation (the text's Section 6.1: only a subset receives q_d, with delays): Fig 2.13's network "
        f"with {k} informed robot{'s' if k > 1 else ''}; every robot settles onto q_d lagged by its path's delays and the "
        "storage stays nonincreasing (leader.rs's derivation) — measured, no theorem claimed", _leader_subset)
       for k in (1, 2, 5)},
    "beyond.planar4_pose": Claim(
        "beyond the dissertation (the text's Section 6.2: end-effector attitude): two 4-link arms under (3.3)-(3.7), "
        "(3.15), (3.17) track the pose (x, y, φ = Σq), each with its sub-task in the 1-D null space; (3.16) never rises "
        "— measured, no theorem claimed", _pose_net),
    "beyond.teleop_pose": Claim(
        "beyond the dissertation (the text's Section 6.2): Fig 4.3a's teleoperation with the pose (x, y, φ) as the task "
        "of a 3-link master and the 3-link slave: e_i, ė_i → 0 with the orientations, V ≤ V(0) — measured, no theorem "
        "claimed", _teleop_pose),
}
"""Preset name → its claim (merged into :data:`netrobots.reproduce.CLAIMS`)."""


# --- the maps ----------------------------------------------------------------------------------

# map.beyond_tracking: (5.40) scaled so that T_M = max(T1 + T2), and the reference's ω (rad/s)
_TM = [0.1, 0.2, 0.3, 0.45, 0.6]
_OMEGA_QD = [0.1, 0.25, 0.5, 1.0, 2.0]
_MAPT_T = 40.0
# beyond.position_feedback_tracking's gains: K1 = 50, B_n = 40, the largest K2 = 370 (joint 3)
_K1, _BN, _K2_MAX = 50.0, 40.0, 370.0


def _tracking_table() -> Any:
    """``beyond.position_feedback_tracking`` over (T_M, ω of q_d): one run per point."""
    import netrobots

    base = netrobots.preset("beyond.position_feedback_tracking").update({"t_final": _MAPT_T, "record_every": 100})
    rows = []
    for t_m in _TM:
        for w in _OMEGA_QD:
            sc = base.update(_ch5_changes(t_m) | {"setpoint.q_d.omega": [float(w)] * 3})
            rows.append({"T_M": float(t_m), "omega_q_d": float(w)} | _row(netrobots.simulate(sc)))
    return _frame(rows, {"T_M": "s", "omega_q_d": "rad/s", "error_rms_after_half": "rad", "error_after_half": "rad"})


# map.beyond_teleop_tv: both delays' amplitude a (s) and their rate max dT/dt = a ω
_AMP = [0.05, 0.1, 0.2, 0.28]
_RATE = [0.1, 0.3, 0.5, 0.7, 0.9]
_MAPV_T = 40.0


def _teleop_table(links: dict[str, Any] | None = None) -> Any:
    """``beyond.teleop_tv_delay`` over (amplitude, max dT/dt): ω = rate / amplitude on both delays;
    with ``links`` (a link table), over that packet link on both channels."""
    import netrobots

    base = netrobots.preset("beyond.teleop_tv_delay").update({"t_final": _MAPV_T})
    if links is not None:
        base = base.update({"teleop.link_master_to_slave": links, "teleop.link_slave_to_master": links})
    rows = []
    for a in _AMP:
        for rate in _RATE:
            ch = {f"teleop.{p}.{k}": v for p in ("delay_master_to_slave", "delay_slave_to_master")
                  for k, v in (("amplitude", float(a)), ("omega", float(rate / a)))}
            res = netrobots.simulate(base.update(ch))
            row = {"amplitude": float(a), "max dT/dt": float(rate)} | _row(res)
            ok = res.status == "finished"
            half = float(res.t[-1]) / 2.0
            row["tracking_error"] = max(row.get("e1_final", np.nan), row.get("e2_final", np.nan))
            row["force_reflection_error"] = _force_reflection_error(res, half) if ok else np.nan
            rows.append(row)
    return _frame(rows, {"amplitude": "s", "max dT/dt": "", "tracking_error": "m", "force_reflection_error": "N"})


# map.beyond_teleop_tv_packets: the same axes over a 100 Hz link on both channels, jitter up to
# 5 ms, 2 % Bernoulli loss, the newest packet held (the rate of ch4.teleop_wall_packets' slow channel)
_TV_LINK: dict[str, Any] = {"sample_period": 0.01, "loss": {"kind": "bernoulli", "p": 0.02},
                            "jitter": {"kind": "uniform", "max": 0.005}}


def _teleop_tv_packets_table() -> Any:
    return _teleop_table(_TV_LINK)


# map.beyond_teleop_packets: both channels' sample period T_s (s) and Bernoulli loss p, uniform
# jitter of up to one period, on ch4.teleop_damping
_TS = [0.002, 0.01, 0.05, 0.2, 0.5, 1.0]
_LOSS = [0.0, 0.1, 0.3, 0.5]
_MAPP_T = 30.0


def _packet_link(ts: float, p: float) -> dict[str, Any]:
    """A link table at sample period ``ts`` with Bernoulli loss ``p`` and jitter up to ``ts``."""
    return {"sample_period": float(ts), "loss": {"kind": "bernoulli", "p": float(p)},
            "jitter": {"kind": "uniform", "max": float(ts)}}


def _teleop_packets_table() -> Any:
    """``ch4.teleop_damping`` over (T_s, p) on both channels' links: one run per point."""
    import netrobots

    base = netrobots.preset("ch4.teleop_damping").update({"t_final": _MAPP_T, "record_every": 25})
    rows = []
    for ts in _TS:
        for p in _LOSS:
            link = _packet_link(ts, p)
            res = netrobots.simulate(base.update({"teleop.link_master_to_slave": link,
                                                  "teleop.link_slave_to_master": link}))
            row = {"sample_period": float(ts), "loss": float(p)} | _row(res)
            ok = res.status == "finished"
            row["tracking_error"] = max(row.get("e1_final", np.nan), row.get("e2_final", np.nan))
            row["force_reflection_error"] = _force_reflection_error(res, float(res.t[-1]) / 2.0) if ok else np.nan
            rows.append(row)
    return _frame(rows, {"sample_period": "s", "loss": "", "tracking_error": "m", "force_reflection_error": "N"})


def _teleop_packets_bound(ts: Any, p: Any) -> Any:
    """Theorem 4.2 (λ = 0.8, k_d = 12, k_r = 8) at T̄ = 0.7 + 2 (T_s + jitter) = 0.7 + 4 T_s."""
    ts = np.asarray(ts, float)
    return np.broadcast_to(st.theorem_4_2(0.8, 12.0, 8.0, 0.7 + 4.0 * ts), np.broadcast(ts, np.asarray(p)).shape)


def _teleop_packets_summary(df: Any) -> str:
    fin = df["status"] == "finished"
    rise = df.pivot_table(index="loss", columns="sample_period", values="storage_max_increase")
    e = df.pivot_table(index="loss", columns="sample_period", values="tracking_error")
    top = rise.index.max()
    inside = [float(t) for t in rise.columns if _teleop_packets_bound(t, 0.0)]
    return (f"{int(fin.sum())}/{len(df)} runs finished; max V/V(0) of (4.22) over the grid "
            f"{df['storage_max_over_initial'].max():.6f}; its largest rise between samples without loss at T_s = "
            + ", ".join(f"{c:g} s {rise.loc[0.0, c]:.2g}" for c in rise.columns)
            + f"; at p = {top:g}: " + ", ".join(f"{rise.loc[top, c]:.2g}" for c in rise.columns)
            + " J; max(|e1|, |e2|) at the end, p = 0: " + ", ".join(f"{e.loc[0.0, c]:.1e}" for c in e.columns)
            + f" m; p = {top:g}: " + ", ".join(f"{e.loc[top, c]:.1e}" for c in e.columns)
            + f" m; Theorem 4.2 at T̄ = 0.7 + 4 T_s holds for T_s ≤ {max(inside):g} s on the grid")


# map.beyond_leader: the number of informed robots (agents in this order) × their delay from the
# reference (s; 0: none), on beyond.leader_subset_1
_INFORMED_ORDER = [1, 4, 2, 5, 3]
_N_INFORMED = [1, 2, 3, 4, 5]
_T_REF = [0.0, 0.1, 0.2, 0.4, 0.8]
_MAPL_T = 80.0


def _leader_table() -> Any:
    """``beyond.leader_subset_1`` over (number informed, their delay): one run per point, with the
    residual of the path-lag prediction where it applies."""
    import netrobots

    base = netrobots.preset("beyond.leader_subset_1").update(
        {"t_final": _MAPL_T, "transient": 0.75 * _MAPL_T, "record_every": 100})
    rows = []
    for k in _N_INFORMED:
        for t_ref in _T_REF:
            delay = {"kind": "constant", "value": float(t_ref)} if t_ref > 0 else {"kind": "none"}
            sc = base.update({"reference.informed": _INFORMED_ORDER[:k], "reference.delay": delay})
            res = netrobots.simulate(sc)
            row = {"informed": int(k), "T_ref": float(t_ref)} | _row(res)
            lags = path_lags(sc)
            ok = res.status == "finished" and lags is not None
            row["lag_residual"] = _lag_residual(res, lags, 0.75 * _MAPL_T) if ok and lags is not None else np.nan
            rows.append(row)
    return _frame(rows, {"informed": "", "T_ref": "s", "tracking_error_peak_after_transient": "rad",
                         "sync_error_peak_after_transient": "rad", "lag_residual": "rad"})


def _leader_summary(df: Any) -> str:
    fin = df["status"] == "finished"
    by = df.pivot_table(index="informed", columns="T_ref", values="tracking_error_peak_after_transient")
    sync = df.pivot_table(index="informed", columns="T_ref", values="sync_error_peak_after_transient")
    t0, t1 = by.columns.min(), by.columns.max()
    return (f"{int(fin.sum())}/{len(df)} runs finished; max_i |q_i − q_d(t)| over the last quarter (rad) at T_ref = {t0:g} s "
            "for " + ", ".join(f"{k} informed {by.loc[k, t0]:.3f}" for k in by.index)
            + f"; at T_ref = {t1:g} s " + ", ".join(f"{by.loc[k, t1]:.3f}" for k in by.index)
            + f"; sync error at T_ref = {t0:g} s " + ", ".join(f"{sync.loc[k, t0]:.3f}" for k in sync.index)
            + f"; path-lag prediction residual max {np.nanmax(df['lag_residual']):.1e} rad; storage max rise "
            f"{df['storage_max_increase'].max():.1e}")


def _row(res: Any) -> dict[str, Any]:
    """A map row of one run: its status and metrics (as ``netrobots.sweep`` gives them)."""
    return {"status": res.status, **{k: float(v) for k, v in res.metrics.items()}}


def _frame(rows: Sequence[dict[str, Any]], units: dict[str, str]) -> Any:
    import pandas as pd

    df = pd.DataFrame(list(rows))
    df.insert(0, "run", np.arange(len(df)))
    df.attrs["units"] = units
    return df


def _tracking_summary(df: Any) -> str:
    by = df.pivot_table(index="omega_q_d", columns="T_M", values="error_rms_after_half")
    low, high = by.index.min(), by.index.max()
    fin = df["status"] == "finished"
    return (f"{int(fin.sum())}/{len(df)} runs finished; RMS |q − q_d| over the second half (rad) at ω = {low:g} rad/s: "
            + ", ".join(f"T_M {c:g} s {by.loc[low, c]:.2e}" for c in by.columns)
            + f"; at ω = {high:g}: " + ", ".join(f"{by.loc[high, c]:.2e}" for c in by.columns)
            + " (amplitude 0.1 rad)")


def _teleop_summary(df: Any) -> str:
    fin = df["status"] == "finished"
    return (f"{int(fin.sum())}/{len(df)} runs finished; max over the grid of max(|e1|, |e2|) at the end "
            f"{df['tracking_error'].max():.2e} m, of the force-reflection error {df['force_reflection_error'].max():.2e} N, "
            f"of max V/V(0) {df['storage_max_over_initial'].max():.6f}; Theorem 4.2 at the mean T̄ = 0.7 s holds on the "
            f"whole grid (Λ = {st.lambda_upper(12.0, 8.0, 0.7):.3f} > λ = 0.8), and at the largest T̄ = 0.7 + 2a up to "
            f"a = {max(_AMP):g} s (Λ = {st.lambda_upper(12.0, 8.0, 0.7 + 2 * max(_AMP)):.3f})")


MAPS: dict[str, MapSpec] = {
    "map.beyond_tracking": MapSpec(
        "Beyond (Section 6.3): tracking a sinusoid over (T_M, ω): beyond.position_feedback_tracking",
        "Corollary 5.1 (set point, joint 3): K2 < (K1 + B_n)/T_M", "T_M", "omega_q_d",
        f"beyond.position_feedback_tracking (K1 = b = 50, K2 = [250, 330, 370], B_n = 40), t_final = {_MAPT_T:g} s; "
        f"delays (5.40) scaled so that T_M ∈ {_TM} s; q_d = [0.4, 0.5, 0.3] + 0.1 sin(ωt) rad with ω ∈ {_OMEGA_QD} rad/s. "
        "Coloured by the RMS and the peak of |q − q_d| over the second half. Measured, no theorem claimed: the overlay is "
        "the set-point condition.",
        _tracking_table, lambda tm, w: st.corollary_5_1(_K1, _K2_MAX, tm, _BN) & np.isfinite(np.asarray(w, float)),
        panels=("error_rms_after_half", "error_after_half"), summary=_tracking_summary),
    "map.beyond_teleop_tv": MapSpec(
        "Beyond (Section 6.2): teleoperation under sinusoidal delays over (amplitude, rate): beyond.teleop_tv_delay",
        "Theorem 4.2 at the mean T̄ = 0.7 s: Λ > λ > k_d/(2k_r)", "amplitude", "max dT/dt",
        f"beyond.teleop_tv_delay (ch4.teleop_damping: λ = 0.8, k_r = 8, k_d = 12), t_final = {_MAPV_T:g} s; "
        f"T1 = 0.3 + a sin(ωt), T2 = 0.4 + a sin(ωt) s with a ∈ {_AMP} s and ω = rate/a for max dT/dt ∈ {_RATE}. "
        "Coloured by max(|e1|, |e2|) at the end (m), the force-reflection error max |F1 − F2| over the second half (N) "
        "and max V/V(0). Measured, no theorem claimed: the overlay is the constant-delay condition at the mean delay.",
        _teleop_table,
        lambda a, r: np.broadcast_to(st.theorem_4_2(0.8, 12.0, 8.0, 0.7), np.broadcast(np.asarray(a), np.asarray(r)).shape),
        panels=("tracking_error", "force_reflection_error", "storage_max_over_initial"), summary=_teleop_summary),
    "map.beyond_teleop_tv_packets": MapSpec(
        "Beyond (Sections 6.2, 6.3): teleoperation under sinusoidal delays over packet links, (amplitude, rate): "
        "beyond.teleop_tv_delay",
        "Theorem 4.2 at the mean T̄ = 0.7 s + 2 (T_s + jitter): Λ > λ > k_d/(2k_r)", "amplitude", "max dT/dt",
        f"map.beyond_teleop_tv's runs (t_final = {_MAPV_T:g} s, a ∈ {_AMP} s, max dT/dt ∈ {_RATE}) with both channels "
        f"over packet links: T_s = {_TV_LINK['sample_period']:g} s, Bernoulli loss {_TV_LINK['loss']['p']:g}, uniform "
        f"jitter up to {_TV_LINK['jitter']['max']:g} s, the newest packet held. Coloured like map.beyond_teleop_tv. "
        "Measured, no theorem claimed: the overlay is the constant-delay condition at the mean delay plus the largest "
        "packet age without loss.",
        _teleop_tv_packets_table,
        lambda a, r: np.broadcast_to(st.theorem_4_2(0.8, 12.0, 8.0, 0.7 + 2 * (0.01 + 0.005)),
                                     np.broadcast(np.asarray(a), np.asarray(r)).shape),
        panels=("tracking_error", "force_reflection_error", "storage_max_over_initial"), summary=_teleop_summary),
    "map.beyond_teleop_packets": MapSpec(
        "Beyond (Sections 6.2, 6.3): teleoperation over packet links, sample period × loss: ch4.teleop_damping",
        "Theorem 4.2 at T̄ = T1 + T2 + 2 (T_s + jitter): Λ > λ > k_d/(2k_r)", "sample_period", "loss",
        f"ch4.teleop_damping (λ = 0.8, k_r = 8, k_d = 12, T1 = 0.3 s, T2 = 0.4 s), t_final = {_MAPP_T:g} s; both channels "
        f"sampled at T_s ∈ {_TS} s with Bernoulli loss p ∈ {_LOSS}, uniform jitter up to T_s, the newest packet held "
        "(\"last\"). Coloured by max(|e1|, |e2|) at the end (m), the force-reflection error max |F1 − F2| over the second "
        "half (N) and the largest rise of (4.22) between recorded samples (J; max V/V(0) in the table). Measured, no theorem claimed: the overlay is the constant-delay condition at "
        "the largest packet age without loss.",
        _teleop_packets_table, _teleop_packets_bound,
        panels=("tracking_error", "force_reflection_error", "storage_max_increase"), summary=_teleop_packets_summary),
    "map.beyond_leader": MapSpec(
        "Beyond (Section 6.1): only some robots know q_d, over (number informed, their delay): beyond.leader_subset_1",
        "leader.rs's derivation (constant delays): s_i → 0, q_i → its own reference at every point; no published theorem",
        "informed", "T_ref",
        f"beyond.leader_subset_1 (ch2.planar5_sync_delay's network and gains, law 2.36), t_final = {_MAPL_T:g} s; the first "
        f"k of the agents {_INFORMED_ORDER} informed, k ∈ {_N_INFORMED}, through a constant delay T_ref ∈ {_T_REF} s "
        "(0: none). Coloured by the peak over the last quarter of max_i |q_i − q_d(t)|, of the sync error and of the "
        "residual of the path-lag prediction |q_i(t) − q_d(t − L_i)|. Measured, no theorem claimed.",
        _leader_table,
        lambda k, t: np.broadcast_to(True, np.broadcast(np.asarray(k), np.asarray(t)).shape),
        panels=("tracking_error_peak_after_transient", "sync_error_peak_after_transient", "lag_residual"),
        summary=_leader_summary),
}
"""Map name → its spec; selected by ``--only`` patterns (``map.beyond_*``), not by a bare run."""
