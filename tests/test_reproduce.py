"""``netrobots reproduce``: the report of a quick run, --only filtering, pass/fail/crash and the
exit code, a (shrunken) stability map in the report."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pytest

import netrobots
from netrobots import reproduce as rp


def _cli(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="netrobots")
    sub = parser.add_subparsers(dest="command")
    rp._cli_add(sub)
    return rp._cli_run(parser.parse_args(argv))


def test_every_preset_has_a_claim() -> None:
    assert set(netrobots.list_presets()) <= set(rp.CLAIMS), set(netrobots.list_presets()) - set(rp.CLAIMS)
    assert set(rp.MAPS) == {"map.thm_5_3", "map.cor_5_1", "map.thm_4_2", "map.eq_3_21"}


def test_every_claim_cites_the_dissertation() -> None:
    """Each claim names the figure, theorem or passage of the dissertation it reproduces."""
    for name, claim in rp.CLAIMS.items():
        assert any(w in claim.text for w in ("Fig", "Theorem", "the text")), (name, claim.text)
    assert "0.96–1.17 rad" in rp.CLAIMS["ch3.planar4_sync"].text and "→ 1" not in rp.CLAIMS["ch3.planar4_sync"].text


@pytest.mark.parametrize("name", ["ch3.planar4_sync", "ch4.teleop_damping", "ch4.teleop_joint_limits",
                                  "ch4.teleop_obstacle", "ch4.teleop_obstacle_off", "ch4.teleop_wall", "ch5.direct",
                                  "ch5.scattering", "ch5.scaled", "ch5.position_feedback"])
def test_claims_read_the_one_result(name: str) -> None:
    """The checks of Chapters 4 and 5 (robots by ``signal(name, robot=i)``) and the reworded
    Chapter 3 claim pass on the result of ``netrobots.simulate``, without plots."""
    res = netrobots.simulate(netrobots.preset(name))
    rp.Context.clear()
    measured, passed = rp.CLAIMS[name].check(res, rp.Context(name, res))
    assert passed, measured
    assert "✗" not in measured


def test_only_filters_presets_and_maps() -> None:
    presets, maps = rp._select("ch5.*")
    assert presets == [n for n in netrobots.list_presets() if n.startswith("ch5.")] and maps == []
    assert rp._select("ch5.direct*") == (["ch5.direct"], [])
    assert rp._select("map.thm*") == ([], ["map.thm_5_3", "map.thm_4_2"])
    assert rp._select("ch4.teleop_wall, map.eq_3_21") == (["ch4.teleop_wall"], ["map.eq_3_21"])
    everything = rp._select(None)
    assert everything == (netrobots.list_presets(), list(rp.MAPS))
    with pytest.raises(netrobots.InvalidInput, match="matches no preset"):
        rp._select("ch9.*")
    # grouped presets stay together, and only when both are selected
    jobs = rp.pool._jobs(*rp._select("ch2.planar5_*,ch5.scaled"))
    assert ("group", ("ch2.planar5_nosync", "ch2.planar5_sync")) in jobs
    assert ("preset", "ch5.scaled") in jobs
    assert ("group", ("ch2.planar5_sync_delay", "ch2.planar5_sync_delay_1khz", "ch2.planar5_sync_packets")) in jobs
    assert ("group", ("ch2.planar5_sync_wifi", "ch2.planar5_sync_wifi_bernoulli")) in jobs
    # the packet run's claim compares with the continuous channel's: one job
    assert ("group", ("ch4.teleop_wall", "ch4.teleop_wall_packets")) in rp.pool._jobs(*rp._select("ch4.teleop_wall*"))


def test_quick_run_writes_the_report(tmp_path: Path) -> None:
    out = tmp_path / "rep"
    summary = rp.reproduce(out=out, only="ch5.direct*", verbose=False, workers=1)
    assert [r["name"] for r in summary["presets"]] == ["ch5.direct"] and summary["maps"] == []
    row = summary["presets"][0]
    assert row["passed"] is True and row["error"] is None and not summary["crashed"]
    md = (out / "report.md").read_text(encoding="utf-8")
    page = (out / "index.html").read_text(encoding="utf-8")
    claim = rp.CLAIMS["ch5.direct"].text
    for text in (md, page):
        assert "ch5.direct" in text and claim in text.replace("&#x27;", "'")
        assert "diverged at t = " in text  # the measured figure
    assert "| **PASS** |" in md and "class='PASS'>PASS<" in page
    figure = netrobots.preset("ch5.direct").figure
    assert f"![{figure} — configuration](presets/ch5.direct/configuration.png)" in md
    for p in row["plots"]:
        assert (out / p).exists() and f"src='{p}'" in page
    assert "run time: simulation" in md
    data = json.loads((out / "summary.json").read_text())
    assert data["presets"][0]["measured"] == row["measured"]


def test_a_failed_claim_is_reported_and_exits_0_a_crash_exits_1(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setitem(rp.CLAIMS, "ch5.direct", rp.Claim("a claim that fails", lambda r, c: ("measured 1.0 (< 0.5)", False)))
    assert _cli(["reproduce", "--out", str(tmp_path / "a"), "--only", "ch5.direct", "--quiet", "--workers", "1"]) == 0
    md = (tmp_path / "a" / "report.md").read_text(encoding="utf-8")
    assert "a claim that fails" in md and "measured 1.0 (< 0.5)" in md and "**FAIL**" in md
    assert "0/1 claims pass" in capsys.readouterr().out

    def boom(res: object, ctx: object) -> tuple[str, bool]:
        raise RuntimeError("criterion exploded")

    monkeypatch.setitem(rp.CLAIMS, "ch5.direct", rp.Claim("a claim that crashes", boom))
    assert _cli(["reproduce", "--out", str(tmp_path / "b"), "--only", "ch5.direct", "--quiet", "--workers", "1"]) == 1
    md = (tmp_path / "b" / "report.md").read_text(encoding="utf-8")
    assert "**CRASH**" in md and "criterion exploded" in md


def test_a_small_map_in_the_report(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """map.thm_5_3 shrunk to 2 × 2 runs of 3 s: the picture, the table and the two shares."""
    monkeypatch.setattr(rp.maps, "_C_540", [0.5, 1.5])
    monkeypatch.setattr(rp.maps, "_K2", [60.0, 900.0])
    monkeypatch.setattr(rp.maps, "_MAP5_T", 3.0)
    out = tmp_path / "m"
    summary = rp.reproduce(out=out, only="map.thm_5_3", verbose=False, workers=1)
    (m,) = summary["maps"]
    assert m["error"] is None and m["runs"] == 4
    # K2 = 60 < 50/T_M for T_M = 0.15, 0.45: inside and stable; K2 = 900 outside
    assert m["inside"] == 2 and m["bound_stable"] == 1.0
    assert (out / "maps" / "map.thm_5_3.png").exists() and (out / "maps" / "map.thm_5_3.csv").exists()
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "share of the bound's region that is stable: 100 %" in md
    assert "share of the stable region the bound misses:" in md
    assert "![Theorem 5.3 over (T_M, K2)" in md


@pytest.mark.skipif(sys.platform != "linux", reason="process pool start-up cost measured on Linux")
def test_two_processes(tmp_path: Path) -> None:
    """The parallel path (a spawn pool) gives the same rows as the in-process one."""
    summary = rp.reproduce(out=tmp_path / "p", only="ch5.direct,ch5.position_feedback", verbose=False, workers=2)
    assert [r["name"] for r in summary["presets"]] == ["ch5.direct", "ch5.position_feedback"]
    assert all(r["passed"] for r in summary["presets"]) and summary["processes"] == 2
