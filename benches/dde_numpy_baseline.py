"""RK4 for delay systems: netrobots-dde (Rust) against a plain numpy implementation of the same
scheme, measured in the same run, in nanoseconds per step.

    python benches/dde_numpy_baseline.py            # also runs `cargo bench` for the Rust side
    python benches/dde_numpy_baseline.py --no-cargo # numpy only

Problems (the ones in crates/dde/benches/dde.rs, dt = 0.01 s):
  scalar/delay_1s     x'(t) = -x(t - 1), x = 1 for t <= 0
  scalar/no_delay     x' = -x
  chain10/delay_0.5s  10 damped oscillators, each reading its neighbours' positions 0.5 s late
  chain10/no_delay    the same chain reading its neighbours' current positions

The scheme is the crate's (see crates/dde/src/history.rs): classic RK4; each channel is stored
per step as the cubic through its values at θ = 0, 1/3, 2/3, 1, the interior ones computed on
the quintic Hermite interpolant of the state through (x, f) at the previous, current and new
node (cubic Hermite on the first step); delayed values are read from a ring buffer holding
ceil(T/dt) + 3 intervals; after a breaking point the cubic Hermite is used again. Simplifications a numpy user would make, none of which changes the
arithmetic per step: the breaking points of these problems fall on grid nodes, so no shortened
steps are needed (and the channels are continuous there, so no right limits are recomputed); intervals are located by index on the uniform grid; all readers share one
delay, so one lookup serves all channels; the read at t + h/2 (and at t + h) is reused by the
second stage (and by f_new). The scalar problem is checked against its exact solution (method
of steps) to show the two implementations integrate the same way.

`integrate_multi` is the same scheme for several readers with different delays (one lookup per
delay per stage time); `ProblemB` (two pendulums coupled through delayed position and velocity
feedback) uses it, and benches/problem_b.py times it against the crate at equal dt. Breaking
points off the grid are not landed on (the step after the node nearest to each one restarts
the cubic Hermite), which changes the accuracy slightly, not the cost per step.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DT = 0.01
T_END = 20.0


def quintic_weights(theta: float) -> np.ndarray:
    """Weights of [x_p, h f_p, x_a, h f_a, x_b, h f_b] at θ, nodes θ = -1, 0, 1."""
    nodes = [-1.0, 0.0, 1.0]
    rows = []
    for z in nodes:
        rows.append([z**k for k in range(6)])
        rows.append([k * z ** (k - 1) if k > 0 else 0.0 for k in range(6)])
    basis = np.linalg.solve(np.array(rows), np.eye(6))  # columns: monomial coefs of each basis fn
    return np.array([theta**k for k in range(6)]) @ basis


def cubic_weights(theta: float) -> np.ndarray:
    t2, t3 = theta * theta, theta**3
    return np.array([2 * t3 - 3 * t2 + 1, t3 - 2 * t2 + theta, -2 * t3 + 3 * t2, t3 - t2])


Q13, Q23 = quintic_weights(1 / 3), quintic_weights(2 / 3)
C13, C23 = cubic_weights(1 / 3), cubic_weights(2 / 3)
POW = np.array([1.0, 0.0, 0.0, 0.0])


class Scalar:
    n, m = 1, 1

    def __init__(self, delayed: bool) -> None:
        self.delay = 1.0 if delayed else None
        self.x0 = np.array([1.0])

    def rhs(self, t: float, x: np.ndarray, z: np.ndarray | None) -> np.ndarray:
        return -(z if z is not None else x)

    def outputs(self, t: float, x: np.ndarray) -> np.ndarray:
        return x.copy()


class Chain:
    OMEGA2, DAMP, KAPPA = 1.0, 0.1, 0.3

    def __init__(self, n: int, delayed: bool) -> None:
        self.n, self.m = 2 * n, n
        self.k = n
        self.delay = 0.5 if delayed else None
        self.x0 = np.zeros(2 * n)
        self.x0[0] = 1.0
        self.zero = np.zeros(1)

    def rhs(self, t: float, x: np.ndarray, z: np.ndarray | None) -> np.ndarray:
        pos, vel = x[: self.k], x[self.k :]
        seen = pos if z is None else z
        left = np.concatenate((self.zero, seen[:-1]))
        right = np.concatenate((seen[1:], self.zero))
        acc = -self.OMEGA2 * pos - self.DAMP * vel + self.KAPPA * (left + right - 2.0 * pos)
        return np.concatenate((vel, acc))

    def outputs(self, t: float, x: np.ndarray) -> np.ndarray:
        return x[: self.k].copy()


def integrate(p, dt: float, t_end: float, record: bool = False):
    """Runs the scheme; returns (steps, recorded states or None)."""
    steps = round(t_end / dt)
    x = p.x0.copy()
    rec = [x.copy()] if record else None
    if p.delay is None:
        f = p.rhs(0.0, x, None)
        for i in range(steps):
            t = i * dt
            k1 = f
            k2 = p.rhs(t + dt / 2, x + dt / 2 * k1, None)
            k3 = p.rhs(t + dt / 2, x + dt / 2 * k2, None)
            k4 = p.rhs(t + dt, x + dt * k3, None)
            x = x + dt / 6 * (k1 + 2 * (k2 + k3) + k4)
            f = p.rhs(t + dt, x, None)
            if record:
                rec.append(x.copy())
        return steps, rec

    T = p.delay
    cap = math.ceil(T / dt) + 3
    coef = np.zeros((cap, p.m, 4))
    count = 0
    hist = p.outputs(0.0, x)  # initial-state history

    def read(t: float) -> np.ndarray:
        s = t - T
        if s <= 1e-12:
            return hist
        j = int(s / dt)
        theta = s / dt - j
        if j >= count:
            j, theta = count - 1, 1.0
        c = coef[j % cap]
        return c[:, 0] + theta * (c[:, 1] + theta * (c[:, 2] + theta * c[:, 3]))

    y = p.outputs(0.0, x)
    f = p.rhs(0.0, x, read(0.0))
    x_prev = f_prev = None
    # Breaking points (initial-state history: x' jumps at 0, x'' at T, x''' at 2T, x'''' at 3T)
    # are grid nodes here; as in the crate, the step after one uses the cubic Hermite so that
    # no interpolant straddles the break.
    breaks = {round(k * T / dt) for k in (1, 2, 3)}
    for i in range(steps):
        t, h = i * dt, dt
        k1 = f
        zh = read(t + h / 2)
        k2 = p.rhs(t + h / 2, x + h / 2 * k1, zh)
        k3 = p.rhs(t + h / 2, x + h / 2 * k2, zh)
        z1 = read(t + h)
        k4 = p.rhs(t + h, x + h * k3, z1)
        x_new = x + h / 6 * (k1 + 2 * (k2 + k3) + k4)
        f_new = p.rhs(t + h, x_new, z1)
        if x_prev is not None:
            data = np.stack((x_prev, h * f_prev, x, h * k1, x_new, h * f_new))
            xs13, xs23 = Q13 @ data, Q23 @ data
        else:
            data = np.stack((x, h * k1, x_new, h * f_new))
            xs13, xs23 = C13 @ data, C23 @ data
        y0, y1, y2, y3 = y, p.outputs(t + h / 3, xs13), p.outputs(t + 2 * h / 3, xs23), p.outputs(t + h, x_new)
        d1 = y1 - y0
        d2 = y2 - 2 * y1 + y0
        d3 = y3 - 3 * y2 + 3 * y1 - y0
        c = coef[count % cap]
        c[:, 0], c[:, 1], c[:, 2], c[:, 3] = y0, 3 * d1 - 1.5 * d2 + d3, 4.5 * (d2 - d3), 4.5 * d3
        count += 1
        x_prev, f_prev, x, f, y = x, k1, x_new, f_new, y3
        if i + 1 in breaks:
            x_prev = None
        if record:
            rec.append(x.copy())
    return steps, rec


class ProblemB:
    """q̈_i = −9.81 sin q_i − 0.5 q̇_i + τ_i, pendulum 1 reading pendulum 2 through T1 (plus
    sin(1.3 t)), pendulum 2 reading pendulum 1 through T2; constant past (0.5, 0, −0.3, 0)."""

    n, m = 4, 4

    def __init__(self, delays: tuple[float, float] = (0.3, 0.5)) -> None:
        self.delays = tuple(delays)
        self.x0 = np.array([0.5, 0.0, -0.3, 0.0])

    def rhs(self, t: float, x: np.ndarray, zs: list[np.ndarray]) -> np.ndarray:
        z1, z2 = zs  # all outputs seen through T1 and through T2
        tau1 = 2.0 * (z1[2] - x[0]) + (z1[3] - x[1]) + np.sin(1.3 * t)
        tau2 = 2.0 * (z2[0] - x[2]) + (z2[1] - x[3])
        return np.array(
            [x[1], -9.81 * np.sin(x[0]) - 0.5 * x[1] + tau1, x[3], -9.81 * np.sin(x[2]) - 0.5 * x[3] + tau2]
        )

    def outputs(self, t: float, x: np.ndarray) -> np.ndarray:
        return x.copy()


def integrate_multi(p, dt: float, t_end: float, record_every: int = 0, laps: list | None = None,
                    lap_steps: int = 0):
    """The scheme of `integrate` with one reader per entry of `p.delays` (initial-state
    history). Returns (steps, recorded states every `record_every` steps, or None).

    With `laps` (a list) and `lap_steps` > 0, appends `(step, time.perf_counter())` before every
    `lap_steps`-th step and after the last one, so that a timing can take stretches of a run
    as short as another tool's whole runs (benches/problem_b.py)."""
    steps = round(t_end / dt)
    delays = p.delays
    x = p.x0.copy()
    rec = [x.copy()] if record_every else None
    cap = math.ceil(max(delays) / dt) + 3
    coef = np.zeros((cap, p.m, 4))
    count = 0
    hist = p.outputs(0.0, x)

    def read(t: float, T: float) -> np.ndarray:
        s = t - T
        if s <= 1e-12:
            return hist
        j = int(s / dt)
        theta = s / dt - j
        if j >= count:
            j, theta = count - 1, 1.0
        c = coef[j % cap]
        return c[:, 0] + theta * (c[:, 1] + theta * (c[:, 2] + theta * c[:, 3]))

    def reads(t: float) -> list[np.ndarray]:
        return [read(t, T) for T in delays]

    y = p.outputs(0.0, x)
    f = p.rhs(0.0, x, reads(0.0))
    x_prev = f_prev = None
    # Breaking points: sums of one to three delays (initial-state history), at the nearest node.
    sums = {0.0}
    breaks = set()
    for _ in range(3):
        sums = {a + T for a in sums for T in delays}
        breaks |= {round(b / dt) for b in sums}
    timed = laps is not None and lap_steps > 0
    next_lap = 0 if timed else steps + 1
    for i in range(steps):
        if i == next_lap:
            laps.append((i, time.perf_counter()))
            next_lap += lap_steps
        t, h = i * dt, dt
        k1 = f
        zh = reads(t + h / 2)
        k2 = p.rhs(t + h / 2, x + h / 2 * k1, zh)
        k3 = p.rhs(t + h / 2, x + h / 2 * k2, zh)
        z1 = reads(t + h)
        k4 = p.rhs(t + h, x + h * k3, z1)
        x_new = x + h / 6 * (k1 + 2 * (k2 + k3) + k4)
        f_new = p.rhs(t + h, x_new, z1)
        if x_prev is not None:
            data = np.stack((x_prev, h * f_prev, x, h * k1, x_new, h * f_new))
            xs13, xs23 = Q13 @ data, Q23 @ data
        else:
            data = np.stack((x, h * k1, x_new, h * f_new))
            xs13, xs23 = C13 @ data, C23 @ data
        y0, y1, y2, y3 = y, p.outputs(t + h / 3, xs13), p.outputs(t + 2 * h / 3, xs23), p.outputs(t + h, x_new)
        d1 = y1 - y0
        d2 = y2 - 2 * y1 + y0
        d3 = y3 - 3 * y2 + 3 * y1 - y0
        c = coef[count % cap]
        c[:, 0], c[:, 1], c[:, 2], c[:, 3] = y0, 3 * d1 - 1.5 * d2 + d3, 4.5 * (d2 - d3), 4.5 * d3
        count += 1
        x_prev, f_prev, x, f, y = x, k1, x_new, f_new, y3
        if i + 1 in breaks:
            x_prev = None
        if record_every and (i + 1) % record_every == 0:
            rec.append(x.copy())
    if timed:
        laps.append((steps, time.perf_counter()))
    return steps, rec


def exact_lag(t: float, tau: float = 1.0) -> float:
    """Method of steps for x' = -x(t - τ), x = 1 on t <= 0."""
    pieces, prev = [], [1.0]
    for _ in range(int(t / tau) + 2):
        at_tau = sum(c * tau**j for j, c in enumerate(prev))
        prev = [at_tau] + [-c / (j + 1) for j, c in enumerate(prev)]
        pieces.append(prev)
    k = int(t // tau)
    u = t - k * tau
    return sum(c * u**j for j, c in enumerate(pieces[k]))


PROBLEMS = {
    "scalar/delay_1s": lambda: Scalar(True),
    "scalar/no_delay": lambda: Scalar(False),
    "chain10/delay_0.5s": lambda: Chain(10, True),
    "chain10/no_delay": lambda: Chain(10, False),
}


def numpy_timings(repeat: int = 3) -> dict[str, float]:
    out = {}
    for name, make in PROBLEMS.items():
        best = math.inf
        for _ in range(repeat):
            p = make()
            t0 = time.perf_counter()
            steps, _ = integrate(p, DT, T_END)
            best = min(best, (time.perf_counter() - t0) / steps)
        out[name] = best * 1e9
    return out


def cargo_timings() -> dict[str, float]:
    cmd = ["cargo", "bench", "-p", "netrobots-dde", "--bench", "dde", "--", "--output-format", "bencher"]
    text = subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True, env=os.environ).stdout
    return {name: float(ns.replace(",", "")) for name, ns in re.findall(r"test (\S+) \.\.\. bench:\s+([\d,.]+) ns/iter", text)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--no-cargo", action="store_true", help="time numpy only")
    args = parser.parse_args()

    _, rec = integrate(Scalar(True), DT, 10.0, record=True)
    err = max(abs(r[0] - exact_lag(i * DT)) for i, r in enumerate(rec))
    print(f"numpy scheme, x' = -x(t-1), dt = {DT}: max error on [0, 10] = {err:.3e}")

    rust = {} if args.no_cargo else cargo_timings()
    py = numpy_timings()
    print(f"{'problem':<22}{'numpy ns/step':>15}{'rust ns/step':>15}{'numpy/rust':>12}")
    for name, ns in py.items():
        r = rust.get(name)
        ratio = f"{ns / r:12.0f}" if r else f"{'-':>12}"
        rs = f"{r:15.1f}" if r else f"{'-':>15}"
        print(f"{name:<22}{ns:15.0f}{rs}{ratio}")
    for pair in (("scalar/delay_1s", "scalar/no_delay"), ("chain10/delay_0.5s", "chain10/no_delay")):
        parts = [f"numpy {py[pair[0]] / py[pair[1]]:.2f}"]
        if pair[0] in rust and pair[1] in rust:
            parts.append(f"rust {rust[pair[0]] / rust[pair[1]]:.2f}")
        print(f"cost of the history, {pair[0]} / {pair[1]}: " + ", ".join(parts))
    return 0


if __name__ == "__main__":
    sys.exit(main())
