"""Chapter 5 over lossy packet links (issue 19): the claims of ``ch5.scattering_lossy`` and
``ch5.position_feedback_lossy`` and the maps ``map.lossy_ch5`` and ``map.packets_ch5`` of
``netrobots reproduce``. Beyond the dissertation: no theorem covers a packet channel, so a claim
states what the run shows, with its numbers.

The audit. A wave channel with a packet link stores ``E(t)`` = the energy its sender put in
(``∫ ½|v1|²``, ``∫ ½|z2|²``) minus the energy its receiver gave out (``∫ ½|u_r|²``, ``u_r`` the
packet in use): ``storage.channel`` (with ``storage.channel_forward`` / ``_backward``, its two
terms; ``crates/waves/src/system.rs``). The channel is passive exactly when ``E(t) ≥ 0`` at every
``t`` — it never gave out more than it took in. For the scattering loop, whose terminals obey
their own power balances (5.4), (5.8) reads ``S_t(t) − S_t(0) + D_c + D_n − W_e = −E(t)`` with
``S_t = ½ q̇ᵀ M q̇ + ½ (x_c − q_d)ᵀ K2 (x_c − q_d)`` the terminals' storage: the terminals'
residual ``R(t)`` (left side, read from the terms ``storage.kinetic``, ``storage.potential``,
``storage.dissipated_*``, ``storage.external_work``) is ``≤ 0`` for a passive channel (for the
continuous one ``−R`` is the energy in flight, ``½ ∫_{t−T}^t |v1|² + ½ ∫_{t−T2}^t |z2|²``), and
``R(t) > 0`` says the loop holds energy the network made. ``R + E`` is the integration's own
closure error, measured on the same run: "beyond rounding" means beyond ten times it.

- ``hold = "last"`` (zero-order hold): a held packet's power is paid by nobody once its
  successor is lost or overtaken. Over a loop that slows down, the held wave is larger than the
  one sent meanwhile, so ``R`` turns positive once the energy in flight has drained.
- ``hold = "energy"`` (the energy-bounded reconstruction of C. Secchi, S. Stramigioli and
  C. Fantuzzi, "Dealing with unreliabilities in digital passive geometric telemanipulation",
  *Proc. IEEE/RSJ IROS* 2003): the receiver outputs a packet only while the energy the packets
  brought in pays for it, so what it gives out never exceeds what the packets carried.
- ``hold = "zero"`` (S. Hirche and M. Buss, "Packet loss effects in passive telepresence
  systems", *Proc. 43rd IEEE CDC* 2004): a packet for one period after its arrival, then zero;
  it gives out at most each packet's ``½|u_k|² T_s`` (less when the next arrives early), also
  passive, and throws away the rest.

The three runs of a claim differ only in ``setpoint.link_*.hold``: the same seed, the same
packets (the counts are compared).

- ``map.lossy_ch5``: loss rate × delay (the delays (5.40) scaled, ``T_M`` their largest sum) on
  ``ch5.position_feedback_lossy``, coloured by outcome and by the late error, with Corollary 5.1's
  ``T_M < (K1 + B_n)/max K2`` of the continuous loop overlaid (a horizontal line: blind to the
  loss). Position feedback rather than scattering, because Theorem 5.1 holds for every constant
  delay: its region would be the whole map, and nothing could be read against it.
- ``map.packets_ch5``: the links' sample period × K2 on ``ch5.position_feedback`` over lossless
  links (both channels sampled, held, the controller continuous; compare ``map.sampled_ch5``,
  where the controller is sampled), with Corollary 5.1 (blind to ``T_s``: a horizontal line).

Both maps are selected by ``--only "map.lossy_ch5,map.packets_ch5"`` (or ``"map.*"``), never by a
bare ``netrobots reproduce``. The grids are module constants, read when a map runs, so a test can
shrink them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from netrobots import stability as st
from netrobots.reproduce.claims import Claim, Context, _finished, _verdict
from netrobots.reproduce.maps import MapSpec, _ch5_changes, _sweep_along

__all__ = ["CLAIMS", "MAPS", "audit"]

_HOLD_PATHS = ("setpoint.link_forward.hold", "setpoint.link_backward.hold")
_COUNTS = ("packets_sent", "packets_lost", "packets_delivered", "packets_reordered")


def _hold(hold: str) -> dict[str, Any]:
    """The changes that give both links ``hold``."""
    return {p: hold for p in _HOLD_PATHS}


def audit(res: Any) -> dict[str, Any]:
    """The channel audit of a Chapter 5 run over packet links (module docs), energies in the
    robot's unit: per channel (``"forward"``, ``"backward"``: those with a link, and their sum
    ``"pair"``) the least
    ``E(t)`` (``min``; < 0: that channel gave out more than it took in), where it is (``at``) and
    the first time ``E < −tol`` (``first``, NaN if never); ``tol`` (ten times the closure error
    ``max |R + E|`` for the scattering loops, 1e-9 of ``scale`` otherwise); ``residual_max`` (the
    terminals' largest ``R``, scattering loops only, else NaN); ``closure``; ``scale``
    (``D_c + D_n`` at the end: the energy the loop dissipated)."""
    t = res.t
    pair = res.signal("storage.channel")
    d = res.signal("storage.dissipated_control") + res.signal("storage.dissipated_natural")
    scale = float(d[-1])
    if res.architecture in ("scattering", "rate_scaled"):
        s = res.signal("storage.kinetic") + res.signal("storage.potential")
        r = s - s[0] + d - res.signal("storage.external_work")
        closure = float(np.max(np.abs(r + pair)))
        tol, r_max = max(10.0 * closure, 1e-12 * scale), float(np.max(r))
    else:
        closure, tol, r_max = float("nan"), 1e-9 * scale, float("nan")
    out: dict[str, Any] = {"tol": tol, "residual_max": r_max, "closure": closure, "scale": scale}
    names = set(res.signal_names())  # the per-channel terms exist when a channel has a link
    channels = [(k, res.signal(f"storage.channel_{k}")) for k in ("forward", "backward")
                if f"storage.channel_{k}" in names]
    for key, e in [*channels, ("pair", pair)]:
        below = np.flatnonzero(e < -tol)
        out[key] = {"min": float(np.min(e)), "at": float(t[np.argmin(e)]),
                    "first": float(t[below[0]]) if below.size else float("nan")}
    return out


def _generated(a: dict[str, Any]) -> bool:
    """Whether some channel (or the pair) gave out more than it took in, beyond rounding."""
    return any(np.isfinite(a[k]["first"]) for k in ("forward", "backward", "pair") if k in a)


def _same_packets(runs: Mapping[str, Any]) -> tuple[str, bool]:
    """The runs of one claim saw the same packets: equal counts on every link."""
    counts = {h: tuple(r.metrics[k] for k in _COUNTS) for h, r in runs.items()}
    first = next(iter(counts.values()))
    n, lost, _, reord = first
    return (f"the same packets under every hold (seed {runs['last'].scenario.get('seed')}): {n:.0f} sent, "
            f"{lost:.0f} lost ({lost / n:.1%}), {reord:.0f} overtaken on the two links",
            all(c == first for c in counts.values()))


def _channel_text(hold: str, a: dict[str, Any], unit: str) -> str:
    """The audit of one run in words."""
    parts = []
    for k in ("forward", "backward", "pair"):
        if k not in a:
            continue
        c = a[k]
        when = (f"below −{a['tol']:.0e} from t = {c['first']:.2f} s, min {c['min']:+.3g} {unit} at {c['at']:.2f} s"
                if np.isfinite(c["first"]) else f"min {c['min']:+.2g} {unit}")
        parts.append(f"{k} {when}")
    text = f"hold = \"{hold}\": E " + "; ".join(parts)
    if np.isfinite(a["residual_max"]):
        text += (f"; the terminals' residual of (5.8) max R = {a['residual_max']:+.3g} {unit} "
                 f"(closure |R + E| ≤ {a['closure']:.0e} {unit}, {a['scale']:.4g} {unit} dissipated)")
    return text


def _lossy(res: Any, ctx: Context, *, name: str, drifts: bool) -> tuple[str, bool]:
    """The same packets under the three holds: with ``"last"`` a channel gives the loop energy it
    never received (``E < 0`` beyond rounding: when and how much; for scattering also the
    terminals' ``R > 0``), with ``"energy"`` and ``"zero"`` no channel ever does. What each does to
    the set point, measured: ``"last"`` ends within 1e-2 rad of ``q_d``; the passive holds
    either do too (``drifts`` False: position feedback, whose spring reads the position itself) or
    have come to rest (moved < 1e-6 rad over the last 10 s) short of it (``drifts``: scattering,
    whose position is carried by the waves, so the energy the holds throw away is motion lost)."""
    runs = {"last": res, "energy": ctx.run(name, _hold("energy")), "zero": ctx.run(name, _hold("zero"))}
    unit = str(res.signal_info("storage")["unit"])
    a = {h: audit(r) for h, r in runs.items()}
    parts = [_finished(r) for r in runs.values()]
    parts.append(_same_packets(runs))
    parts.append((_channel_text("last", a["last"], unit) + ": the channel generated energy", _generated(a["last"])))
    for h in ("energy", "zero"):
        parts.append((_channel_text(h, a[h], unit) + ": passive", not _generated(a[h])))
    travel = np.abs(res.q_d - np.asarray(res.scenario.get("robots.0.q0"), float))
    for h, r in runs.items():
        q = r.signal("q", robot=0)
        err = q[-1] - r.q_d
        moved = float(np.max(np.abs(q[-1] - q[r.window(r.t[-1] - 10.0)][0])))
        share = float(np.max(np.abs(err) / travel))
        text = (f"{h}: final q − q_d = [" + ", ".join(f"{v:+.2e}" for v in err) + f"] rad ({share:.1%} of the "
                f"travel at most), moved {moved:.1e} rad over the last 10 s")
        if h == "last" or not drifts:
            parts.append((text + " (within 1e-2 rad of q_d)", float(np.max(np.abs(err))) < 1e-2))
        else:
            parts.append((text + " (at rest, short of q_d: the motion the thrown-away energy carried)",
                          moved < 1e-6 and share > 0.05))
    return _verdict(parts)


CLAIMS: dict[str, Claim] = {
    "ch5.scattering_lossy": Claim(
        "Fig 5.7 (Theorem 5.1's loop) over 1 kHz links with 20 % loss and jitter: with hold = \"last\" the channel "
        "gives the loop energy it never received (the audit of (5.8): when and how much) and q still ends near q_d; "
        "the passive holds of Secchi et al. (\"energy\") and Hirche–Buss (\"zero\") on the same packets never "
        "do, and the loop comes to rest short of q_d (issue 19; beyond the text)",
        lambda r, c: _lossy(r, c, name="ch5.scattering_lossy", drifts=True)),
    "ch5.position_feedback_lossy": Claim(
        "Fig 5.9 (Theorem 5.3's loop) over 1 kHz links with 10 % loss and jitter: regulated under every hold; the "
        "forward wave channel gives out more energy than it took in with hold = \"last\", never with \"energy\" "
        "or \"zero\" on the same packets (issue 19; beyond the text)",
        lambda r, c: _lossy(r, c, name="ch5.position_feedback_lossy", drifts=False)),
}
"""Preset name → its claim (merged into :data:`netrobots.reproduce.CLAIMS`)."""


# --- map.lossy_ch5: loss × delay on ch5.position_feedback_lossy -----------------------------------

# ch5.position_feedback: K1 = b = 50, B_n = 40, K2 = (250, 330, 370): Corollary 5.1 needs T_M < 90/370
_K1, _BN, _K2_PRESET = 50.0, 40.0, 370.0
_LOSS = [0.0, 0.1, 0.2, 0.3]
_TM = [0.1, 0.2, 0.25, 0.3, 0.35, 0.4]
_LOSSY_T = 12.0
_LOSS_PATHS = ("setpoint.link_forward.loss.p", "setpoint.link_backward.loss.p")


def _lossy_table() -> Any:
    """``ch5.position_feedback_lossy`` over (loss p on both links, T_M of the scaled (5.40))."""
    import netrobots
    import pandas as pd

    base = netrobots.preset("ch5.position_feedback_lossy").update({"t_final": _LOSSY_T, "record_every": 100})
    parts = []
    for p in _LOSS:  # both links lose p: the backward one set here, the forward one is the sweep's column
        sc = base.update({_LOSS_PATHS[1]: p})
        parts.append(_sweep_along(sc, "T_M", _TM, _ch5_changes, {_LOSS_PATHS[0]: [p]}))
    df = pd.concat(parts, ignore_index=True)
    df["run"] = np.arange(len(df))
    df.attrs["sweep"] = parts[0].attrs.get("sweep", {})
    df["late_error"] = df["error_after_half"].where(df["status"] == "finished", np.nan)
    df.attrs["units"] = {_LOSS_PATHS[0]: "1", "T_M": "s", "late_error": "rad"}
    return df


def _lossy_summary(df: Any) -> str:
    cats = st.classify(df).to_numpy()
    p, tm = df[_LOSS_PATHS[0]].to_numpy(float), df["T_M"].to_numpy(float)
    late = df["late_error"].to_numpy(float)
    parts = []
    for v in sorted(set(p)):
        sel = p == v
        stable = sorted(float(t) for t, c in zip(tm[sel], cats[sel]) if c == "stable")
        at = sel & np.isclose(tm, 0.3)
        mid = f", late error {late[at][0]:.2e} rad at T_M = 0.3 s" if at.any() else ""
        parts.append((f"p = {v:.0%}: stable up to T_M = {max(stable):.2g} s" if stable else f"p = {v:.0%}: none stable")
                     + mid)
    return (f"the continuous loop's Corollary 5.1 (T_M < (K1 + B_n)/max K2 = {(_K1 + _BN) / _K2_PRESET:.3f} s) is a "
            "horizontal line, blind to the loss; measured per loss rate: " + "; ".join(parts))


# --- map.packets_ch5: link sample period × K2 on ch5.position_feedback ------------------------------

_TM_PF = 0.3  # ch5.position_feedback's (5.40)
_TS = [1e-3, 5e-3, 20e-3, 50e-3, 0.1, 0.2]
_K2S = [60.0, 130.0, 200.0, 270.0, 370.0, 550.0]
_PACKETS_T = 12.0
_PERIOD_PATHS = ("setpoint.link_forward.sample_period", "setpoint.link_backward.sample_period")


def _periods(ts: float) -> dict[str, float]:
    return {p: ts for p in _PERIOD_PATHS}


def _packets_table() -> Any:
    """``ch5.position_feedback`` with both channels over lossless links of period T_s, over (T_s, K2)."""
    import netrobots

    link = {"sample_period": _TS[0], "hold": "last"}
    sc = netrobots.preset("ch5.position_feedback").update({
        "t_final": _PACKETS_T, "record_every": 100, "setpoint.link_forward": link, "setpoint.link_backward": link})
    df = _sweep_along(sc, "T_s", _TS, _periods, {"setpoint.K2": _K2S})
    df["late_error"] = df["error_after_half"].where(df["status"] == "finished", np.nan)
    df.attrs["units"] = {"T_s": "s", "setpoint.K2": "mN·m/rad", "late_error": "rad"}
    return df


def _packets_summary(df: Any) -> str:
    cats = st.classify(df).to_numpy()
    ts, k2 = df["T_s"].to_numpy(float), df["setpoint.K2"].to_numpy(float)
    inside = np.asarray(st.corollary_5_1(_K1, k2, _TM_PF, _BN), bool)
    parts = [f"{t * 1e3:g} ms {int(np.sum(inside & (ts == t) & (cats == 'stable')))}/{int(np.sum(inside & (ts == t)))}"
             for t in sorted(set(ts))]
    broken = sorted({float(t) for t, i, c in zip(ts, inside, cats) if i and c != "stable"})
    first = f"{broken[0] * 1e3:g} ms" if broken else f"none up to {max(ts) * 1e3:g} ms"
    return (f"stable runs inside Corollary 5.1 (K2 < (K1 + B_n)/T_M = {(_K1 + _BN) / _TM_PF:.0f} mN·m/rad) per link "
            "period: " + ", ".join(parts) + f"; the continuous bound first fails at T_s = {first}")


MAPS: dict[str, MapSpec] = {
    "map.lossy_ch5": MapSpec(
        "Position feedback over lossy links, (loss, T_M): ch5.position_feedback_lossy",
        "Corollary 5.1 (continuous channel): T_M < (K1 + B_n)/max K2", _LOSS_PATHS[0], "T_M",
        f"ch5.position_feedback_lossy (K1 = b = 50, B_n = 40, K2 = (250, 330, 370) mN·m/rad; both links 1 kHz, jitter "
        f"uniform up to 5 ms, hold = \"last\"), t_final = {_LOSSY_T:g} s, dt = 1 ms; Bernoulli loss p ∈ {_LOSS} on "
        f"both links; delays (5.40) scaled so that T_M = max(T1 + T2) ∈ {_TM} s. Coloured by outcome and by the late "
        "error (peak |q − q_d| over the second half). Theorem 5.1's loop (scattering) is not mapped: its bound holds "
        "for every constant delay, the whole map.",
        _lossy_table, lambda p, tm: st.corollary_5_1(_K1, _K2_PRESET, tm, _BN) & np.isfinite(np.asarray(p, float)),
        panels=("late_error",), summary=_lossy_summary),
    "map.packets_ch5": MapSpec(
        "Position feedback over lossless packet links, (T_s, K2): ch5.position_feedback, B_n = 40",
        "Corollary 5.1 (continuous channel): K2 < (K1 + B_n)/T_M", "T_s", "setpoint.K2",
        f"ch5.position_feedback (K1 = b = 50, B_n = 40, delays (5.40): T_M = 0.3 s), t_final = {_PACKETS_T:g} s, "
        f"dt = 1 ms; both channels over links of period T_s ∈ {[t * 1e3 for t in _TS]} ms, no loss or jitter, "
        f"hold = \"last\", the controller continuous; K2 the same on all three joints ∈ {_K2S} mN·m/rad. Coloured "
        "by outcome and by the late error. The overlay is the continuous loop's condition, blind to T_s.",
        _packets_table, lambda ts, k2: st.corollary_5_1(_K1, k2, _TM_PF, _BN) & np.isfinite(np.asarray(ts, float)),
        panels=("late_error",), summary=_packets_summary),
}
"""Map name → its spec; selected by ``--only`` patterns, not by a bare run."""
