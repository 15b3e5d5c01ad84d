"""Chapter 5's position-feedback remote controller (5.28)–(5.31), written in Python.

    python3 examples/python_controllers/ch5_position_feedback.py

The scenario ``ch5.position_feedback`` with its remote controller sampled at 1 kHz, run twice:
by the engine's built-in sampled controller and by the object below
(``setpoint.controller = {kind = "python", sample_period = 1e-3}``). At each sample t_k the
controller receives the wave ``v2`` and the robot's position ``q`` (both sent through T1) and
returns the wave ``z2`` it sends back, held until the next sample. The two runs agree to
rounding: max |Δq| ≤ 1e-9 rad.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

import netrobots


class PositionFeedback:
    """The controller of Fig 5.6, derived from the equations (not from the engine's code).

    (5.28): the controller's output is ``y_c = K1 u_c + K2 (q(t − T1) − q_d)`` for its input
    ``u_c``; the scattering transformation (5.4) at its side gives ``√(2b) v2 = y_c + b u_c``
    and ``v2 − z2 = √(2b) u_c``. Eliminating ``y_c``:
    ``u_c = (√(2b) v2 − K2 (q − q_d)) / (K1 + b)``, then ``z2 = v2 − √(2b) u_c``."""

    def reset(self, info: dict[str, Any]) -> None:
        assert info["role"] == "controller" and info["output"] == "z2"
        n = info["dof"]
        self.k1 = np.broadcast_to(np.asarray(info["K1"], dtype=float), (n,)).copy()
        self.k2 = np.broadcast_to(np.asarray(info["K2"], dtype=float), (n,)).copy()
        self.b = float(info["b"])
        self.q_d = np.asarray(info["q_d"], dtype=float)
        self.root = math.sqrt(2.0 * self.b)
        self.z2 = np.zeros(n)

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray, received: Any) -> np.ndarray:
        v2, q_remote = received["v2"], received["q"]
        u_c = (self.root * v2 - self.k2 * (q_remote - self.q_d)) / (self.k1 + self.b)  # (5.4), (5.28)
        np.subtract(v2, self.root * u_c, out=self.z2)  # v2 − z2 = √(2b) u_c
        return self.z2


def main() -> float:
    base = netrobots.preset("ch5.position_feedback")
    builtin = netrobots.simulate(base.set("setpoint.controller", {"sample_period": 1e-3}))
    python = netrobots.simulate(base.set("setpoint.controller", {"kind": "python", "sample_period": 1e-3}),
                                controllers={0: PositionFeedback()})
    assert builtin.status == python.status == "finished", (builtin.status, python.status)
    dq = float(np.max(np.abs(python.signal("q", robot=0) - builtin.signal("q", robot=0))))
    print(f"ch5.position_feedback at 1 kHz, {python.t[-1]:.0f} s: the Python controller vs the built-in "
          f"sampled one: max |Δq| = {dq:.3e} rad")
    print(f"final error |q − q_d| = {np.max(np.abs(python.error()[-1])):.3e} rad; "
          f"wall {python.wall_time:.2f} s (built-in {builtin.wall_time:.2f} s)")
    assert dq <= 1e-9, dq
    return dq


if __name__ == "__main__":
    main()
