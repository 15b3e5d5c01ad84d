"""The Chapter 2 presets run and show their "must show" column of SCENARIOS.md, in numbers.

Each preset runs once per session (cached). Windows and thresholds are stated next to each test.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

import netrobots

CH2 = [name for name in netrobots.list_presets() if name.startswith("ch2.")]
# presets whose theorem guarantees V̇ ≤ 0 for its storage function (no human input)
PASSIVE = ["ch2.omni_sync", "ch2.omni_sync_delay", "ch2.planar5_nosync", "ch2.planar5_sync",
           "ch2.planar5_sync_delay"]  # fmt: skip


@functools.cache
def run(name: str) -> netrobots.Result:
    return netrobots.simulate(netrobots.preset(name))


def peak(res: netrobots.Result, x: np.ndarray, start: float, stop: float | None = None) -> float:
    return float(np.nanmax(x[..., res.window(start, stop)]))


def mean(res: netrobots.Result, x: np.ndarray, start: float, stop: float | None = None) -> float:
    return float(np.nanmean(x[..., res.window(start, stop)]))


def rise(v: np.ndarray) -> float:
    """Largest rise of v over any earlier value."""
    return float(np.max(v - np.minimum.accumulate(v)))


@pytest.mark.parametrize("name", CH2)
def test_runs_to_the_end_with_finite_data(name: str) -> None:
    res = run(name)
    assert res.status == "finished", (res.diverged_at, res.reason)
    assert res.t[-1] == pytest.approx(res.scenario.get("t_final"))
    for i in range(res.n_robots):
        for sig in ("q", "qd", "tau", "theta_hat", "s"):
            assert np.isfinite(res.signal(sig, robot=i)).all()
    # the engine's metrics agree with the errors recomputed here from the recorded q
    assert res.metrics["tracking_error_peak"] == pytest.approx(res.tracking_error().max(), rel=1e-6)
    assert res.metrics["sync_error_peak"] == pytest.approx(res.sync_error().max(), rel=1e-6)


@pytest.mark.parametrize("name", PASSIVE)
def test_storage_never_increases(name: str) -> None:
    """V̇ ≤ 0 (2.15), (2.21), (2.34) and its delayed form: rises at most integration error."""
    res = run(name)
    v = res.storage
    assert res.storage_name
    scale = float(np.max(np.abs(v)))
    assert scale > 0
    assert rise(v) <= 1e-6 * scale, (rise(v), scale)
    assert res.metrics["storage_max_increase"] <= 1e-6 * scale


def test_omni_sync_synchronizes_with_bounded_estimates() -> None:
    """Fig 2.2, 2.3: the sync error falls to a small fraction of its start; Θ̂ stays bounded."""
    res = run("ch2.omni_sync")
    e = res.sync_error()
    assert e[0] > 0.3  # the agents start apart (0.1 rad per joint and more)
    assert peak(res, e, 5.0) < 0.05 * e[0]
    assert peak(res, e, 25.0) < 0.02 * e[0]
    theta0 = np.array(res.scenario.get("robots.0.controller.theta0"))
    for i in range(res.n_robots):
        th = res.signal("theta_hat", robot=i)
        assert np.max(np.abs(th)) < 2.0 * np.max(np.abs(theta0))
    # tracking too (asymptotically, with adaptation)
    assert peak(res, res.tracking_error(), 25.0) < 0.1 * res.tracking_error()[:, 0].max()


def test_omni_sync_independent_of_delay() -> None:
    """Fig 2.4–2.6: with T12 = 0.3, T21 = 0.5 the agents synchronize to the level of the
    delay-free run (what is left is the adaptive tracking residual, the same in both)."""
    free, late = run("ch2.omni_sync"), run("ch2.omni_sync_delay")
    e, e_free = late.sync_error(), free.sync_error()
    assert peak(late, e, 5.0) < 0.01 * e[0]
    for a in (5.0, 10.0, 15.0, 20.0, 25.0):
        ratio = peak(late, e, a, a + 5.0) / peak(free, e_free, a, a + 5.0)
        assert 0.8 < ratio < 1.25, (a, ratio)
    for i in range(late.n_robots):
        th = late.signal("theta_hat", robot=i)
        assert np.isfinite(th).all() and np.max(np.abs(th)) < 200.0


@pytest.mark.parametrize("name", ["ch2.omni_human", "ch2.omni_human_delay"])
def test_human_input_moves_all_agents_together(name: str) -> None:
    """Fig 2.7–2.9: while the human pushes agent 3's base joint (10–15 s) every agent leaves q_d,
    in the same direction as agent 3; after the push they all return; errors stay bounded."""
    res = run(name)
    track = res.tracking_error()  # (3, T)
    before = [mean(res, track[i], 6.0, 10.0) for i in range(3)]
    during = [mean(res, track[i], 11.0, 15.0) for i in range(3)]
    after = [mean(res, track[i], 21.0, 25.0) for i in range(3)]
    for i in range(3):
        assert during[i] > 3.0 * before[i], (i, before, during)
        assert after[i] < 1.5 * before[i], (i, before, after)
    # together: agents 1 and 2 are pulled the way agent 3 is pushed (joint 1, the pushed one)
    push = res.window(11.0, 15.0)
    dev = [res.signal("q", robot=i)[push, 0] - res.desired()[push, 0] for i in range(3)]
    assert np.sign(dev[2].mean()) == np.sign(dev[0].mean()) == np.sign(dev[1].mean())
    assert min(abs(dev[0].mean()), abs(dev[1].mean())) > 0.2 * abs(dev[2].mean())
    # bounded: never further than 0.5 rad from q_d; the sync error returns to its pre-push level
    assert track.max() < 0.5
    e = res.sync_error()
    assert e.max() < 0.5
    assert peak(res, e, 21.0) < 2.0 * peak(res, e, 5.0, 10.0) + 1e-3


def test_planar5_sync_halves_tracking_and_sync_errors() -> None:
    """Fig 2.11 vs 2.12: after t = 5 s the peak tracking and synchronization errors with the
    coupling (2.33) are at most half those without coupling."""
    alone, sync = run("ch2.planar5_nosync"), run("ch2.planar5_sync")
    m0, m1 = alone.metrics, sync.metrics
    assert m1["tracking_error_peak_after_transient"] <= 0.5 * m0["tracking_error_peak_after_transient"]
    assert m1["sync_error_peak_after_transient"] <= 0.5 * m0["sync_error_peak_after_transient"]
    # cross-check the engine's metrics against the recorded signals
    assert peak(sync, sync.sync_error(), 5.0) == pytest.approx(m1["sync_error_peak_after_transient"], rel=1e-6)
    assert peak(alone, alone.tracking_error(), 5.0) == pytest.approx(
        m0["tracking_error_peak_after_transient"], rel=1e-6
    )


def test_planar5_sync_delay_delay_output_sync_error_keeps_shrinking() -> None:
    """Fig 2.13, (2.18): max over edges of |s_j(t − T_ji) − s_i(t)|; each 5-second window's peak
    after the transient is below the one before, and the sync error of q goes to zero too."""
    res = run("ch2.planar5_sync_delay")
    e = res.sync_error(delayed=True)
    peaks = [peak(res, e, a, a + 5.0) for a in (5.0, 10.0, 15.0, 20.0, 25.0)]
    assert all(b < a for a, b in zip(peaks, peaks[1:])), peaks
    assert peaks[-1] < 0.2 * peaks[0]
    q_sync = res.sync_error()
    assert peak(res, q_sync, 25.0) < 0.2 * peak(res, q_sync, 0.0, 5.0)


def test_planar5_gamma_is_computed() -> None:
    """Lemma A.1: the positive left null vector of L_w; the project computes it (SCENARIOS.md)."""
    sc = netrobots.preset("ch2.planar5_sync")
    n = sc.n_robots
    lw = np.zeros((n, n))
    for j, i in sc.edges():
        w = sc.get(f"edges.{j + 1}->{i + 1}.weight")
        lw[i, j] -= w
        lw[i, i] += w
    u, s, vt = np.linalg.svd(lw.T)
    gamma = vt[-1] / vt[-1][0]
    np.testing.assert_allclose(gamma, [1.0, 4 / 3, 12 / 11, 0.7, 0.375], rtol=1e-9)  # ERRATA 5
    assert s[-1] < 1e-9


def test_planar5_too_long_a_step_is_warned_about() -> None:
    """SCENARIOS.md: the L_w network is stiff (~1.9e3 1/s); dt = 1.5e-3 is refused politely —
    a warning, and a "diverged" status rather than NaN reported as finished."""
    sc = netrobots.preset("ch2.planar5_sync").update({"dt": 1.5e-3, "record_every": 10, "t_final": 5.0})
    res = netrobots.simulate(sc)
    assert any("dt" in w and "too large" in w for w in res.warnings), res.warnings
    assert res.status == "diverged" and res.diverged_at is not None
    # the preset's own step draws no warning (its transient window shortened with the run)
    short = netrobots.preset("ch2.planar5_sync").update({"t_final": 1.0, "transient": 0.5})
    assert not any(w for w in netrobots.simulate(short).warnings)
