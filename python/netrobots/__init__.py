"""netrobots: simulation of networked robotic systems with communication delays.

The robot models live in a Rust core (``netrobots._native``); this package re-exports them:

>>> import netrobots
>>> arm = netrobots.PlanarArm([1.0, 1.0], [1.0, 1.0], [0.01, 0.01])
>>> arm.params().round(3).tolist()
[1.52, 0.5, 0.26, 1.5, 0.5]
"""

from __future__ import annotations

from netrobots._native import MAX_DOF, Omni, PlanarArm, RobotModel, __version__
from netrobots.errors import InvalidInput, NetRobotsError

__all__ = [
    "MAX_DOF",
    "InvalidInput",
    "NetRobotsError",
    "Omni",
    "PlanarArm",
    "RobotModel",
    "__version__",
    "models",
]


def models() -> dict[str, type[RobotModel]]:
    """The robot model classes, by name."""
    return {"PlanarArm": PlanarArm, "Omni": Omni}
