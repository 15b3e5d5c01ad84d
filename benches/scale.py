"""Cost per robot-step of large generated networks, and their memory (issue 15, "Scale").

N two-link arms under the Chapter 2 controller with coupling (2.20), a 0.1 s constant delay on
every edge, dt = 1 ms, the recording thinned to about 11 samples, on a directed ring and on a
random strongly connected graph of mean in-degree 4 (the ``[network]`` table of
docs/scenario.md), for N = 10, 100, 1 000, 10 000::

    cargo build --release -p netrobots-sim --example run_preset
    python3 benches/scale.py [--sizes 10,100,1000,10000] [--callgrind 10,100,1000]
                             [--lengths 0.2,0.6] [--quick] [--binary PATH]

Wall time: each network runs twice, to ``t_final`` and to a fifth of it, in a fresh process
under ``/usr/bin/time``; the difference of the two wall times over the difference of their
robot-steps excludes what is paid once (reading, validation, building, collecting the
result). ``t_final`` is 10 s, except 0.5 s at N = 10 000 (10 s there is ten minutes per run on
this machine; the cost per robot-step is what is compared). Peak RSS is the longer run's
maximum resident set. Instructions: the same difference under ``valgrind --tool=callgrind``
with runs of 0.2 s and 0.6 s (``--lengths``; the delays are 0.1 s: the histories are full in
both), for the sizes of ``--callgrind`` (stable on a noisy machine, where wall times are not).

No interpreter or install: it drives the release build of ``crates/sim/examples/run_preset``
(``CARGO_TARGET_DIR`` is honoured).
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

ROOT = Path(__file__).resolve().parent.parent

TEMPLATE = """\
name = "scale.{topology}_{n}"
t_final = 10.0
dt = 1e-3
record_every = {record_every}
history = "initial_state"

[coupling]
law = "2.20"
allow_unbalanced = true     # the random graph is not balanced

[trajectory]
space = "joint"
offset = [0.0, 0.3]
[[trajectory.terms]]
amplitude = [0.25, 0.15]
omega = [0.5, 0.8]

[network]
topology = "{topology}"
n = {n}
{degree}seed = 7
q0_spread = 0.5

[network.robot]
q0 = [0.0, 0.3]
model = {{ kind = "planar", lengths = [1.2, 1.2], masses = [1.1, 1.1], inertias = [0.01, 0.02] }}
controller = {{ kind = "joint", Lambda = 2.0, K_t = 3.0, K_s = 1.0, adapt = true, Gamma_inv = 0.05, theta0 = [2.647, 0.871, 0.458, 2.178, 0.726] }}

[network.edge]
delay = {{ kind = "constant", value = 0.1 }}
"""

TOPOLOGIES = ("ring", "random")


def scenario(workdir: Path, topology: str, n: int, t_final: float) -> Path:
    """The scenario file of one network, its recording thinned to about 11 samples."""
    path = workdir / f"{topology}_{n}.toml"
    text = TEMPLATE.format(
        topology=topology,
        n=n,
        degree="degree = 4\n" if topology == "random" else "",
        record_every=max(1, round(t_final / 1e-3 / 10)),
    )
    path.write_text(text, encoding="utf-8")
    return path


def timed(binary: Path, file: Path, t_final: float) -> tuple[float, int, int, int]:
    """(wall s, peak RSS kB, steps, robots) of one run in a fresh process."""
    proc = subprocess.run(
        ["/usr/bin/time", "-f", "TIME %e %M", str(binary), str(file), str(t_final)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    steps, robots, status = proc.stdout.split()
    if status != "finished":
        raise SystemExit(f"{file.name}: the run ended {status}")
    m = re.search(r"^TIME (\S+) (\d+)$", proc.stderr, re.MULTILINE)
    if m is None:
        raise SystemExit(f"{file.name}: /usr/bin/time said {proc.stderr!r}")
    return float(m.group(1)), int(m.group(2)), int(steps), int(robots)


def counted(binary: Path, file: Path, t_final: float, workdir: Path) -> tuple[int, int]:
    """(instructions, steps) of one run under callgrind."""
    out = workdir / f"{file.stem}.{t_final}.callgrind"
    proc = subprocess.run(
        ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(binary), str(file), str(t_final)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    steps = int(proc.stdout.split()[0])
    summary = re.search(r"^summary:\s+(\d+)", out.read_text(encoding="utf-8"), re.MULTILINE)
    if summary is None:
        raise SystemExit(f"{file.name}: no summary line in {out}")
    return int(summary.group(1)), steps


def sizes(text: str) -> list[int]:
    return [int(s) for s in text.split(",") if s]


def lengths(text: str) -> tuple[float, float]:
    short, long = (float(s) for s in text.split(","))
    if not 0.1 < short < long:
        raise argparse.ArgumentTypeError("two run lengths, 0.1 s (the delay) < short < long")
    return short, long


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    ap.add_argument("--binary", type=Path, default=target / "release" / "examples" / "run_preset")
    ap.add_argument("--sizes", type=sizes, default=sizes("10,100,1000,10000"))
    ap.add_argument("--callgrind", type=sizes, default=sizes("10,100,1000"),
                    help="sizes counted under callgrind (empty: none)")
    ap.add_argument("--lengths", type=lengths, default=(0.2, 0.6),
                    help="the two run lengths under callgrind, simulated s")
    ap.add_argument("--quick", action="store_true", help="runs a tenth as long (a smoke test)")
    args = ap.parse_args()
    if not args.binary.exists():
        raise SystemExit(f"{args.binary}: build it with cargo build --release -p netrobots-sim --example run_preset")
    scale = 0.1 if args.quick else 1.0
    if args.sizes:
        print("topology  N      edges   t_final s  ns/robot-step  (incl. setup)  peak RSS MB")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for topology in TOPOLOGIES:
            for n in args.sizes:
                t_long = (0.5 if n >= 10_000 else 10.0) * scale
                file = scenario(work, topology, n, t_long)
                w1, _, s1, _ = timed(args.binary, file, t_long / 5)
                w2, rss, s2, robots = timed(args.binary, file, t_long)
                per = (w2 - w1) / ((s2 - s1) * robots) * 1e9
                total = w2 / (s2 * robots) * 1e9
                edges = n if topology == "ring" else 4 * n
                print(f"{topology:8}  {n:<6} {edges:<7} {t_long:<10.3g} {per:13.0f}  {total:13.0f}  {rss / 1024:11.1f}",
                      flush=True)  # fmt: skip
        if args.callgrind and shutil.which("valgrind") is None:
            print("valgrind not found: no instruction counts", file=sys.stderr)
            return 0
        if args.callgrind:
            short, long = args.lengths
            print(f"\ntopology  N      Ir/robot-step   (callgrind, {long} s - {short} s)")
        for topology in TOPOLOGIES:
            for n in args.callgrind:
                file = scenario(work, topology, n, long)
                i1, s1 = counted(args.binary, file, short, work)
                i2, s2 = counted(args.binary, file, long, work)
                print(f"{topology:8}  {n:<6} {(i2 - i1) / ((s2 - s1) * n):14.0f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
