"""mkdocs hooks of the netrobots documentation (``hooks:`` in ``mkdocs.yml``).

- The chapters' figures are rendered at build time, not committed: each preset of :data:`FIGURES`
  is run and drawn by ``netrobots.plotting.plot_result`` (the same PNGs as ``netrobots run`` and
  ``netrobots reproduce`` write) into a temporary directory, and the chosen files are added to
  the site as ``figures/<preset>/<file>.png``.
- ``<!-- presets chN -->`` in a page becomes the table of that chapter's presets, one line each
  from the preset's ``figure`` and ``description`` (``netrobots list``), so it cannot go stale.
- Sphinx roles left in docstrings (``:class:`Result``` …) are shown as plain code.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path
from typing import Any

from mkdocs.structure.files import File, Files

# preset -> the plot_result files shown in the chapter pages
FIGURES: dict[str, tuple[str, ...]] = {
    "ch2.planar5_sync_delay": ("sync.png", "tracking.png"),
    "beyond.leader_subset_1": ("tracking.png",),
    "ch3.planar4_tv": ("paths.png", "sync.png"),
    "ch4.teleop_obstacle": ("paths.png", "errors.png"),
    "ch5.position_feedback": ("configuration.png", "storage.png"),
    "beyond.planar4_pose": ("orientation.png",),
    "beyond.teleop_pose": ("orientation.png",),
}

_rendered: dict[str, bytes] = {}


def _render() -> dict[str, bytes]:
    """``{"figures/<preset>/<file>": PNG bytes}``, rendered once per process."""
    if _rendered:
        return _rendered
    import netrobots
    from netrobots.plotting import plot_result

    with tempfile.TemporaryDirectory(prefix="netrobots-docs-") as tmp:
        for name, wanted in FIGURES.items():
            out = Path(tmp) / name
            written = {p.name: p for p in plot_result(netrobots.simulate(netrobots.preset(name)), out)}
            for file in wanted:
                if file not in written:
                    raise RuntimeError(f"docs/hooks.py: plot_result of {name} wrote no {file} ({', '.join(written)})")
                _rendered[f"figures/{name}/{file}"] = written[file].read_bytes()
    return _rendered


def on_files(files: Files, config: Any) -> Files:
    for uri, content in _render().items():
        files.append(File.generated(config, uri, content=content))
    return files


def _presets_table(chapter: str) -> str:
    from netrobots._presets import preset_descriptions

    rows = [f"| `{name}` | {fig} | {desc.replace('|', '/')} |"
            for name, (fig, desc) in preset_descriptions().items() if name.startswith(chapter + ".")]
    return "\n".join(["| preset | figure | what it shows |", "|---|---|---|", *rows])


_PRESETS = re.compile(r"<!--\s*presets\s+(ch\d)\s*-->")


def on_page_markdown(markdown: str, page: Any, config: Any, files: Files) -> str:
    return _PRESETS.sub(lambda m: _presets_table(m.group(1)), markdown)


_ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|data|attr|exc|obj):(<code>)~?")


def on_page_content(html: str, page: Any, config: Any, files: Files) -> str:
    return _ROLE.sub(r"\1", html)
