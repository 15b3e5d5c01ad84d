"""The result of a Chapter-4 teleoperation run (``docs/scenario.md``, "Teleoperation scenarios").

``netrobots.simulate(scenario)`` returns a :class:`TeleopResult` when the scenario has a
``[teleop]`` table. Signals (``signal(name)``, shape (T, k) or (T,)): ``q1 qd1 q2 qd2`` (joints of
master 1 and slave 2), ``x1 x2 xd1 xd2`` (tips in the world frame), ``tau1 tau2``, ``f1`` (human
force on the master), ``f2`` (slave force on the environment), ``theta_hat1 theta_hat2``,
``s1 s2`` ((4.7)), ``e1 e2 ed1 ed2`` ((4.3)), ``manipulability_slave``, ``manipulability_master``,
``min_clearance`` (smallest d − r of the collision sub-task, +inf without it), ``storage`` (the
functional of the theorem that covers the scenario, ``storage_name``) and
``storage.thm_4_1`` / ``storage.thm_4_2`` / ``storage.thm_4_3``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from netrobots.errors import InvalidInput, require
from netrobots.result import RunRecord
from netrobots.scenario import Scenario

__all__ = ["TeleopResult", "TELEOP_SIGNALS", "is_teleop"]

TELEOP_SIGNALS = (
    "q1", "qd1", "q2", "qd2", "x1", "x2", "xd1", "xd2", "tau1", "tau2", "f1", "f2",
    "theta_hat1", "theta_hat2", "s1", "s2", "e1", "e2", "ed1", "ed2",
    "manipulability_slave", "manipulability_master", "min_clearance",
)  # fmt: skip
_STORAGE = ("thm_4_1", "thm_4_2", "thm_4_3")


def is_teleop(data: Mapping[str, Any]) -> bool:
    """Whether a scenario dict is a teleoperation (Chapter 4) one: it has a ``teleop`` table."""
    return "teleop" in data


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr = np.ascontiguousarray(arr)
    arr.setflags(write=False)
    return arr


class TeleopResult(RunRecord):
    """What ``simulate`` returns for a teleoperation scenario. Arrays are read-only."""

    __slots__ = ("_signals", "_storage", "t")

    def __init__(self, raw: Mapping[str, Any], scenario: Scenario) -> None:
        self.scenario = scenario
        self._raw = dict(raw)
        self.t = _frozen(np.asarray(raw["t"], dtype=float))
        self._signals = {name: _frozen(np.asarray(raw[name], dtype=float)) for name in TELEOP_SIGNALS}
        self._storage = {k: _frozen(np.asarray(v, dtype=float)) for k, v in raw["storage"].items()}

    # --- status -------------------------------------------------------------------------------

    @property
    def gains(self) -> dict[str, Any]:
        """The gain checks: ``theorem_4_2`` (``lambda_upper``, ``lambda_lower``, ``satisfied``; None
        without human damping), ``inequality_4_29``, ``theorem_4_3`` (``k_r_lower``, ...), ``warnings``."""
        return dict(self._raw["gains"])

    @property
    def storage_name(self) -> str:
        """``"thm_4_1"`` (no human, free space), ``"thm_4_2"`` (human damping) or ``"thm_4_3"``."""
        return str(self._raw.get("storage_name", ""))

    @property
    def storage(self) -> np.ndarray:
        return self._storage[self.storage_name]

    @property
    def n_robots(self) -> int:
        return 2

    # --- signals ------------------------------------------------------------------------------

    def signal(self, name: str) -> np.ndarray:
        """A recorded signal by name (module docs)."""
        if name == "storage":
            return self.storage
        if name.startswith("storage."):
            key = name.split(".", 1)[1]
            if key in self._storage:
                return self._storage[key]
        if name in self._signals:
            return self._signals[name]
        raise InvalidInput(f"signal {name!r}: expected one of {', '.join(self.signal_names())}")

    def signal_names(self) -> list[str]:
        return [*TELEOP_SIGNALS, "storage", *(f"storage.{k}" for k in _STORAGE)]

    def norm(self, name: str) -> np.ndarray:
        """The Euclidean norm per sample of a vector signal, shape (T,)."""
        return np.linalg.norm(self.signal(name), axis=1)

    # --- views --------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """Flat arrays for ``np.savez``: t, every signal, storage_thm_4_k."""
        out: dict[str, Any] = {"t": self.t, **self._signals}
        out.update({f"storage_{k}": v for k, v in self._storage.items()})
        return out

    def to_pandas(self, form: str = "wide") -> Any:
        """A pandas DataFrame indexed by t: ``form="wide"`` (one column per ``{signal}.{index}``,
        scalars as ``{signal}``) or ``"long"`` (columns t, signal, index, value)."""
        pd: Any = require("pandas", "TeleopResult.to_pandas()")
        if form not in ("long", "wide"):
            raise InvalidInput(f"form = {form!r}: expected 'long' or 'wide'")
        columns: dict[str, np.ndarray] = {}
        for name, arr in self._signals.items():
            if arr.ndim == 1:
                columns[name] = arr
            else:
                for k in range(arr.shape[1]):
                    columns[f"{name}.{k}"] = arr[:, k]
        for key, arr in self._storage.items():
            columns[f"storage_{key}"] = arr
        wide = pd.DataFrame(columns, index=pd.Index(self.t, name="t"))
        if form == "wide":
            return wide
        long = wide.reset_index().melt(id_vars="t", var_name="column", value_name="value")
        parts = long["column"].str.rsplit(".", n=1, expand=True)
        if parts.shape[1] < 2:
            parts = parts.reindex(columns=range(2))
        long["signal"] = parts[0]
        long["index"] = pd.to_numeric(parts[1], errors="coerce").fillna(0).astype(int)
        return long[["t", "signal", "index", "value"]]

    def __repr__(self) -> str:
        extra = f", diverged_at={self.diverged_at:.4g}" if self.diverged_at is not None else ""
        return f"TeleopResult({self.scenario.name!r}, status={self.status!r}{extra}, samples={self.t.size})"
