"""`ch2.planar5_sync_delay` in netrobots against the same scenario written for JiTCDDE, at equal
accuracy, measured in the same run.

    python3 benches/ch2_jitcdde.py [--t-final 30] [--repeat 3] [--rtols 1e-4,1e-5,1e-6,1e-7] [--breakdown]
                                   [--nr-rtols 1e-6,3e-7]

The JiTCDDE model is generated here from the preset's data: five two-link planar arms (M, C, g
and the regressor Y written symbolically with symengine, the closed forms of
benches/dynamics_vs_numpy.py, checked numerically against `netrobots.PlanarArm`) under
Slotine–Li adaptive tracking (2.3)–(2.6), `u = Y(q, q̇, v, a) Θ̂ − K_t s + τ_s`,
`Θ̂' = −Γ⁻¹ Yᵀ s`, with the weighted delayed coupling (2.36),
`τ_si = Σ_{j→i} K_s w_ji (s_j(t − T_ji) − s_i)`, `s = q̇ − q̇_d + Λ (q − q_d)` — the equations of
crates/sim/src/network.rs. State per robot (q, q̇, Θ̂). The exchanged signal's past is its value
at t = 0 (netrobots' `history = "initial_state"`): JiTCDDE's constant past holds (q, q̇) at
(q0, q̇0), and s_j(t − T) also needs q_d(t − T) and q̇_d(t − T) to stay at q_d(0), q̇_d(0) for
t < T, so the desired trajectory's sinusoids are carried as extra harmonic-oscillator states
(u' = v, v' = −ω² u) whose constant past is their value at 0 (at the current time q_d is the
exact closed form). Initial discontinuities: steps land on all sums of one to three delays
(`land_on_discontinuities` of benches/problem_b.py; jitcdde's own `step_on_discontinuities`
lands on cumulative sums instead, see there). atol = rtol / 100. Compiled with `do_cse=True`
(common-subexpression elimination: about 3.4x faster runs than the default on this model).

Procedure: (1) netrobots at the preset's dt, at dt/2 (timed once) and at dt/4 (the reference; same 0.01 s output
grid); (2) JiTCDDE compiled once (compile time printed apart) and run at each rtol; first the
agreement of the tightest JiTCDDE run with the reference is printed (max |Δq| over the grid,
all robots and joints); (3) error vs the reference and wall time of each run, timed in
--repeat interleaved rounds (netrobots, then every rtol) so both see the same load; JiTCDDE's
time at netrobots' error is interpolated log-linearly in log(error) between the bracketing
rtols (or the nearest point, marked) and the ratio printed (from medians, and from the fastest
samples, which are less affected by other load on the machine). netrobots' time is its Rust-side
`wall_time` (planning + integration, no Python conversion).

`--nr-rtols` adds netrobots with error control (the `[integrator]` table, issue 15: `rtol`, atol
= rtol, the preset's dt sizing the history and the 0.01 s grid) at each rtol, timed in the same
rounds, with JiTCDDE's time interpolated at each one's error the same way.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from problem_b import compile_outside_repo, have_jitcdde, interp_time, run_jitcdde  # noqa: E402

import netrobots  # noqa: E402

PRESET = "ch2.planar5_sync_delay"


def diag(x, n: int) -> list[float]:
    return [float(x)] * n if np.isscalar(x) else [float(v) for v in x]


class Arm:
    """Closed-form M, C, g, Y of a planar arm (absolute angles φ = T q), for any `ops` module
    offering sin and cos (math for numbers, symengine for symbols)."""

    def __init__(self, lengths, masses, inertias, gravity: float = 9.8) -> None:
        n = len(lengths)
        lc = [v / 2 for v in lengths]
        beyond = [sum(masses[a + 1 :]) for a in range(n)]
        p = [[0.0] * n for _ in range(n)]
        for a in range(n):
            p[a][a] = masses[a] * lc[a] ** 2 + inertias[a] + lengths[a] ** 2 * beyond[a]
            for b in range(a + 1, n):
                p[a][b] = p[b][a] = lengths[a] * (masses[b] * lc[b] + lengths[b] * beyond[b])
        self.n, self.p, self.g = n, p, gravity
        self.fm = [masses[a] * lc[a] + lengths[a] * beyond[a] for a in range(n)]

    @staticmethod
    def cums(x):
        out, acc = [], 0
        for v in x:
            acc = acc + v
            out.append(acc)
        return out

    @staticmethod
    def upper(w):
        """Tᵀ w: row i sums w_k over k >= i."""
        return [sum(w[i:], 0) for i in range(len(w))]

    def _tt_m_t(self, a):
        """Tᵀ A T for an n×n nested list."""
        n = self.n
        # (A T)_{ij} = Σ_{k>=j} A_ik ; (Tᵀ B)_{ij} = Σ_{k>=i} B_kj
        at = [[sum(a[i][j:], 0) for j in range(n)] for i in range(n)]
        return [[sum((at[k][j] for k in range(i, n)), 0) for j in range(n)] for i in range(n)]

    def mass_matrix(self, ops, q):
        phi = self.cums(q)
        n = self.n
        return self._tt_m_t([[self.p[a][b] * ops.cos(phi[a] - phi[b]) for b in range(n)] for a in range(n)])

    def coriolis(self, ops, q, qd):
        phi, phid = self.cums(q), self.cums(qd)
        n = self.n
        return self._tt_m_t([[self.p[a][b] * ops.sin(phi[a] - phi[b]) * phid[b] for b in range(n)] for a in range(n)])

    def gravity(self, ops, q):
        phi = self.cums(q)
        return self.upper([self.g * self.fm[a] * ops.cos(phi[a]) for a in range(self.n)])

    def regressor(self, ops, q, qd, v, a):
        """Y as a list of columns (the order of netrobots' parameters)."""
        n = self.n
        phi, phid, nu, alpha = self.cums(q), self.cums(qd), self.cums(v), self.cums(a)
        cols = []
        for ia in range(n):
            w = [0] * n
            w[ia] = alpha[ia]
            if ia > 0:
                w[ia - 1] = -alpha[ia - 1]
            cols.append(self.upper(w))
            for ib in range(ia + 1, n):
                d = phi[ia] - phi[ib]
                w = [0] * n
                w[ia] = ops.cos(d) * alpha[ib] + ops.sin(d) * phid[ib] * nu[ib]
                w[ib] = ops.cos(d) * alpha[ia] - ops.sin(d) * phid[ia] * nu[ia]
                cols.append(self.upper(w))
        for ka in range(n):
            w = [0] * n
            w[ka] = self.g * ops.cos(phi[ka])
            cols.append(self.upper(w))
        return cols


def check_arm(arm: Arm, model: dict) -> float:
    """Largest relative difference of M, C, g, Y against netrobots at a fixed point."""
    ref = netrobots.PlanarArm(model["lengths"], model["masses"], model["inertias"], gravity=arm.g)
    rng = np.random.default_rng(1)
    q, qd, v, a = (rng.uniform(-1, 1, arm.n) for _ in range(4))
    pairs = [
        (np.array(arm.mass_matrix(math, list(q))), ref.mass_matrix(q)),
        (np.array(arm.coriolis(math, list(q), list(qd))), ref.coriolis(q, qd)),
        (np.array(arm.gravity(math, list(q))), ref.gravity(q)),
        (np.array(arm.regressor(math, list(q), list(qd), list(v), list(a))).T, ref.regressor(q, qd, v, a)),
    ]
    return max(float(np.max(np.abs(x - r)) / max(1.0, float(np.max(np.abs(r))))) for x, r in pairs)


def build_jitcdde(data: dict):
    """The closed loop as JiTCDDE right-hand sides; returns (f_sym, x0, delays, q indices)."""
    import symengine as se
    from jitcdde import t, y

    robots = data["robots"]
    traj = data["trajectory"]
    assert traj.get("space", "joint") == "joint"
    assert data.get("coupling", {}).get("law") == "2.36", "the generator implements (2.36) only"
    assert data.get("history", "initial_state") == "initial_state"
    n = 2
    offset = [float(v) for v in traj.get("offset", [0.0] * n)]
    terms = traj.get("terms", [])
    # Desired trajectory at the current time (closed form).
    qd_now = [offset[c] + sum(tm["amplitude"][c] * se.sin(tm["omega"][c] * t + tm["phase"][c]) for tm in terms) for c in range(n)]
    qdd_now = [sum(tm["amplitude"][c] * tm["omega"][c] * se.cos(tm["omega"][c] * t + tm["phase"][c]) for tm in terms) for c in range(n)]
    qddd_now = [-sum(tm["amplitude"][c] * tm["omega"][c] ** 2 * se.sin(tm["omega"][c] * t + tm["phase"][c]) for tm in terms) for c in range(n)]

    stride = 2 * n + 5
    nr = len(robots)
    osc = []  # (component, index of u, omega) — u = a sin(ωt + φ), v = a ω cos(ωt + φ)
    k = nr * stride
    x0 = []
    for r in robots:
        c = r["controller"]
        theta_true = netrobots.PlanarArm(r["model"]["lengths"], r["model"]["masses"], r["model"]["inertias"]).params()
        x0 += list(r.get("q0", [0.0] * n)) + list(r.get("qd0", [0.0] * n)) + list(c.get("theta0", theta_true))
    for tm in terms:
        for comp in range(n):
            a, w, ph = tm["amplitude"][comp], tm["omega"][comp], tm["phase"][comp]
            if a == 0.0:
                continue
            osc.append((comp, k, w))
            x0 += [a * math.sin(ph), a * w * math.cos(ph)]
            k += 2

    def lagged_traj(T):
        qd = [offset[c] + sum(y(u, t - T) for comp, u, _ in osc if comp == c) for c in range(n)]
        qdd = [sum(y(u + 1, t - T) for comp, u, _ in osc if comp == c) for c in range(n)]
        return qd, qdd

    lam = [diag(r["controller"].get("Lambda", 1.0), n) for r in robots]
    f = [None] * k
    delays = set()
    in_edges: dict[int, list[tuple[int, float, float]]] = {i: [] for i in range(nr)}
    for key, e in data.get("edges", {}).items():
        j, i = (int(v) - 1 for v in key.split("->"))
        d = e.get("delay", {"kind": "none"})
        assert d.get("kind") in ("constant", "none"), "constant delays only"
        T = float(d["value"]) if d.get("kind") == "constant" else 0.0
        in_edges[i].append((j, float(e.get("weight", 1.0)), T))
        if T > 0:
            delays.add(T)

    for i, r in enumerate(robots):
        m, c = r["model"], r["controller"]
        assert m.get("kind") == "planar" and c.get("kind") == "joint" and len(m["lengths"]) == n
        assert tuple(m.get("gravity_direction", (0.0, -1.0))) == (0.0, -1.0)
        arm = Arm(m["lengths"], m["masses"], m["inertias"], float(m.get("gravity", 9.8)))
        o = i * stride
        q = [y(o + a) for a in range(n)]
        qd = [y(o + n + a) for a in range(n)]
        th = [y(o + 2 * n + a) for a in range(5)]
        kt = diag(c.get("K_t", 1.0), n)
        ks = float(c.get("K_s", 1.0))
        gi = diag(c.get("Gamma_inv", 1.0), 5)
        v = [qdd_now[a] - lam[i][a] * (q[a] - qd_now[a]) for a in range(n)]
        acc = [qddd_now[a] - lam[i][a] * (qd[a] - qdd_now[a]) for a in range(n)]
        s = [qd[a] - v[a] for a in range(n)]
        tau_s = [0] * n
        for j, w, T in in_edges[i]:
            oj = j * stride
            if T > 0:
                qdl, qddl = lagged_traj(T)
                sj = [y(oj + n + a, t - T) - qddl[a] + lam[j][a] * (y(oj + a, t - T) - qdl[a]) for a in range(n)]
            else:
                sj = [y(oj + n + a) - qdd_now[a] + lam[j][a] * (y(oj + a) - qd_now[a]) for a in range(n)]
            for a in range(n):
                tau_s[a] = tau_s[a] + ks * w * (sj[a] - s[a])
        cols = arm.regressor(se, q, qd, v, acc)
        u = [sum(cols[p][a] * th[p] for p in range(5)) - kt[a] * s[a] + tau_s[a] for a in range(n)]
        M = arm.mass_matrix(se, q)
        C = arm.coriolis(se, q, qd)
        g = arm.gravity(se, q)
        rhs = [u[a] - sum(C[a][b] * qd[b] for b in range(n)) - g[a] for a in range(n)]
        det = M[0][0] * M[1][1] - M[0][1] * M[1][0]
        qdd = [(M[1][1] * rhs[0] - M[0][1] * rhs[1]) / det, (M[0][0] * rhs[1] - M[1][0] * rhs[0]) / det]
        for a in range(n):
            f[o + a] = qd[a]
            f[o + n + a] = qdd[a]
        adapt = bool(c.get("adapt", True))
        for p in range(5):
            f[o + 2 * n + p] = -gi[p] * sum(cols[p][a] * s[a] for a in range(n)) if adapt else se.Integer(0)
    for comp, u, w in osc:
        f[u] = y(u + 1)
        f[u + 1] = -(w**2) * y(u)
    q_idx = [[i * stride + a for a in range(n)] for i in range(nr)]
    return f, x0, sorted(delays), q_idx


def netrobots_q(res) -> np.ndarray:
    return np.concatenate([res.signal("q", robot=i) for i in range(res.n_robots)], axis=1)


def breakdown(data: dict, repeat: int) -> None:
    """Where netrobots' time goes: the same scenario with parts removed (best of `repeat`)."""
    import copy

    def timed(d: dict) -> float:
        sc = netrobots.Scenario.from_dict(d)
        return min(netrobots.simulate(sc).wall_time for _ in range(max(repeat, 2)))

    nr = len(data["robots"])
    steps = round(float(data["t_final"]) / float(data["dt"]))
    variants = {"preset": data}
    d = copy.deepcopy(data)
    for e in d["edges"].values():
        e["delay"] = {"kind": "none"}
    variants["edges without delay (no channels/history reads)"] = d
    d = copy.deepcopy(data)
    for r in d["robots"]:
        r["controller"]["adapt"] = False
    variants["no adaptation (fixed theta0)"] = d
    print("\nnetrobots breakdown (best of runs):")
    for name, d in variants.items():
        w = timed(d)
        print(f"  {name:<50}{w:8.3f} s {w / steps / nr * 1e9:8.0f} ns/robot/step")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--t-final", type=float, default=None, help="simulated seconds (default: the preset's)")
    parser.add_argument("--repeat", type=int, default=3, help="timing samples per point (default 3)")
    parser.add_argument("--rtols", default="1e-4,1e-5,1e-6,1e-7", help="JiTCDDE rtols, comma-separated (default 1e-4,1e-5,1e-6,1e-7)")
    parser.add_argument("--ref-factor", type=int, default=4, help="reference dt = preset dt / this (default 4)")
    parser.add_argument("--breakdown", action="store_true", help="also time netrobots variants (no delays, no adaptation)")
    parser.add_argument("--nr-rtols", default="", help="netrobots with error control at these rtols, comma-separated (default: none)")
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f} (2-core machine; timings are sensitive to it)")

    sc = netrobots.preset(PRESET)
    if args.t_final is not None:
        sc = sc.set("t_final", args.t_final)
    data = sc.to_dict()
    dt, rec_every, t_final = float(data["dt"]), int(data["record_every"]), float(data["t_final"])
    nr = len(data["robots"])
    print(f"preset {PRESET}: {nr} two-link arms, dt = {dt:g}, t_final = {t_final:g} s, output every {dt * rec_every:g} s")

    first = netrobots.simulate(sc)
    q_nr = netrobots_q(first)
    t_grid = np.asarray(first.t)
    steps = int(first._raw.get("steps", round(t_final / dt))) if hasattr(first, "_raw") else round(t_final / dt)
    f = args.ref_factor
    ref_sc = sc.set("dt", dt / f).set("record_every", rec_every * f)
    ref_res = netrobots.simulate(ref_sc)
    q_ref = netrobots_q(ref_res)
    assert np.allclose(ref_res.t, t_grid), "reference grid differs"
    err_nr = float(np.max(np.abs(q_nr - q_ref)))
    t_worst = float(t_grid[np.unravel_index(np.argmax(np.abs(q_nr - q_ref)), q_nr.shape)[0]])
    print(f"netrobots reference: dt = {dt / f:g} ({ref_res.wall_time:.2f} s)")

    half = netrobots.simulate(sc.set("dt", dt / 2).set("record_every", rec_every * 2))
    err_half = float(np.max(np.abs(netrobots_q(half) - q_ref)))
    order = math.log2(err_nr / err_half) if err_half > 0 else float("nan")
    print(f"netrobots convergence: error {err_nr:.2e} at dt, {err_half:.2e} at dt/2 (observed order {order:.2f}; largest at t = {t_worst:.2f} s; "
          f"the reference's own error is then about {err_nr / 2 ** (2 * order):.1e})")

    dde = None
    if not have_jitcdde():
        print("jitcdde/symengine not installed (pip install jitcdde symengine): JiTCDDE rows skipped")
    else:
        for r in data["robots"]:
            m = r["model"]
            d = check_arm(Arm(m["lengths"], m["masses"], m["inertias"], float(m.get("gravity", 9.8))), m)
            assert d < 1e-12, f"symbolic arm differs from netrobots.PlanarArm by {d}"
        from jitcdde import jitcdde

        fsym, x0, delays, q_idx = build_jitcdde(data)
        start = time.perf_counter()
        dde = jitcdde(fsym, verbose=False, max_delay=max(delays))
        compile_outside_repo(dde, do_cse=True)
        compile_secs = time.perf_counter() - start
        print(f"JiTCDDE: {len(fsym)} states, {len(delays)} distinct delays; compiled in {compile_secs:.1f} s (not in the times below)")
        cols = [c for rq in q_idx for c in rq]
    rtols = sorted((float(v) for v in args.rtols.split(",")), reverse=True) if dde is not None else []

    # Interleaved rounds (netrobots, then every rtol), so both see the same load on the machine.
    nr_walls: list[float] = []
    nr_rtols = [float(v) for v in args.nr_rtols.split(",") if v]
    tol_sc = {r: sc.set("integrator", {"rtol": r, "atol": r}) for r in nr_rtols}
    tol_walls: dict[float, list[float]] = {r: [] for r in nr_rtols}
    tol_res: dict[float, object] = {}
    jit_walls: dict[float, list[float]] = {rtol: [] for rtol in rtols}
    jit_x: dict[float, np.ndarray] = {}
    for _ in range(args.repeat):
        nr_walls.append(netrobots.simulate(sc).wall_time)
        for r in nr_rtols:
            res = netrobots.simulate(tol_sc[r])
            tol_walls[r].append(res.wall_time)
            tol_res.setdefault(r, res)
        for rtol in rtols:
            x, wall = run_jitcdde(dde, delays, rtol, t_grid, x0, min_step=1e-16, first_step=1e-4)
            jit_walls[rtol].append(wall)
            jit_x.setdefault(rtol, x)
    nr_secs, nr_best = statistics.median(nr_walls), min(nr_walls)
    rows = [
        dict(method="netrobots", param=f"dt={dt:g}", err=err_nr, secs=nr_secs, best=nr_best),
        dict(method="netrobots", param=f"dt={dt / 2:g}", err=err_half, secs=half.wall_time, best=half.wall_time),
    ]
    if dde is not None:
        jit = []
        for rtol in rtols:
            x = jit_x[rtol]
            e = float(np.max(np.abs(x[:, cols] - q_ref)))
            jit.append(dict(method="JiTCDDE", param=f"rtol={rtol:g}", rtol=rtol, err=e,
                            secs=statistics.median(jit_walls[rtol]), best=min(jit_walls[rtol]), x=x))
        tight = jit[-1]
        diff = np.abs(tight["x"][:, cols] - q_ref)
        where = np.unravel_index(np.argmax(diff), diff.shape)
        print(
            f"agreement: max |q_JiTCDDE({tight['param']}) − q_netrobots(dt={dt / f:g})| = {diff.max():.2e} "
            f"(robot {where[1] // 2 + 1}, joint {where[1] % 2 + 1}, t = {t_grid[where[0]]:.2f} s); "
            f"netrobots dt={dt:g} vs dt={dt / f:g}: {err_nr:.2e}"
        )
        rows += jit

    print(f"\n{'method':<10}{'setting':>14}{'max |Δq| vs ref':>18}{'median [s]':>12}{'best [s]':>10}")
    for r in rows:
        print(f"{r['method']:<10}{r['param']:>14}{r['err']:>18.2e}{r['secs']:>12.3f}{r['best']:>10.3f}")
    jit_rows = [r for r in rows if r["method"] == "JiTCDDE"]
    if jit_rows:
        curve = [(r["err"], r["secs"]) for r in jit_rows]
        w, how = interp_time(err_nr, curve)
        wb, _ = interp_time(err_nr, [(r["err"], r["best"]) for r in jit_rows])
        near = min(jit_rows, key=lambda r: abs(math.log(r["err"]) - math.log(err_nr)))
        print(
            f"\nat netrobots' error {err_nr:.2e}: JiTCDDE {w:.3f} s ({how} on its rtol curve), netrobots {nr_secs:.3f} s "
            f"-> JiTCDDE/netrobots = {w / nr_secs:.2f}x (best times: {wb / nr_best:.2f}x); nearest JiTCDDE point "
            f"{near['param']} (error {near['err']:.2e}, {near['secs']:.3f} s) -> {near['secs'] / nr_secs:.2f}x"
        )
    print(f"netrobots: {nr_secs / steps / nr * 1e9:.0f} ns per robot per step ({steps} steps)")
    if nr_rtols:
        print(f"\nnetrobots with error control ([integrator] rtol = atol; dt = {dt:g} sizes the history and grid):")
        print(f"{'setting':>14}{'max |Δq| vs ref':>18}{'steps':>8}{'rejected':>10}{'median [s]':>12}{'best [s]':>10}"
              f"{'JiTCDDE/it':>12}{'fixed/it':>10}")
        for r in nr_rtols:
            res = tol_res[r]
            assert np.allclose(res.t, t_grid), "error control keeps the recording grid"
            e = float(np.max(np.abs(netrobots_q(res) - q_ref)))
            med, best = statistics.median(tol_walls[r]), min(tol_walls[r])
            ratio = ""
            if jit_rows:
                w, how = interp_time(e, [(row["err"], row["secs"]) for row in jit_rows])
                ratio = f"{w / med:.2f}x" + ("" if how == "interp" else " (nearest)")
            info = res.info
            print(f"{'rtol=' + format(r, 'g'):>14}{e:>18.2e}{res.steps:>8}{str(info.get('steps_rejected', '?')):>10}"
                  f"{med:>12.3f}{best:>10.3f}{ratio:>12}{nr_secs / med:>9.2f}x")
    if args.breakdown:
        breakdown(data, args.repeat)
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
