"""Integrator work–precision on "problem B": netrobots' RK4 (crates/dde) against JiTCDDE and a
plain numpy RK4, measured in the same run.

    python3 benches/problem_b.py [--out out/bench/] [--repeat 7] [--rust-repeat 5] [--no-jitcdde] [--quick]

Problem B: two damped pendulums coupled through delayed position and velocity feedback,

    q̈_i = −9.81 sin q_i − 0.5 q̇_i + τ_i,
    τ1 = 2 (q2(t − T1) − q1) + (q̇2(t − T1) − q̇1) + sin(1.3 t),
    τ2 = 2 (q1(t − T2) − q2) + (q̇1(t − T2) − q̇2),

constant past (q1, q̇1, q2, q̇2) = (0.5, 0, −0.3, 0), t ∈ [0, 20], once with (T1, T2) = (0.3, 0.5)
(breaking points on the grid of every dt below) and once with (0.3137, 0.5071) (off the grid).

Rows:
- netrobots: the crate's RK4 at several dt, run by the Rust example
  crates/dde/examples/problem_b.rs (built here with `cargo build --release`; the timed part is
  `Integrator::run`, inside Rust, not process start; each call first runs the problem untimed
  for 0.1 s, the example's `--warm-up`, then each timing sample repeats the run until it
  lasts ≥ 5 ms).
- numpy: the same scheme in plain numpy (`integrate_multi` of benches/dde_numpy_baseline.py).
- JiTCDDE (if installed): adaptive Bogacki–Shampine with Hermite past, rtol 1e-4 … 1e-8,
  atol = rtol/100, compiled once per delay pair with `do_cse=True` (compile time printed
  apart). Initial discontinuities: steps land on all sums of one to three delays, as netrobots
  does (a loop
  equal to `jitcdde.step_on_discontinuities` except that its targets are absolute times:
  jitcdde 1.8.3's method adds each propagated delay to the *current* time, i.e. lands on
  cumulative sums — 0.3, 0.8 instead of 0.3, 0.5 — see `land_on_discontinuities`).

Error: max over the output grid (every 0.1 s) and the four states of |x − x_ref|, with the
reference netrobots at dt = 1e-4; the reference is cross-checked against JiTCDDE at rtol 1e-10.
Times: --repeat rounds. The machine's speed changes over seconds (other load, a shared host:
the same binary runs at 0.36 or 0.8 µs/step from one second to the next), so ratios are taken
between measurements made back to back: each numpy run (repeated to last >= 0.5 s when one
run is shorter) is bracketed by netrobots runs at the same dt (--rust-repeat samples before and
after, together lasting about as long as the numpy runs, at most 1 s), and each JiTCDDE run by netrobots runs at every dt; a pair's ratio is the other
tool's time over netrobots' mean time around it, and the table gives the median of the pairs'
ratios over the rounds ("paired", the criterion for the targets), beside the ratio of the
fastest samples ("best") and, for numpy, a "stretch" ratio. "Best" favours netrobots: its
samples (5–100 ms) can fall inside a quiet second of the machine, numpy's runs at small dt
(1–5 s) cannot. "Stretch" compares like with like: each numpy run is timed in stretches of
LAP_STEPS steps (12–20 ms, about one netrobots sample; `laps` of `integrate_multi`), and
numpy's time is the sum over the stretches of the fastest time each one took in any round,
over the fastest netrobots sample; both are then estimates of the tool's speed on a quiet
core. Ratios:
numpy / netrobots at equal dt; JiTCDDE / netrobots at equal error, netrobots' time interpolated
log-linearly in log(error) between its two bracketing dt (or, outside its range, its nearest
point, marked). The netrobots rows give the median and fastest of all their samples.
Writes the table to stdout and `problem_b_work_precision.png` + `problem_b.json` to --out.

The dt are 0.1 … 0.001 chosen to divide the 0.1 s output grid (0.025 and 0.0025 in place of
0.02 and 0.002); the coarsest is there so that JiTCDDE's loosest tolerance (error ~1.6e-4) falls
between two netrobots points instead of beyond them. The "plain-ODE" note on the netrobots rows is the same right-hand side coupled
without delay through an empty layout (`--variant ode` of the example): the difference is the
cost of the history. Wall times depend on the machine and its load; the ratios are what the
run compares.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
import dde_numpy_baseline as npb  # noqa: E402

T_END = 20.0
EVERY = 0.1
X0 = [0.5, 0.0, -0.3, 0.0]
DTS = [0.1, 0.05, 0.025, 0.01, 0.005, 0.0025, 0.001]
DT_REF = 1e-4
RTOLS = [1e-4, 1e-5, 1e-6, 1e-7, 1e-8]
RTOL_CHECK = 1e-10
LAP_STEPS = 80  # numpy steps per timed stretch (12–20 ms here, like one netrobots sample)
DELAY_SETS = [(0.3, 0.5), (0.3137, 0.5071)]


# --------------------------------------------------------------------------------------------
# Rust side


def target_dir() -> Path:
    return Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target-bench"))


def build_example(name: str) -> Path:
    env = dict(os.environ, CARGO_TARGET_DIR=str(target_dir()))
    cmd = ["cargo", "build", "--release", "-q", "-p", "netrobots-dde", "--example", name]
    subprocess.run(cmd, cwd=ROOT, check=True, env=env)
    return target_dir() / "release" / "examples" / name


def run_rust(binary: Path, dts: list[float], delays: tuple[float, float], repeat: int, variant: str = "full",
             min_batch: float = 0.005) -> list[dict]:
    cmd = [
        str(binary),
        "--dt",
        ",".join(repr(d) for d in dts),
        "--delays",
        f"{delays[0]!r},{delays[1]!r}",
        "--t-end",
        repr(T_END),
        "--every",
        repr(EVERY),
        "--repeat",
        str(repeat),
        "--variant",
        variant,
        "--min-batch",
        repr(min_batch),
    ]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    runs = json.loads(out)["runs"]
    for r in runs:
        r["x"] = np.asarray(r["x"])
        r["t"] = np.asarray(r["t"])
    return runs


# --------------------------------------------------------------------------------------------
# JiTCDDE side


def have_jitcdde() -> bool:
    try:
        import jitcdde  # noqa: F401
        import symengine  # noqa: F401
    except ImportError:
        return False
    return True


def sums_of_delays(delays: list[float], depth: int, tol: float = 1e-9) -> list[float]:
    """All sums of 1..depth delays (the breaking points of a constant past), sorted, merged."""
    level, out = {0.0}, set()
    for _ in range(depth):
        level = {a + d for a in level for d in delays}
        out |= level
    merged: list[float] = []
    for v in sorted(out):
        if not merged or v - merged[-1] > tol:
            merged.append(v)
    return merged


def land_on_discontinuities(dde, breaks: list[float], grid: np.ndarray) -> list[np.ndarray]:
    """`jitcdde.step_on_discontinuities` with absolute targets: adaptive steps that land on
    every time in `breaks`, sampling the grid points passed on the way (the dense output of
    the steps, as `integrate` returns). Returns the samples; the caller continues with
    `dde.integrate`."""
    dde._initiate()
    dde.initial_discontinuities_handled = True
    DDE = dde.DDE
    samples = [np.asarray(DDE.get_current_state()).copy()]
    gi = 1
    for target in breaks:
        while DDE.get_t() < target - 1e-12:
            if dde.try_single_step(min(dde.dt, target - DDE.get_t())):
                DDE.accept_step()
                while gi < len(grid) and grid[gi] <= DDE.get_t():
                    samples.append(np.asarray(DDE.get_recent_state(grid[gi])).copy())
                    gi += 1
    DDE.forget(dde.max_delay)
    return samples


def jitcdde_problem_b(delays: tuple[float, float]):
    """Compiles problem B for JiTCDDE; returns (dde, compile seconds)."""
    import symengine as se
    from jitcdde import jitcdde, t, y

    t1, t2 = delays
    f = [
        y(1),
        -9.81 * se.sin(y(0)) - 0.5 * y(1) + 2 * (y(2, t - t1) - y(0)) + (y(3, t - t1) - y(1)) + se.sin(1.3 * t),
        y(3),
        -9.81 * se.sin(y(2)) - 0.5 * y(3) + 2 * (y(0, t - t2) - y(2)) + (y(1, t - t2) - y(3)),
    ]
    start = time.perf_counter()
    dde = jitcdde(f, verbose=False)
    compile_outside_repo(dde, do_cse=True)
    return dde, time.perf_counter() - start


def compile_outside_repo(dde, **kwargs) -> None:
    """`compile_C` runs setuptools in the working directory, which would read the repository's
    pyproject.toml; compile from a scratch directory instead."""
    here = os.getcwd()
    with tempfile.TemporaryDirectory() as scratch:
        os.chdir(scratch)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                dde.compile_C(**kwargs)
        finally:
            os.chdir(here)


def run_jitcdde(dde, delays, rtol: float, grid: np.ndarray, x0, depth: int = 3,
                min_step: float = 1e-14, first_step: float = 1e-3) -> tuple[np.ndarray, float]:
    """One integration over the grid from a constant past `x0`, landing on the sums of up to
    `depth` delays before the grid's end; returns (samples, wall seconds)."""
    dde.purge_past()
    dde.constant_past(list(x0), time=0.0)
    dde.set_integration_parameters(rtol=rtol, atol=rtol * 1e-2, min_step=min_step, first_step=first_step)
    breaks = [b for b in sums_of_delays(list(delays), depth) if b < grid[-1]]
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = land_on_discontinuities(dde, breaks, grid)
        for T in grid[len(out) :]:
            out.append(dde.integrate(T))
    wall = time.perf_counter() - start
    return np.asarray(out), wall


# --------------------------------------------------------------------------------------------


def max_err(x: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(np.asarray(x) - ref)))


def interp_time(err: float, curve: list[tuple[float, float]]) -> tuple[float, str]:
    """netrobots' time at error `err` on its work–precision curve [(error, time)], log-log."""
    pts = sorted(curve)
    le = math.log(err)
    for (e0, w0), (e1, w1) in zip(pts, pts[1:]):
        if e0 <= err <= e1 and e1 > e0:
            a = (le - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp((1 - a) * math.log(w0) + a * math.log(w1)), "interp"
    e_near, w_near = min(pts, key=lambda p: abs(math.log(p[0]) - le))
    return w_near, "nearest" if err < pts[0][0] or err > pts[-1][0] else "interp"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="out/bench/", help="directory for the PNG and JSON (default out/bench/)")
    parser.add_argument("--repeat", type=int, default=7, help="timing rounds (default 7)")
    parser.add_argument("--rust-repeat", type=int, default=5, help="netrobots samples per round (default 5)")
    parser.add_argument("--no-jitcdde", action="store_true", help="skip the JiTCDDE rows")
    parser.add_argument("--quick", action="store_true", help="numpy only at dt >= 0.005, one round")
    args = parser.parse_args()
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)

    use_jit = not args.no_jitcdde and have_jitcdde()
    if not args.no_jitcdde and not use_jit:
        print("jitcdde/symengine not installed (pip install jitcdde symengine): JiTCDDE rows skipped")

    binary = build_example("problem_b")
    print(f"load average: {os.getloadavg()[0]:.2f} (2 cores here; 'best' = fastest sample, less sensitive to load)")
    grid = np.round(np.arange(0.0, T_END + EVERY / 2, EVERY), 12)
    rounds = 1 if args.quick else args.repeat
    np_dts = [d for d in DTS if d >= 0.005] if args.quick else DTS
    report: dict = {"delay_sets": []}

    for delays in DELAY_SETS:
        print(f"\n=== problem B, delays T1 = {delays[0]}, T2 = {delays[1]} s, t in [0, {T_END}] ===")
        ref_run = run_rust(binary, [DT_REF], delays, repeat=1)[0]
        ref = ref_run["x"]
        assert np.allclose(ref_run["t"], grid), "output grids differ"
        # Interleaved rounds: each round times every netrobots dt (--rust-repeat samples), the
        # plain-ODE variant, every numpy dt and every JiTCDDE rtol once, so that all methods see
        # the same load on the machine.
        dde = None
        check = None
        if use_jit:
            dde, compile_secs = jitcdde_problem_b(delays)
            x_chk, _ = run_jitcdde(dde, delays, RTOL_CHECK, grid, X0)
            check = max_err(x_chk, ref)
        rust_s: dict[float, list[float]] = {dt: [] for dt in DTS}
        ode_s: dict[float, list[float]] = {dt: [] for dt in DTS}
        np_s: dict[float, list[float]] = {dt: [] for dt in np_dts}
        # Per numpy run, the durations of its stretches of LAP_STEPS steps (the same steps in every run).
        np_laps: dict[float, list[list[float]]] = {dt: [] for dt in np_dts}
        jit_s: dict[float, list[float]] = {rtol: [] for rtol in RTOLS}
        # Paired measurements: (other tool's time, netrobots' mean time around it).
        np_pairs: dict[float, list[tuple[float, float]]] = {dt: [] for dt in np_dts}
        jit_pairs: dict[float, list[tuple[float, dict[float, float]]]] = {rtol: [] for rtol in RTOLS}
        rust_first = {r["dt"]: r for r in run_rust(binary, DTS, delays, 1)}
        np_first, jit_first = {}, {}

        def rust_around(dts: list[float], secs_hint: float) -> list[dict]:
            """netrobots samples lasting about half of `secs_hint` (at most 0.5 s): one call."""
            n = args.rust_repeat
            batch = max(0.005, min(0.5, secs_hint / 2) / (n * len(dts)))
            runs = run_rust(binary, dts, delays, n, min_batch=batch)
            for r in runs:
                rust_s[r["dt"]] += r["secs"]
            return runs

        for _ in range(rounds):
            for dt in np_dts:
                hint = 250e-6 * T_END / dt  # rough numpy time per run
                # Short numpy runs are repeated so that a pair compares windows of >= 0.5 s.
                n_np = max(1, round(0.5 / hint))
                before = rust_around([dt], hint * n_np)[0]["secs"]
                walls = []
                for _ in range(n_np):
                    laps: list[tuple[int, float]] = []
                    start = time.perf_counter()
                    steps, rec = npb.integrate_multi(npb.ProblemB(delays), dt, T_END, record_every=round(EVERY / dt),
                                                     laps=laps, lap_steps=LAP_STEPS)
                    walls.append(time.perf_counter() - start)
                    np_laps[dt].append([t1 - t0 for (_, t0), (_, t1) in zip(laps, laps[1:])])
                after = rust_around([dt], hint * n_np)[0]["secs"]
                np_s[dt] += walls
                np_pairs[dt].append((statistics.fmean(walls), statistics.fmean(before + after)))
                np_first.setdefault(dt, (steps, np.asarray(rec)))
            for r in run_rust(binary, DTS, delays, args.rust_repeat, variant="ode"):
                ode_s[r["dt"]] += r["secs"]
            if dde is not None:
                for rtol in RTOLS:
                    before = rust_around(DTS, 0.02)
                    x, wall = run_jitcdde(dde, delays, rtol, grid, X0)
                    after = rust_around(DTS, 0.02)
                    means = {b["dt"]: statistics.fmean(b["secs"] + a["secs"]) for b, a in zip(before, after)}
                    jit_s[rtol].append(wall)
                    jit_pairs[rtol].append((wall, means))
                    jit_first.setdefault(rtol, x)
            else:
                rust_around(DTS, 0.02)
        steps_of = {dt: rust_first[dt]["steps"] for dt in DTS}
        rows = [
            dict(method="netrobots", param=dt, steps=steps_of[dt], err=max_err(rust_first[dt]["x"], ref),
                 secs=statistics.median(rust_s[dt]), best=min(rust_s[dt]))
            for dt in DTS
        ]
        ode = {dt: dict(median_secs=statistics.median(ode_s[dt]), steps=round(T_END / dt)) for dt in DTS}
        rust_by_dt = {r["param"]: r for r in rows}
        curve = [(r["err"], r["secs"]) for r in rows]
        np_rows = [
            dict(method="numpy", param=dt, steps=np_first[dt][0], err=max_err(np_first[dt][1], ref),
                 secs=statistics.median(np_s[dt]), best=min(np_s[dt]), best_stretch=sum(map(min, zip(*np_laps[dt]))))
            for dt in np_dts
        ]
        jit_rows = [
            dict(method="JiTCDDE", param=rtol, steps=None, err=max_err(jit_first[rtol], ref),
                 secs=statistics.median(jit_s[rtol]), best=min(jit_s[rtol]))
            for rtol in (RTOLS if dde is not None else [])
        ]

        # ---- table
        print(f"reference: netrobots dt = {DT_REF:g} ({ref_run['steps']} steps, {ref_run['breaks']} breaking points)")
        if check is not None:
            print(f"cross-check: max |netrobots(dt=1e-4) − JiTCDDE(rtol={RTOL_CHECK:g}, atol={RTOL_CHECK * 1e-2:g})| = {check:.2e}")
            print(f"JiTCDDE compile time (once, not in the times below): {compile_secs:.2f} s")
        hdr = (f"{'method':<10}{'dt / rtol':>10}{'steps':>7}{'max error':>11}{'median ms':>11}{'best ms':>10}{'µs/step':>9}"
               "  ratio (paired median; best; numpy stretch)")
        print(hdr)
        print("-" * (len(hdr) + 40))

        def line(r: dict, steps: str, per: str, extra: str) -> None:
            print(f"{r['method']:<10}{r['param']:>10g}{steps:>7}{r['err']:>11.2e}{r['secs'] * 1e3:>11.3f}{r['best'] * 1e3:>10.3f}{per:>9}  {extra}")

        for r in rows:
            o = ode.get(r["param"])
            extra = f"plain-ODE RK4 of the same RHS: {o['median_secs'] / o['steps'] * 1e6:.2f} µs/step" if o else ""
            line(r, str(r["steps"]), f"{r['secs'] / r['steps'] * 1e6:.2f}", extra)
        for r in np_rows:
            rr = rust_by_dt[r["param"]]
            r["ratio"] = statistics.median(w / m for w, m in np_pairs[r["param"]])
            r["ratio_best"] = r["best"] / rr["best"]
            r["ratio_stretch"] = r["best_stretch"] / rr["best"]
            line(r, str(r["steps"]), f"{r['secs'] / r['steps'] * 1e6:.1f}",
                 f"numpy/netrobots at equal dt: {r['ratio']:.0f}x; {r['ratio_best']:.0f}x; {r['ratio_stretch']:.0f}x")
        best_curve = [(r["err"], r["best"]) for r in rows]
        for r in jit_rows:
            w, how = interp_time(r["err"], curve)
            wb, _ = interp_time(r["err"], best_curve)
            paired = [wall / interp_time(r["err"], [(q["err"], means[q["param"]]) for q in rows])[0]
                      for wall, means in jit_pairs[r["param"]]]
            r["ratio"], r["ratio_best"], r["how"] = statistics.median(paired), r["best"] / wb, how
            line(r, "-", "-", f"JiTCDDE/netrobots at equal error: {r['ratio']:.1f}x; {r['ratio_best']:.1f}x "
                 f"({how}; netrobots {w * 1e3:.3f} ms)")
        for key, label, goal in (("numpy", "numpy at equal dt", 300), ("jitcdde", "JiTCDDE at equal error", 10)):
            pts = np_rows if key == "numpy" else jit_rows
            if not pts:
                continue
            med = [r["ratio"] for r in pts]
            bst = [r["ratio_best"] for r in pts]
            stretch = [r["ratio_stretch"] for r in pts if "ratio_stretch" in r]
            extra = f", stretch ratios {min(stretch):.1f}-{max(stretch):.1f}x" if stretch else ""
            print(f"target >= {goal}x {label}: paired ratios {min(med):.1f}-{max(med):.1f}x (median {statistics.median(med):.1f}x), "
                  f"best-time ratios {min(bst):.1f}-{max(bst):.1f}x{extra} -> {'met' if min(med) >= goal else 'NOT met at every point'}")
        report["delay_sets"].append(
            dict(delays=delays, check=check, rows=rows, numpy=np_rows, jitcdde=jit_rows,
                 ode={str(k): v["median_secs"] for k, v in ode.items()})
        )

    # ---- plot
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(report["delay_sets"]), figsize=(11, 4.5), sharey=True)
    for ax, ds in zip(np.atleast_1d(axes), report["delay_sets"]):
        for key, style, label in (("rows", "o-", "netrobots RK4 (dt)"), ("numpy", "s--", "numpy RK4 (dt)"), ("jitcdde", "^-", "JiTCDDE (rtol)")):
            pts = ds[key]
            if not pts:
                continue
            ax.loglog([p["err"] for p in pts], [p["secs"] for p in pts], style, label=label)
            for p in pts:
                ax.annotate(f"{p['param']:g}", (p["err"], p["secs"]), fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.set_title(f"problem B, T = {ds['delays'][0]} / {ds['delays'][1]} s")
        ax.set_xlabel("max error vs reference (dt = 1e-4)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    np.atleast_1d(axes)[0].set_ylabel("wall time per run [s]")
    fig.tight_layout()
    png = out_dir / "problem_b_work_precision.png"
    fig.savefig(png, dpi=120)
    with open(out_dir / "problem_b.json", "w") as fh:
        json.dump(report, fh, indent=1, default=float)
    print(f"load average at the end: {os.getloadavg()[0]:.2f}")
    print(f"\nwrote {png} and {out_dir / 'problem_b.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
