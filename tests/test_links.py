"""What a packet link records (issue 19): per channel the sent signal, the value in use and its
age as signals on the recording grid, and the first changes of the value in use (its steps) in
``info["links"][key]["log"]``. Truth from the packet schedule, known independently of the
integrator: without loss or jitter over a constant delay T, the packet sent at k T_s arrives at
k T_s + T, so at t the value in use is the one sent at s(t) = floor((t − T) / T_s) T_s, its age
is t − s(t), and it equals what was sent then."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import netrobots

T12, T_S = 0.3, 4e-3  # the preset's delay on 1->2; a sample period of 4 recorded steps


def _omni(link: dict[str, object], t_final: float = 1.0) -> netrobots.Scenario:
    return (netrobots.preset("ch2.omni_sync_delay").set("t_final", t_final).set("record_every", 1)
            .set('edges.1->2.link', link))


@pytest.fixture(scope="module")
def clean() -> netrobots.Result:
    return netrobots.simulate(_omni({"sample_period": T_S}))


def test_the_value_in_use_is_what_was_sent_at_its_send_time(clean: netrobots.Result) -> None:
    t = clean.t
    assert clean.signal_info("link.1->2.received")["robots"] == [1]  # received by robot 2 (index 1)
    sent = clean.signal("link.1->2.sent", robot=1)
    got = clean.signal("link.1->2.received", robot=1)
    age = clean.signal("link.1->2.age", robot=1)
    before = t < T12 - 1e-9
    assert np.all(np.isnan(got[before])) and np.all(np.isnan(age[before]))
    after = ~before
    send = np.floor((t[after] - T12) / T_S + 1e-9) * T_S
    assert np.allclose(age[after], t[after] - send, atol=1e-9, rtol=0)
    assert age[after].min() >= T12 - 1e-9 and age[after].max() < T12 + T_S
    # the send times are on the recording grid (dt = 1 ms): compare with the sent signal there
    idx = np.rint(send / clean.scenario.get("dt")).astype(int)
    assert np.array_equal(got[after], sent[idx])


def test_the_log_gives_the_steps_of_the_received_signal(clean: netrobots.Result) -> None:
    log = clean.info["links"]["1->2"]["log"]
    t, s, v = np.asarray(log["t"]), np.asarray(log["send_t"]), np.asarray(log["value"])
    n = int(clean.metrics["packets_delivered"])
    assert len(t) == min(n, netrobots_log_rows()) and v.shape == (len(t), 3)
    assert np.allclose(t - s, T12, atol=1e-9) and np.allclose(np.diff(s), T_S, atol=1e-9)
    # each step's value is the value in use on the grid until the next step
    got = clean.signal("link.1->2.received", robot=1)
    for k in (0, 10, len(t) - 2):
        inside = (clean.t >= t[k] + 1e-9) & (clean.t < t[k + 1] - 1e-9)
        assert np.array_equal(got[inside], np.broadcast_to(v[k], got[inside].shape))


def netrobots_log_rows() -> int:
    return 2048  # netrobots_dde::LINK_LOG_CHANGES


def test_a_lost_packet_ages_the_value_in_use() -> None:
    r = netrobots.simulate(_omni({"sample_period": T_S, "loss": {"kind": "bernoulli", "p": 0.3}}, t_final=2.0))
    age = r.signal("link.1->2.age", robot=1)
    ok = np.isfinite(age)
    # a value in use after j losses in a row is j periods older than the newest possible
    lag = np.rint((age[ok] - T12) / T_S - 0.5 + 1e-6)
    assert lag.min() == 0 and lag.max() >= 2
    log = r.info["links"]["1->2"]["log"]
    assert len(log["t"]) == r.metrics["packets_delivered"]


def test_chapter_5_records_both_channels() -> None:
    sc = (netrobots.preset("ch5.position_feedback").set("t_final", 1.0)
          .set("setpoint.link_forward", {"sample_period": 2e-3})
          .set("setpoint.link_backward", {"sample_period": 2e-3}))
    r = netrobots.simulate(sc)
    assert r.signal_info("link.forward.age")["robots"] is None  # the controller's: a signal of the run
    assert r.signal_info("link.backward.age")["robots"] == [0]
    fwd = r.signal("link.forward.age")
    ok = np.isfinite(fwd)
    T1 = np.asarray(sc.setpoint_delays(r.t)[0])
    # the packet in use left at most one period before the newest that can have arrived
    assert np.all(fwd[ok] >= T1[ok] - 1e-6) and np.all(fwd[ok] <= T1[ok] + 2e-3 + 1e-3)
    assert set(r.info["links"]) == {"forward", "backward"}


def test_a_linked_run_draws_its_links(clean: netrobots.Result, tmp_path: Path) -> None:
    from netrobots.plotting import plot_result

    paths = plot_result(clean, tmp_path)
    assert tmp_path / "links.png" in paths and (tmp_path / "links.png").stat().st_size > 10_000
