"""Type stubs of the native core (``netrobots._native``)."""

from collections.abc import Callable, Sequence
from typing import TypeAlias, final

import numpy as np
import numpy.typing as npt
from typing_extensions import disjoint_base

_ArrayLike: TypeAlias = npt.ArrayLike
_FloatArray: TypeAlias = npt.NDArray[np.float64]

__version__: str
MAX_DOF: int

@disjoint_base
class RobotModel:
    """An Euler–Lagrange robot model: ``M(q) q̈ + C(q, q̇) q̇ + g(q) = τ``."""

    @property
    def dof(self) -> int: ...
    @property
    def task_dim(self) -> int: ...
    @property
    def n_links(self) -> int: ...
    @property
    def n_params(self) -> int: ...
    @property
    def param_names(self) -> list[str]: ...
    @property
    def link_lengths(self) -> list[float]: ...
    def params(self) -> _FloatArray: ...
    def mass_matrix(self, q: _ArrayLike) -> _FloatArray: ...
    def coriolis(self, q: _ArrayLike, qd: _ArrayLike) -> _FloatArray: ...
    def gravity(self, q: _ArrayLike) -> _FloatArray: ...
    def regressor(self, q: _ArrayLike, qd: _ArrayLike, v: _ArrayLike, a: _ArrayLike) -> _FloatArray: ...
    def inverse_dynamics(
        self, q: _ArrayLike, qd: _ArrayLike, v: _ArrayLike, a: _ArrayLike
    ) -> _FloatArray: ...
    def forward_dynamics(self, q: _ArrayLike, qd: _ArrayLike, tau: _ArrayLike) -> _FloatArray: ...
    def energy(self, q: _ArrayLike, qd: _ArrayLike) -> tuple[float, float]: ...
    def fk(self, q: _ArrayLike, link: int | None = None, at: float | None = None) -> _FloatArray: ...
    def jacobian(
        self, q: _ArrayLike, link: int | None = None, at: float | None = None
    ) -> _FloatArray: ...
    def jacobian_dot(
        self, q: _ArrayLike, qd: _ArrayLike, link: int | None = None, at: float | None = None
    ) -> _FloatArray: ...
    def manipulability(self, q: _ArrayLike) -> float: ...
    def manipulability_gradient(self, q: _ArrayLike) -> _FloatArray: ...
    def det_jjt_gradient(self, q: _ArrayLike) -> _FloatArray: ...

@final
class PlanarArm(RobotModel):
    """An n-link planar revolute arm (SI units, relative joint angles)."""

    def __new__(
        cls,
        lengths: Sequence[float] | _ArrayLike,
        masses: Sequence[float] | _ArrayLike,
        inertias: Sequence[float] | _ArrayLike,
        *,
        com: Sequence[float] | _ArrayLike | None = None,
        gravity: float | None = None,
        gravity_direction: Sequence[float] | _ArrayLike | None = None,
    ) -> PlanarArm: ...

@final
class Omni(RobotModel):
    """The PHANToM Omni's three actuated joints (g, m, s: torques in mN·m)."""

    def __new__(
        cls,
        *,
        l1: float | None = None,
        l2: float | None = None,
        m2: float | None = None,
        m3: float | None = None,
        com2: float | None = None,
        com3: float | None = None,
        inertia1: Sequence[float] | _ArrayLike | None = None,
        inertia2: Sequence[float] | _ArrayLike | None = None,
        inertia3: Sequence[float] | _ArrayLike | None = None,
        gravity: float | None = None,
    ) -> Omni: ...
    @staticmethod
    def appendix_b() -> Omni: ...

def validate_scenario(data: dict[str, object]) -> dict[str, object]:
    """Checks a scenario dict (docs/scenario.md); returns it with every default filled in.

    Raises ``netrobots.InvalidInput`` with ``"path: value: reason"``.
    """
    ...

def simulate(data: dict[str, object]) -> dict[str, object]:
    """Validates and runs a scenario dict with the GIL released (Ctrl-C raises KeyboardInterrupt).

    Returns ``{"t": (T,), "robots": [{"q": (T,n), "qd": (T,n), "X": (T,m), "tau": (T,n),
    "theta_hat": (T,p), "signal": (T,k), "signal_name": "s"|"r"}, ...], "storage": (T,),
    "storage_name": str, "status": "finished"|"diverged", "diverged_at": float|None,
    "reason": str|None, "metrics": dict[str, float], "warnings": list[str],
    "wall_time": float, "steps": int}``.
    """
    ...

def validate_setpoint(data: dict[str, object]) -> dict[str, object]:
    """Checks a set-point (Chapter 5) scenario dict (docs/scenario.md, "Set-point scenarios");
    returns it with every default filled in.

    Raises ``netrobots.InvalidInput`` with ``"path: value: reason"``.
    """
    ...

def simulate_setpoint(data: dict[str, object]) -> dict[str, object]:
    """Validates and runs a set-point scenario dict with the GIL released.

    Returns ``{"t": (T,), "q", "qd", "tau", "x_c", "u_c", "y_c", "v1", "z1", "z2", "v2": (T,n),
    "storage": {"kinetic", "potential", "channel", "total", "dissipated_control",
    "dissipated_natural", "external_work", "balance": (T,)}, "status": "finished"|"diverged",
    "diverged_at": float|None, "reason": str|None, "bounds": dict, "metrics": dict[str, float],
    "architecture": str, "q_d": (n,), "warnings": list[str], "wall_time": float, "steps": int,
    "breaking_points": int}``.
    """
    ...

@final
class Graph:
    """A directed weighted communication graph on agents 1..n (Appendix A)."""

    def __new__(cls, n: int, edges: Sequence[tuple[int, int, float]]) -> Graph: ...
    @staticmethod
    def from_laplacian(laplacian: Sequence[Sequence[float]] | _ArrayLike) -> Graph: ...
    @staticmethod
    def from_adjacency(adjacency: Sequence[Sequence[float]] | _ArrayLike) -> Graph: ...
    @property
    def n(self) -> int: ...
    def edges(self) -> list[tuple[int, int, float]]: ...
    def laplacian(self) -> _FloatArray: ...
    def is_balanced(self) -> bool: ...
    def is_strongly_connected(self) -> bool: ...
    def left_null_vector(self) -> _FloatArray: ...
    def edges_table(self) -> dict[str, dict[str, float]]: ...

def sweep_chunk(
    base: dict[str, object],
    runs: list[list[tuple[str, object]]],
    threads: int | None = None,
    *,
    seed: int = 0,
    indices: list[int] | None = None,
    trace_every: int | None = None,
    progress: Callable[[int], object] | None = None,
) -> list[dict[str, object]]:
    """Runs a chunk of a sweep (``netrobots.sweep`` drives it): each run applies its
    ``(path, value)`` assignments to a copy of ``base``, validates and simulates it, keeping only
    metrics. Runs go in parallel on a pool of ``threads`` (None: one per core) with the GIL
    released; Ctrl-C cancels the rest and raises KeyboardInterrupt; ``progress(k)`` is called with
    the number of runs finished since its last call. Run ``k`` has index ``indices[k]``
    (default ``k``) and seed ``splitmix64``-derived from ``(seed, index)``.

    Returns, in the order of ``runs``, ``{"index": int, "seed": int, "status": "finished" |
    "diverged" | "invalid: …" | "error: …" | "cancelled", "diverged_at": float | None,
    "reason": str | None, "metrics": dict[str, float], "warnings": list[str], "steps": int,
    "wall_time": float, "trace": None | {"t": (T,), "storage": (T,), "q": [(T*n,), ...]}}``.
    """
    ...

def validate_teleop(data: dict[str, object]) -> dict[str, object]:
    """Checks a teleoperation (Chapter 4, ``[teleop]`` table) scenario dict; returns it with every
    default filled in (``q0``, ``qd0``, ``base``, ``theta0`` in the canonical ordering, ...).

    Raises ``netrobots.InvalidInput`` with ``"path: value: reason"``.
    """
    ...

def simulate_teleop(data: dict[str, object]) -> dict[str, object]:
    """Validates and runs a teleoperation scenario dict with the GIL released (Ctrl-C raises
    KeyboardInterrupt).

    Returns ``{"t": (T,), "q1", "qd1", "tau1", "s1": (T,n1), "q2", "qd2", "tau2", "s2": (T,n2),
    "x1", "x2", "xd1", "xd2", "f1", "f2", "e1", "e2", "ed1", "ed2": (T,m), "theta_hat1": (T,p1),
    "theta_hat2": (T,p2), "manipulability_slave", "manipulability_master", "min_clearance": (T,),
    "storage": {"thm_4_1", "thm_4_2", "thm_4_3": (T,)}, "storage_name": str,
    "status": "finished"|"diverged", "diverged_at": float|None, "reason": str|None,
    "gains": {"lambda", "k_r", "t_bar": float, "theorem_4_2": dict|None,
    "inequality_4_29": dict|None, "theorem_4_3": dict, "warnings": list[str]},
    "metrics": dict[str, float], "warnings": list[str], "wall_time": float}``.
    """
    ...
