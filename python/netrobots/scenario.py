"""Scenarios: immutable values over the nested table of ``docs/scenario.md``.

A :class:`Scenario` holds the data the user gave (``to_dict()``, written by ``to_toml``) and the
same data with every default filled in by the native validator (``to_dict(filled=True)``). The
document is validated once, by ``netrobots._native.validate``, which also decides its ``kind``
(``"network"``, ``"teleop"`` or ``"setpoint"``); the scenario keeps that handle, and
``netrobots.simulate`` runs it without validating again. Every
field has a *path*: table keys and array indices joined by dots, e.g. ``"dt"``,
``"robots.0.controller.K_s"``, ``"edges.1->2.delay.mean"`` (edge names contain ``-`` and ``>``
but never ``.``). ``set`` returns a new, validated scenario; nothing ever changes in place.

>>> import netrobots
>>> sc = netrobots.preset("ch2.planar5_sync")
>>> sc.get("robots.0.controller.K_t")
3.0
>>> sc.set("robots.0.controller.K_t", 4.0).get("robots.0.controller.K_t")
4.0
"""

from __future__ import annotations

import copy
import json
import math
import os
import tomllib
from collections.abc import Iterator, Mapping
from typing import Any, Literal

import numpy as np

from netrobots import _native
from netrobots.errors import InvalidInput, require

__all__ = ["Kind", "Scenario", "delay_value", "trajectory_value"]

Kind = Literal["network", "teleop", "setpoint"]


def _plain(value: Any, path: str) -> Any:
    """A deep copy of ``value`` made of dict / list / str / bool / int / float only (numpy arrays
    and scalars, tuples converted); a non-string table key raises InvalidInput naming its path."""
    if isinstance(value, Mapping):
        out = {}
        for key, item in value.items():
            if not isinstance(key, str):
                where = f"{path}." if path else ""
                raise InvalidInput(f"{where}{key!r}: field names must be strings, got {key!r}")
            out[key] = _plain(item, f"{path}.{key}" if path else key)
        return out
    if isinstance(value, np.ndarray):
        return _plain(value.tolist(), path)
    if isinstance(value, (list, tuple)):
        return [_plain(item, f"{path}.{i}" if path else str(i)) for i, item in enumerate(value)]
    if isinstance(value, np.generic):
        return _plain(value.item(), path)
    if isinstance(value, int) and not isinstance(value, bool) and not -(2**63) <= value < 2**64:
        raise InvalidInput(f"{path or '(scenario)'}: {value}: integer out of range (|x| < 2^63)")
    return copy.deepcopy(value)


def _split(path: str) -> list[str]:
    if not isinstance(path, str) or not path or any(part == "" for part in path.split(".")):
        raise InvalidInput(f"path {path!r}: expected a dotted field path such as 'robots.0.controller.K_s'")
    return path.split(".")


def _is_leaf(value: Any) -> bool:
    if isinstance(value, dict):
        return False
    if isinstance(value, list):
        return not any(isinstance(item, dict) for item in value)
    return True


def _walk(value: Any, prefix: str) -> Iterator[str]:
    if _is_leaf(value):
        if prefix:
            yield prefix
        return
    items = value.items() if isinstance(value, dict) else enumerate(value)
    for key, item in items:
        yield from _walk(item, f"{prefix}.{key}" if prefix else str(key))


def _child(node: Any, part: str, path: str) -> Any:
    """``node[part]`` for a dict key or a list index; KeyError when it does not exist."""
    if isinstance(node, dict):
        return node[part]
    if isinstance(node, list):
        if not part.lstrip("-").isdigit():
            raise InvalidInput(f"{path}: {part!r} is not an index into a list of {len(node)}")
        index = int(part)
        if not 0 <= index < len(node):
            raise InvalidInput(f"{path}: index {index} out of range (the list has {len(node)} entries)")
        return node[index]
    raise KeyError(part)


def _lookup(data: Any, parts: list[str], path: str) -> Any:
    node = data
    for part in parts:
        node = _child(node, part, path)
    return node


def _as_float(x: Any) -> float:
    return float(x)


def delay_value(delay: Mapping[str, Any] | None, t: np.ndarray | float) -> np.ndarray:
    """The delay model of ``docs/scenario.md`` evaluated at ``t`` (seconds), vectorized."""
    t_arr = np.asarray(t, dtype=float)
    if not delay or delay.get("kind", "none") == "none":
        return np.zeros_like(t_arr)
    kind = delay["kind"]
    if kind == "constant":
        return np.full_like(t_arr, _as_float(delay["value"]))
    if kind == "sinusoid":
        wave = delay["mean"] + delay["amplitude"] * np.sin(delay["omega"] * t_arr + delay.get("phase", 0.0))
        return np.asarray(wave, dtype=float)
    if kind == "table":
        return np.asarray(np.interp(t_arr, np.asarray(delay["times"], float), np.asarray(delay["values"], float)))
    if kind == "sum":
        return sum((delay_value(term, t_arr) for term in delay["terms"]), np.zeros_like(t_arr))
    raise InvalidInput(f"delay.kind: unknown delay model {kind!r}")


def trajectory_value(trajectory: Mapping[str, Any], t: np.ndarray | float) -> np.ndarray:
    """q_d(t) or X_d(t) = offset + Σ amplitude ∘ sin(omega t + phase), shape (len(t), dim)."""
    t_arr = np.atleast_1d(np.asarray(t, dtype=float))[:, None]
    offset = np.atleast_1d(np.asarray(trajectory.get("offset", [0.0]), dtype=float))
    terms = trajectory.get("terms", [])
    dim = max([offset.size] + [np.atleast_1d(term["amplitude"]).size for term in terms])
    out = np.broadcast_to(offset, (t_arr.shape[0], dim)).copy()
    for term in terms:
        amp = np.atleast_1d(np.asarray(term["amplitude"], float))
        omega = np.atleast_1d(np.asarray(term.get("omega", 0.0), float))
        phase = np.atleast_1d(np.asarray(term.get("phase", 0.0), float))
        out += amp * np.sin(omega * t_arr + phase)
    return out


class Scenario:
    """An immutable, validated scenario (``docs/scenario.md``).

    ``Scenario(data)`` validates ``data`` with the native engine (once) and raises
    :class:`netrobots.InvalidInput` naming the field path and the value when it is wrong.
    """

    __slots__ = ("_data", "_filled", "_source", "_kind", "_handle")

    _data: dict[str, Any]
    _filled: dict[str, Any]
    _source: str | None
    _kind: Kind
    _handle: _native.Validated | None

    def __init__(self, data: Mapping[str, Any] | Scenario, *, _source: str | None = None) -> None:
        if isinstance(data, Scenario):  # already validated: share it
            for slot in ("_data", "_filled", "_kind", "_handle"):
                object.__setattr__(self, slot, getattr(data, slot))
            object.__setattr__(self, "_source", _source if _source is not None else data._source)
            return
        if not isinstance(data, Mapping):
            raise InvalidInput(f"scenario: expected a table (dict), got {type(data).__name__} {data!r:.80}")
        raw = _plain(data, "")
        handle = _native.validate(raw)
        object.__setattr__(self, "_data", raw)
        object.__setattr__(self, "_source", _source)
        object.__setattr__(self, "_handle", handle)
        object.__setattr__(self, "_kind", handle.kind)
        object.__setattr__(self, "_filled", _plain(handle.normalized(), ""))

    # --- construction -------------------------------------------------------------------------

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Scenario:
        """A scenario from a nested dict (deep-copied)."""
        return cls(data)

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Scenario:
        """Load a TOML file; syntax and field errors raise InvalidInput naming the file and field.

        The file is read safely (``netrobots._files``): binary data, text that is not UTF-8, a
        file over 16 MiB or nesting deeper than 64 levels is an InvalidInput naming the file."""
        from netrobots._files import read_toml

        name = os.fspath(path)
        return cls._from_loaded(read_toml(name, "scenario file"), name)

    @classmethod
    def from_toml_string(cls, text: str, *, source: str = "<string>") -> Scenario:
        """Parse a scenario from TOML text (errors name ``source``; nesting bounded as in
        :meth:`from_toml`)."""
        from netrobots._files import parse_toml

        if not isinstance(text, str):
            raise InvalidInput(f"{source}: expected TOML text (str), got {type(text).__name__}")
        return cls._from_loaded(parse_toml(text, source), source)

    @classmethod
    def _from_loaded(cls, data: dict[str, Any], source: str) -> Scenario:
        try:
            return cls(data, _source=source)
        except InvalidInput as err:  # the message names the file; path/value/reason stay the field's
            raise InvalidInput(f"{source}: {err}", path=err.path, value=err.value, reason=err.reason,
                               errors=err.errors) from None  # fmt: skip

    # --- serialization ------------------------------------------------------------------------

    def to_dict(self, *, filled: bool = False) -> dict[str, Any]:
        """A deep copy of the data as given, or with every default filled in (``filled=True``)."""
        return copy.deepcopy(self._filled if filled else self._data)

    def to_toml_string(self) -> str:
        header = f"# netrobots scenario (format v1, docs/scenario.md): {self.name}\n"
        return header + _TomlWriter().dumps(_toml_ready(self._data))

    def to_toml(self, path: str | os.PathLike[str]) -> None:
        """Write the scenario (as given, defaults left implicit) to a TOML file."""
        name = os.fspath(path)
        try:
            with open(name, "w", encoding="utf-8") as f:
                f.write(self.to_toml_string())
        except OSError as err:
            raise InvalidInput(f"{name}: cannot write the scenario file: {err.strerror or err}") from None

    # --- fields -------------------------------------------------------------------------------

    def validate(self) -> Scenario:
        """Validate again with the native engine (done on construction too); returns ``self``."""
        _native.validate(self._data)
        return self

    @property
    def handle(self) -> _native.Validated:
        """The native validated document that ``netrobots.simulate`` and sweeps run (kept from
        construction; re-created on first use after unpickling)."""
        if self._handle is None:
            object.__setattr__(self, "_handle", _native.validate(self._data))
        assert self._handle is not None
        return self._handle

    def paths(self) -> list[str]:
        """Every settable leaf field path (defaults included), in document order.

        Vectors are leaves (``"robots.0.q0"``); ``get``/``set`` also take an element index
        (``"robots.0.q0.1"``)."""
        return list(_walk(self._filled, ""))

    def get(self, path: str) -> Any:
        """The value at ``path`` (given, or the default the validator filled in)."""
        parts = _split(path)
        for source in (self._data, self._filled):
            try:
                return copy.deepcopy(_lookup(source, parts, path))
            except (KeyError, TypeError):
                continue
        raise InvalidInput(f"{path}: no such field in scenario {self.name!r}")

    def set(self, path: str, value: Any) -> Scenario:
        """A new scenario with ``path`` set to ``value`` (validated; ``self`` is unchanged)."""
        return self.update({path: value})

    def update(self, changes: Mapping[str, Any]) -> Scenario:
        """A new scenario with several paths changed at once (validated once)."""
        raw = copy.deepcopy(self._data)
        for path, value in changes.items():
            _assign(raw, self._filled, _split(path), path, _plain(value, path))
        return Scenario(raw)

    # --- convenience --------------------------------------------------------------------------

    @property
    def name(self) -> str:
        return str(self._filled.get("name", self._data.get("name", "")))

    @property
    def description(self) -> str:
        return str(self._filled.get("description", "") or "")

    @property
    def figure(self) -> str:
        return str(self._filled.get("figure", "") or "")

    @property
    def n_robots(self) -> int:
        return len(self._filled.get("robots", []))

    @property
    def kind(self) -> Kind:
        """What the native validator read the document as: ``"network"`` (Chapters 2–3),
        ``"teleop"`` (Chapter 4) or ``"setpoint"`` (Chapter 5)."""
        return self._kind

    @property
    def is_setpoint(self) -> bool:
        """Whether this is a set-point scenario (Chapter 5, ``kind == "setpoint"``)."""
        return self._kind == "setpoint"

    @property
    def space(self) -> str:
        """``"joint"`` (Chapter 2, and set-point scenarios) or ``"task"`` (Chapter 3)."""
        return str(self._filled.get("trajectory", {}).get("space", "joint"))

    def setpoint_delays(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Set-point scenarios: ``(T1(t), T2(t))``, the forward (robot → controller) and backward
        (controller → robot) delays, seconds."""
        if not self.is_setpoint:
            raise InvalidInput(f"scenario {self.name!r} has no [setpoint] table")
        sp = self._filled["setpoint"]
        return delay_value(sp["delay_forward"], t), delay_value(sp["delay_backward"], t)

    def edges(self) -> list[tuple[int, int]]:
        """The edges as (j, i) pairs of 0-based robot indices: robot i receives robot j's output."""
        out = []
        for key in self._filled.get("edges", {}):
            j, i = key.split("->")
            out.append((int(j) - 1, int(i) - 1))
        return out

    def delay(self, j: int, i: int, t: np.ndarray | float) -> np.ndarray:
        """The delay T_ji(t) of edge j→i (0-based indices), seconds."""
        edge = self._filled["edges"][f"{j + 1}->{i + 1}"]
        return delay_value(edge.get("delay"), t)

    def model(self, robot: int) -> Any:
        """The robot model of ``robots.<robot>`` as a ``netrobots.PlanarArm`` / ``netrobots.Omni``."""
        spec = dict(self._filled["robots"][robot]["model"])
        kind = spec.pop("kind", "planar")
        if kind == "omni":
            return _native.Omni(**{k: v for k, v in spec.items() if v is not None})
        lengths, masses, inertias = spec.pop("lengths"), spec.pop("masses"), spec.pop("inertias")
        known = {k: spec[k] for k in ("com", "gravity", "gravity_direction") if spec.get(k) is not None}
        return _native.PlanarArm(lengths, masses, inertias, **known)

    def desired(self, t: np.ndarray | float) -> np.ndarray:
        """The shared desired trajectory q_d(t) or X_d(t), shape (len(t), dim); for a set-point
        scenario the constant ``setpoint.q_d``."""
        if self.is_setpoint:
            q_d = np.asarray(self._filled["setpoint"]["q_d"], dtype=float)
            return np.broadcast_to(q_d, (np.atleast_1d(np.asarray(t)).shape[0], q_d.size)).copy()
        return trajectory_value(self._filled.get("trajectory", {}), t)

    # --- value semantics ----------------------------------------------------------------------

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("Scenario is immutable: use scenario.set(path, value)")

    def __delattr__(self, name: str) -> None:
        raise AttributeError("Scenario is immutable")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        return self._filled == other._filled

    def __hash__(self) -> int:
        return hash(json.dumps(self._filled, sort_keys=True, default=str))

    def __copy__(self) -> Scenario:
        return self

    def __deepcopy__(self, memo: dict[int, Any]) -> Scenario:
        return self

    def __reduce__(self) -> tuple[Any, ...]:
        # the native handle is not pickled: re-created on first use (``handle``)
        return (_restore, (self._data, self._filled, self._kind, self._source))

    def __repr__(self) -> str:
        f = self._filled
        if self._kind == "setpoint":
            return (
                f"Scenario(name={self.name!r}, setpoint={f['setpoint']['architecture']!r}, "
                f"t_final={f.get('t_final')!r}, dt={f.get('dt')!r})"
            )
        if self._kind == "teleop":
            return (
                f"Scenario(name={self.name!r}, teleop, robots={self.n_robots}, "
                f"t_final={f.get('t_final')!r}, dt={f.get('dt')!r})"
            )
        law = f.get("coupling", {}).get("law", "none")
        return (
            f"Scenario(name={self.name!r}, robots={self.n_robots}, edges={len(f.get('edges', {}))}, "
            f"coupling={law!r}, t_final={f.get('t_final')!r}, dt={f.get('dt')!r})"
        )


def _restore(data: dict[str, Any], filled: dict[str, Any], kind: Kind, source: str | None) -> Scenario:
    """Unpickle a scenario validated before it was pickled (its handle is made on first use)."""
    sc = object.__new__(Scenario)
    for slot, value in (("_data", data), ("_filled", filled), ("_kind", kind), ("_source", source), ("_handle", None)):
        object.__setattr__(sc, slot, value)
    return sc


def _assign(raw: Any, filled: Any, parts: list[str], path: str, value: Any) -> None:
    """Set ``raw[parts] = value``, creating the tables (or expanding scalar gains to the vector the
    validator filled in) on the way."""
    node, fnode = raw, filled
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        fchild = None
        if fnode is not None:
            try:
                fchild = _child(fnode, part, path)
            except (KeyError, TypeError):
                fchild = None
        if isinstance(node, dict):
            if last:
                node[part] = value
                return
            if part not in node or not isinstance(node[part], (dict, list)):
                existing = node.get(part)
                if isinstance(fchild, list) and not isinstance(existing, list):
                    # a scalar gain (number × identity) addressed element-wise: expand it
                    node[part] = copy.deepcopy(fchild)
                elif isinstance(fchild, dict) or existing is None:
                    node[part] = {}
                else:
                    raise InvalidInput(
                        f"{path}: {'.'.join(parts[: depth + 1])} = {existing!r} has no entries "
                        "(a number is a gain × identity: set the whole vector instead)"
                    )
        elif isinstance(node, list):
            index = _child_index(node, part, path)
            if last:
                node[index] = value
                return
            node, fnode = node[index], fchild
            continue
        else:
            raise InvalidInput(f"{path}: {'.'.join(parts[:depth])} = {node!r} has no fields")
        node, fnode = node[part], fchild


def _child_index(node: list[Any], part: str, path: str) -> int:
    if not part.isdigit() or int(part) >= len(node):
        raise InvalidInput(f"{path}: {part!r} is not an index into a list of {len(node)}")
    return int(part)


def _toml_ready(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _toml_ready(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [_toml_ready(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return value  # tomli-w writes nan / inf, which TOML allows
    return value


class _TomlWriter:
    """The scenario layout of docs/scenario.md: tables and arrays of tables for the structure,
    vectors on one line, delays as inline tables. Scalars and keys are quoted by tomli-w."""

    _INLINE = ("delay", "delay_forward", "delay_backward")

    def __init__(self) -> None:
        self._tomli_w: Any = require("tomli_w", "Scenario.to_toml()")

    def key(self, key: str) -> str:
        if key and all(c.isascii() and (c.isalnum() or c in "_-") for c in key):
            return key
        return str(self._tomli_w.dumps({key: 0}).rsplit(" = ", 1)[0])

    def value(self, value: Any) -> str:
        if isinstance(value, dict):
            inner = ", ".join(f"{self.key(k)} = {self.value(v)}" for k, v in value.items())
            return "{ " + inner + " }" if inner else "{}"
        if isinstance(value, list):
            return "[" + ", ".join(self.value(v) for v in value) + "]"
        return str(self._tomli_w.dumps({"v": value})[4:].rstrip("\n"))

    @staticmethod
    def _is_tables(value: Any) -> bool:
        return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)

    def dumps(self, data: dict[str, Any]) -> str:
        lines: list[str] = []
        self._table(data, "", lines)
        return "\n".join(lines).lstrip("\n") + "\n"

    def _structural(self, key: str, value: Any) -> bool:
        return (isinstance(value, dict) and key not in self._INLINE) or self._is_tables(value)

    def _table(self, table: dict[str, Any], prefix: str, lines: list[str]) -> None:
        nested = []
        for k, v in table.items():
            if self._structural(k, v):
                nested.append((k, v))
            else:
                lines.append(f"{self.key(k)} = {self.value(v)}")
        for k, v in nested:
            name = f"{prefix}{self.key(k)}"
            if isinstance(v, dict):
                # a table holding only sub-tables is defined by them: no bare header
                if not v or any(not self._structural(kk, vv) for kk, vv in v.items()):
                    lines += ["", f"[{name}]"]
                self._table(v, f"{name}.", lines)
            else:
                for item in v:
                    lines += ["", f"[[{name}]]"]
                    self._table(item, f"{name}.", lines)
