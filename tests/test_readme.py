"""The README stays true: CI runs exactly its two commands, its Python example runs, and its
scenario file and sweep spec load."""

from __future__ import annotations

import os
import re
import runpy
from pathlib import Path

import pytest

import netrobots
from netrobots.sweep import load_spec

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, re.S)


def test_ci_runs_the_readme_commands_exactly() -> None:
    setup, tests = (b.strip() for b in _blocks("sh")[:2])
    ci = [line.strip() for line in (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()]
    assert setup in ci and tests in ci
    assert ci.index(setup) < ci.index(tests)


def test_the_python_example_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (code,) = _blocks("python")
    script = tmp_path / "example.py"
    script.write_text(code, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    runpy.run_path(os.fspath(script), run_name="__main__")
    assert (tmp_path / "out" / "map.png").stat().st_size > 0
    assert any((tmp_path / "out" / "fig5_9").glob("*.png"))


def test_the_scenario_file_and_sweep_spec_load(tmp_path: Path) -> None:
    spec_text, scenario_text = _blocks("toml")[:2]
    (tmp_path / "s.toml").write_text(scenario_text, encoding="utf-8")
    sc = netrobots.Scenario.from_toml(tmp_path / "s.toml")
    assert netrobots.simulate(sc.set("t_final", 1.0)).status == "finished"
    (tmp_path / "w.toml").write_text(spec_text, encoding="utf-8")
    spec = load_spec(tmp_path / "w.toml")
    assert spec["n"] == 1000 and set(spec["space"]) == {"setpoint.delay_forward.mean", "setpoint.K2"}
