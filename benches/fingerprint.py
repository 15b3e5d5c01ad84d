"""Every preset's recorded output before and after a change, compared signal by signal.

A refactor must keep every preset's output (within 1e-12, each larger difference explained).
Record the presets with one build, change the code, record again and compare::

    cargo build --release -p netrobots-sim --example run_preset
    python3 benches/fingerprint.py record /tmp/fp-before
    ... change, rebuild ...
    python3 benches/fingerprint.py record /tmp/fp-after
    python3 benches/fingerprint.py compare /tmp/fp-before /tmp/fp-after

``compare`` prints, per preset, the largest absolute difference of any recorded signal or
metric (0 when bit-identical) and the signal where it is, and exits 1 when one exceeds
``--tol`` (default 1e-12) or a status or step count changed. JSON keeps every double exactly
(shortest round-trip form), so 0 means the same bits.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PRESETS = ROOT / "python" / "netrobots" / "presets"
RUNNER = ROOT / "target" / "release" / "examples" / "run_preset"


def record(out: Path, runner: Path, only: str | None) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for f in sorted(PRESETS.glob("*.toml")):
        if only and not any(f.stem.startswith(p) for p in only.split(",")):
            continue
        # From the presets' folder: a packet link's relative trace file resolves as netrobots.preset does.
        subprocess.run([str(runner), str(f.resolve()), "--dump", str((out / f"{f.stem}.json").resolve())],
                       check=True, capture_output=True, cwd=PRESETS)  # fmt: skip
        print(f"recorded {f.stem}", flush=True)


def worst(a: dict, b: dict) -> tuple[float, str]:
    """The largest |difference| between two dumps and where it is. Signals and metrics only in
    ``b`` are new (named, not a difference); one missing from ``b`` is."""
    big, where = 0.0, ""
    new = []
    for group in ("signals", "metrics"):
        for key in sorted(set(a[group]) | set(b[group])):
            if key not in a[group]:
                new.append(key)
                continue
            if key not in b[group]:
                return math.inf, f"{group}.{key} missing after"
            x, y = a[group][key], b[group][key]  # null: a NaN or an infinity
            xs, ys = (x, y) if isinstance(x, list) else ([x], [y])
            if len(xs) != len(ys):
                return math.inf, f"{group}.{key}: {len(xs)} against {len(ys)} values"
            for u, v in zip(xs, ys):
                d = 0.0 if u == v else abs(u - v) if u is not None and v is not None else math.inf
                if d > big or math.isnan(d):
                    big, where = d, f"{group}.{key}"
    if new:
        where += f"{'; ' if where else ''}new: {', '.join(new[:3])}{' …' if len(new) > 3 else ''}"
    return big, where


def compare(before: Path, after: Path, tol: float) -> int:
    bad = 0
    for f in sorted(before.glob("*.json")):
        g = after / f.name
        if not g.exists():
            print(f"{f.stem:<30} missing after")
            bad += 1
            continue
        a, b = json.loads(f.read_text()), json.loads(g.read_text())
        if (a["status"], a["steps"]) != (b["status"], b["steps"]):
            print(f"{f.stem:<30} status/steps {a['status']}/{a['steps']} -> {b['status']}/{b['steps']}")
            bad += 1
            continue
        d, where = worst(a, b)
        flag = "" if d <= tol else "  <-- above tolerance"
        bad += d > tol
        print(f"{f.stem:<30} {d:10.3e}  {where}{flag}")
    return 1 if bad else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record")
    r.add_argument("out", type=Path)
    r.add_argument("--runner", type=Path, default=RUNNER)
    r.add_argument("--only", help="comma-separated name prefixes")
    c = sub.add_parser("compare")
    c.add_argument("before", type=Path)
    c.add_argument("after", type=Path)
    c.add_argument("--tol", type=float, default=1e-12)
    args = ap.parse_args()
    if args.cmd == "record":
        record(args.out, args.runner, args.only)
        return 0
    return compare(args.before, args.after, args.tol)


if __name__ == "__main__":
    raise SystemExit(main())
