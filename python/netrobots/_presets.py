"""The presets of ``../shared/SCENARIOS.md``, shipped as TOML data files in ``netrobots/presets``.

>>> import netrobots
>>> "ch2.planar5_sync" in netrobots.list_presets()
True
"""

from __future__ import annotations

import tomllib
from importlib import resources
from importlib.resources.abc import Traversable

from netrobots.errors import InvalidInput
from netrobots.scenario import Scenario

__all__ = ["list_presets", "preset", "preset_descriptions", "preset_path"]

_SUFFIX = ".toml"


def _folder() -> Traversable:
    return resources.files("netrobots") / "presets"


def _files() -> dict[str, Traversable]:
    return {
        f.name[: -len(_SUFFIX)]: f
        for f in _folder().iterdir()
        if f.is_file() and f.name.endswith(_SUFFIX)
    }


def list_presets() -> list[str]:
    """The names of the shipped presets, sorted (``ch2.*``, ``ch3.*``, …)."""
    return sorted(_files())


def preset_descriptions() -> dict[str, tuple[str, str]]:
    """``{name: (figure, description)}`` read from the files (no validation)."""
    out = {}
    for name, f in sorted(_files().items()):
        data = tomllib.loads(f.read_text(encoding="utf-8"))
        out[name] = (str(data.get("figure", "")), str(data.get("description", "")))
    return out


def preset_path(name: str) -> Traversable:
    files = _files()
    if name not in files:
        raise InvalidInput(f"preset {name!r}: no such preset; available: {', '.join(sorted(files))}")
    return files[name]


def preset(name: str) -> Scenario:
    """The named preset as a validated :class:`Scenario`."""
    f = preset_path(name)
    return Scenario.from_toml_string(f.read_text(encoding="utf-8"), source=f"preset {name}",
                                     base=str(_folder()))
