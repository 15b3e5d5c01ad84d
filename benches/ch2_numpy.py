"""`ch2.planar5_sync_delay` in netrobots against a plain numpy implementation of the same preset,
measured in the same run: ns per integration step per robot and simulated seconds per wall
second.

    python benches/ch2_numpy.py [--t-final 2.0]

The numpy version integrates the same closed loop — five two-link arms under Slotine–Li adaptive
tracking (2.3)–(2.6) with the weighted delayed coupling (2.36) — with classic RK4 at the preset's
step, reading each neighbour's delayed output s_j(t − T_ji) by cubic Hermite interpolation of the
stored (q_j, q̇_j, q̈_j) history on the uniform grid (the delays of the preset are constant). It is
written the way a researcher would write it in numpy: one vectorised model evaluation per robot per
stage (`NumpyArm` of benches/dynamics_vs_numpy.py). Both runs start from the preset's data and
their final states are compared, so the two integrate the same system.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from dynamics_vs_numpy import NumpyArm  # noqa: E402

import netrobots  # noqa: E402

PRESET = "ch2.planar5_sync_delay"


def diag(x: float | list[float], n: int) -> np.ndarray:
    return np.full(n, float(x)) if np.isscalar(x) else np.asarray(x, dtype=float)


class Trajectory:
    def __init__(self, spec: dict) -> None:
        self.offset = np.asarray(spec.get("offset"), dtype=float)
        terms = spec.get("terms", [])
        self.amp = np.array([t["amplitude"] for t in terms], dtype=float).reshape(len(terms), -1)
        self.omega = np.array([t["omega"] for t in terms], dtype=float).reshape(len(terms), -1)
        self.phase = np.array([t["phase"] for t in terms], dtype=float).reshape(len(terms), -1)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        arg = self.omega * t + self.phase
        s, c = np.sin(arg), np.cos(arg)
        qd = self.offset + (self.amp * s).sum(0)
        return qd, (self.amp * self.omega * c).sum(0), -(self.amp * self.omega**2 * s).sum(0)


class NumpyNetwork:
    """The closed loop of the preset, state x = [q_i, q̇_i, Θ̂_i]_i."""

    def __init__(self, data: dict) -> None:
        self.robots = []
        for r in data["robots"]:
            m = r["model"]
            arm = NumpyArm(np.array(m["lengths"]), np.array(m["masses"]), np.array(m["inertias"]))
            c = r["controller"]
            n = arm.n
            theta_true = netrobots.PlanarArm(m["lengths"], m["masses"], m["inertias"]).params()
            self.robots.append(
                dict(
                    arm=arm,
                    lam=diag(c.get("Lambda", 1.0), n),
                    kt=diag(c.get("K_t", 1.0), n),
                    ks=float(c.get("K_s", 1.0)),
                    gamma_inv=diag(c.get("Gamma_inv", 1.0), len(theta_true)),
                    adapt=bool(c.get("adapt", True)),
                    theta0=np.asarray(c.get("theta0", theta_true), dtype=float),
                    theta_true=theta_true,
                    q0=np.asarray(r.get("q0", np.zeros(n)), dtype=float),
                    qd0=np.asarray(r.get("qd0", np.zeros(n)), dtype=float),
                )
            )
        self.traj = Trajectory(data["trajectory"])
        self.edges = []  # (j, i, weight, delay steps)
        self.dt = float(data["dt"])
        for key, e in data.get("edges", {}).items():
            j, i = (int(a) - 1 for a in key.split("->"))
            delay = e.get("delay", {"kind": "none"})
            value = float(delay.get("value", 0.0)) if delay.get("kind") == "constant" else 0.0
            self.edges.append((j, i, float(e.get("weight", 1.0)), value))
        self.n = 2
        self.p = 5
        self.stride = 2 * self.n + self.p

    def initial_state(self) -> np.ndarray:
        return np.concatenate([np.concatenate([r["q0"], r["qd0"], r["theta0"]]) for r in self.robots])

    def s_of(self, i: int, q: np.ndarray, qd: np.ndarray, t: float) -> np.ndarray:
        qdes, qddes, _ = self.traj(t)
        return qd - qddes + self.robots[i]["lam"] * (q - qdes)

    def rhs(self, t: float, x: np.ndarray, delayed_s: list[list[tuple[float, np.ndarray]]]) -> np.ndarray:
        out = np.empty_like(x)
        qdes, qddes, qdddes = self.traj(t)
        for i, r in enumerate(self.robots):
            k = i * self.stride
            q, qd, th = x[k : k + 2], x[k + 2 : k + 4], x[k + 4 : k + 9]
            arm, lam = r["arm"], r["lam"]
            v = qddes - lam * (q - qdes)
            a = qdddes - lam * (qd - qddes)
            s = qd - v
            tau_s = np.zeros(2)
            for w, sj in delayed_s[i]:
                tau_s += r["ks"] * w * (sj - s)
            y = arm.regressor(q, qd, v, a)
            u = y @ th - r["kt"] * s + tau_s
            m = arm.mass_matrix(q)
            qdd = np.linalg.solve(m, u - arm.coriolis(q, qd) @ qd - arm.gravity(q))
            out[k : k + 2] = qd
            out[k + 2 : k + 4] = qdd
            out[k + 4 : k + 9] = -r["gamma_inv"] * (y.T @ s) if r["adapt"] else 0.0
        return out


def run_numpy(data: dict, t_final: float) -> tuple[np.ndarray, float, int]:
    net = NumpyNetwork(data)
    dt = net.dt
    steps = int(round(t_final / dt))
    x = net.initial_state()
    # History of (q, q̇, q̈) per robot on the grid, as far back as the largest delay needs.
    max_lag = max((e[3] for e in net.edges), default=0.0)
    window = int(np.ceil(max_lag / dt)) + 3
    hist = np.zeros((window, len(net.robots), 3, 2))
    filled = 0

    def record(x: np.ndarray, f: np.ndarray) -> None:
        nonlocal filled
        hist[:-1] = hist[1:]
        for i in range(len(net.robots)):
            k = i * net.stride
            hist[-1, i] = (x[k : k + 2], x[k + 2 : k + 4], f[k + 2 : k + 4])
        filled += 1

    def delayed(t_now: float, t: float) -> list[list[tuple[float, np.ndarray]]]:
        # s_j(t − T) for every in-edge of every robot; before t = 0 the signal holds its initial
        # value s_j(0) (the engine's default `history = "initial_state"`).
        out = [[] for _ in net.robots]
        for j, i, w, lag in net.edges:
            tq = t - lag
            if lag == 0.0:
                raise ValueError("the baseline handles delayed edges only")
            if tq <= 0.0:
                r = net.robots[j]
                out[i].append((w, net.s_of(j, r["q0"], r["qd0"], 0.0)))
                continue
            else:
                back = (t_now - tq) / dt  # intervals behind the newest stored node
                kk = int(np.floor(back))
                th = 1.0 - (back - kk)
                hi, lo = hist[-1 - kk, j], hist[-2 - kk, j]
                t2, t3 = th * th, th**3
                h00, h10, h01, h11 = 2 * t3 - 3 * t2 + 1, t3 - 2 * t2 + th, -2 * t3 + 3 * t2, t3 - t2
                q = h00 * lo[0] + h10 * dt * lo[1] + h01 * hi[0] + h11 * dt * hi[1]
                qd = h00 * lo[1] + h10 * dt * lo[2] + h01 * hi[1] + h11 * dt * hi[2]
            out[i].append((w, net.s_of(j, q, qd, tq)))
        return out

    f = net.rhs(0.0, x, delayed(0.0, 0.0))
    record(x, f)
    start = time.perf_counter()
    for n in range(steps):
        t = n * dt
        k1 = f
        k2 = net.rhs(t + dt / 2, x + dt / 2 * k1, delayed(t, t + dt / 2))
        k3 = net.rhs(t + dt / 2, x + dt / 2 * k2, delayed(t, t + dt / 2))
        k4 = net.rhs(t + dt, x + dt * k3, delayed(t, t + dt))
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        f = net.rhs(t + dt, x, delayed(t + dt, t + dt))
        record(x, f)
    return x, time.perf_counter() - start, steps


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--t-final", type=float, default=2.0, help="simulated seconds for numpy (default 2)")
    args = parser.parse_args()
    scenario = netrobots.preset(PRESET)
    data = scenario.to_dict()
    n_robots = len(data["robots"])
    short = scenario.set("t_final", args.t_final)
    rust = netrobots.simulate(short)
    x_np, wall_np, steps = run_numpy(data, args.t_final)
    x_rs = np.concatenate(
        [np.concatenate([rust.signal("q", i)[-1], rust.signal("qd", i)[-1]]) for i in range(n_robots)]
    )
    x_np_q = np.concatenate([x_np[i * 9 : i * 9 + 4] for i in range(n_robots)])
    full = netrobots.simulate(scenario)
    wall_rs = full.wall_time
    steps_rs = int(round(float(data["t_final"]) / float(data["dt"])))
    ns_rs = wall_rs / steps_rs / n_robots * 1e9
    ns_np = wall_np / steps / n_robots * 1e9
    print(f"preset {PRESET}: {n_robots} robots, dt = {data['dt']}")
    print(f"  agreement after {args.t_final} s (max |Δ(q, q̇)|): {np.max(np.abs(x_rs - x_np_q)):.2e}")
    print(f"  numpy     : {ns_np:12.0f} ns/step/robot, {args.t_final / wall_np:8.3f} simulated s per wall s")
    print(f"  netrobots : {ns_rs:12.0f} ns/step/robot, {float(data['t_final']) / wall_rs:8.1f} simulated s per wall s")
    print(f"  ratio     : {ns_np / ns_rs:12.0f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
