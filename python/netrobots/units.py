"""The units of the numbers netrobots shows besides its signals (whose units the engine records):
a run's metrics, derived from the units of the signals they measure (:func:`metric_units`), and a
scenario's fields, by path (:func:`field_unit`) — for sweep tables (``df.attrs["units"]``), the
command line's metric table and the axes of stability maps.

An empty string means no unit is known: the engine records none for that signal (``theta_hat``,
whose entries mix units; the waves of Chapter 5), or the field is a count, a flag or a gain whose
unit depends on the task coordinates. ``"1"`` is a ratio (dimensionless).

>>> field_unit("setpoint.delay_forward.mean"), field_unit("t_final"), field_unit("trajectory.terms.0.omega")
('s', 's', 'rad/s')
>>> metric_units("setpoint", {"q": "rad", "storage": "mJ"})["final_error"]
'rad'
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["field_unit", "metric_units"]

# metric name -> the signal whose unit it has, by kind ("1": a ratio, "s": a time)
_SETPOINT = {"final_error": "q", "peak_error": "q", "error_after_half": "q", "error_rms_after_half": "q",
             "reference_work": "storage", "storage_max_increase": "storage",
             "dissipated_control": "storage", "energy_balance_residual": "1", "energy_balance_max": "1",
             "round_trip": "s"}  # fmt: skip
_TELEOP_PREFIX = (("ed1_", "ed"), ("ed2_", "ed"), ("e1_", "e"), ("e2_", "e"), ("manipulability_", "manipulability"))


# Packet links (issue 19, every chapter): counts over the run's links, the fraction lost and the
# delivered packets' latency (arrival − send, s).
_PACKETS = {f"packets_{w}": "packets" for w in ("sent", "lost", "delivered", "reordered", "dropped")} | {
    "packet_loss_rate": "1", "packet_latency_mean": "s", "packet_latency_max": "s"}


def metric_units(kind: str, signal_units: Mapping[str, str], signal_name: str | None = None) -> dict[str, str]:
    """``{metric: unit}`` for every metric a run of ``kind`` reports (docs/scenario.md), from the
    units of the run's signals (``{name: unit}``, as ``Result.signal_info(name)["unit"]``);
    ``signal_name``: a network run's exchanged signal (``"s"``: the errors are in q's unit,
    ``"r"``: in X's)."""
    def unit(of: str) -> str:
        return of if of in ("1", "s") else str(signal_units.get(of, ""))

    if kind == "setpoint":
        return {name: unit(of) for name, of in _SETPOINT.items()} | _PACKETS
    if kind == "teleop":
        out = {f"{e}_{w}": unit(of) for prefix, of in _TELEOP_PREFIX[:4]
               for e in [prefix[:-1]] for w in ("final", "peak")}  # fmt: skip
        out |= {f"manipulability_{w}": unit("manipulability") for w in ("slave_min", "slave_mean", "master_min")}
        out |= {"storage_max_over_initial": "1", "storage_max_increase": unit("storage"), "contact_time": "s",
                "min_clearance_minus_r": unit("min_clearance")}  # fmt: skip
        for k in (1, 2, 3):
            out |= {f"thm_4_{k}_max_over_initial": "1", f"thm_4_{k}_max_increase": unit("storage")}
        # teleop.task = "pose": |φ_2 − φ_1|
        return out | {"orientation_error_final": "rad", "orientation_error_peak": "rad"} | _PACKETS
    error = unit("X" if signal_name == "r" else "q")
    out = {f"{what}_{w}": error for what in ("tracking_error", "sync_error")
           for w in ("final", "peak", "peak_after_transient")}  # fmt: skip
    # a [reference] table (crates/network/src/leader.rs): the tracking error of each group
    out |= {f"tracking_error_{g}_{w}": error for g in ("informed", "uninformed")
            for w in ("final", "peak_after_transient")}  # fmt: skip
    # controller.task = "pose": |φ_i − φ_d|
    out |= {"orientation_error_final": "rad", "orientation_error_peak_after_transient": "rad"}
    return out | {"time_to_converge": "s", "storage_max_increase": unit("storage")} | _PACKETS


def _torque(doc: Mapping[str, Any] | None, robot: int) -> str:
    """The torque unit of robot ``robot``'s model in the scenario ``doc``: mN·m for the Omni."""
    if not doc:
        return "N·m"
    robots = doc.get("robots") or []
    model: Any = robots[robot].get("model", {}) if 0 <= robot < len(robots) else None
    if model is None:
        model = (doc.get("network") or {}).get("robot", {}).get("model", {})
    return "mN·m" if isinstance(model, Mapping) and model.get("kind") == "omni" else "N·m"


def field_unit(path: str, scenario: Any = None) -> str:
    """The unit of the scenario field at ``path`` (a dotted path as ``Scenario.paths()`` lists,
    ``*`` allowed as in sweeps), or ``""`` when none is known. ``scenario`` (a ``Scenario`` or its
    dict) tells the robot's model, for the units of masses and torque gains (the Omni works in
    g and mN·m)."""
    doc = scenario.to_dict(filled=True) if hasattr(scenario, "to_dict") else scenario
    parts = [p for p in str(path).split(".") if p]
    if not parts:
        return ""
    last = parts[-1]
    while last.isdigit() and len(parts) > 1:  # an entry of an array: the array's unit
        parts = parts[:-1]
        last = parts[-1]
    robot = int(parts[1]) if parts[0] == "robots" and len(parts) > 1 and parts[1].isdigit() else 0
    torque = _torque(doc, robot if parts[0] == "robots" else 0)
    omni = torque == "mN·m"
    if len(parts) == 1 and last in ("t_final", "dt", "transient"):
        return "s"
    if last == "sample_period":  # a controller's T_s (issue 16)
        return "s"
    if parts[0] == "integrator":  # error control (issue 15): steps in s, rtol dimensionless
        return "s" if last in ("max_step", "min_step") else ""
    if any(p == "link" or p.startswith("link_") for p in parts):  # a packet link (issue 19), every chapter
        return {"offset": "s", "max": "s", "mean": "s", "samples": "s", "bandwidth": "packets/s", "queue": "packets",
                "p": "1", "p_good_bad": "1", "p_bad_good": "1", "loss_good": "1", "loss_bad": "1"}.get(last, "")  # fmt: skip
    if any(p.startswith("delay") for p in parts):
        return {"value": "s", "mean": "s", "amplitude": "s", "values": "s", "times": "s", "omega": "rad/s",
                "phase": "rad"}.get(last, "")  # fmt: skip
    if "trajectory" in parts:
        joint = (doc or {}).get("trajectory", {}).get("space", "joint") == "joint"
        return {"omega": "rad/s", "phase": "rad"}.get(last, "rad" if joint and last in ("offset", "amplitude") else "")
    if "model" in parts:
        if last in ("lengths", "com", "l1", "l2", "com2", "com3"):
            return "m"
        if last in ("masses", "m2", "m3"):
            return "g" if omni else "kg"
        if last.startswith("inertia"):
            return "g·m²" if omni else "kg·m²"
        return "m/s²" if last == "gravity" else ""
    if parts[0] == "setpoint":
        return {"K1": f"{torque}·s/rad", "b": f"{torque}·s/rad", "B_n": f"{torque}·s/rad", "K2": f"{torque}/rad",
                "d": "1", "q_d": "rad", "x_c0": "rad", "sample_period": "s"}.get(last, "s" if last == "times" else "")  # fmt: skip
    if parts[0] == "teleop":
        return {"lambda": "1/s", "k_r": "N·s/m", "K_J": "N·s/m", "k_d": "N·s/m", "stiffness": "N/m",
                "damping": "N·s/m", "start": "s", "end": "s", "times": "s", "target": "m"}.get(last, "")  # fmt: skip
    if last in ("q0", "target", "center"):
        return "rad"
    if last == "times":
        return "s"
    if last == "qd0":
        return "rad/s"
    if last == "base":
        return "m"
    if "controller" in parts:
        task = (doc or {}).get("trajectory", {}).get("space", "joint") == "task"
        if last == "Lambda":
            return "1/s"
        if last in ("K_t",) or (last == "K_s" and not task):
            return f"{torque}·s/rad"
        return ""
    if parts[0] == "robots" and last == "K":  # Chapter 4's K_i of (4.5)
        return f"{torque}·s/rad"
    if parts[0] == "edges" and last == "d":
        return "1"
    return ""
