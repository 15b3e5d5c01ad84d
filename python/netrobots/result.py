"""The result of a simulation: recorded time series as numpy arrays, status and metrics.

``netrobots.simulate(scenario)`` returns a :class:`Result`. Per-robot signals are ``"q"``,
``"qd"``, ``"X"``, ``"tau"``, ``"theta_hat"`` and the exchanged output ``"s"`` (joint space) or
``"r"`` (task space); ``"storage"`` is the theorem's storage function (one per run).

A set-point scenario (Chapter 5, a ``[setpoint]`` table) gives a :class:`SetpointResult`
instead: one robot's ``"q"``, ``"qd"``, ``"tau"`` (the torque τ_s applied to it), the controller's
``"x_c"``, ``"u_c"``, ``"y_c"``, the waves ``"v1"``, ``"z1"``, ``"z2"``, ``"v2"``, the terms of the
storage functional (``"kinetic"``, ``"potential"``, ``"channel"``, ``"total"`` = ``"storage"``,
``"dissipated_control"``, ``"dissipated_natural"``, ``"external_work"``, ``"balance"``) and the
theorems' ``bounds``.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

import numpy as np

from netrobots.errors import InvalidInput, NetRobotsError, require
from netrobots.scenario import Scenario

__all__ = ["RunRecord", "Result", "SetpointResult", "simulate", "ROBOT_SIGNALS", "SETPOINT_SIGNALS", "STORAGE_TERMS"]

ROBOT_SIGNALS = ("q", "qd", "X", "tau", "theta_hat", "signal")
_DIMS = {
    "q": "joint", "qd": "joint", "tau": "joint", "s": "joint", "X": "task", "r": "task", "theta_hat": "param",
}  # fmt: skip


class RunRecord:
    """What every result has: the scenario, the status and the run's metrics and warnings."""

    __slots__ = ("scenario", "_raw")

    scenario: Scenario
    _raw: dict[str, Any]
    t: np.ndarray

    def to_dict(self) -> dict[str, Any]:  # pragma: no cover - every result defines it
        raise NotImplementedError

    @property
    def status(self) -> str:
        """``"finished"`` or ``"diverged"`` (see ``diverged_at`` and ``reason``)."""
        return str(self._raw["status"])

    @property
    def diverged_at(self) -> float | None:
        """The time (s) at which the run was stopped as diverged, or None."""
        value = self._raw.get("diverged_at")
        return None if value is None else float(value)

    @property
    def reason(self) -> str | None:
        """Why the run was stopped, in words, or None."""
        value = self._raw.get("reason")
        return None if value is None else str(value)

    @property
    def metrics(self) -> dict[str, float]:
        """The named metrics of docs/scenario.md."""
        return {k: float(v) for k, v in self._raw.get("metrics", {}).items()}

    @property
    def warnings(self) -> list[str]:
        """Validation warnings (bypassed assumptions, gain checks) and run events."""
        return [str(w) for w in self._raw.get("warnings", [])]

    @property
    def wall_time(self) -> float:
        """Wall-clock seconds of the native run."""
        return float(self._raw.get("wall_time", float("nan")))

    def window(self, start: float, stop: float | None = None) -> np.ndarray:
        """A boolean mask of the recorded times in [start, stop]."""
        stop = self.t[-1] if stop is None else stop
        return (self.t >= start) & (self.t <= stop)

    def save_npz(self, path: str) -> None:
        """Write ``to_dict()`` to a compressed ``.npz`` file."""
        try:
            np.savez_compressed(path, **self.to_dict())
        except OSError as err:
            raise InvalidInput(f"{path}: cannot write the result: {err.strerror or err}") from None


class Result(RunRecord):
    """What ``simulate`` returns. Arrays are read-only numpy views."""

    __slots__ = ("_robots", "t", "storage", "_desired")

    def __init__(self, raw: Mapping[str, Any], scenario: Scenario) -> None:
        self.scenario = scenario
        self._raw = dict(raw)
        self.t = _frozen(np.asarray(raw["t"], dtype=float))
        t_len = self.t.shape[0]
        self._robots: list[dict[str, Any]] = []
        for i, robot in enumerate(raw["robots"]):
            rec: dict[str, Any] = {}
            for key in ROBOT_SIGNALS:
                arr = np.asarray(robot[key], dtype=float)
                if arr.ndim == 1:
                    arr = arr.reshape(t_len, -1)
                if arr.shape[0] != t_len:  # pragma: no cover - a native bug
                    raise NetRobotsError(f"robots.{i}.{key} has {arr.shape[0]} rows for {t_len} times")
                rec[key] = _frozen(arr)
            rec["signal_name"] = str(robot.get("signal_name", "s"))
            self._robots.append(rec)
        self.storage = _frozen(np.asarray(raw["storage"], dtype=float).reshape(-1))
        self._desired: np.ndarray | None = None

    # --- status -------------------------------------------------------------------------------

    @property
    def storage_name(self) -> str:
        return str(self._raw.get("storage_name", ""))

    @property
    def n_robots(self) -> int:
        return len(self._robots)

    @property
    def signal_name(self) -> str:
        """The exchanged output: ``"s"`` (joint space) or ``"r"`` (task space)."""
        return self._robots[0]["signal_name"] if self._robots else "s"

    # --- signals ------------------------------------------------------------------------------

    def signal(self, name: str, robot: int | None = None) -> np.ndarray:
        """A recorded signal: shape (T, k) for one robot (0-based), (N, T, k) stacked over robots
        (robot=None; refused when the robots' sizes differ), (T,) for ``"storage"``."""
        if name == "storage":
            if robot is not None:
                raise InvalidInput(f"robot = {robot!r}: the storage function belongs to the whole network")
            return self.storage
        key = self._key(name)
        if robot is None:
            arrays = [rec[key] for rec in self._robots]
            shapes = {a.shape for a in arrays}
            if len(shapes) > 1:
                sizes = [a.shape[1] for a in arrays]
                raise InvalidInput(
                    f"signal {name!r}: the robots' sizes differ ({sizes}); ask for one robot with robot=i"
                )
            return _frozen(np.stack(arrays)) if arrays else np.empty((0, self.t.size, 0))
        if not isinstance(robot, (int, np.integer)) or not 0 <= robot < self.n_robots:
            raise InvalidInput(f"robot = {robot!r}: expected an index 0..{self.n_robots - 1}")
        return self._robots[int(robot)][key]

    def _key(self, name: str) -> str:
        if name in ("q", "qd", "X", "tau", "theta_hat"):
            return name
        if name in ("s", "r", "signal"):
            if name != "signal" and self._robots and name != self.signal_name:
                raise InvalidInput(
                    f"signal {name!r}: this run exchanges {self.signal_name!r} "
                    f"({'joint' if self.signal_name == 's' else 'task'} space)"
                )
            return "signal"
        raise InvalidInput(
            f"signal {name!r}: expected one of q, qd, X, tau, theta_hat, {self.signal_name}, storage"
        )

    def signal_names(self) -> list[str]:
        return ["q", "qd", "X", "tau", "theta_hat", self.signal_name, "storage"]

    # --- derived errors (computed from the recorded data) ---------------------------------------

    def desired(self) -> np.ndarray:
        """q_d(t) (joint space) or X_d(t) (task space, the controller's units, as X) at the recorded times."""
        if self._desired is None:
            self._desired = _frozen(self.scenario.desired(self.t))
        return self._desired

    def _output(self, robot: int) -> np.ndarray:
        # X is recorded in the controller's units (task_scale × tip position)
        return self._robots[robot]["X" if self.scenario.space == "task" else "q"]

    def tracking_error(self, robot: int | None = None) -> np.ndarray:
        """|q_i − q_d| (joint) or |X_i − X_d| (task, controller units) per time; (N, T) for robot=None."""
        if robot is None:
            return np.stack([self.tracking_error(i) for i in range(self.n_robots)])
        return np.linalg.norm(self._output(robot) - self.desired(), axis=1)

    def sync_error(self, edge: tuple[int, int] | None = None, *, delayed: bool = False) -> np.ndarray:
        """|y_j − y_i| of edge j→i (0-based), y = q or X; for ``delayed=True`` the delay-output error
        (2.18) |s_j(t − T_ji) − s_i(t)| on the exchanged signal (NaN before t = T_ji).
        ``edge=None``: the max over edges, shape (T,)."""
        edges = self.scenario.edges() if edge is None else [edge]
        if not edges:
            return np.zeros_like(self.t)
        rows = []
        for j, i in edges:
            if delayed:
                sj, si = self._robots[j]["signal"], self._robots[i]["signal"]
                shifted = self.t - self.scenario.delay(j, i, self.t)
                late = np.column_stack([np.interp(shifted, self.t, sj[:, k]) for k in range(sj.shape[1])])
                err = np.linalg.norm(late - si, axis=1)
                err[shifted < self.t[0]] = np.nan
            else:
                err = np.linalg.norm(self._output(j) - self._output(i), axis=1)
            rows.append(err)
        stacked = np.vstack(rows)
        if edge is not None:
            return stacked[0]
        with np.errstate(all="ignore"):
            out = np.nanmax(np.where(np.isnan(stacked), -np.inf, stacked), axis=0)
        out[np.isinf(out)] = np.nan
        return out

    # --- views --------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """Flat arrays for ``np.savez``: t, storage, robot{i}_{signal}."""
        out: dict[str, Any] = {"t": self.t, "storage": self.storage}
        for i, rec in enumerate(self._robots):
            for key in ROBOT_SIGNALS:
                name = rec["signal_name"] if key == "signal" else key
                out[f"robot{i}_{name}"] = rec[key]
        return out

    def to_pandas(self, form: str = "long") -> Any:
        """A pandas DataFrame: ``form="long"`` (columns t, robot, signal, index, value; storage rows
        have robot −1) or ``"wide"`` (index t, one column per ``{signal}.{robot}.{index}``)."""
        pd: Any = require("pandas", "Result.to_pandas()")
        if form not in ("long", "wide"):
            raise InvalidInput(f"form = {form!r}: expected 'long' or 'wide'")
        columns: dict[str, np.ndarray] = {}
        for i, rec in enumerate(self._robots):
            for key in ROBOT_SIGNALS:
                name = rec["signal_name"] if key == "signal" else key
                for k in range(rec[key].shape[1]):
                    columns[f"{name}.{i}.{k}"] = rec[key][:, k]
        columns["storage"] = self.storage
        wide = pd.DataFrame(columns, index=pd.Index(self.t, name="t"))
        if form == "wide":
            return wide
        long = wide.reset_index().melt(id_vars="t", var_name="column", value_name="value")
        parts = long["column"].str.split(".", expand=True)
        if parts.shape[1] < 3:  # only storage
            parts = parts.reindex(columns=range(3))
        long["signal"] = parts[0]
        long["robot"] = pd.to_numeric(parts[1], errors="coerce").fillna(-1).astype(int)
        long["index"] = pd.to_numeric(parts[2], errors="coerce").fillna(0).astype(int)
        return long[["t", "robot", "signal", "index", "value"]]

    def to_xarray(self) -> Any:
        """An xarray Dataset over time ``t``: each signal stacked as (robot, t, joint|task|param)
        when every robot has the same size, else one variable ``{signal}_{i}`` per robot over
        (t, ``{dim}_{i}``); ``storage`` over (t,); ``attrs`` carry status and metrics."""
        xr: Any = require("xarray", "Result.to_xarray()")
        data_vars: dict[str, Any] = {"storage": (("t",), self.storage)}
        for key in ROBOT_SIGNALS:
            name = self.signal_name if key == "signal" else key
            dim = _DIMS[name]
            arrays = [rec[key] for rec in self._robots]
            if arrays and len({a.shape for a in arrays}) == 1:
                data_vars[name] = (("robot", "t", dim), np.stack(arrays))
            else:
                for i, arr in enumerate(arrays):
                    data_vars[f"{name}_{i}"] = (("t", f"{dim}_{i}"), arr)
        attrs: dict[str, Any] = {"scenario": self.scenario.name, "status": self.status}
        attrs.update({f"metric_{k}": v for k, v in self.metrics.items()})
        if self.diverged_at is not None:
            attrs["diverged_at"] = self.diverged_at
        coords = {"t": self.t, "robot": np.arange(self.n_robots)}
        return xr.Dataset(data_vars, coords=coords, attrs=attrs)

    def __repr__(self) -> str:
        extra = f", diverged_at={self.diverged_at:.4g}" if self.diverged_at is not None else ""
        return (
            f"Result({self.scenario.name!r}, status={self.status!r}{extra}, "
            f"robots={self.n_robots}, samples={self.t.size})"
        )

SETPOINT_SIGNALS = ("q", "qd", "tau", "x_c", "u_c", "y_c", "v1", "z1", "z2", "v2")
STORAGE_TERMS = ("kinetic", "potential", "channel", "total", "dissipated_control", "dissipated_natural",
                 "external_work", "balance")  # fmt: skip
# the storage functional each architecture's theorem uses (docs/scenario.md)
_STORAGE_NAMES = {"direct": "direct", "scattering": "5.6-5.7", "rate_scaled": "5.26",
                  "position_feedback": "theorem-5.3"}  # fmt: skip

class SetpointResult(RunRecord):
    """What ``simulate`` returns for a set-point (Chapter 5) scenario. Arrays are read-only.

    ``signal(name)``: (T, n) for ``SETPOINT_SIGNALS``, (T,) for ``STORAGE_TERMS`` and ``"storage"``
    (the theorem's functional, = ``"total"``). ``bounds`` is the dict of the sufficient conditions
    (``T_M``, ``round_trip``, ``K2_max_thm_5_3``, ``K2_max_cor_5_1``, ``B_n_min_cor_5_1``,
    ``d_max_5_24``, ``predicted_final_q``, ``violations``, …)."""

    __slots__ = ("t", "_signals", "_storage", "q_d")

    def __init__(self, raw: Mapping[str, Any], scenario: Scenario) -> None:
        self.scenario = scenario
        self._raw = dict(raw)
        self.t = _frozen(np.asarray(raw["t"], dtype=float))
        t_len = self.t.shape[0]
        self._signals: dict[str, np.ndarray] = {}
        for key in SETPOINT_SIGNALS:
            arr = np.asarray(raw[key], dtype=float)
            if arr.ndim == 1:
                arr = arr.reshape(t_len, -1)
            if arr.shape[0] != t_len:  # pragma: no cover - a native bug
                raise NetRobotsError(f"{key} has {arr.shape[0]} rows for {t_len} times")
            self._signals[key] = _frozen(arr)
        self._storage = {k: _frozen(np.asarray(raw["storage"][k], dtype=float).reshape(-1)) for k in STORAGE_TERMS}
        self.q_d = _frozen(np.asarray(raw["q_d"], dtype=float))

    # --- status -------------------------------------------------------------------------------

    @property
    def bounds(self) -> dict[str, Any]:
        return copy.deepcopy(dict(self._raw["bounds"]))

    @property
    def architecture(self) -> str:
        return str(self._raw["architecture"])

    @property
    def storage_name(self) -> str:
        """The theorem's functional: ``"5.6-5.7"`` (Thm 5.1), ``"5.26"`` (Thm 5.2),
        ``"theorem-5.3"`` (Thm 5.3), ``"direct"`` (no theorem)."""
        return _STORAGE_NAMES.get(self.architecture, self.architecture)

    @property
    def storage(self) -> np.ndarray:
        return self._storage["total"]

    @property
    def n_robots(self) -> int:
        return 1

    # --- signals ------------------------------------------------------------------------------

    def signal(self, name: str) -> np.ndarray:
        """A recorded signal: (T, n) for q, qd, tau, x_c, u_c, y_c, v1, z1, z2, v2; (T,) for a
        storage term or ``"storage"``."""
        if name in self._signals:
            return self._signals[name]
        if name == "storage":
            return self.storage
        if name in self._storage:
            return self._storage[name]
        raise InvalidInput(f"signal {name!r}: expected one of {', '.join(self.signal_names())}")

    def signal_names(self) -> list[str]:
        return [*SETPOINT_SIGNALS, "storage", *STORAGE_TERMS]

    def desired(self) -> np.ndarray:
        """q_d at the recorded times, shape (T, n)."""
        return _frozen(np.broadcast_to(self.q_d, (self.t.size, self.q_d.size)))

    def error(self) -> np.ndarray:
        """|q(t) − q_d| (Euclidean) per recorded time."""
        return np.asarray(np.linalg.norm(self._signals["q"] - self.q_d, axis=1), dtype=float)

    # --- views --------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """Flat arrays for ``np.savez``: t, q_d, every signal and storage term."""
        out: dict[str, Any] = {"t": self.t, "q_d": self.q_d}
        out.update(self._signals)
        out.update({f"storage_{k}": v for k, v in self._storage.items()})
        return out

    def to_pandas(self, form: str = "long") -> Any:
        """A pandas DataFrame: ``form="wide"`` (index t, columns ``{signal}.{joint}`` and the storage
        terms) or ``"long"`` (columns t, signal, index, value; storage terms have index 0)."""
        pd: Any = require("pandas", "SetpointResult.to_pandas()")
        if form not in ("long", "wide"):
            raise InvalidInput(f"form = {form!r}: expected 'long' or 'wide'")
        columns: dict[str, np.ndarray] = {}
        for key, arr in self._signals.items():
            for k in range(arr.shape[1]):
                columns[f"{key}.{k}"] = arr[:, k]
        columns.update(self._storage)
        wide = pd.DataFrame(columns, index=pd.Index(self.t, name="t"))
        if form == "wide":
            return wide
        long = wide.reset_index().melt(id_vars="t", var_name="column", value_name="value")
        parts = long["column"].str.split(".", expand=True).reindex(columns=range(2))
        long["signal"] = parts[0]
        long["index"] = pd.to_numeric(parts[1], errors="coerce").fillna(0).astype(int)
        return long[["t", "signal", "index", "value"]]

    def __repr__(self) -> str:
        extra = f", diverged_at={self.diverged_at:.4g}" if self.diverged_at is not None else ""
        return (
            f"SetpointResult({self.scenario.name!r}, {self.architecture}, status={self.status!r}{extra}, "
            f"samples={self.t.size})"
        )

def _frozen(arr: np.ndarray) -> np.ndarray:
    arr = np.ascontiguousarray(arr)
    arr.setflags(write=False)
    return arr


def simulate(scenario: Scenario | Mapping[str, Any]) -> Result | SetpointResult:
    """Run a scenario (a :class:`Scenario` or a dict) with the native engine: a
    :class:`Result`, or a :class:`SetpointResult` for a set-point (Chapter 5) scenario."""
    from netrobots.scenario import _native_fn

    if not isinstance(scenario, Scenario):
        scenario = Scenario(scenario)
    if scenario.is_setpoint:
        return SetpointResult(_native_fn("simulate_setpoint")(scenario.to_dict()), scenario)
    if "teleop" in scenario.to_dict():  # Chapter 4: a TeleopResult (netrobots._teleop)
        from netrobots._teleop import TeleopResult

        return TeleopResult(_native_fn("simulate_teleop")(scenario.to_dict()), scenario)  # type: ignore[return-value]
    raw = _native_fn("simulate")(scenario.to_dict())
    return Result(raw, scenario)
