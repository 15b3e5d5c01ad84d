"""What a controller written in Python costs beyond its own code.

``ch5.position_feedback`` (dt = 1 ms) with its remote controller sampled at 1 kHz, 20 s: 20 001
samples. Run (a) with the built-in sampled controller and (b) with ``kind = "python"`` and a
trivial law that returns a preallocated zero array. (b − a) / samples is the overhead of one
callback: taking the GIL, copying the sample into the law's buffers, the call, reading its
return value. Reported two ways::

    python3 benches/python_controller.py [--repeat 7] [--callgrind] [--short 10] [--long 20]

- wall times, best of ``--repeat`` runs in this process (targets: ≤ 5 µs per callback, the
  20 s trivial-law run ≤ 0.3 s);
- with ``--callgrind``, instructions (valgrind's callgrind) of each kind of run at two lengths,
  ``--short`` and ``--long`` simulated s, in fresh interpreters: the difference of the two
  totals excludes what is paid once (interpreter start, imports, validation, the result), and
  the difference between the two kinds over the samples is the callback's own count.

Needs the package's release build (``pip install .``, or the release ``_native`` on
PYTHONPATH); ``--callgrind`` needs valgrind.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

import netrobots

PRESET = "ch5.position_feedback"


class Trivial:
    """Returns a preallocated zero array: all that is left to time is the callback itself."""

    def reset(self, info: dict[str, Any]) -> None:
        self.out = np.zeros(info["output_len"])

    def __call__(self, t: float, q: Any, qd: Any, received: Any) -> np.ndarray:
        return self.out


def scenario(kind: str, t_final: float) -> netrobots.Scenario:
    controller = {"sample_period": 1e-3} if kind == "builtin" else {"kind": "python", "sample_period": 1e-3}
    return netrobots.preset(PRESET).set("t_final", t_final).set("setpoint.controller", controller)


def run(kind: str, t_final: float) -> netrobots.Result:
    sc = scenario(kind, t_final)
    return netrobots.simulate(sc, controllers=None if kind == "builtin" else {0: Trivial()})


DRIVER = """
import sys
sys.path.insert(0, sys.argv[3])
import python_controller as b
r = b.run(sys.argv[1], float(sys.argv[2]))
print(r.status)
"""


def callgrind(kind: str, t_final: float, workdir: Path) -> int:
    out = workdir / f"{kind}.{t_final}.callgrind"
    driver = workdir / "driver.py"
    driver.write_text(DRIVER, encoding="utf-8")
    proc = subprocess.run(
        ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable, str(driver), kind,
         str(t_final), str(Path(__file__).resolve().parent)],
        capture_output=True, text=True, check=True, env={**os.environ, "PYTHONHASHSEED": "0"},
    )  # fmt: skip
    if proc.stdout.split()[-1] != "finished":
        raise SystemExit(f"{kind}: the run ended {proc.stdout}")
    summary = re.search(r"^summary:\s+(\d+)", out.read_text(encoding="utf-8"), re.MULTILINE)
    if summary is None:
        raise SystemExit(f"no summary line in {out}")
    return int(summary.group(1))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--t-final", type=float, default=20.0)
    ap.add_argument("--callgrind", action="store_true")
    ap.add_argument("--short", type=float, default=10.0)
    ap.add_argument("--long", type=float, default=20.0)
    args = ap.parse_args()
    samples = round(args.t_final / 1e-3) + 1
    best: dict[str, float] = {}
    for kind in ("builtin", "python"):
        run(kind, 0.5)  # warm up
    for _ in range(args.repeat):
        for kind in ("builtin", "python"):
            start = time.perf_counter()
            r = run(kind, args.t_final)
            wall = time.perf_counter() - start
            assert r.status == "finished"
            best[kind] = min(best.get(kind, np.inf), wall)
    per = (best["python"] - best["builtin"]) / samples
    print(f"netrobots {netrobots.__version__}: {PRESET}, {args.t_final:g} s at 1 kHz ({samples} samples), "
          f"best of {args.repeat}")
    print(f"  built-in sampled controller   {best['builtin']:.4f} s")
    print(f"  trivial Python law            {best['python']:.4f} s   (target <= 0.3 s)")
    print(f"  overhead per callback         {per * 1e6:.2f} us   (target <= 5 us)")
    if args.callgrind:
        if shutil.which("valgrind") is None:
            print("valgrind is not installed", file=sys.stderr)
            return 2
        n = round((args.long - args.short) / 1e-3)
        with tempfile.TemporaryDirectory() as tmp:
            ir = {(k, t): callgrind(k, t, Path(tmp)) for k in ("builtin", "python") for t in (args.short, args.long)}
        d_builtin = ir[("builtin", args.long)] - ir[("builtin", args.short)]
        d_python = ir[("python", args.long)] - ir[("python", args.short)]
        print(f"callgrind, runs of {args.short:g} s and {args.long:g} s ({n} samples between them):")
        print(f"  built-in: {d_builtin / n:,.0f} Ir per sample (the 1 ms step included)")
        print(f"  Python:   {d_python / n:,.0f} Ir per sample")
        print(f"  the callback: {(d_python - d_builtin) / n:,.0f} Ir")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
