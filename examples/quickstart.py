"""Quick start: run a preset of the dissertation, change a gain by its path, compare the metrics.

    python3 examples/quickstart.py
"""

from __future__ import annotations

import netrobots

print("presets:", ", ".join(netrobots.list_presets()))

scenario = netrobots.preset("ch2.planar5_sync").set("t_final", 10.0)
print(scenario)
result = netrobots.simulate(scenario)
print(f"status: {result.status}, {result.t.size} samples, wall {result.wall_time:.3f} s")
for name, value in result.metrics.items():
    print(f"  {name:<40} {value:.4g}")

# Scenarios are values: set() returns a new one. Halve every coupling weight (a sweep point).
weaker = scenario
for path in scenario.paths():
    if path.startswith("edges.") and path.endswith(".weight"):
        weaker = weaker.set(path, 0.5 * scenario.get(path))
other = netrobots.simulate(weaker)
print(
    "sync error after the transient: full weights "
    f"{result.metrics['sync_error_peak_after_transient']:.4g} rad, half weights "
    f"{other.metrics['sync_error_peak_after_transient']:.4g} rad"
)

q = result.signal("q")  # (robots, samples, joints); robots counted from 0
print("q of agent 1 at the end:", q[0, -1].round(4), " q_d:", result.desired()[-1].round(4))

# Every chapter gives the same Result: named signals per robot, one long table.
teleop = netrobots.simulate(netrobots.preset("ch4.teleop_damping").set("t_final", 2.0))
print(teleop.kind, teleop.signal_names())
print("slave tip X at 2 s:", teleop.signal("X", robot=1)[-1].round(4), teleop.signal_info("X")["unit"])
print(teleop.to_pandas().head())
