"""`ch2.planar5_sync_delay` with error control (the `[integrator]` table, issue 15) against the
fixed step, at equal error, counted with callgrind: no Python, the native runner.

    cargo build --release -p netrobots-sim --example run_preset
    python3 benches/ch2_tolerance.py [--t-final 10] [--rtols 1e-5,3e-6,1e-6,3e-7] [--no-callgrind]

Error: max |Δq| over the 0.01 s recording grid, every robot and joint, against the fixed step
at dt/4 (as benches/ch2_jitcdde.py computes it). Cost: instructions (callgrind's total) per
robot per simulated second, setup excluded by differencing two run lengths (`--short`,
`--t-final`, both without the dump); the error is that of the longer run. Steps are the
accepted ones (the rejected ones are in the run's `info["steps_rejected"]`, not in the dump).
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PRESET = ROOT / "python" / "netrobots" / "presets" / "ch2.planar5_sync_delay.toml"
RUNNER = ROOT / "target" / "release" / "examples" / "run_preset"


def variant(text: str, dt: float, record_every: int, integrator: dict | None) -> str:
    """The preset with `dt`, `record_every` replaced and an `[integrator]` table appended."""
    text = re.sub(r"^dt = .*$", f"dt = {dt!r}", text, count=1, flags=re.MULTILINE)
    text = re.sub(r"^record_every = .*$", f"record_every = {record_every}", text, count=1, flags=re.MULTILINE)
    if integrator:
        text += "\n[integrator]\n" + "".join(f"{k} = {v!r}\n" for k, v in integrator.items())
    return text


def run(runner: Path, toml: Path, t_final: float, dump: Path | None, callgrind: bool, work: Path) -> tuple[int, int, int]:
    """(steps, robots, instructions or 0)."""
    cmd = [str(runner), str(toml), str(t_final)] + (["--dump", str(dump)] if dump else [])
    ir = 0
    if callgrind:
        out = work / f"{toml.stem}.{t_final}.cg"
        cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", *cmd]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
    steps, robots, status = proc.stdout.split()
    assert status == "finished", status
    if callgrind:
        m = re.search(r"^summary:\s+(\d+)", out.read_text(), re.MULTILINE)
        assert m is not None
        ir = int(m.group(1))
    return int(steps), int(robots), ir


def q_of(dump: Path) -> tuple[list[float], list[list[float]]]:
    d = json.loads(dump.read_text())
    keys = sorted(k for k in d["signals"] if k.startswith("q["))
    return d["signals"]["t"], [sum(d["signals"][k], []) if d["signals"][k] and isinstance(d["signals"][k][0], list) else d["signals"][k] for k in keys]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runner", type=Path, default=RUNNER)
    ap.add_argument("--t-final", type=float, default=10.0)
    ap.add_argument("--short", type=float, default=4.0, help="the shorter callgrind run, simulated s")
    ap.add_argument("--rtols", default="1e-5,3e-6,1e-6,3e-7")
    ap.add_argument("--atol-factor", type=float, default=1.0, help="atol = rtol × this (default 1)")
    ap.add_argument("--max-step", type=float, default=None, help="integrator.max_step, s (default none)")
    ap.add_argument("--no-callgrind", action="store_true")
    args = ap.parse_args()
    text = PRESET.read_text()
    dt = float(re.search(r"^dt = ([^\s#]+)", text, re.MULTILINE).group(1))
    rec = int(re.search(r"^record_every = (\d+)", text, re.MULTILINE).group(1))
    work = Path(tempfile.mkdtemp(prefix="ch2tol-"))
    files = {}

    def make(name: str, dt_: float, rec_: int, integ: dict | None) -> Path:
        p = work / f"{name}.toml"
        p.write_text(variant(text, dt_, rec_, integ))
        files[name] = p
        return p

    ref = make("ref", dt / 4, rec * 4, None)
    run(args.runner, ref, args.t_final, work / "ref.json", False, work)
    _, q_ref = q_of(work / "ref.json")

    def error(dump: Path) -> float:
        _, q = q_of(dump)
        return max(abs(a - b) for qa, qb in zip(q, q_ref) for a, b in zip(qa, qb))

    rows = [("fixed", f"dt={dt:g}", make("fixed", dt, rec, None))]
    for r in (float(v) for v in args.rtols.split(",")):
        integ = {"rtol": r, "atol": r * args.atol_factor}
        if args.max_step:
            integ["max_step"] = args.max_step
        rows.append(("tolerance", f"rtol={r:g}", make(f"tol{r:g}", dt, rec, integ)))
    print(f"ch2.planar5_sync_delay, t_final = {args.t_final:g} s, reference dt = {dt / 4:g}, atol = rtol × {args.atol_factor:g}")
    print(f"{'mode':<10}{'setting':>14}{'max |Δq|':>11}{'steps':>8}{'Ir/robot/sim s':>16}{'vs fixed':>10}")
    base = None
    for mode, setting, toml in rows:
        dump = work / f"{toml.stem}.json"
        steps, robots, _ = run(args.runner, toml, args.t_final, dump, False, work)
        err = error(dump)
        per = ""
        ratio = ""
        if not args.no_callgrind:
            # Both counted runs without the dump (its cost grows with the run length).
            _, _, ir_long = run(args.runner, toml, args.t_final, None, True, work)
            _, _, ir_short = run(args.runner, toml, args.short, None, True, work)
            cost = (ir_long - ir_short) / (args.t_final - args.short) / robots
            base = cost if base is None else base
            per = f"{cost:16.4g}"
            ratio = f"{base / cost:10.2f}"
        print(f"{mode:<10}{setting:>14}{err:11.2e}{steps:8d}{per}{ratio}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
