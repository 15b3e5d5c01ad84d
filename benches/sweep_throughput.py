"""Sweep throughput (issue 7): N runs of ``ch5.position_feedback`` (20 s at dt = 1 ms each) over
a uniform sample of the delay mean and K2, on this machine's cores.

Prints, measured in the same process:
- runs per second with 2 threads (the whole sweep) and with 1 thread (a subset);
- the parallel efficiency at 2 threads, rate(2) / (2 rate(1))   (target >= 0.9);
- the per-run overhead of the Python and binding layer at 1 thread: elapsed time of the sweep
  minus the sum of the runs' own (Rust-side) wall times, over that sum   (target < 5 %);
- the same runs through a plain Python loop of ``netrobots.simulate`` calls, as a ratio.
The efficiency, overhead and loop figures use one set of runs (``--single``, same samples) timed
three ways, so that the mix of diverging (short) and finished runs is the same.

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


def _loop(sc: netrobots.Scenario, df: object) -> float:
    """The rows of ``df`` through ``netrobots.simulate`` one by one; seconds."""
    t0 = time.perf_counter()
    for _, r in df.iterrows():  # type: ignore[attr-defined]
        try:  # as the sweep does: an invalid sample is a row, not a stop
            netrobots.simulate(
                sc.set("setpoint.delay_forward.mean", float(r["setpoint.delay_forward.mean"])).set(
                    "setpoint.K2.0", float(r["setpoint.K2.0"])
                )
            )
        except netrobots.InvalidInput:
            pass
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10_000, help="runs of the all-core sweep (default 10000)")
    ap.add_argument("--single", type=int, default=400, help="runs timed at 1 and at all threads (default 400)")
    args = ap.parse_args()
    sc = netrobots.preset("ch5.position_feedback")
    steps = round(sc.get("t_final") / sc.get("dt"))
    threads = os.cpu_count() or 1

    t0 = time.perf_counter()
    df = netrobots.sweep(sc, space(), n=args.runs, seed=1, workers=threads, verbose=True)
    wall_n = time.perf_counter() - t0

    # The same runs (same samples) at 1 thread, at all threads, and as a plain loop.
    t0 = time.perf_counter()
    df1 = netrobots.sweep(sc, space(), n=args.single, seed=2, workers=1, verbose=False)
    wall_1 = time.perf_counter() - t0
    t0 = time.perf_counter()
    netrobots.sweep(sc, space(), n=args.single, seed=2, workers=threads, verbose=False)
    wall_2 = time.perf_counter() - t0
    inside = float(df1["wall_time"].sum())
    overhead = (wall_1 - inside) / inside
    wall_loop = _loop(sc, df1)

    status = df["status"].map(lambda s: s.split(":")[0]).value_counts().to_dict()
    print()
    print(f"ch5.position_feedback, {steps} steps per run, {threads} cores")
    print(f"{'case':<34}{'runs':>8}{'wall s':>10}{'runs/s':>10}{'us/step/core':>14}")
    for name, n, w, cores in [
        (f"sweep, {threads} threads", len(df), wall_n, threads),
        (f"same {args.single} runs: sweep, 1 thread", len(df1), wall_1, 1),
        (f"same {args.single} runs: sweep, {threads} threads", len(df1), wall_2, threads),
        (f"same {args.single} runs: simulate() loop", len(df1), wall_loop, 1),
    ]:
        print(f"{name:<34}{n:>8}{w:>10.2f}{n / w:>10.1f}{1e6 * w * cores / n / steps:>14.3f}")
    print(f"statuses of the {len(df)}-run sweep: {status}")
    print(f"parallel efficiency at {threads} threads (same runs): {wall_1 / (threads * wall_2):.3f}   (target >= 0.9)")
    print(f"Python + binding overhead per run (1 thread): {100 * overhead:.2f} %   (target < 5 %)")
    print(f"plain simulate() loop / sweep at {threads} threads (same runs): {wall_loop / wall_2:.2f}x")


if __name__ == "__main__":
    main()
