"""The documentation builds: ``mkdocs build --strict`` (warnings are errors) into a temporary
directory, every page of the nav is there, the chapter pages show their figures (rendered at build
time by ``docs/hooks.py``) and their presets, and every public name of ``netrobots.__all__`` has
its entry in the API reference."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

import netrobots

ROOT = Path(__file__).resolve().parents[1]

pytest.importorskip("mkdocs", reason="the docs build needs mkdocs: pip install '.[test]'")
pytest.importorskip("mkdocstrings", reason="the API reference needs mkdocstrings[python]: pip install '.[test]'")
pytest.importorskip("mkdocstrings_handlers.python", reason="the API reference needs mkdocstrings[python]")

PAGES = ["index.html", "scenario/index.html", "python_controllers/index.html",
         *(f"chapters/ch{k}/index.html" for k in (2, 3, 4, 5)),
         *(f"reference/{p}/index.html" for p in ("results", "scenarios", "sweeps", "stability", "plotting",
                                                 "models", "errors", "units")),
         "reference/index.html"]  # fmt: skip


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("site")
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)  # fmt: skip
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stdout}\n{proc.stderr}"
    assert "WARNING" not in proc.stderr, proc.stderr
    return out


def test_every_page_is_built(site: Path) -> None:
    for page in PAGES:
        assert (site / page).is_file(), page


def test_every_public_name_is_in_the_reference(site: Path) -> None:
    html = "".join(p.read_text(encoding="utf-8") for p in (site / "reference").rglob("*.html"))
    ids = set(re.findall(r'id="([^"]+)"', html))
    missing = [name for name in netrobots.__all__ if f"netrobots.{name}" not in ids]
    assert not missing, f"not in the API reference (docs/reference/*.md): {missing}"


def test_chapter_pages_show_their_figures_and_presets(site: Path) -> None:
    for k in (2, 3, 4, 5):
        page = site / f"chapters/ch{k}/index.html"
        html = page.read_text(encoding="utf-8")
        images = re.findall(r'<img[^>]*src="([^"]+)"', html)
        assert images, f"chapter {k} shows no figure"
        for src in images:
            png = (page.parent / src).resolve()
            assert png.is_file(), src
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5_000, src
        for name in netrobots.list_presets():
            if name.startswith(f"ch{k}."):
                assert f"<code>{name}</code>" in html, f"preset {name} missing from chapter {k}"
        assert re.search(rf"\({k}\.\d+\)", html), f"chapter {k} cites no equation number"


def test_no_sphinx_roles_or_doctest_quotes_left(site: Path) -> None:
    for page in (site / "reference").rglob("*.html"):
        html = page.read_text(encoding="utf-8")
        assert not re.search(r":(class|func|meth|mod|data|attr|exc):", html), page
        assert "<blockquote>\n<blockquote>" not in html and "&gt;&gt;&gt;" not in html.replace(
            '<span class="gp">&gt;&gt;&gt; </span>', ""), page
