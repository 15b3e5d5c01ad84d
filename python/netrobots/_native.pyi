"""Type stubs of the native core (``netrobots._native``)."""

from collections.abc import Callable, Sequence
from typing import Any, Literal, TypeAlias, TypedDict, final, type_check_only

import numpy as np
import numpy.typing as npt
from typing_extensions import disjoint_base

_ArrayLike: TypeAlias = npt.ArrayLike
_FloatArray: TypeAlias = npt.NDArray[np.float64]

__version__: str
MAX_DOF: int
MAX_DEPTH: int
MAX_THREADS: int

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

# --- one pipeline for every chapter: validate -> simulate -> RunDict ------------------------

_Kind: TypeAlias = Literal["network", "teleop", "setpoint"]
_RunStatus: TypeAlias = Literal["finished", "diverged", "cancelled", "failed"]
_OutcomeStatus: TypeAlias = Literal["finished", "diverged", "invalid", "cancelled", "error"]

@type_check_only
class SignalDict(TypedDict):
    """One recorded signal: ``data`` is (T, k), or (T,) for one number per sample."""

    name: str
    robot: int | None
    unit: str
    data: _FloatArray

@type_check_only
class RunInfo(TypedDict, total=False):
    """The chapter's extras: ``signal_name`` (network: ``"s"`` joint space, ``"r"`` task space);
    ``gains`` (teleop: the checks of Theorems 4.2, 4.3 and (4.29)); ``bounds``, ``architecture``,
    ``q_d``, ``breaking_points`` (setpoint)."""

    signal_name: Literal["s", "r"]
    gains: dict[str, Any]
    bounds: dict[str, Any]
    architecture: str
    q_d: list[float]
    breaking_points: int

@type_check_only
class RunDict(TypedDict):
    """What ``simulate`` returns, the same keys for every chapter."""

    kind: _Kind
    t: _FloatArray
    signals: list[SignalDict]
    storage_name: str
    status: _RunStatus
    diverged_at: float | None
    reason: str | None
    stopped_at: float
    metrics: dict[str, float]
    warnings: list[str]
    steps: int
    wall_time: float
    info: RunInfo

@type_check_only
class SweepTrace(TypedDict):
    """A thinned record of one sweep run: (S,) times and storage, each robot's (S, n_i) q."""

    t: _FloatArray
    storage: _FloatArray
    q: list[_FloatArray]

@type_check_only
class SweepOutcome(TypedDict):
    """One run of ``sweep_chunk``: its metrics and status, the message in ``reason`` (for
    ``"invalid"`` and ``"error"`` too)."""

    index: int
    seed: int
    status: _OutcomeStatus
    diverged_at: float | None
    reason: str | None
    metrics: dict[str, float]
    warnings: list[str]
    steps: int
    wall_time: float
    trace: SweepTrace | None

@final
class Validated:
    """A scenario document read once, its kind decided once and every field checked
    (``validate``); ``simulate`` and ``sweep_chunk`` take it instead of the dict. Picklable (by
    its document)."""

    @property
    def kind(self) -> _Kind: ...
    @property
    def warnings(self) -> list[str]: ...
    def normalized(self) -> dict[str, Any]:
        """The document with every default filled in."""
        ...
    def expanded(self) -> dict[str, Any]:
        """The normalized document with a generated ``[network]`` written out as its robots and
        edges (otherwise the normalized document)."""
        ...
    def document(self) -> dict[str, Any]:
        """The document as given."""
        ...

@final
class CancelFlag:
    """A thread-safe flag that stops a run (or a sweep chunk) at its next check, every 0.5
    simulated s; set it from another thread or from a ``progress`` callback."""

    def __new__(cls) -> CancelFlag: ...
    def set(self) -> None: ...
    def clear(self) -> None: ...
    def is_set(self) -> bool: ...

def validate(data: dict[str, Any]) -> Validated:
    """Reads a scenario document once, decides its kind and checks every field
    (docs/scenario.md). Raises ``netrobots.InvalidInput`` with ``path``, ``value``, ``reason``."""
    ...

def assign(doc: dict[str, Any], defaults: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    """``doc`` with the field at ``path`` set to ``value``: the one assignment rule of
    ``Scenario.set`` and of sweeps (every segment but the last names a table or array of ``doc``
    or of ``defaults``, the normalized document; a scalar gain addressed element-wise is
    expanded; indices must exist). Raises ``netrobots.InvalidInput`` naming the path."""
    ...

def simulate(
    doc: dict[str, Any] | Validated,
    *,
    cancel: CancelFlag | None = None,
    progress: Callable[[float], object] | None = None,
    controllers: dict[int, Any] | None = None,
) -> RunDict:
    """Runs a scenario (validating a dict first) with the GIL released. Every 0.5 simulated s it
    checks Ctrl-C and ``cancel`` and calls ``progress(t)``. A set ``cancel`` stops the run with
    status ``"cancelled"`` and what was recorded so far; Ctrl-C raises ``KeyboardInterrupt``
    whose ``partial`` is that RunDict. A fault of the engine raises ``netrobots.SimulationError``.
    ``controllers``: ``{robot index: object}`` for the ``kind = "python"`` controllers, each
    called with the GIL taken at its samples; one that fails raises
    ``netrobots.ControllerError`` from its exception, ``t`` the sample time and ``partial`` the
    RunDict (status ``"failed"``)."""
    ...

def sweep_chunk(
    base: dict[str, Any],
    runs: list[list[tuple[str, object]]],
    threads: int | None = None,
    *,
    seed: int = 0,
    indices: list[int] | None = None,
    trace_every: int | None = None,
    progress: Callable[[int], object] | None = None,
    controllers: dict[int, Any] | None = None,
) -> list[SweepOutcome]:
    """Runs a chunk of a sweep (``netrobots.sweep`` drives it): each run applies its
    ``(path, value)`` assignments to a copy of ``base``, validates and simulates it, keeping only
    metrics (and, with ``trace_every``, every ``trace_every``-th recorded sample of t, storage
    and q). Runs go in parallel on a pool of ``threads`` (None: one per core) with the GIL
    released; Ctrl-C cancels the rest and raises KeyboardInterrupt; ``progress(k)`` is called with
    the number of runs finished since its last call; ``controllers`` (``{robot index:
    object}``): every run gets its own ``copy.deepcopy`` of each. Run ``k`` has index ``indices[k]``
    (default ``k``) and seed ``splitmix64``-derived from ``(seed, index)``. Returns the outcomes
    in the order of ``runs``."""
    ...
