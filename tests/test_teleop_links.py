"""Packet links on Chapter 4's channels (issue 19): ``teleop.link_master_to_slave`` /
``teleop.link_slave_to_master`` from Python, and the invariants of ``ch4.teleop_wall_packets``
that no claim states, checked against numbers that do not come from the engine: one packet per
sample period, Bernoulli losses within binomial bounds, latencies of T plus a uniform jitter, the
identity between the storage functionals (4.22) and Theorem 4.1's, and nothing different from
the continuous channel before the first packet can arrive."""

from __future__ import annotations

import math

import numpy as np
import pytest

import netrobots


@pytest.fixture(scope="module")
def runs() -> tuple[netrobots.Result, netrobots.Result]:
    """``ch4.teleop_wall_packets`` and ``ch4.teleop_wall`` (the continuous channel), cut to 20 s."""
    short = {"t_final": 20.0}
    packets = netrobots.simulate(netrobots.preset("ch4.teleop_wall_packets").update(short))
    cont = netrobots.simulate(netrobots.preset("ch4.teleop_wall").update(short))
    return packets, cont


def test_the_packet_counts_are_those_of_the_links(runs: tuple[netrobots.Result, netrobots.Result]) -> None:
    res, _ = runs
    assert res.status == "finished"
    sc = res.scenario
    t_final = float(sc.get("t_final"))
    t = {"master_to_slave": float(sc.get("teleop.delay_master_to_slave.value")),
         "slave_to_master": float(sc.get("teleop.delay_slave_to_master.value"))}
    total = 0
    for key in ("master_to_slave", "slave_to_master"):
        ts = float(sc.get(f"teleop.link_{key}.sample_period"))
        p = float(sc.get(f"teleop.link_{key}.loss.p"))
        jmax = float(sc.get(f"teleop.link_{key}.jitter.max"))
        link = res.info["links"][key]
        # samples at k T_s, k = 0, 1, … while k T_s < t_final (500 Hz over 20 s: 10 000; 100 Hz: 2 000)
        n = math.ceil(t_final / ts - 1e-9)
        assert link["sent"] == n
        total += n
        # Bernoulli(p) losses: within 4 standard deviations of n p
        sd = math.sqrt(n * p * (1 - p))
        assert abs(link["lost"] - n * p) <= 4 * sd, (key, link)
        # what is neither lost nor delivered is in flight: sent within the last T + jitter
        in_flight = n - link["lost"] - link["delivered"]
        assert 0 <= in_flight <= (t[key] + jmax) / ts + 1, (key, link)
        # latency = T + U(0, jmax): every one in [T, T + jmax], the mean T + jmax/2 within 4 sd of a mean
        assert t[key] - 1e-12 <= link["latency_max"] <= t[key] + jmax + 1e-12
        mean_sd = jmax / math.sqrt(12 * link["delivered"])
        assert abs(link["latency_mean"] - (t[key] + jmax / 2)) <= 4 * mean_sd, (key, link)
        # jitter above one period reorders
        assert link["reordered"] > 0
    assert res.metrics["packets_sent"] == total


def test_the_storage_functionals_and_the_start(runs: tuple[netrobots.Result, netrobots.Result]) -> None:
    res, cont = runs
    v41, v42 = res.signal("storage.thm_4_1"), res.signal("storage.thm_4_2")
    lam, k_r = float(res.scenario.get("teleop.lambda")), float(res.scenario.get("teleop.k_r"))
    x1, x2 = res.signal("X", robot=0), res.signal("X", robot=1)
    # (4.22) = Theorem 4.1's functional + λ k_r |X1 − X2|², over packets as over the continuous channel
    gap = lam * k_r * np.sum((x1 - x2) ** 2, axis=1)
    np.testing.assert_allclose(v42 - v41, gap, rtol=1e-9, atol=1e-12)
    # positive definite: every term is a square, a quadratic form of a positive matrix or a
    # windowed integral of one
    assert np.all(v41 >= 0.0) and np.all(res.signal("storage.thm_4_3") >= 0.0)
    # before the first packet can arrive (the smaller delay, 0.3 s) each arm reads the other's
    # history, as over the continuous channel: the same run, bit for bit
    early = res.t < 0.3 - 1e-9
    assert early.sum() > 10
    for name, robot in (("q", 0), ("q", 1), ("e", 1)):
        assert np.array_equal(res.signal(name, robot=robot)[early], cont.signal(name, robot=robot)[early])
    assert np.array_equal(v42[early], cont.signal("storage.thm_4_2")[early])


@pytest.mark.parametrize(("field", "value", "path"), [
    ("teleop.link_master_to_slave", {"sample_period": 0.01, "loss": {"kind": "bernoulli", "p": 1.5}},
     "teleop.link_master_to_slave.loss.p"),
    ("teleop.link_slave_to_master", {"sample_period": 1e-3}, "teleop.link_slave_to_master.sample_period"),
    ("teleop.link_slave_to_master", {"sample_period": 0.01, "hold": "energy"}, "teleop.link_slave_to_master.hold"),
    ("teleop.link_master_to_slave", {"sample_period": 0.01, "bandwidth": 500.0, "queue": 2, "share": "up"},
     "teleop.link_master_to_slave.share"),
])
def test_a_bad_link_is_refused_by_name(field: str, value: object, path: str) -> None:
    with pytest.raises(netrobots.InvalidInput) as err:
        netrobots.preset("ch4.teleop_wall").update({field: value})
    assert err.value.path == path


def test_the_link_fields_have_their_units() -> None:
    from netrobots.units import field_unit

    assert field_unit("teleop.link_master_to_slave.sample_period") == "s"
    assert field_unit("teleop.link_slave_to_master.jitter.max") == "s"
    assert field_unit("teleop.link_slave_to_master.loss.p") == "1"
    assert field_unit('edges."1->2".link.bandwidth') == "packets/s"


def test_an_absent_link_is_the_continuous_channel() -> None:
    base = netrobots.preset("ch4.teleop_damping").update({"t_final": 2.0})
    a = netrobots.simulate(base)
    b = netrobots.simulate(base.update({"teleop.link_master_to_slave": {"sample_period": 0.0}}))
    assert np.array_equal(a.signal("q", robot=1), b.signal("q", robot=1))
    assert "packets_sent" not in a.metrics and "packets_sent" not in b.metrics


def test_sampled_arms_over_links_of_their_own_period_see_what_the_continuous_channel_gives() -> None:
    """Both arms' laws sampled at 1 kHz read the other side only at their ticks k T_s. A link
    sampling at the same instants (no loss, no jitter) delivers at k T_s + T the value sent at
    k T_s, and an arrival at a tick counts as arrived: each tick reads X(t_k − T), exactly what the
    continuous channel gives there. So the motion is the same up to rounding; at T_s = 2 ms the
    ticks read packets up to 1 ms old and it is not."""
    sc = netrobots.preset("ch4.teleop_damping_1khz").set("t_final", 3.0)
    ref = netrobots.simulate(sc)

    def over_links(ts: float) -> netrobots.Result:
        linked = sc
        for key in ("master_to_slave", "slave_to_master"):
            linked = linked.set(f"teleop.link_{key}", {"sample_period": ts})
        return netrobots.simulate(linked)

    same, coarser = over_links(1e-3), over_links(2e-3)
    for i in range(2):
        q = np.asarray(ref.signal("q", i))
        assert np.abs(np.asarray(same.signal("q", i)) - q).max() < 1e-13
        assert np.abs(np.asarray(coarser.signal("q", i)) - q).max() > 1e-6
    assert same.info["links"]["master_to_slave"]["delivered"] > 0
