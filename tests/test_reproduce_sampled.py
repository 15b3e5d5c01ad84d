"""``netrobots reproduce`` for the sampled-data controllers (issue 16): the ``ch5.position_feedback_1khz``
claim, and ``map.sampled_ch5`` (shrunk) selected only by its pattern, with the continuous loop's
Corollary 5.1 over it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import netrobots
from netrobots import reproduce as rp
from netrobots.reproduce import sampled


def test_the_sampled_map_runs_only_when_named() -> None:
    assert "map.sampled_ch5" not in rp._select(None)[1]
    assert rp._select("map.sampled_*") == ([], ["map.sampled_ch5"])
    assert "ch5.position_feedback_1khz" in rp.CLAIMS


def test_the_1khz_claim_passes_on_its_run() -> None:
    res = netrobots.simulate(netrobots.preset("ch5.position_feedback_1khz"))
    rp.Context.clear()
    measured, passed = rp.CLAIMS["ch5.position_feedback_1khz"].check(res, rp.Context("ch5.position_feedback_1khz", res))
    assert passed, measured
    assert "sampled at 1000 Hz" in measured


def test_a_small_sampled_map(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """2 × 2 runs of 8 s: K2 = 130 < (K1 + B_n)/T_M = 300 is inside the continuous bound and stable at
    T_s = 1 ms; K2 = 550 is outside."""
    monkeypatch.setattr(sampled, "_TS", [1e-3, 50e-3])
    monkeypatch.setattr(sampled, "_K2S", [130.0, 550.0])
    monkeypatch.setattr(sampled, "_MAPS_T", 8.0)
    out = tmp_path / "s"
    summary = rp.reproduce(out=out, only="map.sampled_*", verbose=False, workers=1)
    (m,) = summary["maps"]
    assert m["error"] is None and m["runs"] == 4 and m["inside"] == 2, m
    assert (out / "maps" / "map.sampled_ch5.png").exists()
    assert "stable runs inside Corollary 5.1" in m["measured"]
    import pandas as pd

    df = pd.read_csv(out / "maps" / "map.sampled_ch5.csv")
    fast = df[(df["setpoint.controller.sample_period"] == 1e-3) & (df["setpoint.K2"] == 130.0)]
    assert (fast["status"] == "finished").all() and np.all(fast["error_after_half"] < 0.2 * fast["peak_error"])
