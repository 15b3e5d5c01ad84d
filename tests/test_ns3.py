"""Traces from ns-3 (python/netrobots/network_ns3.py, python/netrobots/_ns3/netrobots_ns3.cc).

The point-to-point case against its analytic latency (propagation + serialization of the packet
with its UDP/IP/PPP headers), a DropTail queue overflowing under cross traffic (losses, bounded
queueing, bursts), Wi-Fi contention of the five-arm network at 1 kHz against one stream alone,
determinism by seed. Skipped, with the reason, when ns-3 (libns3-dev) is not installed; the
channel extraction and the missing-ns-3 error run everywhere.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import pytest

import netrobots
import netrobots.network_ns3 as ns3
from netrobots.errors import InvalidInput, NetRobotsError


def _have_ns3() -> str | None:
    try:
        ns3._find_ns3()
    except NetRobotsError as err:
        return str(err)
    return None


_MISSING = _have_ns3()
needs_ns3 = pytest.mark.skipif(_MISSING is not None, reason=f"ns-3 not installed ({_MISSING})")

# UDP (8) + IPv4 (20) + PPP (2) bytes around the payload on a point-to-point link
P2P_HEADERS = 8 + 20 + 2


def _rows(path: Path) -> list[tuple[int, float, float | None]]:
    with path.open() as f:
        body = list(csv.reader(f))
    assert body[0] == ["sequence", "send_time", "arrival_time"]
    return [(int(r[0]), float(r[1]), float(r[2]) if r[2] else None) for r in body[1:]]


def _one_edge(t_final: float = 1.0) -> netrobots.Scenario:
    """Two robots of the five-arm preset, edges 1->2 and 2->1 (the graph strongly connected)."""
    base = netrobots.preset("ch2.planar5_sync_delay").to_dict()
    base["robots"] = base["robots"][:2]
    edge = {"weight": 1.0, "delay": {"kind": "constant", "value": 0.1}}
    base["edges"] = {"1->2": edge, "2->1": edge}
    base["t_final"] = t_final
    base.pop("transient", None)
    return netrobots.Scenario(base)


# --- everywhere ------------------------------------------------------------------------------

def test_channels_of_every_chapter() -> None:
    net = ns3.channels(netrobots.preset("ch2.planar5_sync_delay"), sample_period=1e-3, keep_delay=True)
    edges = netrobots.preset("ch2.planar5_sync_delay").edges()
    assert [(int(c.sender) - 1, int(c.receiver) - 1) for c in net] == edges
    by = {c.path: c for c in net}
    assert by["edges.4->1.link"].extra_delay == 0.8 and by["edges.4->1.link"].name == "edge_4_to_1"
    assert all(c.packet_size == 16 + 16 * 2 and c.duration == 30.0 and c.sample_period == 1e-3 for c in net)
    tele = ns3.channels(netrobots.preset("ch4.teleop_wall"), sample_period=2e-3)
    assert [(c.name, c.sender, c.receiver) for c in tele] == [
        ("master_to_slave", "master", "slave"), ("slave_to_master", "slave", "master")]
    assert all(c.extra_delay == 0.0 for c in tele)
    sp = ns3.channels(netrobots.preset("ch5.scattering"), sample_period=1e-3, keep_delay=True, extra_delay=1e-3)
    assert [(c.path, c.sender, c.extra_delay) for c in sp] == [
        ("setpoint.link_forward", "robot", 0.3 + 1e-3), ("setpoint.link_backward", "controller", 0.2 + 1e-3)]


def test_channels_refuse_what_cannot_be_simulated() -> None:
    s = netrobots.preset("ch2.planar5_sync_delay")
    with pytest.raises(InvalidInput) as err:
        ns3.channels(s)  # continuous channels, no period given
    j, i = s.edges()[0]
    assert err.value.path == f"edges.{j + 1}->{i + 1}.link.sample_period"
    with pytest.raises(InvalidInput, match="packet_size"):
        ns3.channels(s, sample_period=1e-3, packet_size=8)
    with pytest.raises(InvalidInput, match="keep_delay"):
        ns3.channels(netrobots.preset("ch3.planar4_tv"), sample_period=1e-3, keep_delay=True)
    with pytest.raises(InvalidInput, match="topology"):
        ns3.generate(s, "token-ring", "unused", sample_period=1e-3)
    with pytest.raises(InvalidInput, match="not an option"):
        ns3.generate(s, "p2p", "unused", sample_period=1e-3, colour="red")


def test_a_link_sample_period_is_the_channels() -> None:
    try:
        s = netrobots.preset("ch2.planar5_sync_delay").update({"edges.3->1.link": {"sample_period": 2e-3}})
    except InvalidInput as err:
        pytest.skip(f"edges.*.link not yet read by the network chapter ({err})")
    by = {c.path: c for c in ns3.channels(s, sample_period=1e-3)}
    assert by["edges.3->1.link"].sample_period == 2e-3 and by["edges.4->1.link"].sample_period == 1e-3


def test_without_ns3_a_clear_error(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("NETROBOTS_NS3_INCLUDE", str(tmp_path / "nowhere"))
    with pytest.raises(NetRobotsError, match="apt-get install libns3-dev"):
        ns3.build()


def test_link_changes_point_at_the_files(tmp_path: Path) -> None:
    changes = ns3.link_changes({"edges.1->2.link": tmp_path / "a.csv"}, hold="zero")
    assert changes == {"edges.1->2.link": {"kind": "trace", "file": str((tmp_path / "a.csv").resolve()),
                                           "hold": "zero"}}


# --- with ns-3 -------------------------------------------------------------------------------

@needs_ns3
@pytest.mark.parametrize(("rate", "delay", "size", "rate_bps", "delay_s"), [
    ("1Mbps", "50ms", 64, 1e6, 0.05),      # the check: 50.752 ms
    ("2Mbps", "10ms", 200, 2e6, 0.01),
])
def test_p2p_latency_is_propagation_plus_serialization(tmp_path: Path, rate: str, delay: str, size: int,
                                                       rate_bps: float, delay_s: float) -> None:
    paths = ns3.generate(_one_edge(), "p2p", tmp_path, sample_period=1e-3, packet_size=size,
                         rate=rate, delay=delay)
    rows = _rows(paths["edges.1->2.link"])
    expected = delay_s + (size + P2P_HEADERS) * 8 / rate_bps
    if size == 64:
        assert expected == pytest.approx(0.050752, abs=1e-12)
    assert len(rows) == 1001 and [r[0] for r in rows] == list(range(1001))
    assert all(r[1] == pytest.approx(1e-3 * r[0], abs=1e-12) for r in rows)
    assert all(r[2] is not None and r[2] - r[1] == pytest.approx(expected, abs=2e-9) for r in rows)


@needs_ns3
def test_p2p_extra_delay_is_added(tmp_path: Path) -> None:
    paths = ns3.generate(_one_edge(0.2), "p2p", tmp_path, sample_period=1e-3, packet_size=64, extra_delay=0.25)
    assert all(r[2] is not None and r[2] - r[1] == pytest.approx(0.300752, abs=2e-9)
               for r in _rows(paths["edges.1->2.link"]))


@needs_ns3
def test_droptail_overflow_under_cross_traffic(tmp_path: Path) -> None:
    """1 Mb/s link, 20-packet DropTail queue, Poisson cross traffic of 1000-byte packets: at
    0.1 Mb/s (load 0.85) and a 100-packet queue nothing is lost; at 1.5 Mb/s (over capacity) the queue overflows, losses come in
    runs, and a delivered packet waited at most for the queue ahead of it."""
    q, cross = 20, 1000
    light = ns3.generate(_one_edge(), "p2p", tmp_path / "light", sample_period=1e-3, packet_size=64,
                         queue=100, cross_rate=1e5, cross_size=cross)
    st = ns3.trace_stats(light["edges.1->2.link"])
    assert st["lost"] == 0 and st["latency_min"] == pytest.approx(0.050752, abs=2e-9)
    assert st["latency_max"] > 0.050752 + 1e-4  # it did queue behind cross traffic
    heavy = ns3.generate(_one_edge(), "p2p", tmp_path / "heavy", sample_period=1e-3, packet_size=64,
                         queue=q, cross_rate=1.5e6, cross_size=cross)
    st = ns3.trace_stats(heavy["edges.1->2.link"])
    # offered 1.5 Mb/s of cross + 0.75 Mb/s of samples into 1 Mb/s: over half the bytes are dropped
    assert st["loss_rate"] > 0.2
    assert st["p_loss_after_loss"] > 1.5 * st["loss_rate"]  # overflow episodes: bursts
    # the queue ahead, all cross packets, plus the one being sent and this one
    bound = 0.05 + ((q + 1) * (cross + P2P_HEADERS) + 64 + P2P_HEADERS) * 8 / 1e6
    assert st["latency_max"] <= bound + 1e-9


@needs_ns3
def test_wifi_contention_of_five_arms_at_1khz(tmp_path: Path) -> None:
    """Five robots' seven edges at 1 kHz in one 802.11n cell shared with two 15 Mb/s stations:
    latencies spread over orders of magnitude, correlated from packet to packet (queueing), and
    losses come in bursts (a robot that sends on two edges overruns its MAC queue's lifetime,
    both edges together); two robots alone in the same cell lose nothing and wait little."""
    five = netrobots.preset("ch2.planar5_sync_delay").update({"t_final": 2.0})
    opts: dict[str, Any] = {"standard": "n", "wifi_rate": "HtMcs7"}
    alone = ns3.generate(_one_edge(2.0), "wifi", tmp_path / "alone", sample_period=1e-3, **opts)
    quiet = ns3.trace_stats(alone["edges.1->2.link"])
    assert quiet["lost"] == 0
    # at least the frame's bits (payload, UDP, IP, LLC, MAC header) at the PHY rate, 65 Mb/s
    assert quiet["latency_min"] > (48 + 8 + 20 + 8 + 28) * 8 / 65e6
    assert quiet["latency_p99"] < 5e-3
    busy = ns3.generate(five, "wifi", tmp_path / "busy", sample_period=1e-3, stations=7,
                        cross_rate=15e6, cross_size=1400, **opts)
    stats = {p: ns3.trace_stats(f) for p, f in busy.items()}
    spread = {p: (s["latency_p50"], s["latency_p99"], s["latency_lag1"]) for p, s in stats.items()}
    assert all(s["latency_p99"] > 10 * quiet["latency_p99"] for s in stats.values()), spread
    assert all(s["latency_lag1"] > 0.5 for s in stats.values()), spread
    lossy = {p: s for p, s in stats.items() if s["loss_rate"] > 0.005}
    assert lossy, {p: s["loss_rate"] for p, s in stats.items()}
    bursts = {p: (s["loss_rate"], s["p_loss_after_loss"], s["mean_burst"]) for p, s in lossy.items()}
    assert all(s["p_loss_after_loss"] > 10 * s["loss_rate"] and s["mean_burst"] > 5 for s in lossy.values()), bursts


@needs_ns3
def test_same_seed_same_traces(tmp_path: Path) -> None:
    def run(seed: int, where: str) -> bytes:
        paths = ns3.generate(_one_edge(0.5), "p2p", tmp_path / where, sample_period=1e-3, packet_size=64,
                             seed=seed, queue=10, cross_rate=1.2e6)
        return paths["edges.1->2.link"].read_bytes()

    a, b, c = run(3, "a"), run(3, "b"), run(4, "c")
    assert a == b and a != c
    assert not math.isnan(ns3.trace_stats(tmp_path / "a" / "edge_1_to_2.csv")["loss_rate"])


@needs_ns3
def test_csma_bus_latency_and_the_cli(tmp_path: Path) -> None:
    """A 100 Mb/s bus (6.56 µs): the packet that wins the bus arrives after propagation +
    serialization with UDP, IP and Ethernet (14 + 4) headers; the one sent at the same instant by
    the other node waits for it. The command line says when a trace is faster than dt."""
    from netrobots.cli import main

    scenario = tmp_path / "two.toml"
    _one_edge(0.1).to_toml(scenario)
    code = main(["network", "ns3", str(scenario), "--topology", "csma", "--out", str(tmp_path / "bus"),
                 "--sample-period", "1e-3", "--packet-size", "48"])
    assert code == 0
    first = ns3.trace_stats(tmp_path / "bus" / "edge_1_to_2.csv")
    second = ns3.trace_stats(tmp_path / "bus" / "edge_2_to_1.csv")
    wire = 6.56e-6 + (48 + 8 + 20 + 14 + 4) * 8 / 100e6
    winner, loser = sorted([first, second], key=lambda s: s["latency_mean"])
    assert winner["latency_min"] == pytest.approx(wire, abs=2e-9)
    assert winner["latency_max"] == pytest.approx(wire, abs=2e-9)
    assert loser["latency_min"] > wire + (48 + 46) * 8 / 100e6  # after the winner's frame
    assert winner["lost"] == loser["lost"] == 0


@needs_ns3
def test_cli_warns_below_dt_and_fails_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    from netrobots.cli import main

    scenario = tmp_path / "two.toml"
    _one_edge(0.05).to_toml(scenario)
    args = ["network", "ns3", str(scenario), "--topology", "csma", "--out", str(tmp_path / "bus"),
            "--sample-period", "1e-3"]
    assert main(args) == 0
    assert "deliver sooner than dt" in capsys.readouterr().err
    assert main([*args, "--extra-delay", "1e-3"]) == 0
    assert "deliver sooner than dt" not in capsys.readouterr().err
    monkeypatch.setenv("NETROBOTS_NS3_INCLUDE", str(tmp_path / "nowhere"))
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("netrobots: error: ns-3 is not installed") and err.count("\n") == 1
