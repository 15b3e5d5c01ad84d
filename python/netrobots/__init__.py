"""netrobots: simulation of networked robotic systems with communication delays.

The robot models and the simulation engine live in a Rust core (``netrobots._native``); this
package holds scenarios (:class:`Scenario`, TOML), the presets of the dissertation
(:func:`preset`, :func:`list_presets`), results (:func:`simulate` → :class:`Result`, the same for
every chapter; :meth:`Result.save_npz` / :func:`load`, :meth:`Result.save_mat` for MATLAB), plots
and animations: :func:`animate` ``(result, "arms.gif", fps=20, speed=1.0)``
draws the robots moving into a GIF (Pillow) or an MP4 (ffmpeg), in real time by default —
``speed`` is simulated seconds per second of video (2: twice as fast), ``fps`` frames per second,
so a run of D simulated seconds makes ``floor(D · fps / speed) + 1`` frames.
The robot models:

>>> import netrobots
>>> arm = netrobots.PlanarArm([1.0, 1.0], [1.0, 1.0], [0.01, 0.01])
>>> arm.params().round(3).tolist()
[1.52, 0.5, 0.26, 1.5, 0.5]
"""

from __future__ import annotations

from netrobots._native import MAX_DOF, CancelFlag, Graph, Omni, PlanarArm, RobotModel, __version__
from netrobots._presets import list_presets, preset
from netrobots.plotting.animation import animate
from netrobots.errors import ControllerError, FieldError, InvalidInput, MissingDependency, NetRobotsError, SimulationError
from netrobots.result import Result, SignalInfo, load, simulate
from netrobots.scenario import Scenario
from netrobots.stability import stability_map
from netrobots.sweep import grid, log_uniform, normal, sweep, truncated_normal, uniform

__all__ = [
    "MAX_DOF",
    "CancelFlag",
    "ControllerError",
    "FieldError",
    "Graph",
    "InvalidInput",
    "MissingDependency",
    "NetRobotsError",
    "Omni",
    "PlanarArm",
    "Result",
    "RobotModel",
    "Scenario",
    "SignalInfo",
    "SimulationError",
    "__version__",
    "animate",
    "list_presets",
    "load",
    "models",
    "preset",
    "simulate",
    "stability_map",
    "sweep", "grid", "uniform", "log_uniform", "normal", "truncated_normal",
]


def models() -> dict[str, type[RobotModel]]:
    """The robot model classes, by name."""
    return {"PlanarArm": PlanarArm, "Omni": Omni}
