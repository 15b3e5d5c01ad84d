"""Instructions per robot per integration step of each preset, from valgrind's callgrind.

Wall times move with the machine's load; instruction counts do not. Each preset is run twice
under ``valgrind --tool=callgrind`` in a fresh interpreter, shortened to two run lengths; the
difference of the two totals over the difference of their step counts excludes everything paid
once (interpreter start, imports, validation, building the system, collecting the result)::

    python3 benches/callgrind_presets.py [--presets ch2.planar5_sync_delay,ch5.position_feedback]
                                         [--short 5] [--long 15]

The runs must be long enough for the cost per step to settle: Chapter 5's first second lands
many shortened steps on the waves' breaking points (0.2 s against 0.6 s even gives a negative
difference). What stays uncertain is the start of the interpreter (its allocations move with
the address layout, about a million instructions from run to run), divided by the steps
between the two lengths: about 1 % with the defaults.

Needs valgrind (``apt-get install valgrind``) and the package installed with its release build
(``pip install .``): an editable debug build counts something else. ``--native`` counts the engine
alone, without Python, through the release build of ``crates/sim/examples/run_preset.rs``
(``cargo build --release -p netrobots-sim --example run_preset``): no install needed, and the
interpreter's start-up noise is gone (the two ways agree within 1 %).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

DEFAULT = "ch2.planar5_sync_delay,ch3.planar4_tv,ch4.teleop_damping,ch5.position_feedback"

DRIVER = """
import sys, netrobots
res = netrobots.simulate(netrobots.preset(sys.argv[1]).set("t_final", float(sys.argv[2])))
print(res.steps, res.n_robots, res.status)
"""


ROOT = Path(__file__).resolve().parent.parent
PRESETS = ROOT / "python" / "netrobots" / "presets"


def counted(name: str, t_final: float, workdir: Path, native: Path | None,
            presets: Path = PRESETS) -> tuple[int, int, int]:
    """(instructions, steps, robots) of one run of ``name`` shortened to ``t_final`` (natively:
    of the file ``presets / name.toml``)."""
    out = workdir / f"{name}.{t_final}.callgrind"
    if native is None:
        driver = workdir / "driver.py"
        driver.write_text(DRIVER, encoding="utf-8")
        command = [sys.executable, str(driver), name, str(t_final)]
    else:
        command = [str(native), str(presets / f"{name}.toml"), str(t_final)]
    proc = subprocess.run(
        ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", *command],
        capture_output=True, text=True, check=True,
        env={**os.environ, "PYTHONHASHSEED": "0"},  # the same interpreter start every time
    )  # fmt: skip
    steps, robots, status = proc.stdout.split()
    if status != "finished":
        raise SystemExit(f"{name}: the shortened run ended {status}")
    summary = re.search(r"^summary:\s+(\d+)", out.read_text(encoding="utf-8"), re.MULTILINE)
    if summary is None:
        raise SystemExit(f"{name}: no summary line in {out}")
    return int(summary.group(1)), int(steps), int(robots)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--presets", default=DEFAULT)
    ap.add_argument("--short", type=float, default=5.0, help="the shorter run, simulated s")
    ap.add_argument("--long", type=float, default=15.0, help="the longer run, simulated s")
    ap.add_argument("--native", nargs="?", type=Path, metavar="RUN_PRESET",
                    const=ROOT / "target" / "release" / "examples" / "run_preset",
                    help="count the engine alone with this binary (default: the release build of run_preset)")
    args = ap.parse_args()
    if shutil.which("valgrind") is None:
        print("valgrind is not installed (apt-get install valgrind)", file=sys.stderr)
        return 2
    if args.native is None:
        import netrobots

        what = f"netrobots {netrobots.__version__}"
    elif not args.native.exists():
        print(f"{args.native}: build it with cargo build --release -p netrobots-sim --example run_preset",
              file=sys.stderr)
        return 2
    else:
        what = f"engine alone ({args.native})"
    print(f"{what}; runs of {args.short} s and {args.long} s under callgrind")
    print(f"{'preset':<26}{'robots':>7}{'steps':>8}{'Ir per robot-step':>20}")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.presets.split(","):
            ir1, s1, robots = counted(name, args.short, Path(tmp), args.native)
            ir2, s2, _ = counted(name, args.long, Path(tmp), args.native)
            per = (ir2 - ir1) / (s2 - s1) / robots
            print(f"{name:<26}{robots:>7}{s2 - s1:>8}{per:>20.0f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
