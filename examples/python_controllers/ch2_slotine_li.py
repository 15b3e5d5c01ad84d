"""Chapter 2's Slotine–Li controller with the (2.20) coupling, every robot in Python.

    python3 examples/python_controllers/ch2_slotine_li.py

The network ``ch2.omni_sync_delay`` (Fig 2.4: two PHANToM Omnis coupled by (2.20) over
delays of 0.3 s and 0.5 s) with every controller sampled at 1 kHz, run twice: by the engine's
built-in sampled controllers and with every robot's controller ``kind = "python"``, run by the
object below. At each sample t_k the law sees its robot's ``q``, ``q̇`` and the ``s_j`` of (2.4) its
neighbours sent, as delivered (``received["j->i"]``), and returns the torque held until the
next sample. Θ̂ follows (2.6) discretised by forward Euler at the samples (what the engine's
sampled controller does: its rate is held between ticks). The regressor Y is netrobots' own
robot model (``netrobots.Omni.regressor``; ``netrobots.PlanarArm`` for planar arms). The two runs agree to rounding:
max |Δq| ≤ 1e-9 rad.
"""

from __future__ import annotations

from typing import Any

import numpy as np

import netrobots


def _vector(value: Any, n: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()


class SlotineLi:
    """(2.3)–(2.6) with (2.20), from the equations. At ``t_k``: ``q̃ = q − q_d``,
    ``v = q̇_d − Λ q̃``, ``a = q̈_d − Λ (q̇ − q̇_d)``, ``s = q̇ − v`` (2.4);
    ``τ = Y(q, q̇, v, a) Θ̂_k − K_t s + Σ_j (α_j s_j(t_k − T_ji) − β_j s)`` ((2.20): α = β = K_s);
    ``Θ̂_{k+1} = Θ̂_k − T_s Γ⁻¹ Yᵀ s`` (forward Euler of (2.6), ERRATA 6).

    ``K_t``, ``Γ⁻¹`` and ``Θ̂(0)`` are the law's own (its constructor); ``Λ``, the trajectory,
    the model and the edge gains come from ``reset(info)``."""

    def __init__(self, k_t: Any, gamma_inv: float, theta0: Any) -> None:
        self.k_t_given = k_t
        self.gamma_inv = np.asarray(gamma_inv, dtype=float)  # a number or Γ⁻¹'s diagonal
        self.theta = np.array(theta0, dtype=float)

    def reset(self, info: dict[str, Any]) -> None:
        n = info["dof"]
        m = dict(info["model"])
        kind, theta = m.pop("kind"), m.pop("theta")
        if kind == "omni":
            self.model: netrobots.RobotModel = netrobots.Omni(**m)
        else:
            self.model = netrobots.PlanarArm(m.pop("lengths"), m.pop("masses"), m.pop("inertias"), **m)
        # the regressor's parameter order is the engine's: Θ(model) as the engine computed it
        assert np.allclose(self.model.params(), theta, rtol=1e-12, atol=0.0)
        self.k_t = _vector(self.k_t_given, n)
        self.lam = _vector(info["controller"]["Lambda"], n)
        self.ts = float(info["sample_period"])
        traj = info["trajectory"]
        self.offset = np.asarray(traj["offset"], dtype=float)
        self.terms = [(np.asarray(tm["amplitude"], dtype=float), np.asarray(tm["omega"], dtype=float),
                       np.asarray(tm.get("phase") or np.zeros(n), dtype=float)) for tm in traj.get("terms", [])]
        self.edges = [(e["name"], float(e["alpha"]), float(e["beta"])) for e in info["edges"]]
        assert info["coupling"]["law"] == "2.20"

    def desired(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q_d, q̇_d, q̈_d at t: offset + Σ amplitude ∘ sin(omega t + phase)."""
        q_d, qd_d, qdd_d = self.offset.copy(), np.zeros_like(self.offset), np.zeros_like(self.offset)
        for amp, w, ph in self.terms:
            arg = w * t + ph
            q_d += amp * np.sin(arg)
            qd_d += amp * w * np.cos(arg)
            qdd_d -= amp * w * w * np.sin(arg)
        return q_d, qd_d, qdd_d

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray, received: Any) -> np.ndarray:
        q_d, qd_d, qdd_d = self.desired(t)
        v = qd_d - self.lam * (q - q_d)
        a = qdd_d - self.lam * (qd - qd_d)
        s = qd - v  # (2.4)
        y = self.model.regressor(q, qd, v, a)
        tau = y @ self.theta - self.k_t * s
        for name, alpha, beta in self.edges:
            tau += alpha * received[name] - beta * s  # (2.20)
        self.theta -= self.ts * self.gamma_inv * (y.T @ s)  # (2.6), forward Euler at the samples
        return tau


def with_python_robots(sc: netrobots.Scenario) -> tuple[netrobots.Scenario, dict[int, SlotineLi]]:
    """``sc`` with every robot's controller ``kind = "python"`` and the laws that replace them."""
    laws = {}
    for i, robot in enumerate(sc.to_dict(filled=True)["robots"]):
        c = robot["controller"]
        assert c["kind"] == "joint" and c["adapt"], c
        laws[i] = SlotineLi(c["K_t"], c["Gamma_inv"], c["theta0"])
        sc = sc.set(f"robots.{i}.controller", {"kind": "python", "Lambda": c["Lambda"], "K_s": c["K_s"],
                                                "sample_period": c["sample_period"]})
    return sc, laws


def main(t_final: float = 10.0) -> float:
    base = netrobots.preset("ch2.omni_sync_delay").set("t_final", t_final)
    for i in range(base.n_robots):
        base = base.set(f"robots.{i}.controller.sample_period", 1e-3)  # dt = 1e-3: one sample per step
    builtin = netrobots.simulate(base)
    sc, laws = with_python_robots(base)
    python = netrobots.simulate(sc, controllers=laws)
    assert builtin.status == python.status == "finished", (builtin.status, python.status)
    dq = max(float(np.max(np.abs(python.signal("q", robot=i) - builtin.signal("q", robot=i))))
             for i in range(builtin.n_robots))
    print(f"ch2.omni_sync_delay, (2.20), {t_final:.0f} s at 1 kHz, {len(laws)} robots in Python: "
          f"max |Δq| = {dq:.3e} rad vs the built-in sampled controllers")
    print(f"sync error at the end {python.metrics['sync_error_final']:.3e} rad; wall {python.wall_time:.2f} s "
          f"(built-in {builtin.wall_time:.2f} s)")
    assert dq <= 1e-9, dq
    return dq


if __name__ == "__main__":
    main()
