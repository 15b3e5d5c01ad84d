"""M, C, g and Y for a 3-link planar arm: netrobots' Rust core against a plain numpy
implementation, measured in the same run.

    python benches/dynamics_vs_numpy.py            # runs `cargo bench` for the Rust side too
    python benches/dynamics_vs_numpy.py --no-cargo # numpy only

The numpy version is the textbook closed form, vectorised: with absolute angles φ = T q,
M = Tᵀ (P ∘ cos(φ_a − φ_b)) T, C = Tᵀ (P ∘ sin(φ_a − φ_b) φ̇_b) T, g = Tᵀ (|g| G ∘ cos φ), and the
regressor assembled column by column. Its output is checked against netrobots before timing.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import timeit
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
L = np.array([1.08, 0.98, 0.94])
MASS = np.array([3.12, 1.85, 1.02])
INERTIA = np.array([0.12, 0.07, 0.04])
G = 9.8


class NumpyArm:
    def __init__(self, lengths: np.ndarray, masses: np.ndarray, inertias: np.ndarray) -> None:
        n = len(lengths)
        lc = lengths / 2
        beyond = np.array([masses[a + 1 :].sum() for a in range(n)])
        p = np.empty((n, n))
        for a in range(n):
            p[a, a] = masses[a] * lc[a] ** 2 + inertias[a] + lengths[a] ** 2 * beyond[a]
            for b in range(a + 1, n):
                p[a, b] = p[b, a] = lengths[a] * (masses[b] * lc[b] + lengths[b] * beyond[b])
        self.n, self.p = n, p
        self.first_moment = masses * lc + lengths * beyond
        self.t = np.tril(np.ones((n, n)))
        self.iu = np.triu_indices(n, 1)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        phi = self.t @ q
        return self.t.T @ (self.p * np.cos(phi[:, None] - phi[None, :])) @ self.t

    def coriolis(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        phi, phid = self.t @ q, self.t @ qd
        return self.t.T @ (self.p * np.sin(phi[:, None] - phi[None, :]) * phid[None, :]) @ self.t

    def gravity(self, q: np.ndarray) -> np.ndarray:
        return self.t.T @ (G * self.first_moment * np.cos(self.t @ q))

    def regressor(self, q: np.ndarray, qd: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        n, t = self.n, self.t
        phi, phid, nu, alpha = t @ q, t @ qd, t @ v, t @ a
        cols = []
        upper = t.T  # row i of Tᵀ sums w_k over k ≥ i
        for ia in range(n):
            w = np.zeros(n)  # D_ia
            w[ia] = alpha[ia]
            if ia > 0:
                w[ia - 1] = -alpha[ia - 1]
            cols.append(upper @ w)
            for ib in range(ia + 1, n):
                d = phi[ia] - phi[ib]
                w = np.zeros(n)
                w[ia] = np.cos(d) * alpha[ib] + np.sin(d) * phid[ib] * nu[ib]
                w[ib] = np.cos(d) * alpha[ia] - np.sin(d) * phid[ia] * nu[ia]
                cols.append(upper @ w)
        for ka in range(n):
            w = np.zeros(n)
            w[ka] = G * np.cos(phi[ka])
            cols.append(upper @ w)
        return np.stack(cols, axis=1)


def numpy_timings(repeat: int = 7) -> dict[str, float]:
    arm = NumpyArm(L, MASS, INERTIA)
    q, qd = np.array([0.3, 0.5, 0.7]), np.array([-0.5, -0.1, 0.3])
    v, a = np.array([-0.2, -0.1, 0.0]), np.array([1.0, 0.7, 0.4])
    import netrobots

    ref = netrobots.PlanarArm(L, MASS, INERTIA, gravity=G)
    np.testing.assert_allclose(arm.mass_matrix(q), ref.mass_matrix(q), rtol=1e-12)
    np.testing.assert_allclose(arm.coriolis(q, qd), ref.coriolis(q, qd), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(arm.gravity(q), ref.gravity(q), rtol=1e-12)
    np.testing.assert_allclose(arm.regressor(q, qd, v, a), ref.regressor(q, qd, v, a), rtol=1e-12, atol=1e-14)
    cases = {
        "M": lambda: arm.mass_matrix(q),
        "C": lambda: arm.coriolis(q, qd),
        "g": lambda: arm.gravity(q),
        "Y": lambda: arm.regressor(q, qd, v, a),
        "M+C+g": lambda: (arm.mass_matrix(q), arm.coriolis(q, qd), arm.gravity(q)),
    }
    out = {}
    for name, fn in cases.items():
        timer = timeit.Timer(fn)
        number, _ = timer.autorange()
        out[name] = min(timer.repeat(repeat, number)) / number * 1e9
    return out


def cargo_timings() -> dict[str, dict[str, float]]:
    cmd = ["cargo", "bench", "-p", "netrobots-dynamics", "--bench", "dynamics", "--", "--output-format", "bencher"]
    text = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=True).stdout
    out: dict[str, dict[str, float]] = {}
    for model, name, ns in re.findall(r"test (\w+)/(\S+) \.\.\. bench:\s+([\d,.]+) ns/iter", text):
        out.setdefault(model, {})[name] = float(ns.replace(",", ""))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--no-cargo", action="store_true", help="time numpy only")
    args = parser.parse_args()
    rust = {} if args.no_cargo else cargo_timings()
    py = numpy_timings()
    print(f"{'quantity':<10} {'numpy 3-link [ns]':>18} {'Rust 3-link [ns]':>17} {'ratio':>8} {'Rust Omni [ns]':>15}")
    for name, ns in py.items():
        r = rust.get("planar3", {}).get(name)
        o = rust.get("omni", {}).get(name)
        ratio = f"{ns / r:8.0f}x" if r else "       -"
        print(f"{name:<10} {ns:18.0f} {r if r else float('nan'):17.1f} {ratio} {o if o else float('nan'):15.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
