"""Sampled-data controllers (issue 16, part 1): the claims of the ``*_1khz`` presets and the
``map.sampled_*`` maps of ``netrobots reproduce``.

- ``ch5.position_feedback_1khz``: ``ch5.position_feedback`` with its remote controller
  (5.28)–(5.31) sampled at 1 kHz (``setpoint.controller.sample_period = 1e-3``): the run
  against the continuous one, and Theorem 5.3's conclusion (regulation) still measured.
- ``map.sampled_ch5``: the sample period ``T_s`` × ``K2`` on ``ch5.position_feedback`` (B_n = 40,
  the delays (5.40), ``T_M = 0.3`` s), coloured by the stability category and by the late error,
  with the continuous loop's Corollary 5.1, ``K2 < (K1 + B_n)/T_M``, overlaid: a condition that
  does not see ``T_s`` (a horizontal line). Where the runs inside it stop being stable, sampling
  has broken the bound. Selected by ``--only "map.sampled_*"`` (or ``"map.*"``), never by a bare
  ``netrobots reproduce``.

The grids are module constants (``_TS``, ``_K2S``, ``_MAPS_T``), read when the map runs, so a test
can shrink them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from netrobots import stability as st
from netrobots.reproduce.claims import Claim, Context, _finished, _verdict
from netrobots.reproduce.maps import MapSpec

__all__ = ["CLAIMS", "MAPS"]


# --- ch5.position_feedback_1khz --------------------------------------------------------------------


def _pf_1khz(res: Any, ctx: Context) -> tuple[str, bool]:
    """Theorem 5.3's regulation with the controller sampled at 1 kHz; the deviation from the
    continuous run (``ch5.position_feedback``) and the storage audit, measured."""
    cont = ctx.run("ch5.position_feedback")
    q, qc = res.signal("q", robot=0), cont.signal("q", robot=0)
    n = min(len(q), len(qc))
    dev = float(np.max(np.abs(q[:n] - qc[:n])))
    err = float(np.max(np.abs(q[-1] - res.q_d)))
    tail = float(np.max(np.abs(q[res.window(res.t[-1] - 2.0)] - res.q_d)))
    ts = float(res.scenario.get("setpoint.controller.sample_period"))
    return _verdict([
        _finished(res),
        (f"sampled at {1 / ts:g} Hz: max |q − q_continuous| = {dev:.1e} rad over the run (< 1e-2)", dev < 1e-2),
        (f"Theorem 5.3's conclusion still holds: final error {err:.1e} rad (< 1e-3), over the last 2 s {tail:.1e} "
         "(< 2e-3)", err < 1e-3 and tail < 2e-3),
    ])


CLAIMS: dict[str, Claim] = {
    "ch5.position_feedback_1khz": Claim(
        "Fig 5.9 (Theorem 5.3) with the remote controller (5.28)–(5.31) sampled at 1 kHz, the experiments' loop: "
        "regulated, close to the continuous run", _pf_1khz),
}
"""Preset name → its claim (merged into :data:`netrobots.reproduce.CLAIMS`)."""


# --- map.sampled_ch5 -------------------------------------------------------------------------------

# ch5.position_feedback: K1 = b = 50, B_n = 40, (5.40) with T_M = 0.3 s
_K1, _BN, _TM = 50.0, 40.0, 0.3
_TS = [1e-3, 5e-3, 20e-3, 50e-3, 0.1, 0.15, 0.2, 0.3]
_K2S = [60.0, 130.0, 200.0, 270.0, 370.0, 550.0]
_MAPS_T = 15.0


def _sampled_table() -> Any:
    """``ch5.position_feedback`` (B_n = 40) over (T_s, K2), K2 the same on every joint."""
    import netrobots

    sc = netrobots.preset("ch5.position_feedback_1khz").update({"t_final": _MAPS_T, "record_every": 100})
    df = netrobots.sweep(sc, {"setpoint.controller.sample_period": _TS, "setpoint.K2": _K2S}, workers=1,
                         verbose=False)
    df["late_error"] = df["error_after_half"].where(df["status"] == "finished", np.nan)
    df.attrs["units"] = {"setpoint.controller.sample_period": "s", "setpoint.K2": "mN·m/rad", "late_error": "rad"}
    return df


def _sampled_summary(df: Any) -> str:
    cats = st.classify(df)
    ts = df["setpoint.controller.sample_period"].to_numpy(float)
    k2 = df["setpoint.K2"].to_numpy(float)
    inside = np.asarray(st.corollary_5_1(_K1, k2, _TM, _BN), bool)
    parts = []
    for t in sorted(set(ts)):
        sel = inside & (ts == t)
        stable = int(np.sum(sel & (cats == "stable").to_numpy()))
        parts.append(f"{t * 1e3:g} ms {stable}/{int(sel.sum())}")
    broken = sorted({float(t) for t, i, c in zip(ts, inside, cats) if i and c != "stable"})
    first = f"{broken[0] * 1e3:g} ms" if broken else f"none up to {max(ts) * 1e3:g} ms"
    return ("stable runs inside Corollary 5.1 (K2 < (K1 + B_n)/T_M = "
            f"{(_K1 + _BN) / _TM:.0f} mN·m/rad) per T_s: " + ", ".join(parts)
            + f"; the continuous bound first fails at T_s = {first}")


MAPS: dict[str, MapSpec] = {
    "map.sampled_ch5": MapSpec(
        "Sampled position feedback over (T_s, K2): ch5.position_feedback, B_n = 40",
        "Corollary 5.1 (continuous loop): K2 < (K1 + B_n)/T_M", "setpoint.controller.sample_period", "setpoint.K2",
        f"ch5.position_feedback_1khz (K1 = b = 50, B_n = 40, delays (5.40): T_M = 0.3 s), t_final = {_MAPS_T:g} s, "
        f"dt = 1 ms; the remote controller (5.28)–(5.31) sampled at T_s ∈ {[t * 1e3 for t in _TS]} ms and held; "
        f"K2 the same on all three joints ∈ {_K2S} mN·m/rad. Coloured by outcome and by the late error "
        "(peak |q − q_d| over the second half). The overlay is the continuous loop's condition, blind to T_s.",
        _sampled_table, lambda ts, k2: st.corollary_5_1(_K1, k2, _TM, _BN) & np.isfinite(np.asarray(ts, float)),
        panels=("late_error",), summary=_sampled_summary),
}
"""Map name → its spec; selected by ``--only`` patterns (``map.sampled_*``), not by a bare run."""
