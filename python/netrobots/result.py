"""The result of a simulation, one class for every chapter: recorded time series as read-only
numpy arrays, the status, the metrics and the chapter's extras.

``netrobots.simulate(scenario)`` returns a :class:`Result`. Its signals are named, belong to a
robot (counted from 0 in every chapter; in Chapter 4 the master is robot 0 and the slave robot 1)
or to the whole run, and carry a unit (``signal_info``):

- network (Chapters 2–3), each robot: ``q`` (rad), ``qd``, ``X`` (task position as the
  controller sees it, task_scale × tip), ``tau``, ``theta_hat`` and the exchanged ``s`` (joint
  space) or ``r`` (task space); the run: ``storage``.
- teleop (Chapter 4), each robot: ``q``, ``qd``, ``X``, ``Xd`` (tip position and velocity, world
  frame), ``tau``, ``F`` (robot 0: the human's force on the master; robot 1: the slave's force on
  the environment), ``theta_hat``, ``s`` (4.7), ``e``, ``ed`` (4.3), ``manipulability``; robot 1:
  ``min_clearance``; the run: ``storage`` and ``storage.thm_4_1`` … ``storage.thm_4_3``.
- setpoint (Chapter 5), robot 0: ``q``, ``qd``, ``tau`` (τ_s); the run: the controller's
  ``x_c``, ``u_c``, ``y_c``, the waves ``v1``, ``z1``, ``z2``, ``v2``, ``storage`` (the theorem's
  total) and its terms ``storage.kinetic``, ``storage.potential``, ``storage.channel``,
  ``storage.dissipated_control``, ``storage.dissipated_natural``, ``storage.external_work``,
  ``storage.balance``.

``signal(name, robot=i)`` is robot i's (T, k) array ((T,) for one number per sample);
``signal(name)`` stacks a robot signal over the robots that have it, (N, T, k), and returns a
signal of the run as it is. The chapter's extras exist only where they mean something (elsewhere
they raise :class:`~netrobots.InvalidInput` naming the kind that has them): network
``signal_name``, ``desired()``, ``tracking_error()``, ``sync_error()``; setpoint ``bounds``,
``architecture``, ``q_d``, ``desired()``, ``error()``; teleop ``gains``, ``norm()``.
"""

from __future__ import annotations

import copy
import json
import os
import re
import zipfile
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, Literal, TypedDict

import numpy as np

from netrobots import _native
from netrobots.errors import ControllerError, InvalidInput, SimulationError, require
from netrobots.scenario import Kind, Scenario

if TYPE_CHECKING:
    from netrobots._native import RunDict

__all__ = ["NPZ_META", "Kind", "Result", "SignalInfo", "Status", "load", "simulate"]

Status = Literal["finished", "diverged", "cancelled", "failed"]
NPZ_META = "_netrobots"
"""The entry of a ``save_npz`` file that holds everything but the arrays (JSON text, a 0-d array)."""
_NPZ_FORMAT = 1
_KIND_WORDS = {"network": "network (Chapters 2–3)", "teleop": "teleop (Chapter 4)", "setpoint": "setpoint (Chapter 5)"}


class SignalInfo(TypedDict):
    """What ``Result.signal_info(name)`` tells about a signal.

    ``robots``: the robots that have it (None for a signal of the whole run); ``columns``: the
    number of columns k of each of those robots' (T, k) arrays, in the order of ``robots`` (one
    entry for a signal of the run), 0 for one number per sample (shape (T,))."""

    name: str
    robots: list[int] | None
    unit: str
    columns: list[int]


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr = np.ascontiguousarray(arr, dtype=float)
    arr.setflags(write=False)
    return arr


def _columns(arr: np.ndarray) -> int:
    return 0 if arr.ndim == 1 else int(arr.shape[1])


class Result:
    """What ``simulate`` returns, for every chapter. Arrays are read-only numpy arrays.

    Views: ``to_pandas``, ``to_xarray`` (units in ``attrs``); files: ``save_npz`` (read back by
    :func:`netrobots.load`), ``save_mat`` (MATLAB)."""

    __slots__ = ("scenario", "t", "_raw", "_signals", "_units", "_stacked")

    scenario: Scenario
    t: np.ndarray

    def __init__(self, raw: RunDict, scenario: Scenario) -> None:
        self.scenario = scenario
        self._raw = raw
        self.t = _frozen(np.asarray(raw["t"], dtype=float).reshape(-1))
        n_t = self.t.shape[0]
        # name -> {robot (None: the run) -> array}, in record order
        self._signals: dict[str, dict[int | None, np.ndarray]] = {}
        self._units: dict[str, str] = {}
        self._stacked: dict[str, np.ndarray] = {}
        for sig in raw["signals"]:
            name, robot = str(sig["name"]), sig["robot"]
            arr = np.asarray(sig["data"], dtype=float)
            if arr.ndim not in (1, 2) or arr.shape[0] != n_t:
                raise SimulationError(f"signal {name!r} (robot {robot}) has shape {arr.shape} for {n_t} recorded times")
            entry = self._signals.setdefault(name, {})
            if robot in entry or (entry and (robot is None) != (None in entry)):
                raise SimulationError(f"signal {name!r} recorded twice for robot {robot}")
            entry[None if robot is None else int(robot)] = _frozen(arr)
            self._units[name] = str(sig["unit"])

    # --- status -------------------------------------------------------------------------------

    @property
    def kind(self) -> Kind:
        """``"network"`` (Chapters 2–3), ``"teleop"`` (Chapter 4) or ``"setpoint"`` (Chapter 5)."""
        return self._raw["kind"]

    @property
    def status(self) -> Status:
        """``"finished"``, ``"diverged"`` (see ``diverged_at``, ``reason``), ``"cancelled"``
        (a cancel flag or Ctrl-C; the arrays hold what was recorded up to ``stopped_at``) or
        ``"failed"`` (a controller written in Python failed: the partial result of a
        :class:`~netrobots.ControllerError`, ``reason`` says why)."""
        return self._raw["status"]

    @property
    def diverged_at(self) -> float | None:
        """The time (s) at which the run was stopped as diverged, or None."""
        value = self._raw["diverged_at"]
        return None if value is None else float(value)

    @property
    def reason(self) -> str | None:
        """Why the run diverged or was cancelled, in words, or None."""
        value = self._raw["reason"]
        return None if value is None else str(value)

    @property
    def stopped_at(self) -> float:
        """The last simulated time reached (s): ``t_final`` unless stopped early."""
        return float(self._raw["stopped_at"])

    @property
    def metrics(self) -> dict[str, float]:
        """The chapter's named metrics (docs/scenario.md)."""
        return {str(k): float(v) for k, v in self._raw["metrics"].items()}

    @property
    def metric_units(self) -> dict[str, str]:
        """The unit of each metric (``""``: none known, ``"1"``: a ratio), derived from the
        units of the signals it measures (:func:`netrobots.units.metric_units`)."""
        from netrobots.units import metric_units

        signal_name = self._raw["info"].get("signal_name") if self.kind == "network" else None
        known = metric_units(self.kind, self._units, signal_name)
        return {name: known.get(name, "") for name in self.metrics}

    @property
    def warnings(self) -> list[str]:
        """Validation warnings (bypassed assumptions, gain checks) and run events."""
        return [str(w) for w in self._raw["warnings"]]

    @property
    def steps(self) -> int:
        """Integration steps taken (t_final / dt on a plain grid, more with breaking points)."""
        return int(self._raw["steps"])

    @property
    def wall_time(self) -> float:
        """Wall-clock seconds of the native run."""
        return float(self._raw["wall_time"])

    @property
    def info(self) -> dict[str, Any]:
        """The chapter's extras as the engine returned them (a copy)."""
        return copy.deepcopy(dict(self._raw["info"]))

    @property
    def n_robots(self) -> int:
        """The number of robots that have signals."""
        robots = [r for entry in self._signals.values() for r in entry if r is not None]
        return 1 + max(robots) if robots else 0

    @property
    def storage_name(self) -> str:
        """The theorem's storage functional (``"2.21"``, ``"3.16-delayed"``, ``"thm_4_2"``,
        ``"5.6-5.7"``, …), recorded as the signal ``"storage"``."""
        return str(self._raw["storage_name"])

    @property
    def storage(self) -> np.ndarray:
        """The theorem's storage functional over time, (T,): ``signal("storage")``."""
        return self.signal("storage")

    @property
    def storage_terms(self) -> dict[str, np.ndarray]:
        """The ``storage.*`` signals by name without the prefix (Chapter 5's terms, Chapter 4's
        functionals of each theorem); empty when the run records none."""
        return {name[len("storage."):]: entry[None] for name, entry in self._signals.items()
                if name.startswith("storage.") and None in entry}  # fmt: skip

    # --- signals ------------------------------------------------------------------------------

    def signal_names(self) -> list[str]:
        """Every recorded signal's name, once each, in record order."""
        return list(self._signals)

    def _entry(self, name: str) -> dict[int | None, np.ndarray]:
        entry = self._signals.get(name) if isinstance(name, str) else None
        if entry is None:
            raise InvalidInput(
                path="name", value=repr(name),
                reason=f"no such signal in this {self.kind} run; expected one of {', '.join(self._signals)}",
            )  # fmt: skip
        return entry

    def signal_info(self, name: str) -> SignalInfo:
        """The signal's robots (None for a signal of the run), unit and columns per robot."""
        entry = self._entry(name)
        robots = None if None in entry else [r for r in entry if r is not None]
        return SignalInfo(name=name, robots=robots, unit=self._units[name],
                          columns=[_columns(a) for a in entry.values()])  # fmt: skip

    def signal(self, name: str, robot: int | None = None) -> np.ndarray:
        """A recorded signal: robot ``robot``'s (T, k) array, or (T,) for one number per sample;
        with ``robot=None`` a robot signal stacked over the robots that have it, (N, T, k)
        (refused when their sizes differ), or a signal of the whole run, (T, k) or (T,)."""
        entry = self._entry(name)
        if None in entry:
            if robot is not None:
                raise InvalidInput(
                    path="robot", value=repr(robot),
                    reason=f"{name!r} is a signal of the whole run: ask for it without robot",
                )  # fmt: skip
            return entry[None]
        if robot is None:
            stacked = self._stacked.get(name)
            if stacked is None:
                arrays = list(entry.values())
                if len({a.shape for a in arrays}) > 1:
                    sizes = ", ".join(f"robot {r}: {_columns(a)}" for r, a in entry.items())
                    raise InvalidInput(
                        path="robot", value="None",
                        reason=f"the robots' sizes of {name!r} differ ({sizes}): ask for one robot with robot=i",
                    )  # fmt: skip
                stacked = self._stacked[name] = _frozen(np.stack(arrays))
            return stacked
        if isinstance(robot, (int, np.integer)) and not isinstance(robot, bool) and int(robot) in entry:
            return entry[int(robot)]
        have = [r for r in entry if r is not None]
        raise InvalidInput(path="robot", value=repr(robot), reason=f"{name!r} is recorded for robots {have}")

    def window(self, start: float, stop: float | None = None) -> np.ndarray:
        """A boolean mask of the recorded times in [start, stop] (stop: the last time)."""
        end = self.t[-1] if stop is None else stop
        return np.asarray((self.t >= start) & (self.t <= end))

    # --- views --------------------------------------------------------------------------------

    def _items(self) -> list[tuple[str, int | None, np.ndarray]]:
        return [(name, robot, arr) for name, entry in self._signals.items() for robot, arr in entry.items()]

    def to_dict(self) -> dict[str, Any]:
        """Flat arrays for ``np.savez``: ``t``, ``{name}`` for a signal of the run and
        ``{name}.{robot}`` for a robot's."""
        out: dict[str, Any] = {"t": self.t}
        for name, robot, arr in self._items():
            out[name if robot is None else f"{name}.{robot}"] = arr
        return out

    def save_npz(self, path: str | os.PathLike[str]) -> None:
        """Write the result to an ``.npz`` file: the arrays of ``to_dict()`` (``t``, ``{name}``,
        ``{name}.{robot}``; ``numpy.load`` reads them) and, under :data:`NPZ_META`
        (``"_netrobots"``), a JSON text with everything else — kind, status, ``diverged_at``,
        ``reason``, ``stopped_at``, metrics, warnings, steps, wall time, the chapter's extras
        (``info``), each signal's robot and unit in record order, and the scenario as TOML — so
        that :func:`netrobots.load` gives the :class:`Result` back. Uncompressed: recorded floats
        deflate by only about a tenth (110 of 120 MB for 1 000 arms over 5 s) while deflating them
        takes seconds."""
        arrays = self.to_dict()
        arrays[NPZ_META] = np.array(json.dumps(self._meta(), allow_nan=True))
        try:
            np.savez(path, **arrays)
        except OSError as err:
            raise InvalidInput(path=os.fspath(path), value="(result)",
                               reason=f"cannot write the result: {err.strerror or err}") from None  # fmt: skip

    def _meta(self) -> dict[str, Any]:
        raw = self._raw
        return {
            "format": _NPZ_FORMAT, "kind": raw["kind"], "status": raw["status"],
            "diverged_at": self.diverged_at, "reason": self.reason, "stopped_at": self.stopped_at,
            "metrics": self.metrics, "warnings": self.warnings, "steps": self.steps,
            "wall_time": self.wall_time, "storage_name": self.storage_name, "info": self.info,
            "signals": [[name, robot, self._units[name]] for name, robot, _ in self._items()],
            "scenario": self.scenario.to_toml_string(),
        }  # fmt: skip

    def save_mat(self, path: str | os.PathLike[str]) -> None:
        """Write the result to a MATLAB ``.mat`` file (level 5, ``load('r.mat')`` in MATLAB or
        Octave; ``scipy.io.loadmat`` in Python). Needs scipy (``pip install scipy``).

        Every name in the file is a valid MATLAB identifier (a letter, then letters, digits and
        underscores, at most 63 characters): a signal's name has each other character replaced
        by ``_`` (``storage.thm_4_1`` → ``storage_thm_4_1``; ``names`` gives the original).
        The variables:

        - ``t``: the recorded times, T×1 (s).
        - ``robots``: a 1×N struct array, ``robots(i).q`` robot i − 1's signal as T×k (T×1 for
          one number per sample); ``[]`` where that robot does not record the signal. In
          Chapter 4 ``robots(1)`` is the master and ``robots(2)`` the slave.
        - ``run``: a struct of the signals of the whole run (``run.storage``, Chapter 5's
          ``run.x_c``, ``run.storage_kinetic`` …), each T×k or T×1.
        - ``units``: a struct, the unit of each signal by its MATLAB name (char; ``''`` none).
        - ``names``: an S×2 cell array, each row {MATLAB name, original signal name}.
        - ``metrics``: a struct of the metrics (doubles); ``metric_units`` their units.
        - ``info``: a struct of ``scenario`` (the name), ``kind``, ``status``, ``reason`` (``''``
          if none), ``diverged_at`` (NaN if none), ``stopped_at``, ``steps``, ``wall_time``,
          ``storage_name``, ``warnings`` (a cell array of char) and the chapter's extras
          (``signal_name``, ``bounds``, ``gains``, ``q_d`` …; None is ``[]``).
        - ``scenario_toml``: the scenario as TOML text (``Scenario.to_toml_string()``).
        """
        sio: Any = require("scipy.io", "Result.save_mat()")
        fields = _mat_names(self.signal_names())
        n = self.n_robots
        robot_names = [name for name in self._signals if None not in self._signals[name]]
        robots = np.empty((1, n), dtype=[(fields[name], object) for name in robot_names])
        for i in range(n):
            for name in robot_names:
                arr = self._signals[name].get(i)
                robots[0, i][fields[name]] = np.empty((0, 0)) if arr is None else _column(arr)
        run = {fields[name]: _column(entry[None]) for name, entry in self._signals.items() if None in entry}
        metric_fields = _mat_names(list(self.metrics))
        info = {"scenario": self.scenario.name, "kind": self.kind, "status": self.status,
                "reason": self.reason or "", "diverged_at": np.nan if self.diverged_at is None else self.diverged_at,
                "stopped_at": self.stopped_at, "steps": float(self.steps), "wall_time": self.wall_time,
                "storage_name": self.storage_name, "warnings": _cell(self.warnings)}  # fmt: skip
        info.update(_mat_value(self.info))
        names = np.empty((len(fields), 2), dtype=object)
        for row, (name, field) in enumerate(fields.items()):
            names[row] = [field, name]
        data = {
            "t": _column(self.t), "robots": robots, "run": run,
            "units": {fields[name]: self._units[name] for name in self._signals}, "names": names,
            "metrics": {metric_fields[k]: v for k, v in self.metrics.items()},
            "metric_units": {metric_fields[k]: v for k, v in self.metric_units.items()},
            "info": _mat_value(info), "scenario_toml": self.scenario.to_toml_string(),
        }  # fmt: skip
        try:
            sio.savemat(path, data, format="5", long_field_names=True, do_compression=False, oned_as="column")
        except OSError as err:
            raise InvalidInput(path=os.fspath(path), value="(result)",
                               reason=f"cannot write the result: {err.strerror or err}") from None  # fmt: skip

    def to_pandas(self, form: str = "long") -> Any:
        """A pandas DataFrame. ``form="long"`` (the default, every chapter): columns ``t``,
        ``signal``, ``robot`` (pandas Int64, <NA> for a signal of the run), ``index`` (the
        column, 0 for a scalar signal), ``value``. ``form="wide"``: index ``t``, one column per
        ``{name}.{robot}.{index}`` (robot signals; ``{name}.{robot}`` when scalar),
        ``{name}.{index}`` or ``{name}`` (signals of the run). ``df.attrs["units"]`` maps each
        signal name (long) or column (wide) to its unit, ``t`` to ``"s"``."""
        pd: Any = require("pandas", "Result.to_pandas()")
        if form not in ("long", "wide"):
            raise InvalidInput(path="form", value=repr(form), reason="expected 'long' or 'wide'")
        n_t = self.t.size
        if form == "wide":
            columns: dict[str, np.ndarray] = {}
            units = {"t": "s"}
            for name, robot, arr in self._items():
                head = name if robot is None else f"{name}.{robot}"
                if arr.ndim == 1:
                    columns[head] = arr
                else:
                    columns.update({f"{head}.{k}": arr[:, k] for k in range(arr.shape[1])})
                units.update({c: self._units[name] for c in columns if c == head or c.startswith(head + ".")})
            wide = pd.DataFrame(columns, index=pd.Index(self.t, name="t"))
            wide.attrs["units"] = units
            return wide
        t, names, robots, index, value = [], [], [], [], []
        for name, robot, arr in self._items():
            k = max(_columns(arr), 1)
            t.append(np.tile(self.t, k))
            names.append(np.full(n_t * k, name, dtype=object))
            robots.append(np.full(n_t * k, -1 if robot is None else robot, dtype=np.int64))
            index.append(np.repeat(np.arange(k, dtype=np.int64), n_t))
            value.append(arr.reshape(n_t, k).T.reshape(-1))
        robot_col = np.concatenate(robots) if robots else np.empty(0, dtype=np.int64)
        long = pd.DataFrame({
            "t": np.concatenate(t) if t else np.empty(0),
            "signal": np.concatenate(names) if names else np.empty(0, dtype=object),
            "robot": pd.arrays.IntegerArray(robot_col, robot_col < 0),
            "index": np.concatenate(index) if index else np.empty(0, dtype=np.int64),
            "value": np.concatenate(value) if value else np.empty(0),
        })  # fmt: skip
        long.attrs["units"] = {"t": "s", **self._units}
        return long

    def to_xarray(self) -> Any:
        """An xarray Dataset over time ``t``: a robot signal stacked as (robot, t, ``{name}_index``)
        when every robot has it with the same size, else one variable ``{name}.{robot}`` per
        robot; a signal of the run over (t,) or (t, ``{name}_index``). Each variable's unit is
        in its ``attrs["units"]`` (the CF convention; also ``attrs["unit"]``; ``""`` none known),
        the coordinate ``t`` has ``units = "s"``; the Dataset's ``attrs`` carry kind, status,
        steps, ``metric_{name}`` and ``metric_{name}_units``."""
        xr: Any = require("xarray", "Result.to_xarray()")
        n = self.n_robots
        data_vars: dict[str, Any] = {}
        for name, entry in self._signals.items():
            attrs = {"units": self._units[name], "unit": self._units[name]}
            dim = f"{name}_index"
            if None in entry:
                arr = entry[None]
                data_vars[name] = (("t",) if arr.ndim == 1 else ("t", dim), arr, attrs)
            elif list(entry) == list(range(n)) and len({a.shape for a in entry.values()}) == 1:
                arr = self.signal(name)
                data_vars[name] = (("robot", "t") if arr.ndim == 2 else ("robot", "t", dim), arr, attrs)
            else:
                for robot, arr in entry.items():
                    dims = ("t",) if arr.ndim == 1 else ("t", f"{name}.{robot}_index")
                    data_vars[f"{name}.{robot}"] = (dims, arr, attrs)
        attrs_ds: dict[str, Any] = {
            "scenario": self.scenario.name, "kind": self.kind, "status": self.status,
            "storage_name": self.storage_name, "steps": self.steps, "stopped_at": self.stopped_at,
        }  # fmt: skip
        if self.diverged_at is not None:
            attrs_ds["diverged_at"] = self.diverged_at
        attrs_ds.update({f"metric_{k}": v for k, v in self.metrics.items()})
        attrs_ds.update({f"metric_{k}_units": v for k, v in self.metric_units.items()})
        coords = {"t": ("t", self.t, {"units": "s"}), "robot": np.arange(n)}
        return xr.Dataset(data_vars, coords=coords, attrs=attrs_ds)

    # --- chapter extras -------------------------------------------------------------------------

    def _only(self, what: str, *kinds: Kind) -> None:
        if self.kind not in kinds:
            have = " and ".join(_KIND_WORDS[k] for k in kinds)
            raise InvalidInput(path=what, value=f"a {self.kind} result", reason=f"only {have} results have it")

    @property
    def signal_name(self) -> str:
        """Network: the exchanged output, ``"s"`` (joint space) or ``"r"`` (task space)."""
        self._only("signal_name", "network")
        return str(self._raw["info"]["signal_name"])

    def desired(self) -> np.ndarray:
        """Network: q_d(t) (joint space) or X_d(t) (task space, in the controller's units, as X);
        setpoint: the constant q_d. Shape (T, dim) at the recorded times."""
        self._only("desired", "network", "setpoint")
        cached = self._stacked.get("(desired)")
        if cached is None:
            cached = self._stacked["(desired)"] = _frozen(self.scenario.desired(self.t))
        return cached

    def _output(self, robot: int) -> np.ndarray:
        # X is recorded in the controller's units (task_scale × tip position)
        return self.signal("X" if self.signal_name == "r" else "q", robot=robot)

    def tracking_error(self, robot: int | None = None) -> np.ndarray:
        """Network: |q_i − q_d| (joint) or |X_i − X_d| (task, controller units) per time, (T,);
        (N, T) for robot=None."""
        self._only("tracking_error", "network")
        if robot is None:
            return np.stack([self.tracking_error(i) for i in range(self.n_robots)])
        return np.asarray(np.linalg.norm(self._output(robot) - self.desired(), axis=1))

    def sync_error(self, edge: tuple[int, int] | None = None, *, delayed: bool = False) -> np.ndarray:
        """Network: |y_j − y_i| of edge j→i (0-based), y = q or X; with ``delayed=True`` the
        delay-output error (2.18) |s_j(t − T_ji) − s_i(t)| of the exchanged signal (NaN before
        t = T_ji). ``edge=None``: the max over edges, shape (T,)."""
        self._only("sync_error", "network")
        edges = self.scenario.edges() if edge is None else [edge]
        if not edges:
            return np.zeros_like(self.t)
        rows = []
        for j, i in edges:
            if delayed:
                sj, si = (self.signal(self.signal_name, robot=r) for r in (j, i))
                shifted = self.t - self.scenario.delay(j, i, self.t)
                late = np.column_stack([np.interp(shifted, self.t, sj[:, k]) for k in range(sj.shape[1])])
                err = np.linalg.norm(late - si, axis=1)
                err[shifted < self.t[0]] = np.nan
            else:
                err = np.linalg.norm(self._output(j) - self._output(i), axis=1)
            rows.append(err)
        stacked = np.vstack(rows)
        if edge is not None:
            return np.asarray(stacked[0])
        with np.errstate(all="ignore"):
            out = np.nanmax(np.where(np.isnan(stacked), -np.inf, stacked), axis=0)
        out[np.isinf(out)] = np.nan
        return np.asarray(out)

    @property
    def bounds(self) -> dict[str, Any]:
        """Setpoint: the sufficient conditions of the theorems (``T_M``, ``round_trip``,
        ``K2_max_thm_5_3``, ``K2_max_cor_5_1``, ``B_n_min_cor_5_1``, ``d_max_5_24``,
        ``predicted_final_q``, ``violations``, …)."""
        self._only("bounds", "setpoint")
        return copy.deepcopy(dict(self._raw["info"]["bounds"]))

    @property
    def architecture(self) -> str:
        """Setpoint: ``"direct"``, ``"scattering"``, ``"rate_scaled"`` or ``"position_feedback"``."""
        self._only("architecture", "setpoint")
        return str(self._raw["info"]["architecture"])

    @property
    def q_d(self) -> np.ndarray:
        """Setpoint: the set point q_d, (n,) (for a moving reference its value at t = 0; the
        signal ``"q_d"`` holds q_d(t))."""
        self._only("q_d", "setpoint")
        return _frozen(np.asarray(self._raw["info"]["q_d"], dtype=float))

    def error(self) -> np.ndarray:
        """Setpoint: |q(t) − q_d(t)| (Euclidean) per recorded time, (T,)."""
        self._only("error", "setpoint")
        ref = self.signal("q_d", robot=0) if "q_d" in self.signal_names() else self.q_d
        return np.asarray(np.linalg.norm(self.signal("q", robot=0) - ref, axis=1))

    @property
    def gains(self) -> dict[str, Any]:
        """Teleop: the gain checks, ``theorem_4_2`` (``lambda_upper``, ``lambda_lower``,
        ``satisfied``; None without human damping), ``inequality_4_29``, ``theorem_4_3``
        (``k_r_lower``, …), ``lambda``, ``k_r``, ``t_bar``, ``warnings``."""
        self._only("gains", "teleop")
        return copy.deepcopy(dict(self._raw["info"]["gains"]))

    def norm(self, name: str, robot: int) -> np.ndarray:
        """Teleop: the Euclidean norm per sample of robot ``robot``'s vector signal, (T,)."""
        self._only("norm", "teleop")
        return np.asarray(np.linalg.norm(self.signal(name, robot=robot).reshape(self.t.size, -1), axis=1))

    def __repr__(self) -> str:
        extra = f", diverged_at={self.diverged_at:.4g}" if self.diverged_at is not None else ""
        if self.status in ("cancelled", "failed"):
            extra = f", stopped_at={self.stopped_at:.4g}"
        return (
            f"Result({self.scenario.name!r}, kind={self.kind!r}, status={self.status!r}{extra}, "
            f"robots={self.n_robots}, samples={self.t.size})"
        )


# --- files: MATLAB names and values, load --------------------------------------------------------

_MAT_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,62}")


def _mat_name(name: str) -> str:
    """``name`` as a MATLAB identifier: other characters → ``_``, a leading ``x`` unless it
    starts with a letter, cut to 63 characters."""
    out = re.sub(r"[^A-Za-z0-9_]", "_", str(name))
    if not out[:1].isalpha() or not out[:1].isascii():
        out = "x" + out
    return out[:63]


def _mat_names(names: list[str]) -> dict[str, str]:
    """Distinct MATLAB identifiers for ``names`` (a clash gets ``_2``, ``_3`` …), in order."""
    out: dict[str, str] = {}
    used: set[str] = set()
    for name in names:
        base = candidate = _mat_name(name)
        k = 2
        while candidate in used:
            suffix = f"_{k}"
            candidate = base[: 63 - len(suffix)] + suffix
            k += 1
        used.add(candidate)
        out[name] = candidate
    return out


def _column(arr: np.ndarray) -> np.ndarray:
    """A recorded array as MATLAB wants it: T×k (T×1 for one number per sample)."""
    return np.asarray(arr, dtype=float).reshape(arr.shape[0], -1)


def _cell(items: list[Any]) -> np.ndarray:
    cell = np.empty((len(items), 1), dtype=object)
    for k, item in enumerate(items):
        cell[k, 0] = item
    return cell


def _mat_value(value: Any) -> Any:
    """An engine extra as a MATLAB value: dicts → structs (names made valid), None → ``[]``,
    lists of numbers → arrays, other lists → cell arrays."""
    if isinstance(value, Mapping):
        fields = _mat_names([str(k) for k in value])
        return {fields[str(k)]: _mat_value(v) for k, v in value.items()}
    if value is None:
        return np.empty((0, 0))
    if isinstance(value, bool):
        return value
    if isinstance(value, (list, tuple)):
        if value and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            return np.asarray(value, dtype=float)
        return _cell([_mat_value(v) for v in value])
    return value


def _bad_file(name: str, reason: str) -> InvalidInput:
    return InvalidInput(f"{name}: {reason}", path=name, value="", reason=reason)


def load(path: str | os.PathLike[str]) -> Result:
    """The :class:`Result` that :meth:`Result.save_npz` (or ``netrobots run``'s ``result.npz``)
    wrote to ``path``, with its scenario: every signal, unit, metric, status word, warning and
    extra as saved. A missing, unreadable or corrupt file, or an ``.npz`` not written by
    ``save_npz`` (no :data:`NPZ_META` entry), raises :class:`~netrobots.InvalidInput` naming
    the path."""
    name = os.fspath(path)
    if not os.path.exists(name):
        raise _bad_file(name, "no such file")
    if os.path.isdir(name):
        raise _bad_file(name, "is a directory, not a result file (.npz)")
    try:
        with np.load(name, allow_pickle=False) as data:
            if NPZ_META not in data.files:
                raise _bad_file(name, f"not a netrobots result: no {NPZ_META!r} entry (written by Result.save_npz)")
            meta = json.loads(str(data[NPZ_META][()]))
            arrays = {key: np.array(data[key]) for key in data.files if key != NPZ_META}
    except InvalidInput:
        raise
    except OSError as err:
        raise _bad_file(name, f"cannot read the file: {err.strerror or err}") from None
    except (ValueError, zipfile.BadZipFile, EOFError, KeyError, TypeError, UnicodeDecodeError) as err:
        raise _bad_file(name, f"not a readable .npz result (corrupt or truncated): {err}") from None
    if not isinstance(meta, dict) or meta.get("format") != _NPZ_FORMAT:
        found = meta.get("format") if isinstance(meta, dict) else None
        raise _bad_file(name, f"result format {found!r}: this netrobots reads format {_NPZ_FORMAT}")
    try:
        signals = []
        for sig_name, robot, unit in meta["signals"]:
            key = sig_name if robot is None else f"{sig_name}.{robot}"
            signals.append({"name": sig_name, "robot": robot, "unit": unit, "data": arrays[key]})
        raw = {"kind": meta["kind"], "t": arrays["t"], "signals": signals, "storage_name": meta["storage_name"],
               "status": meta["status"], "diverged_at": meta["diverged_at"], "reason": meta["reason"],
               "stopped_at": meta["stopped_at"], "metrics": meta["metrics"], "warnings": meta["warnings"],
               "steps": meta["steps"], "wall_time": meta["wall_time"], "info": meta["info"]}  # fmt: skip
        text = meta["scenario"]
    except (KeyError, TypeError, ValueError) as err:
        raise _bad_file(name, f"incomplete result metadata ({type(err).__name__}: {err})") from None
    scenario = Scenario.from_toml_string(text, source=f"{name} (its scenario)")
    try:
        return Result(raw, scenario)  # type: ignore[arg-type]
    except SimulationError as err:
        raise _bad_file(name, f"inconsistent arrays: {err}") from None


def simulate(
    scenario: Scenario | Mapping[str, Any],
    *,
    cancel: _native.CancelFlag | None = None,
    progress: Callable[[float], object] | None = None,
    controllers: Mapping[int, Any] | None = None,
) -> Result:
    """Run a scenario (a :class:`Scenario` or a dict) with the native engine; every chapter
    gives a :class:`Result`. Every 0.5 simulated s the run checks ``cancel`` (a
    :class:`netrobots.CancelFlag`, settable from any thread or from ``progress``: once set, the run
    stops with status ``"cancelled"`` and keeps what it recorded) and calls ``progress(t)``. On Ctrl-C it raises ``KeyboardInterrupt`` whose ``result`` is the
    partial :class:`Result` (status ``"cancelled"``).

    ``controllers``: ``{robot index: object}``, the controllers written in Python of the robots
    whose controller table says ``kind = "python"`` (docs/python_controllers.md): each object's
    optional ``reset(info)`` is called once, then ``obj(t, q, qd, received)`` at every sample;
    the objects themselves are run (not copies). A controller that fails raises
    :class:`~netrobots.ControllerError` from its exception, with ``t`` and the partial
    ``result``."""
    sc = scenario if isinstance(scenario, Scenario) else Scenario(scenario)
    try:
        raw = _native.simulate(sc.handle, cancel=cancel, progress=progress,
                               controllers=dict(controllers) if isinstance(controllers, Mapping) else controllers)
    except (KeyboardInterrupt, ControllerError) as err:
        partial = getattr(err, "partial", None)
        if partial is not None:
            setattr(err, "result", Result(partial, sc))
        raise
    return Result(raw, sc)
