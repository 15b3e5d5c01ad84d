"""Scenarios: immutable values over the nested table of ``docs/scenario.md``.

A :class:`Scenario` holds the data the user gave (``to_dict()``, written by ``to_toml``) and the
same data with every default filled in by the native validator (``to_dict(filled=True)``). One read
from TOML text (a file, a string, a preset) also keeps that text, so that ``to_toml`` writes the
text back with its comments (units, reasons) and only the changed values edited. The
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

    __slots__ = ("_data", "_filled", "_source", "_kind", "_handle", "_text", "_written", "_base")

    _data: dict[str, Any]
    _filled: dict[str, Any]
    _source: str | None
    _kind: Kind
    _handle: _native.Validated | None
    _text: str | None  # the TOML text the data was read from (its comments are written back)
    _written: dict[str, Any] | None  # a generated network written out, once asked for
    _base: str | None  # the folder a packet link's relative trace file is taken from

    def __init__(self, data: Mapping[str, Any] | Scenario, *, _source: str | None = None,
                 _text: str | None = None, _base: str | None = None) -> None:  # fmt: skip
        if isinstance(data, Scenario):  # already validated: share it
            for slot in ("_data", "_filled", "_kind", "_handle", "_written", "_base"):
                object.__setattr__(self, slot, getattr(data, slot))
            object.__setattr__(self, "_source", _source if _source is not None else data._source)
            object.__setattr__(self, "_text", _text if _text is not None else data._text)
            return
        if not isinstance(data, Mapping):
            raise InvalidInput(f"scenario: expected a table (dict), got {type(data).__name__} {data!r:.80}")
        from netrobots._files import check_depth

        check_depth(data)  # before _plain, which recurses
        raw = _plain(data, "")
        handle = _native.validate(_trace_files_from(raw, _base))
        object.__setattr__(self, "_data", raw)
        object.__setattr__(self, "_base", _base)
        object.__setattr__(self, "_source", _source)
        object.__setattr__(self, "_text", _text)
        object.__setattr__(self, "_handle", handle)
        object.__setattr__(self, "_kind", handle.kind)
        object.__setattr__(self, "_filled", _plain(handle.normalized(), ""))
        object.__setattr__(self, "_written", None)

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
        data = read_toml(name, "scenario file")
        return cls._from_loaded(data, name, _reread_text(name), os.path.dirname(os.path.abspath(name)))

    @classmethod
    def from_toml_string(cls, text: str, *, source: str = "<string>", base: str | None = None) -> Scenario:
        """Parse a scenario from TOML text (errors name ``source``; nesting bounded as in
        :meth:`from_toml`). ``base``: the directory a relative trace ``file`` of a packet link is
        taken from (default: the working directory; :meth:`from_toml` uses the file's)."""
        from netrobots._files import parse_toml

        if not isinstance(text, str):
            raise InvalidInput(f"{source}: expected TOML text (str), got {type(text).__name__}")
        return cls._from_loaded(parse_toml(text, source), source, text, base)

    @classmethod
    def _from_loaded(cls, data: dict[str, Any], source: str, text: str | None, base: str | None) -> Scenario:
        try:
            return cls(data, _source=source, _text=text, _base=base)
        except InvalidInput as err:  # the message names the file; path/value/reason stay the field's
            raise InvalidInput(f"{source}: {err}", path=err.path, value=err.value, reason=err.reason,
                               errors=err.errors) from None  # fmt: skip

    # --- serialization ------------------------------------------------------------------------

    def to_dict(self, *, filled: bool = False) -> dict[str, Any]:
        """A deep copy of the data as given, or with every default filled in (``filled=True``)."""
        return copy.deepcopy(self._filled if filled else self._data)

    def to_toml_string(self) -> str:
        """The scenario as TOML text (the data as given, defaults left implicit).

        A scenario read from TOML text (``from_toml``, ``from_toml_string``, ``netrobots.preset``),
        and every scenario ``set``/``update`` made from it, is written as that text edited with
        tomlkit: its comments and layout kept, changed values replaced in place (their trailing
        comments kept), removed fields removed, new ones added to their table. Unchanged, the text
        is returned as it was read. A scenario made from a dict is written in the layout of
        docs/scenario.md under a one-line header comment (so is one read from text when tomlkit
        is not installed, or in the unforeseen case that the edited text would not read back as
        the data). Either way ``from_toml_string`` of the
        text equals the scenario, with the same ``to_dict()``."""
        data = _toml_ready(self._data)
        if self._text is not None and _TomlEditor.available():
            edited = _TomlEditor().edit(self._text, data)
            if edited is not None:
                return edited
        header = f"# netrobots scenario (format v1, docs/scenario.md): {self.name}\n"
        return header + _TomlWriter().dumps(data)

    def to_toml(self, path: str | os.PathLike[str]) -> None:
        """Write the scenario (as given, defaults left implicit) to a TOML file
        (:meth:`to_toml_string`: a scenario read from TOML keeps that text's comments)."""
        name = os.fspath(path)
        try:
            with open(name, "w", encoding="utf-8") as f:
                f.write(self.to_toml_string())
        except OSError as err:
            raise InvalidInput(f"{name}: cannot write the scenario file: {err.strerror or err}") from None

    # --- fields -------------------------------------------------------------------------------

    def validate(self) -> Scenario:
        """Validate again with the native engine (done on construction too); returns ``self``."""
        _native.validate(_trace_files_from(self._data, self._base))
        return self

    @property
    def handle(self) -> _native.Validated:
        """The native validated document that ``netrobots.simulate`` and sweeps run (kept from
        construction; re-created on first use after unpickling)."""
        if self._handle is None:
            object.__setattr__(self, "_handle", _native.validate(_trace_files_from(self._data, self._base)))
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
        raw: Any = self._data
        for path, value in changes.items():
            _split(path)
            # the one assignment rule, shared with sweeps (netrobots_experiment::assign)
            raw = _native.assign(raw, self._filled, path, _plain(value, path))
        return Scenario(raw, _text=self._text, _base=self._base)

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
        if "network" in self._filled:
            return int(self._filled["network"]["n"])
        return len(self._filled.get("robots", []))

    def _network(self) -> dict[str, Any]:
        """The normalized document, a generated ``[network]`` written out as its robots and
        edges (computed on first use: 10 000 robots make a large table)."""
        if "network" not in self._filled:
            return self._filled
        if self._written is None:
            object.__setattr__(self, "_written", _plain(self.handle.expanded(), ""))
        assert self._written is not None
        return self._written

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
        for key in self._network().get("edges", {}):
            j, i = key.split("->")
            out.append((int(j) - 1, int(i) - 1))
        return out

    def delay(self, j: int, i: int, t: np.ndarray | float) -> np.ndarray:
        """The delay T_ji(t) of edge j→i (0-based indices), seconds."""
        edge = self._network()["edges"][f"{j + 1}->{i + 1}"]
        return delay_value(edge.get("delay"), t)

    def model(self, robot: int) -> Any:
        """The robot model of ``robots.<robot>`` as a ``netrobots.PlanarArm`` / ``netrobots.Omni``."""
        spec = dict(self._network()["robots"][robot]["model"])
        kind = spec.pop("kind", "planar")
        if kind == "omni":
            return _native.Omni(**{k: v for k, v in spec.items() if v is not None})
        lengths, masses, inertias = spec.pop("lengths"), spec.pop("masses"), spec.pop("inertias")
        known = {k: spec[k] for k in ("com", "gravity", "gravity_direction") if spec.get(k) is not None}
        return _native.PlanarArm(lengths, masses, inertias, **known)

    def desired(self, t: np.ndarray | float) -> np.ndarray:
        """The shared desired trajectory q_d(t) or X_d(t), shape (len(t), dim); for a set-point
        scenario ``setpoint.q_d``: the constant set point, or a moving reference (a sinusoid
        ``{offset, amplitude, omega, phase}`` or a ``{times, values}`` table, linear between
        knots and held outside, docs/scenario.md)."""
        if self.is_setpoint:
            ts = np.atleast_1d(np.asarray(t, dtype=float))
            q_d = self._filled["setpoint"]["q_d"]
            if isinstance(q_d, Mapping) and "times" in q_d:
                knots, rows = np.asarray(q_d["times"], dtype=float), np.asarray(q_d["values"], dtype=float)
                return np.stack([np.interp(ts, knots, rows[:, i]) for i in range(rows.shape[1])], axis=1)
            if isinstance(q_d, Mapping):
                offset = np.asarray(q_d["offset"], dtype=float)
                amplitude, omega = np.asarray(q_d["amplitude"], dtype=float), np.asarray(q_d["omega"], dtype=float)
                phase = np.asarray(q_d.get("phase", np.zeros_like(offset)), dtype=float)
                return np.asarray(offset + amplitude * np.sin(np.outer(ts, omega) + phase))
            q = np.asarray(q_d, dtype=float)
            return np.broadcast_to(q, (ts.shape[0], q.size)).copy()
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
        return (_restore, (self._data, self._filled, self._kind, self._source, self._text, self._base))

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


def _restore(data: dict[str, Any], filled: dict[str, Any], kind: Kind, source: str | None,
             text: str | None = None, base: str | None = None) -> Scenario:  # fmt: skip
    """Unpickle a scenario validated before it was pickled (its handle is made on first use)."""
    sc = object.__new__(Scenario)
    for slot, value in (("_data", data), ("_filled", filled), ("_kind", kind), ("_source", source),
                        ("_handle", None), ("_text", text), ("_written", None), ("_base", base)):  # fmt: skip
        object.__setattr__(sc, slot, value)
    return sc


def _reread_text(name: str) -> str | None:
    """The text of the scenario file ``name`` that ``read_toml`` has just read (a BOM dropped), kept
    for its comments; None when it cannot be read again. ``to_toml`` edits it to hold the data
    read, so a file changed in between costs only its comments."""
    from netrobots._files import MAX_FILE_BYTES

    try:
        with open(name, "rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)
        return raw.decode("utf-8-sig")
    except (OSError, UnicodeDecodeError):
        return None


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


def _same(a: Any, b: Any) -> bool:
    """Whether two plain TOML values are the same data: equal, of the same types (``1`` is not
    ``1.0`` nor ``True``), floats by their repr (``nan`` is ``nan``, ``-0.0`` is not ``0.0``)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if type(a) is not type(b):
        return False
    return repr(a) == repr(b) if isinstance(a, float) else bool(a == b)


class _TomlEditor:
    """Edits a tomlkit document parsed from a scenario's TOML text so that it holds exactly the
    given data, keeping every comment and the layout of what did not change.

    Tables and arrays of tables are edited key by key and entry by entry, arrays element by
    element (a comment after an element stays with it), inline tables stay inline. A changed
    scalar is replaced in place, its trailing comment kept at its column where it fits. New values
    take the writer's layout (:class:`_TomlWriter`): tables and ``[[arrays of tables]]`` for the
    structure, delays as inline tables, vectors on one line."""

    def __init__(self) -> None:
        import tomlkit
        from tomlkit import items

        self._tk: Any = tomlkit
        self._items: Any = items
        self._writer = _TomlWriter()

    @staticmethod
    def available() -> bool:
        """Whether tomlkit can be imported (a dependency; without it the comments are not kept)."""
        try:
            import tomlkit  # noqa: F401
        except ImportError:
            return False
        return True

    def edit(self, text: str, data: dict[str, Any]) -> str | None:
        """``text`` edited to hold ``data``; None when the edited text would not read back as
        ``data`` (then the caller writes the data afresh). Text that still holds ``data`` is
        returned as it is, without the (slow, for large files) tomlkit round trip."""
        try:
            if _same(tomllib.loads(text), data):
                return text
        except Exception:  # noqa: BLE001 - not plain TOML any more: edit it below
            pass
        try:
            doc = self._tk.parse(text)
            self._table(doc, data, inline=False)
            out = str(doc.as_string())
            back = tomllib.loads(out)
        except Exception:  # noqa: BLE001 - whatever tomlkit cannot do, the data is written afresh
            return None
        return out if _same(back, data) else None

    # --- containers ---------------------------------------------------------------------------

    def _table(self, table: Any, data: dict[str, Any], *, inline: bool) -> None:
        """Make the tomlkit table (document, table or inline table) hold ``data``."""
        for key in [k for k in table if k not in data]:
            del table[key]
        for key, value in data.items():
            if key in table:
                self._replace(table, key, value, inline=inline)
            else:
                table[key] = self._new(key, value, inline=inline)

    def _replace(self, table: Any, key: str, value: Any, *, inline: bool) -> None:
        items = self._items
        old = table.item(key) if hasattr(table, "item") else table[key]  # item(): a Bool too
        if isinstance(value, dict) and self._editable_inline(old, value):
            self._table(old, value, inline=True)
            return
        if isinstance(value, dict) and isinstance(old, items.Table):
            was_super = old.is_super_table()
            self._table(old, value, inline=False)
            if was_super and not value:  # a table made by its sub-tables only: now the bare header
                table[key] = self._tk.table()
            return
        if _TomlWriter._is_tables(value) and isinstance(old, items.AoT):
            self._tables(old, value)
            return
        if isinstance(value, list) and isinstance(old, items.Array):
            self._array(old, value)
            return
        if not isinstance(old, (items.Table, items.AoT, items.Array)):  # a scalar or an inline table
            if not _same(self._unwrap(old), value):
                table[key] = self._scalar_like(old, value)
            return
        # the shape changed (a table became a value, a vector a table, ...): written anew
        new = self._new(key, value, inline=inline)
        if not inline and isinstance(old, (items.Table, items.AoT)) != isinstance(new, (items.Table, items.AoT)):
            del table[key]  # a value moves above the sub-tables, a table below the values
        table[key] = new

    def _tables(self, aot: Any, value: list[dict[str, Any]]) -> None:
        """An array of tables (``[[robots]]``): its entries edited, extra ones removed, new ones appended."""
        for entry, data in zip(list(aot), value):
            self._table(entry, data, inline=False)
        while len(aot) > len(value):
            del aot[len(aot) - 1]
        for data in value[len(aot) :]:
            entry = self._new_table(data)
            entry.trivia.indent = "\n"
            aot.append(entry)

    def _array(self, array: Any, value: list[Any]) -> None:
        """An array: elements edited in place (comments after them kept), extra ones removed, new ones appended."""
        items = self._items
        for i, (old, data) in enumerate(zip(list(array), value)):
            if isinstance(data, dict) and self._editable_inline(old, data):
                self._table(old, data, inline=True)
            elif isinstance(data, list) and isinstance(old, items.Array):
                self._array(old, data)
            elif isinstance(old, (items.InlineTable, items.Array)) or not _same(self._unwrap(old), data):
                array[i] = self._value(data)
        while len(array) > len(value):
            del array[len(array) - 1]
        for data in value[len(array) :]:
            array.append(self._value(data))

    def _editable_inline(self, old: Any, data: dict[str, Any]) -> bool:
        """Whether ``old`` is an inline table with the keys of ``data``, to be edited value by value
        (its spacing kept); one whose keys change is written anew, in the writer's layout (an inline
        table holds no comments)."""
        return isinstance(old, self._items.InlineTable) and set(old.keys()) == set(data)

    def _unwrap(self, item: Any) -> Any:
        return item.unwrap() if isinstance(item, self._items.Item) else item

    # --- new items ----------------------------------------------------------------------------

    def _new(self, key: str, value: Any, *, inline: bool) -> Any:
        """A new item for ``key = value``: a table or an array of tables where the writer makes
        one (never inside an inline table), else a value."""
        if inline or not self._writer._structural(key, value):
            return self._value(value)
        if isinstance(value, dict):
            return self._new_table(value)
        aot = self._tk.aot()
        for data in value:
            aot.append(self._new_table(data))
        return aot

    def _new_table(self, data: dict[str, Any]) -> Any:
        structural = [self._writer._structural(k, v) for k, v in data.items()]
        table = self._tk.table(is_super_table=bool(data) and all(structural))
        for key, value in data.items():
            table[key] = self._new(key, value, inline=False)
        return table

    def _value(self, value: Any) -> Any:
        """A value (scalar, vector, inline table) laid out as the writer lays it out."""
        return self._tk.parse(f"v = {self._writer.value(value)}\n").item("v")

    def _scalar_like(self, old: Any, value: Any) -> Any:
        """The new value for a scalar, its trailing comment kept at the old column if it fits."""
        new = self._value(value)
        if not isinstance(old, self._items.Item):
            return new
        trivia = old.trivia
        if trivia.comment and trivia.comment_ws.strip(" ") == "":
            grown = len(new.as_string()) - len(old.as_string())
            new.trivia.comment_ws = " " * max(1, len(trivia.comment_ws) - grown)
        return new


def _trace_files_from(data: dict[str, Any], base: str | None) -> dict[str, Any]:
    """``data`` for the engine, with every packet link's relative trace ``file`` (a table under
    a key ``link…`` with ``kind = "trace"``) taken from ``base`` (a TOML file's folder; the
    working directory without one) or, when it is not there, from the presets' folder (the
    traces shipped with the package, so a preset copied elsewhere still finds them). ``data``
    itself (as given, written back by ``to_toml``) keeps the path as written."""
    from importlib import resources

    shipped = str(resources.files("netrobots") / "presets")

    def resolve(file: str) -> str:
        for folder in (base or os.getcwd(), shipped):
            candidate = os.path.join(folder, file)
            if os.path.isfile(candidate):
                return candidate
        return file  # the engine names the link's file field and the path it could not read

    def walk(v: Any, key: str) -> Any:
        if isinstance(v, dict):
            if (key.startswith("link") and v.get("kind") == "trace" and isinstance(v.get("file"), str)
                    and not os.path.isabs(v["file"])):
                return {**v, "file": resolve(v["file"])}
            return {k: walk(x, k) for k, x in v.items()}
        if isinstance(v, list):
            return [walk(x, key) for x in v]
        return v

    out: dict[str, Any] = walk(data, "")
    return out
