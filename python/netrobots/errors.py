"""The exception tree of netrobots: every error the package raises derives from NetRobotsError."""

from __future__ import annotations

__all__ = ["NetRobotsError", "InvalidInput"]


class NetRobotsError(Exception):
    """Base class of every exception raised by netrobots."""


class InvalidInput(NetRobotsError, ValueError):
    """An argument or field has a wrong shape, type or value; the message names it and the value."""
