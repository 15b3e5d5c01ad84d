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
