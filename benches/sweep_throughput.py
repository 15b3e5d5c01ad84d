"""Sweep throughput (issue 7): N runs of ``ch5.position_feedback`` (20 s at dt = 1 ms each) over
a uniform sample of the delay mean and K2, on this machine's cores.

Prints, measured in the same process:
- runs per second with 2 threads (the whole sweep) and with 1 thread (a subset);
- the parallel efficiency at 2 threads, rate(2) / (2 rate(1))   (target >= 0.9);
- the per-run overhead of the Python and binding layer at 1 thread: elapsed time of the sweep
  minus the sum of the runs' own (Rust-side) wall times, over that sum   (target < 5 %);
- the same runs through a plain Python loop of ``netrobots.simulate`` calls, as a ratio.

Rerun: ``python3 benches/sweep_throughput.py`` (10 000 runs, a few minutes on 2 cores);
``--runs 1000`` for a quick look. Not a test: it asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import time

import netrobots


def space() -> dict[str, object]:
    return {
        "setpoint.delay_forward.mean": netrobots.uniform(0.10, 0.30),
        "setpoint.K2.0": netrobots.uniform(50.0, 600.0),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10_000, help="runs of the 2-thread sweep (default 10000)")
    ap.add_argument("--single", type=int, default=None, help="runs at 1 thread (default runs/10, at least 200)")
    ap.add_argument("--loop", type=int, default=200, help="runs of the plain simulate() loop (default 200)")
    args = ap.parse_args()
    sc = netrobots.preset("ch5.position_feedback")
    steps = round(sc.get("t_final") / sc.get("dt"))
    threads = os.cpu_count() or 1
    n1 = args.single or max(200, args.runs // 10)

    t0 = time.perf_counter()
    df = netrobots.sweep(sc, space(), n=args.runs, seed=1, workers=threads, verbose=True)
    wall_n = time.perf_counter() - t0
    rate_n = len(df) / wall_n

    t0 = time.perf_counter()
    df1 = netrobots.sweep(sc, space(), n=n1, seed=2, workers=1, verbose=False)
    wall_1 = time.perf_counter() - t0
    rate_1 = len(df1) / wall_1
    inside = float(df1["wall_time"].sum())
    overhead = (wall_1 - inside) / inside

    rows = df1.head(args.loop)
    t0 = time.perf_counter()
    for _, r in rows.iterrows():
        netrobots.simulate(
            sc.set("setpoint.delay_forward.mean", float(r["setpoint.delay_forward.mean"])).set(
                "setpoint.K2.0", float(r["setpoint.K2.0"])
            )
        )
    wall_loop = time.perf_counter() - t0
    rate_loop = len(rows) / wall_loop

    status = df["status"].map(lambda s: s.split(":")[0]).value_counts().to_dict()
    print()
    print(f"ch5.position_feedback, {steps} steps per run, {threads} cores")
    print(f"{'case':<34}{'runs':>8}{'wall s':>10}{'runs/s':>10}{'us/step':>10}")
    for name, n, w in [
        (f"sweep, {threads} threads", len(df), wall_n),
        ("sweep, 1 thread", len(df1), wall_1),
        ("plain loop of simulate()", len(rows), wall_loop),
    ]:
        print(f"{name:<34}{n:>8}{w:>10.2f}{n / w:>10.1f}{1e6 * w / n / steps * (threads if 'threads' in name else 1):>10.3f}")
    print(f"statuses: {status}")
    print(f"parallel efficiency at {threads} threads: {rate_n / (threads * rate_1):.3f}   (target >= 0.9)")
    print(f"Python + binding overhead per run (1 thread): {100 * overhead:.2f} %   (target < 5 %)")
    print(f"sweep ({threads} threads) / plain simulate() loop: {rate_n / rate_loop:.2f}x")


if __name__ == "__main__":
    main()
