"""The exception tree of netrobots: every error the package raises derives from NetRobotsError."""

from __future__ import annotations

__all__ = ["NetRobotsError", "InvalidInput", "MissingDependency"]


class NetRobotsError(Exception):
    """Base class of every exception raised by netrobots."""


class InvalidInput(NetRobotsError, ValueError):
    """An argument or field has a wrong shape, type or value; the message names it and the value."""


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
