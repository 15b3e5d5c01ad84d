"""The ``netrobots`` command: ``list`` names every preset; ``run`` writes result.npz,
metrics.json and the plots; bad input is an error message naming the field, not a traceback."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

import netrobots


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "netrobots.cli", *args], capture_output=True, text=True)


def test_list_names_every_preset_with_its_description() -> None:
    out = cli("list")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    for name in netrobots.list_presets():
        line = next(line for line in lines if line.split()[0] == name)
        assert "Fig" in line and len(line) > len(name) + 20
    assert len(lines) == len(netrobots.list_presets())


def test_run_preset_writes_result_metrics_and_plots(tmp_path: Path) -> None:
    out_dir = tmp_path / "out"
    out = cli("run", "ch3.planar4_sync", "--out", str(out_dir), "--t-final", "2")
    assert out.returncode == 0, out.stderr
    data = np.load(out_dir / "result.npz")
    assert data["t"][-1] == 2.0
    assert data["q.0"].shape == (data["t"].size, 3)  # to_dict(): {name}.{robot}
    metrics = json.loads((out_dir / "metrics.json").read_text())
    assert metrics["status"] == "finished" and metrics["scenario"] == "ch3.planar4_sync"
    assert "sync_error_peak" in metrics["metrics"]
    pngs = {p.name for p in out_dir.glob("*.png")}
    assert {"paths.png", "sync.png", "joints_agent1.png", "manipulability_agent4.png", "estimates.png",
            "torques.png", "storage.png"} <= pngs  # fmt: skip
    for p in out_dir.glob("*.png"):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert netrobots.Scenario.from_toml(out_dir / "scenario.toml") == netrobots.preset(
        "ch3.planar4_sync"
    ).set("t_final", 2.0)


def test_run_file_with_set(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    netrobots.preset("ch2.omni_human").set("t_final", 1.0).to_toml(path)
    out = cli("run", str(path), "--out", str(tmp_path / "o"), "--set", "robots.0.controller.K_s=2.5")
    assert out.returncode == 0, out.stderr
    assert {"joints.png", "tracking.png", "sync.png"} <= {p.name for p in (tmp_path / "o").glob("*.png")}
    saved = netrobots.Scenario.from_toml(tmp_path / "o" / "scenario.toml")
    assert saved.get("robots.0.controller.K_s") == 2.5


def test_run_errors_name_the_field(tmp_path: Path) -> None:
    out = cli("run", "ch2.omni_sync", "--out", str(tmp_path), "--set", "dt=-1")
    assert out.returncode == 2
    assert "dt" in out.stderr and "-1" in out.stderr and "Traceback" not in out.stderr
    out = cli("run", "no.such.preset", "--out", str(tmp_path))
    assert out.returncode == 2 and "no.such.preset" in out.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("dt = [\n")
    out = cli("run", str(bad), "--out", str(tmp_path))
    assert out.returncode == 2 and "bad.toml" in out.stderr and "syntax" in out.stderr


def test_version_and_info_still_work() -> None:
    assert cli("--version").stdout.strip() == f"netrobots {netrobots.__version__}"
    assert "PlanarArm" in cli("info").stdout
