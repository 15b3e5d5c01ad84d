"""A generated network (the ``[network]`` table of docs/scenario.md) seen from Python: the
scenario reports the robots and edges it stands for, runs, and sweeps over its fields."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

import netrobots

RING = Path(__file__).resolve().parent.parent / "examples" / "ring_1000.toml"


def small_ring(n: int = 6) -> netrobots.Scenario:
    doc = tomllib.loads(RING.read_text(encoding="utf-8"))
    doc["network"]["n"] = n
    doc["t_final"] = 0.5
    doc["record_every"] = 10
    return netrobots.Scenario.from_dict(doc)


def test_a_generated_ring_reports_its_robots_edges_and_models() -> None:
    sc = small_ring(6)
    assert sc.n_robots == 6
    # robot i receives robot i-1 (0-based (j, i) pairs), once around the ring
    assert sorted(sc.edges()) == sorted(((i - 1) % 6, i) for i in range(6))
    assert np.allclose(sc.delay(5, 0, np.array([0.0, 1.0])), 0.1)
    arm = sc.model(3)
    assert np.allclose(arm.link_lengths, [1.2, 1.2])


def test_a_generated_ring_runs_every_robot() -> None:
    res = netrobots.simulate(small_ring(6))
    assert res.status == "finished"
    assert res.n_robots == 6
    q = np.stack([res.signal("q", robot=i) for i in range(6)])
    assert q.shape[0] == 6 and np.isfinite(q).all()
    # q0_spread = 0.5 rad: the robots start apart, from the seeded spread
    assert np.ptp(q[:, 0, 0]) > 0.05


def test_bad_generated_fields_name_their_path() -> None:
    with pytest.raises(netrobots.InvalidInput) as e:
        small_ring(6).set("network.n", 0)
    assert "network.n" in str(e.value)
    with pytest.raises(netrobots.InvalidInput) as e:
        small_ring(6).set("network.topology", "star")
    assert "network.topology" in str(e.value)
