"""The shipped type stubs match the native module (mypy's stubtest)."""

from __future__ import annotations

import subprocess
import sys

import pytest


def test_native_stubs_match_the_module() -> None:
    pytest.importorskip("mypy")
    out = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "netrobots._native", "--ignore-missing-stub"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stdout + out.stderr


def test_the_package_passes_mypy_strict() -> None:
    """`mypy --strict` on python/netrobots (the settings are pyproject.toml's [tool.mypy])."""
    pytest.importorskip("mypy")
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    if not (root / "python" / "netrobots").is_dir():
        pytest.skip("needs the source tree")
    out = subprocess.run([sys.executable, "-m", "mypy"], capture_output=True, text=True, cwd=root)
    assert out.returncode == 0, out.stdout + out.stderr
