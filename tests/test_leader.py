"""Only some robots know the trajectory (issue 17 part 1, Section 6.1): the ``[reference]`` table
(crates/network/src/leader.rs), the presets ``beyond.leader_subset_1/_2/_5`` against the lags their
paths predict, the map ``map.beyond_leader`` and ``--only "beyond.leader*,map.beyond_leader"``.

Skipped on a native module built before the table existed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import netrobots
from netrobots import reproduce as rp
from netrobots.reproduce import beyond

LEADER = ["beyond.leader_subset_1", "beyond.leader_subset_2", "beyond.leader_subset_5"]


def _built() -> bool:
    try:
        netrobots.preset("beyond.leader_subset_1")
    except netrobots.NetRobotsError:
        return False
    return True


pytestmark = pytest.mark.skipif(not _built(), reason="the native module predates [reference] (rebuild crates/python)")


def test_only_selects_exactly_this_part() -> None:
    presets, maps = rp._select("beyond.leader*,map.beyond_leader")
    assert presets == LEADER and maps == ["map.beyond_leader"]
    assert "map.beyond_leader" not in rp.MAPS  # a bare reproduce runs the dissertation's four maps only
    for name in LEADER:
        assert "measured, no theorem claimed" in rp.CLAIMS[name].text


def test_path_lags_from_the_graph() -> None:
    # ch2.planar5_sync_delay's chain 1->2 (0.2 s) ->3 (0.6) ->4 (0.3) ->5 (0.25), reference 0.2 s late
    lags = [beyond.path_lags(netrobots.preset(n)) for n in LEADER]
    assert lags[0] == pytest.approx([0.2, 0.4, 1.0, 1.3, 1.55])
    assert lags[1] == pytest.approx([0.2, 0.4, 1.0, 0.2, 0.45])
    assert lags[2] == pytest.approx([0.2] * 5)
    # agent 1 averages three neighbours when it is not informed: no pure lag
    assert beyond.path_lags(netrobots.preset(LEADER[0]).set("reference.informed", [3])) is None


@pytest.mark.parametrize("name", LEADER)
def test_leader_presets_follow_their_path_lags(name: str) -> None:
    res = netrobots.simulate(netrobots.preset(name))
    rp.Context.clear()
    measured, passed = rp.CLAIMS[name].check(res, rp.Context(name, res))
    assert passed, measured
    lags = beyond.path_lags(res.scenario)
    assert lags is not None
    start = float(res.scenario.get("transient"))
    resid = beyond._lag_residual(res, lags, start)
    # the lag itself is large: |q_d(t) − q_d(t − L)| is 0.03 rad for L = 0.2 s, ~0.25 rad for 1.55 s
    now = beyond._lag_residual(res, [0.0] * len(lags), start)
    assert resid < 0.1 * now, (resid, now)
    m = res.metrics
    if name.endswith("_5"):
        assert m["tracking_error_uninformed_final"] == 0.0  # an empty group
    else:
        assert m["tracking_error_uninformed_peak_after_transient"] > m["tracking_error_informed_peak_after_transient"]
    assert m["storage_max_increase"] <= 1e-9 * float(res.signal("storage")[0])


def test_a_table_informing_everyone_without_delay_is_the_dissertations_run() -> None:
    base = netrobots.preset("ch2.planar5_sync_delay").set("t_final", 3.0)
    a = netrobots.simulate(base)
    b = netrobots.simulate(base.set("reference", {"informed": [1, 2, 3, 4, 5]}))
    for i in range(5):
        assert np.array_equal(a.signal("q", robot=i), b.signal("q", robot=i))
    assert np.array_equal(a.signal("storage"), b.signal("storage"))


@pytest.mark.parametrize(("field", "value", "path"), [
    ("reference.informed", [1, 6], "reference.informed.1"),
    ("reference.informed", [2, 2], "reference.informed.1"),
    ("reference.informed", [], "reference.informed"),
    ("reference.delay", {"kind": "constant", "value": -1.0}, "reference.delay.value"),
    ("reference.delays", [{"kind": "constant", "value": 0.1}] * 2, "reference.delays"),
])
def test_bad_values_are_refused_naming_the_field(field: str, value: object, path: str) -> None:
    with pytest.raises(netrobots.InvalidInput) as e:
        netrobots.preset("beyond.leader_subset_1").set(field, value)
    assert e.value.path == path


def test_a_small_leader_map(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(beyond, "_N_INFORMED", [1, 5])
    monkeypatch.setattr(beyond, "_T_REF", [0.0, 0.4])
    monkeypatch.setattr(beyond, "_MAPL_T", 10.0)
    summary = rp.reproduce(out=tmp_path / "l", only="map.beyond_leader", verbose=False, workers=1)
    (m,) = summary["maps"]
    assert m["error"] is None and m["runs"] == 4, m
    table = np.genfromtxt(tmp_path / "l" / "maps" / "map.beyond_leader.csv", delimiter=",", names=True)
    # five informed without delay: the dissertation's network, every robot on q_d itself
    five = (table["informed"] == 5) & (table["T_ref"] == 0.0)
    one = (table["informed"] == 1) & (table["T_ref"] == 0.4)
    assert table["tracking_error_peak_after_transient"][five] < table["tracking_error_peak_after_transient"][one]
    assert (tmp_path / "l" / "maps" / "map.beyond_leader.png").exists()
