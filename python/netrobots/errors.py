"""The exception tree of netrobots: every error the package raises derives from NetRobotsError.

Bad input is :class:`InvalidInput` (also a ``ValueError``), structured like the engine's own
error: the field ``path`` (``"edges.1->2.delay"``), the offending ``value`` as text and the
``reason`` in words, with ``errors`` listing every wrong field (one :class:`FieldError` each, the
first equal to path / value / reason). ``str(err)`` is ``"{path}: {value}: {reason}"``:

>>> err = InvalidInput("setpoint.K2.1: -600: must be positive")
>>> err.path, err.value, err.reason
('setpoint.K2.1', '-600', 'must be positive')
>>> err.errors[0] == FieldError("setpoint.K2.1", "-600", "must be positive")
True

A fault of the engine itself (not of the user's input) is a :class:`SimulationError`; a
controller written in Python that fails during a run (raises, returns a wrong shape or a
non-finite value) is a :class:`ControllerError`, raised from the controller's own exception.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

__all__ = ["NetRobotsError", "InvalidInput", "FieldError", "SimulationError", "ControllerError", "MissingDependency",
           "require"]


class NetRobotsError(Exception):
    """Base class of every exception raised by netrobots."""


class FieldError(NamedTuple):
    """One wrong field: its dotted ``path``, the ``value`` as given (as text) and the ``reason``."""

    path: str
    value: str
    reason: str


def _parse(message: str) -> FieldError:
    """``"path: value: reason"`` → its three parts; ``"path: reason"`` has no value; a message
    without ``": "`` is all reason."""
    parts = message.split(": ", 2)
    if len(parts) == 3:
        return FieldError(*parts)
    if len(parts) == 2:
        return FieldError(parts[0], "", parts[1])
    return FieldError("", "", message)


def _join(field: FieldError) -> str:
    return ": ".join(part for part in field if part)


class InvalidInput(NetRobotsError, ValueError):
    """An argument or field has a wrong shape, type or value.

    ``InvalidInput(message, *, path="", value="", reason="", errors=None)``: when ``path``,
    ``value`` and ``reason`` are all empty they are read from a ``"path: value: reason"``
    message (or from ``errors[0]`` when given); ``errors`` defaults to that one field. The
    message is ``str(err)``; without one it is ``"{path}: {value}: {reason}"``."""

    path: str
    value: str
    reason: str
    errors: list[FieldError]

    def __init__(
        self,
        message: str = "",
        *,
        path: str = "",
        value: str = "",
        reason: str = "",
        errors: Sequence[FieldError | tuple[str, str, str]] | None = None,
    ) -> None:
        listed = [FieldError(*(str(part) for part in e)) for e in errors] if errors else []
        if path or value or reason:
            first = FieldError(str(path), str(value), str(reason))
        elif listed:
            first = listed[0]
        else:
            first = _parse(str(message))
        if not listed or listed[0] != first:
            listed.insert(0, first)
        super().__init__(str(message) or _join(first))
        self.path, self.value, self.reason = first
        self.errors = listed


class SimulationError(NetRobotsError, RuntimeError):
    """The engine itself failed (an integrator fault or a bug), not the user's input."""


class ControllerError(NetRobotsError, RuntimeError):
    """A controller written in Python (``simulate(..., controllers={i: obj})``) failed during a
    run: it raised (the exception is ``__cause__``, its traceback attached), returned a value of
    the wrong type or length, or a non-finite entry. ``t`` is the sample time (s; None when it
    failed in ``reset``), ``result`` the partial :class:`~netrobots.Result` (status
    ``"failed"``, recorded up to the failing sample; None when it failed in ``reset``)."""

    t: float | None
    result: Any

    def __init__(self, message: str = "", *, t: float | None = None) -> None:
        super().__init__(message)
        self.t = t
        self.result = None


class MissingDependency(NetRobotsError, ImportError):
    """An optional dependency (pandas, xarray, matplotlib) is needed for this call; the message
    names the package to install."""


def require(module: str, purpose: str) -> object:
    """Import an optional dependency, or raise MissingDependency naming it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as err:
        raise MissingDependency(f"{purpose} needs {module}: pip install {module.split('.')[0]}") from err
