"""Reading scenario files and sweep specs safely, and bounding the nesting of any value.

Every document that reaches the native engine — a TOML file, a dict handed to a sweep, a value
of a sweep's space — is checked here first, because the native conversion recurses and a deep
enough value would overflow its stack (issue 18). The limits, and how to change them:

- ``MAX_DEPTH`` = 64 levels of tables and arrays (a scenario needs about 8:
  ``robots.0.controller.subtask.obstacles.0.center.0``); environment variable
  ``NETROBOTS_MAX_DEPTH``.
- ``MAX_FILE_BYTES`` = 16 MiB per file (tomllib parses about 1 MB/s); environment variable ``NETROBOTS_MAX_FILE_BYTES``.

A file that is binary (a NUL byte), not UTF-8, larger than the limit, nested deeper than the
limit or not TOML raises :class:`netrobots.InvalidInput` naming the file (and the field path when
there is one), never ``UnicodeDecodeError`` or ``RecursionError``.

>>> check_depth({"a": [1, {"b": 2}]}, "doc")
3
>>> check_depth([[[[0]]]], "x", limit=3)
Traceback (most recent call last):
...
netrobots.errors.InvalidInput: x.0.0.0: [0]: nested more than 3 levels deep (the limit; NETROBOTS_MAX_DEPTH changes it)
"""

from __future__ import annotations

import os
import re
import tomllib
from collections.abc import Mapping
from typing import Any

from netrobots.errors import InvalidInput

__all__ = ["MAX_DEPTH", "MAX_FILE_BYTES", "check_depth", "invalid", "out_dir", "read_toml", "parse_toml"]


def _env_int(name: str, default: int) -> int:
    try:
        value = int(os.environ.get(name, default))
    except ValueError:
        return default
    return value if value > 0 else default


MAX_DEPTH = _env_int("NETROBOTS_MAX_DEPTH", 64)
MAX_FILE_BYTES = _env_int("NETROBOTS_MAX_FILE_BYTES", 16 * 2**20)

_KEY_START = re.compile(r"[,{\[]")


def _long_dotted_key(text: str, limit: int) -> int | None:
    """The line (1-based) of a dotted key of more than ``limit`` parts, or None. tomllib takes
    time quadratic in the parts of a key (9.9 s for 100 000), so such a file is refused before
    it is parsed. Only lines with more than ``limit`` dots are looked at (C-speed counts)."""
    for number, line in enumerate(text.splitlines(), 1):
        if line.count(".") <= limit:
            continue
        stripped = line.lstrip()
        if stripped.startswith("["):  # a table header [a.b.c] / [[a.b.c]]
            end = stripped.find("]")
            header = stripped[: end if end >= 0 else len(stripped)]
            if "," not in header and header.count(".") > limit:
                return number
        pos = line.find("=")
        while pos >= 0:  # every `key = value` of the line (inline tables too)
            key = _KEY_START.split(line[:pos])[-1]
            if key.count(".") > limit:
                return number
            pos = line.find("=", pos + 1)
    return None


def invalid(path: str, value: Any, reason: str) -> InvalidInput:
    """An InvalidInput ``"path: value: reason"`` (with ``.path``/``.value``/``.reason`` where the
    error class takes them)."""
    shown = "" if value is None or value == "" else (value if isinstance(value, str) else _short(value))
    msg = f"{path}: {shown}: {reason}" if shown else f"{path}: {reason}"
    return InvalidInput(msg, path=path, value=shown, reason=reason)


def _short(value: Any, width: int = 60) -> str:
    """``repr`` of a value cut to ``width`` characters, without walking all of a deep one."""
    text = _bounded_repr(value, width + 1)
    return text if len(text) <= width else text[: width - 1] + "…"


def _bounded_repr(value: Any, budget: int) -> str:
    out: list[str] = []
    used = 0
    stack: list[Any] = [value]
    while stack and used < budget:
        item = stack.pop()
        if isinstance(item, _Tok):
            piece = item.text
        elif isinstance(item, Mapping):
            piece = "{"
            entries = list(item.items())[:8]
            stack.append(_Tok("}"))
            for k, (key, v) in reversed(list(enumerate(entries))):
                stack.append(v)
                stack.append(_Tok(f"{', ' if k else ''}{key!r}: "))
        elif isinstance(item, (list, tuple)):
            piece = "["
            stack.append(_Tok("]"))
            for k, v in reversed(list(enumerate(item[:8]))):
                stack.append(v)
                if k:
                    stack.append(_Tok(", "))
        else:
            piece = repr(item)[:budget]
        out.append(piece)
        used += len(piece)
    return "".join(out)


class _Tok:
    __slots__ = ("text",)

    def __init__(self, text: str) -> None:
        self.text = text


def check_depth(value: Any, path: str = "", *, limit: int | None = None) -> int:
    """The nesting depth of ``value`` (dicts, lists, tuples; a scalar is 0), walked without
    recursion; raises InvalidInput naming the first path nested deeper than ``limit``
    (default :data:`MAX_DEPTH`)."""
    limit = MAX_DEPTH if limit is None else limit
    deepest = 0
    containers = (Mapping, list, tuple)
    # (node, depth, parent path, key): a path is built only for containers, when reached
    stack: list[tuple[Any, int, str, str | None]] = [(value, 0, path, None)]
    while stack:
        node, depth, parent, key = stack.pop()
        where = parent if key is None else (f"{parent}.{key}" if parent else key)
        if isinstance(node, Mapping):
            children: Any = ((str(k), v) for k, v in node.items() if isinstance(v, containers))
        elif isinstance(node, (list, tuple)):
            children = ((str(i), v) for i, v in enumerate(node) if isinstance(v, containers))
        else:
            continue
        if depth + 1 > limit:
            raise invalid(_abbreviate(where, path) or "(value)", node,
                          f"nested more than {limit} levels deep (the limit; NETROBOTS_MAX_DEPTH changes it)")
        deepest = max(deepest, depth + 1)
        for k, child in children:
            stack.append((child, depth + 1, where, k))
    return deepest


def _abbreviate(where: str, root: str) -> str:
    """``root.a.b.c.…(n more).z`` for a deep path: the root and its first and last levels."""
    parts = where.split(".")
    head = len(root.split(".")) if root else 0
    if len(parts) <= head + 6:
        return where
    keep = parts[: head + 3]
    return ".".join(keep) + f".…({len(parts) - len(keep) - 1} more)." + parts[-1]


def _bracket_depth(data: bytes) -> int:
    """An upper bound of the nesting of ``[``/``{`` in ``data`` (brackets in strings and comments
    counted too), in one pass of numpy."""
    import numpy as np

    if not data:
        return 0
    b = np.frombuffer(data, dtype=np.uint8)
    step = np.zeros(b.size, dtype=np.int32)
    step[(b == ord("[")) | (b == ord("{"))] = 1
    step[(b == ord("]")) | (b == ord("}"))] = -1
    return int(np.cumsum(step).max(initial=0))


def parse_toml(text: str, source: str, *, limit: int | None = None) -> dict[str, Any]:
    """Parse TOML text, bounding its nesting; errors are InvalidInput naming ``source``."""
    limit = MAX_DEPTH if limit is None else limit
    # Cheap checks before parsing: brackets nested far deeper than the limit (tomllib recurses
    # on them), a dotted key longer than the limit (tomllib is quadratic in its parts).
    if _bracket_depth(text.encode("utf-8", "surrogatepass")) > 4 * max(limit, MAX_DEPTH):
        raise invalid(source, None, f"arrays or inline tables nested far more than {limit} levels deep "
                                    "(the limit; NETROBOTS_MAX_DEPTH changes it)")
    line = _long_dotted_key(text, limit)
    if line is not None:
        raise invalid(source, None, f"line {line}: a dotted key of more than {limit} parts "
                                    "(the nesting limit; NETROBOTS_MAX_DEPTH changes it)")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise invalid(source, None, f"TOML syntax error: {err}") from None
    except RecursionError:
        raise invalid(source, None, f"nested more than {limit} levels deep (the limit; NETROBOTS_MAX_DEPTH "
                                    "changes it)") from None
    try:
        check_depth(data, "", limit=limit)
    except InvalidInput as err:
        raise invalid(source, None, str(err)) from None
    return data


def read_toml(path: str | os.PathLike[str], what: str = "scenario file", *,
              max_bytes: int | None = None) -> dict[str, Any]:
    """Read and parse a TOML file safely (size, binary, encoding, nesting checked); every
    failure is an InvalidInput naming the file."""
    name = os.fspath(path)
    limit = MAX_FILE_BYTES if max_bytes is None else max_bytes
    try:
        if os.path.isdir(name):
            raise invalid(name, None, f"is a directory, not a {what}")
        with open(name, "rb") as f:
            data = f.read(limit + 1)  # bounded even for /dev/zero or a growing file
    except OSError as err:
        raise invalid(name, None, f"cannot read the {what}: {err.strerror or err}") from None
    if len(data) > limit:
        raise invalid(name, None, f"larger than {limit} bytes, the limit for a {what} "
                                  "(NETROBOTS_MAX_FILE_BYTES changes it)")
    return parse_bytes(data, name, what)


def parse_bytes(data: bytes, source: str, what: str = "scenario file") -> dict[str, Any]:
    """Decode (UTF-8, a leading BOM allowed) and parse TOML bytes; errors name ``source``."""
    nul = data.find(b"\x00")
    if nul >= 0:
        raise invalid(source, None, f"binary data (a NUL byte at offset {nul}), not a TOML {what}")
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        raise invalid(source, None, f"not UTF-8 text (byte 0x{data[err.start]:02x} at offset {err.start}, "
                                    f"line {line}): a {what} is a TOML text file") from None
    return parse_toml(text, source)


def out_dir(path: str | os.PathLike[str], flag: str = "--out") -> Any:
    """An output directory that exists (made with its parents) and is writable, as a Path;
    a path that is a file, cannot be made or is not writable is an InvalidInput naming ``flag``."""
    from pathlib import Path

    out = Path(path)
    if out.exists() and not out.is_dir():
        raise invalid(flag, os.fspath(out), "exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise invalid(flag, os.fspath(out), f"cannot create the directory: {err.strerror or err}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise invalid(flag, os.fspath(out), "the directory is not writable")
    return out
