"""What a packet link costs per step (issue 19's target: with ``sample_period = dt`` and no loss,
a step costs at most 1.2x the continuous channel's, on ``ch2.planar5_sync_delay``).

    python3 benches/link_cost.py [--preset ch2.planar5_sync_delay] [--short 2] [--long 6] [--repeat 5]

The preset is written twice into a temporary folder, as it is and with ``link = { sample_period =
dt }`` on every edge (no loss, no jitter: each packet arrives on a grid node, since the delays are
multiples of dt), and both are counted with callgrind through the native runner (the difference
of two run lengths over the difference of their steps excludes setup; see
benches/callgrind_presets.py), then timed in the same run, interleaved, ``--repeat`` times each
(best and median wall ratio). Needs valgrind, the installed package (to write the variant) and
``cargo build --release -p netrobots-sim --example run_preset``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from callgrind_presets import ROOT, counted  # noqa: E402

import netrobots  # noqa: E402

RUNNER = Path(os.environ.get("NETROBOTS_RUNNER", ROOT / "target" / "release" / "examples" / "run_preset"))


def variants(name: str, folder: Path) -> tuple[str, str]:
    """Writes ``name`` as it is and with a link of period dt on every edge; their file stems."""
    sc = netrobots.preset(name)
    sc.to_toml(folder / "continuous.toml")
    linked = sc
    for j, i in sc.edges():  # 0-based
        linked = linked.set(f"edges.{j + 1}->{i + 1}.link", {"sample_period": sc.get("dt")})
    linked.to_toml(folder / "linked.toml")
    return "continuous", "linked"


def wall(toml: Path, t_final: float) -> float:
    start = time.perf_counter()
    subprocess.run([str(RUNNER), str(toml), str(t_final)], check=True, capture_output=True)
    return time.perf_counter() - start


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--preset", default="ch2.planar5_sync_delay")
    ap.add_argument("--short", type=float, default=2.0)
    ap.add_argument("--long", type=float, default=6.0)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--wall-t-final", type=float, default=20.0)
    args = ap.parse_args()
    if not RUNNER.exists():
        print(f"{RUNNER}: cargo build --release -p netrobots-sim --example run_preset", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        per: dict[str, float] = {}
        print(f"{args.preset}: callgrind, runs of {args.short} s and {args.long} s")
        for stem in variants(args.preset, folder):
            ir1, s1, robots = counted(stem, args.short, folder, RUNNER, folder)
            ir2, s2, _ = counted(stem, args.long, folder, RUNNER, folder)
            per[stem] = (ir2 - ir1) / (s2 - s1) / robots
            print(f"  {stem:<11} {s2 - s1:>7} steps  {per[stem]:>8.0f} Ir per robot-step", flush=True)
        print(f"  ratio linked / continuous: {per['linked'] / per['continuous']:.3f} (target <= 1.2)")
        times: dict[str, list[float]] = {"continuous": [], "linked": []}
        for _ in range(args.repeat):
            for stem in times:
                times[stem].append(wall(folder / f"{stem}.toml", args.wall_t_final))
        best = min(times["linked"]) / min(times["continuous"])
        med = statistics.median(times["linked"]) / statistics.median(times["continuous"])
        print(f"  wall, {args.wall_t_final} s simulated, {args.repeat} interleaved runs each: "
              f"best {min(times['continuous']):.3f} s vs {min(times['linked']):.3f} s (ratio {best:.3f}), "
              f"median ratio {med:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
