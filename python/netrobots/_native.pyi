"""Type stubs of the native core (``netrobots._native``)."""

from collections.abc import Sequence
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
