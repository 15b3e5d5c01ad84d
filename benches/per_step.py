"""Nanoseconds per robot per integration step of `netrobots.simulate`, one preset per chapter.

    python3 benches/per_step.py [--repeat 3] [--presets ch2.planar5_sync_delay,ch3.planar4_tv,...]

For each preset the whole run is timed (`wall_time` as reported by the Rust side: planning plus
integration, without the conversion of the recording to Python; the Python-side wall time
around `netrobots.simulate` is printed too), the median over --repeat runs is divided by the
number of steps (as reported by the run, which counts the shortened steps landing on breaking
points) and by the number of robots; the fastest run ("best") is printed too. Presets (default): ch2.planar5_sync_delay (5 two-link
arms, adaptive synchronization, constant delays), ch3.planar4_tv (4 arms, task space,
time-varying delays), ch4.teleop_damping (master/slave teleoperation), ch5.position_feedback
(wave-variable teleoperation with position feedback).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import netrobots

DEFAULT = ["ch2.planar5_sync_delay", "ch3.planar4_tv", "ch4.teleop_damping", "ch5.position_feedback"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3, help="runs per preset (default 3)")
    parser.add_argument("--presets", default=",".join(DEFAULT), help="comma-separated preset names")
    args = parser.parse_args()
    known = set(netrobots.list_presets())
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    hdr = (
        f"{'preset':<26}{'robots':>7}{'dt [s]':>9}{'t_final':>9}{'steps':>8}"
        f"{'wall [s]':>10}{'best':>8}{'py wall':>9}{'ns/robot/step':>15}{'(best)':>8}{'sim s/wall s':>14}"
    )
    print(hdr)
    print("-" * len(hdr))
    for name in args.presets.split(","):
        if name not in known:
            print(f"{name:<26} (no such preset)")
            continue
        sc = netrobots.preset(name)
        data = sc.to_dict()
        walls, pys, res = [], [], None
        for _ in range(args.repeat):
            start = time.perf_counter()
            res = netrobots.simulate(sc)
            pys.append(time.perf_counter() - start)
            walls.append(res.wall_time)
        dt, t_final = float(data["dt"]), float(data["t_final"])
        steps = res.steps
        robots = int(res.n_robots)
        wall = statistics.median(walls)
        status = "" if res.status == "finished" else f"  ({res.status})"
        print(
            f"{name:<26}{robots:>7}{dt:>9g}{t_final:>9g}{steps:>8}{wall:>10.3f}{min(walls):>8.3f}{statistics.median(pys):>9.3f}"
            f"{wall / steps / robots * 1e9:>15.0f}{min(walls) / steps / robots * 1e9:>8.0f}{t_final / wall:>14.1f}{status}"
        )
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
