"""The section "beyond the dissertation: measured, no theorem claimed" of ``netrobots reproduce``
(issue 17, parts 2 and 4): its presets, claims and maps, and ``--only "beyond.*,map.beyond_*"``
selecting exactly it. Fast (shrunken maps).

The set-point tests (``beyond.scattering_tracking``, ``beyond.position_feedback_tracking``,
``map.beyond_tracking``) need the native module built with the moving reference of
``crates/waves`` (``setpoint.q_d`` as a table); they are skipped on an older build.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import netrobots
from netrobots import reproduce as rp
from netrobots.plotting import plot_result
from netrobots.reproduce import beyond

BEYOND_PRESETS = ["beyond.leader_subset_1", "beyond.leader_subset_2", "beyond.leader_subset_5",
                  "beyond.planar4_pose", "beyond.position_feedback_tracking", "beyond.scattering_tracking",
                  "beyond.teleop_pose", "beyond.teleop_tv_delay"]


def _moving_reference_built() -> bool:
    try:
        netrobots.preset("beyond.scattering_tracking")
    except netrobots.NetRobotsError:
        return False
    return True


needs_rebuild = pytest.mark.skipif(not _moving_reference_built(),
                                   reason="the native module predates setpoint.q_d as a sinusoid (rebuild crates/python)")


def test_only_selects_exactly_the_beyond_section() -> None:
    presets, maps = rp._select("beyond.*,map.beyond_*")
    assert presets == BEYOND_PRESETS and maps == ["map.beyond_tracking", "map.beyond_teleop_tv",
                                                       "map.beyond_teleop_tv_packets", "map.beyond_teleop_packets",
                                                       "map.beyond_leader"]
    assert set(presets) <= set(rp.CLAIMS) and all(beyond.is_beyond(n) for n in presets + maps)
    # a bare run: every preset, the dissertation's four maps
    assert rp._select(None)[1] == list(rp.MAPS) and not any(beyond.is_beyond(n) for n in rp.MAPS)
    for name in BEYOND_PRESETS:
        assert "measured, no theorem claimed" in rp.CLAIMS[name].text


def test_teleop_tv_delay_claim_and_numbers() -> None:
    res = netrobots.simulate(netrobots.preset("beyond.teleop_tv_delay"))
    rp.Context.clear()
    measured, passed = rp.CLAIMS["beyond.teleop_tv_delay"].check(res, rp.Context("beyond.teleop_tv_delay", res))
    assert passed, measured
    assert res.metrics["storage_max_over_initial"] <= 1.0 + 1e-9
    assert max(res.metrics[k] for k in ("e1_final", "e2_final")) < 1e-5  # measured 1.5e-6
    assert "Λ = 1.620 > λ = 0.8" in measured and "T1 + T2 = 0.9 s Λ = 1.354" in measured


def test_a_small_teleop_tv_map_in_the_report(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(beyond, "_AMP", [0.05, 0.28])
    monkeypatch.setattr(beyond, "_RATE", [0.1, 0.9])
    monkeypatch.setattr(beyond, "_MAPV_T", 20.0)
    out = tmp_path / "b"
    summary = rp.reproduce(out=out, only="map.beyond_teleop_tv", verbose=False, workers=1)
    (m,) = summary["maps"]
    assert m["error"] is None and m["runs"] == 4 and m["inside"] == 4
    table = np.genfromtxt(out / "maps" / "map.beyond_teleop_tv.csv", delimiter=",", names=True)
    assert np.all(table["storage_max_over_initial"] <= 1.0 + 1e-9)
    md = (out / "report.md").read_text(encoding="utf-8")
    assert f"## {beyond.SECTION}" in md and "- measured: 4/4 runs finished" in md
    assert (out / "maps" / "map.beyond_teleop_tv.png").exists()


def test_a_small_teleop_tv_map_over_packets(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """map.beyond_teleop_tv_packets shrunk to 2 × 2 runs of 10 s: every run over 100 Hz links
    sends one packet per period on each channel and keeps (4.22) at or below V(0)."""
    monkeypatch.setattr(beyond, "_AMP", [0.05, 0.28])
    monkeypatch.setattr(beyond, "_RATE", [0.1, 0.9])
    monkeypatch.setattr(beyond, "_MAPV_T", 10.0)
    out = tmp_path / "v"
    summary = rp.reproduce(out=out, only="map.beyond_teleop_tv_packets", verbose=False, workers=1)
    (m,) = summary["maps"]
    assert m["error"] is None and m["runs"] == 4 and m["inside"] == 4
    table = np.genfromtxt(out / "maps" / "map.beyond_teleop_tv_packets.csv", delimiter=",", names=True)
    assert np.all(table["packets_sent"] == 2 * np.ceil(10.0 / 0.01 - 1e-9))
    assert np.all(table["storage_max_over_initial"] <= 1.0 + 1e-9)


def test_a_small_teleop_packets_map_in_the_report(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """map.beyond_teleop_packets shrunk to 2 × 2 runs of 10 s: T_s = 2 ms is inside Theorem 4.2's
    region at T̄ = 0.7 + 4 T_s, T_s = 0.5 s (T̄ = 2.7 s > the 1.72 s where Λ = λ = 0.8) outside."""
    monkeypatch.setattr(beyond, "_TS", [0.002, 0.5])
    monkeypatch.setattr(beyond, "_LOSS", [0.0, 0.3])
    monkeypatch.setattr(beyond, "_MAPP_T", 10.0)
    out = tmp_path / "p"
    summary = rp.reproduce(out=out, only="map.beyond_teleop_packets", verbose=False, workers=1)
    (m,) = summary["maps"]
    assert m["error"] is None and m["runs"] == 4 and m["inside"] == 2
    table = np.genfromtxt(out / "maps" / "map.beyond_teleop_packets.csv", delimiter=",", names=True)
    # each run's links sent one packet per period on each of the two channels
    for ts, sent in zip(table["sample_period"], table["packets_sent"]):
        assert sent == 2 * np.ceil(10.0 / ts - 1e-9)
    assert (out / "maps" / "map.beyond_teleop_packets.png").exists()


@needs_rebuild
@pytest.mark.parametrize("name", ["beyond.scattering_tracking", "beyond.position_feedback_tracking"])
def test_tracking_presets(name: str) -> None:
    res = netrobots.simulate(netrobots.preset(name))
    rp.Context.clear()
    measured, passed = rp.CLAIMS[name].check(res, rp.Context(name, res))
    assert passed, measured
    e = np.max(np.abs(res.signal("q", robot=0) - res.signal("q_d")), axis=1)[res.window(res.t[-1] / 2)]
    # crates/waves/tests/tracking.rs: 8.62e-3 (scattering), 1.57e-2 rad (position feedback)
    assert e.max() == pytest.approx(8.62e-3 if "scattering" in name else 1.569e-2, rel=0.02)
    if "scattering" in name:
        assert res.metrics["energy_balance_residual"] < 1e-6 and res.metrics["reference_work"] > 1.0


@needs_rebuild
def test_a_small_tracking_map(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(beyond, "_TM", [0.1, 0.45])
    monkeypatch.setattr(beyond, "_OMEGA_QD", [0.25, 2.0])
    monkeypatch.setattr(beyond, "_MAPT_T", 20.0)
    summary = rp.reproduce(out=tmp_path / "t", only="map.beyond_tracking", verbose=False, workers=1)
    (m,) = summary["maps"]
    assert m["error"] is None and m["runs"] == 4 and m["inside"] == 2  # Corollary 5.1: T_M < 90/370 = 0.243 s
    assert "RMS |q − q_d|" in m["measured"]


# --- end-effector orientation (issue 17 part 3) ---------------------------------------------------


def test_planar4_pose_claim_and_numbers(tmp_path: Path) -> None:
    """Two 4-link arms on the pose (x, y, φ): the orientation error from 0.8 rad to below 1e-3 rad past
    the transient, the storage (3.16) never rising, and the figures with φ − φ_d."""
    res = netrobots.simulate(netrobots.preset("beyond.planar4_pose"))
    rp.Context.clear()
    measured, passed = rp.CLAIMS["beyond.planar4_pose"].check(res, rp.Context("beyond.planar4_pose", res))
    assert passed, measured
    x, xd = res.signal("X", robot=0), res.desired()
    assert x.shape[1] == 3 == xd.shape[1]
    # φ = Σ q, independently of the engine's kinematics
    assert np.allclose(x[:, 2], res.signal("q", robot=0).sum(axis=1), atol=1e-12)
    assert abs(x[0, 2] - xd[0, 2]) == pytest.approx(0.8, abs=1e-12)
    assert res.metrics["orientation_error_peak_after_transient"] < 1e-3
    assert res.metric_units["orientation_error_final"] == "rad"
    assert res.metrics["storage_max_increase"] <= 1e-9 * res.signal("storage")[0]
    files = {p.name for p in plot_result(res, tmp_path)}
    assert "orientation.png" in files


def test_teleop_pose_claim_and_numbers(tmp_path: Path) -> None:
    res = netrobots.simulate(netrobots.preset("beyond.teleop_pose"))
    rp.Context.clear()
    measured, passed = rp.CLAIMS["beyond.teleop_pose"].check(res, rp.Context("beyond.teleop_pose", res))
    assert passed, measured
    x1, x2 = res.signal("X", robot=0), res.signal("X", robot=1)
    # φ_1(0) = 1.2 + 0.8 − 0.5, φ_2(0) = 0.5 − 0.3 + 0.3: 1 rad apart
    assert (x1[0, 2], x2[0, 2]) == (pytest.approx(1.5, abs=1e-12), pytest.approx(0.5, abs=1e-12))
    assert res.metrics["orientation_error_peak"] == pytest.approx(1.0, abs=1e-9)
    assert res.metrics["orientation_error_final"] < 1e-3
    assert res.metrics["storage_max_over_initial"] <= 1.0 + 1e-9
    assert "Λ = 1.620 > λ = 0.8" in measured
    files = {p.name for p in plot_result(res, tmp_path)}
    assert "orientation.png" in files


@pytest.mark.parametrize(("path", "value", "where"), [
    ("robots.0.controller.task", "attitude", "robots.0.controller.task"),
    ("robots.0.controller.task_scale", 10.0, "robots.0.controller.task_scale"),
    ("trajectory.offset", [1.4, 1.0], "trajectory.offset"),
])
def test_a_bad_pose_field_is_refused_by_name(path: str, value: object, where: str) -> None:
    with pytest.raises(netrobots.InvalidInput) as err:
        netrobots.preset("beyond.planar4_pose").update({path: value})
    assert err.value.path == where


def test_a_two_link_master_cannot_hold_a_pose() -> None:
    sc = netrobots.preset("ch4.teleop_damping").to_dict()
    sc["teleop"]["task"] = "pose"
    with pytest.raises(netrobots.InvalidInput) as err:
        netrobots.Scenario(sc)
    assert err.value.path == "teleop.task" and "robots.0" in str(err.value)
