"""The Chapter 3 presets run and show their "must show" column of SCENARIOS.md, in numbers."""

from __future__ import annotations

import copy
import functools

import numpy as np
import pytest

import netrobots
from netrobots import Scenario

CH3 = [name for name in netrobots.list_presets() if name.startswith("ch3.")]
# V̇ ≤ 0: (3.16) for no delay, the functional of Theorem 3.2 for (3.22); not (3.15) under delays
PASSIVE = ["ch3.planar4_nosync", "ch3.planar4_sync", "ch3.planar4_tv", "ch3.omni3_tv"]


def without_subtask(name: str, robot: int) -> Scenario:
    data = netrobots.preset(name).to_dict()
    del data["robots"][robot]["controller"]["subtask"]
    data["name"] = f"{name} without the sub-task of agent {robot + 1}"
    return Scenario(data)


@functools.cache
def run(name: str, variant: str = "") -> netrobots.Result:
    if variant == "no_subtask_1":
        return netrobots.simulate(without_subtask(name, 0))
    if variant == "no_subtask_4":
        return netrobots.simulate(without_subtask(name, 3))
    return netrobots.simulate(netrobots.preset(name))


def peak(res: netrobots.Result, x: np.ndarray, start: float, stop: float | None = None) -> float:
    return float(np.nanmax(x[..., res.window(start, stop)]))


def mean(res: netrobots.Result, x: np.ndarray, start: float, stop: float | None = None) -> float:
    return float(np.nanmean(x[..., res.window(start, stop)]))


def rise(v: np.ndarray) -> float:
    return float(np.max(v - np.minimum.accumulate(v)))


@pytest.mark.parametrize("name", CH3)
def test_runs_to_the_end_with_finite_data(name: str) -> None:
    res = run(name)
    assert res.status == "finished", (res.diverged_at, res.reason)
    assert res.t[-1] == pytest.approx(res.scenario.get("t_final"))
    for i in range(res.n_robots):
        for sig in ("q", "qd", "X", "tau", "theta_hat", "r"):
            assert np.isfinite(res.signal(sig, robot=i)).all()
    assert res.metrics["tracking_error_peak"] == pytest.approx(res.tracking_error().max(), rel=1e-6)


@pytest.mark.parametrize("name", PASSIVE)
def test_storage_never_increases(name: str) -> None:
    res = run(name)
    v = res.storage
    scale = float(np.max(np.abs(v)))
    assert scale > 0
    assert rise(v) <= 1e-6 * scale, (rise(v), scale)
    assert res.metrics["storage_max_increase"] <= 1e-6 * scale


def test_planar4_nosync_each_tip_tracks_alone() -> None:
    """Fig 3.2a: without coupling every tip still converges to X_d (within 1 cm after 10 s)."""
    res = run("ch3.planar4_nosync")
    track = res.tracking_error()
    for i in range(4):
        assert peak(res, track[i], 10.0) < 0.01, i
        assert track[i, 0] > 0.1  # they start away from X_d


def test_planar4_sync_tips_synchronize_then_track() -> None:
    """Fig 3.2b: with K_s = 10 the tips come together before they reach X_d, and both errors vanish."""
    res, alone = run("ch3.planar4_sync"), run("ch3.planar4_nosync")
    sync, track = res.sync_error(), res.tracking_error().max(axis=0)
    assert peak(res, sync, 10.0) < 0.01 and peak(res, track, 10.0) < 0.01
    # synchronize first: the sync error drops below 5 cm earlier than the tracking error
    t_sync = res.t[np.argmax(sync < 0.05)]
    t_track = res.t[np.argmax(track < 0.05)]
    assert t_sync < t_track
    # and earlier than without coupling
    t_alone = alone.t[np.argmax(alone.sync_error() < 0.05)]
    assert t_sync < t_alone


def test_planar4_sync_subtask_drives_q11_to_one() -> None:
    """Fig 3.3: q_11 averages within 0.1 rad of 1 rad over the last 10 s with the sub-task, and
    stays far from 1 without it."""
    with_sub, without = run("ch3.planar4_sync"), run("ch3.planar4_sync", "no_subtask_1")
    q11 = with_sub.signal("q", robot=0)[:, 0]
    q11_free = without.signal("q", robot=0)[:, 0]
    assert abs(mean(with_sub, q11, 20.0) - 1.0) < 0.1
    assert abs(mean(without, q11_free, 20.0) - 1.0) > 0.3
    # the sub-task lives in the null space: the tip still tracks
    assert peak(with_sub, with_sub.tracking_error()[0], 10.0) < 0.01


def test_planar4_sync_subtask_raises_manipulability_of_agent4() -> None:
    """Fig 3.4: agent 4's manipulability averages higher with ψ4 = ∂det(J Jᵀ)/∂q than without."""
    with_sub, without = run("ch3.planar4_sync"), run("ch3.planar4_sync", "no_subtask_4")
    arm = with_sub.scenario.model(3)
    w_sub = np.array([arm.manipulability(q) for q in with_sub.signal("q", robot=3)])
    w_free = np.array([arm.manipulability(q) for q in without.signal("q", robot=3)])
    assert mean(with_sub, w_sub, 10.0) > mean(without, w_free, 10.0) * 1.05, (
        mean(with_sub, w_sub, 10.0), mean(without, w_free, 10.0))  # fmt: skip


def test_planar4_tv_beats_the_naive_coupling() -> None:
    """Fig 3.5–3.7: under the time-varying delays, (3.22) synchronizes better after 10 s than the
    delay-free law (3.15) applied naively, and keeps shrinking."""
    naive, tv = run("ch3.planar4_tv_naive"), run("ch3.planar4_tv")
    e_naive, e_tv = naive.sync_error(), tv.sync_error()
    assert peak(tv, e_tv, 10.0) < peak(naive, e_naive, 10.0)
    assert tv.metrics["sync_error_peak_after_transient"] < naive.metrics["sync_error_peak_after_transient"]
    # per axis, as Figs 3.6 (x) and 3.7 (y)
    for k in range(2):
        def axis_peak(res: netrobots.Result, k: int = k) -> float:
            x = [res.signal("X", robot=i)[:, k] for i in range(4)]
            errs = np.abs(np.array([x[j] - x[i] for j, i in res.scenario.edges()]))
            return peak(res, errs.max(axis=0), 10.0)

        assert axis_peak(tv) < axis_peak(naive), k
    assert peak(tv, e_tv, 20.0) < peak(tv, e_tv, 10.0, 20.0)


def test_omni3_tv_bounded_and_synchronizing() -> None:
    """Fig 3.8b–3.10: bounded torques and estimates; the sync error falls from ~100 mm to below
    1 mm within one lap, and its peak keeps falling lap after lap (the adaptive residual)."""
    res = run("ch3.omni3_tv")
    e = res.sync_error()  # mm (controller units)
    laps = [peak(res, e, a, a + 10.0) for a in (0.0, 10.0, 20.0, 30.0)]
    assert laps[0] > 50.0 and laps[1] < 0.01 * laps[0]
    assert all(b < a for a, b in zip(laps, laps[1:])), laps
    for i in range(3):
        tau = res.signal("tau", robot=i)
        assert np.max(np.abs(tau[res.window(10.0)])) < 1000.0  # mN·m: the Omni's scale
        th = res.signal("theta_hat", robot=i)
        th0 = np.array(res.scenario.get(f"robots.{i}.controller.theta0"))
        assert np.max(np.abs(th - th0)) < 0.5 * np.max(np.abs(th0))


def test_omni3_with_the_delay_free_law_runs_and_warns() -> None:
    """Fig 3.8a's run: (3.15) under the time-varying delays is covered by no theorem; it runs, and
    the result says so."""
    sc = netrobots.preset("ch3.omni3_tv").update({"coupling.law": "3.15", "t_final": 20.0})
    naive = netrobots.simulate(sc)
    assert naive.status == "finished"
    assert any("3.22" in w for w in naive.warnings), naive.warnings


def test_without_subtask_helper_keeps_the_rest() -> None:
    sc = without_subtask("ch3.planar4_sync", 0)
    base = netrobots.preset("ch3.planar4_sync")
    assert sc.get("robots.3.controller.subtask.kind") == "det_jjt"
    d0, d1 = copy.deepcopy(base.to_dict()), sc.to_dict()
    del d0["robots"][0]["controller"]["subtask"]
    d0["name"] = d1["name"]
    assert d0 == d1
