"""Chapter 5 over lossy packet links (issue 19): the ``*_lossy`` presets, their claims and maps.

Truth from outside the engine: the loss count is Binomial(n, p) (the model's definition); with
``hold = "energy"`` the energy the backward wave delivers never exceeds what the packets that
arrived carried (the tank's rule, integrated here from the recorded waves and a trace this test
writes); without loss the packet loop tends to the continuous one at first order in ``T_s`` (a
zero-order hold lags ``T_s / 2``); bad values are refused naming the user's field path.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

import netrobots
from netrobots import InvalidInput
from netrobots import reproduce as rp
from netrobots.reproduce import lossy

LOSSY = ["ch5.scattering_lossy", "ch5.position_feedback_lossy"]
HOLDS = ("setpoint.link_forward.hold", "setpoint.link_backward.hold")


def holds(h: str) -> dict[str, str]:
    return {p: h for p in HOLDS}


def test_presets_are_listed_with_claims_and_their_maps_only_when_named() -> None:
    assert set(LOSSY) <= set(netrobots.list_presets()) and set(LOSSY) <= set(rp.CLAIMS)
    presets, maps = rp._select(None)
    assert set(LOSSY) <= set(presets) and not set(lossy.MAPS) & set(maps)
    assert rp._select("map.lossy_ch5,map.packets_ch5") == ([], ["map.lossy_ch5", "map.packets_ch5"])
    for name in LOSSY:
        sc = netrobots.preset(name)
        for side in ("forward", "backward"):
            link = sc.get(f"setpoint.link_{side}")
            assert link["sample_period"] == sc.get("dt") == 1e-3 and 0 < link["loss"]["p"] <= 0.3, link
            assert link["jitter"]["max"] > 0 and link["hold"] == "last"


def test_the_loss_count_is_binomial() -> None:
    """Over 40 seeds, about 2 × 1000 packets each with p = 0.3: the lost counts' mean within 4 standard
    errors of n p, their variance within the chi-square 0.1 %–99.9 % band of n p (1 − p)."""
    p, seeds = 0.3, list(range(40))
    sc = netrobots.preset("ch5.scattering_lossy").update({
        "t_final": 1.0, "setpoint.link_forward.loss.p": p, "setpoint.link_backward.loss.p": p})
    df = netrobots.sweep(sc, {"seed": seeds}, workers=1, verbose=False)
    n = df["packets_sent"].to_numpy(float)
    assert np.all(n == n[0]) and 2 * 1000 <= n[0] <= 2 * 1001, n[:3]  # one sample per ms on each link
    lost = df["packets_lost"].to_numpy(float)
    mean, var = n[0] * p, n[0] * p * (1 - p)
    assert abs(lost.mean() - mean) < 4 * np.sqrt(var / len(seeds)), (lost.mean(), mean)
    # (m − 1) s² / σ² ~ χ²(39): 0.1 % and 99.9 % quantiles 17.9 and 72.1
    chi = (len(seeds) - 1) * lost.var(ddof=1) / var
    assert 17.9 < chi < 72.1, chi
    assert len(set(lost)) > 10  # the seeds draw different packets
    # every packet is lost, delivered or still in flight at the end (at most (T + J)/T_s + 1 per link)
    flight = n - lost - df["packets_delivered"].to_numpy(float)
    assert np.all(flight >= 0) and np.all(flight <= (0.3 + 0.005) / 1e-3 + 1 + (0.2 + 0.005) / 1e-3 + 1)


def test_the_same_seed_gives_the_same_packets_under_every_hold() -> None:
    sc = netrobots.preset("ch5.scattering_lossy").set("t_final", 2.0)
    counts = []
    for h in ("last", "zero", "energy"):
        m = netrobots.simulate(sc.update(holds(h))).metrics
        counts.append(tuple(m[k] for k in ("packets_sent", "packets_lost", "packets_delivered", "packets_reordered")))
    assert counts[0] == counts[1] == counts[2] and counts[0][1] > 0 and counts[0][3] > 0, counts


# Dyadic times (exact in binary): steps DT, packets every 2 DT at the odd nodes, delays of whole steps.
DT = 2.0**-11
TS = 2 * DT


def _trace(path: Path, *, p: float, t_final: float, seed: int) -> list[tuple[float, float | None]]:
    """A backward-channel trace written here: packets at the odd nodes s_k = (2k + 1) DT, delay
    410 DT (0.2 s) plus a jitter of 0–4 whole periods, each lost with probability p (our own
    generator). Every time is a node exactly, so arrivals at one node are simultaneous."""
    rng = np.random.default_rng(seed)
    rows: list[tuple[float, float | None]] = []
    lines = ["sequence,send_time,arrival_time"]
    k = 0
    while (s := (2 * k + 1) * DT) <= t_final:
        a = None if rng.random() < p else s + 410 * DT + int(rng.integers(0, 5)) * TS
        rows.append((s, a))
        lines.append(f"{k},{s!r}," + ("" if a is None else repr(a)))
        k += 1
    path.write_text("\n".join(lines) + "\n")
    return rows


def _backward_run(tmp_path: Path, hold: str) -> tuple[Any, list[tuple[float, float | None]]]:
    """``ch5.scattering`` for 2 s on the dyadic grid, its backward channel replaying our trace
    (30 % lost) with ``hold``, recorded at every node."""
    rows = _trace(tmp_path / "backward.csv", p=0.3, t_final=2.0, seed=5)
    sc = netrobots.preset("ch5.scattering").update({
        "t_final": 2.0, "dt": DT, "record_every": 1,
        "setpoint.delay_forward.value": 615 * DT, "setpoint.delay_backward.value": 410 * DT,
        "setpoint.link_backward": {"kind": "trace", "file": str(tmp_path / "backward.csv"), "sample_period": TS,
                                   "order": "latest", "hold": hold}})
    res = netrobots.simulate(sc)
    assert res.status == "finished" and np.all(np.diff(res.t) == DT)
    return res, rows


def _taken(rows: list[tuple[float, float | None]]) -> list[tuple[int, int]]:
    """(arrival node, send node) of the packets taken into use, in order: a packet is taken when
    it arrives newer than every packet before it (``order = "latest"``), the newest of those
    arriving at one node."""
    arrivals: dict[int, list[int]] = {}
    for s, a in rows:
        if a is not None:
            arrivals.setdefault(round(a / DT), []).append(round(s / DT))
    out, newest = [], -1
    for j in sorted(arrivals):
        k = max(arrivals[j])
        if k > newest:
            newest = k
            out.append((j, k))
    return out


def test_the_energy_hold_never_delivers_more_than_the_packets_carried(tmp_path: Path) -> None:
    """Secchi et al.'s tank, derived here: packet k taken at a fills it with E_k = ½|z2(s_k)|² T_s
    and is output while the tank lasts, at power ½|z2(s_k)|²; so what the receiver gives out,
    ∫ ½|z1|², is Σ_{taken} E_k minus what the tank holds: never more than the packets taken carried.
    Without jitter inside a period each packet's energy runs out exactly one period after its
    arrival, so z1 is predicted node by node from the trace: the packet's value for two nodes, then
    zero until the next one taken. The zero-order hold breaks the energy bound (it pays for the
    lost packets' slots with the held ones), so the check can fail."""
    res, rows = _backward_run(tmp_path, "energy")
    t, z1, z2 = res.t, res.signal("z1"), res.signal("z2")
    taken = _taken(rows)
    predicted, carried = np.zeros_like(z1), np.zeros_like(t)
    for i, (j, k) in enumerate(taken):
        end = taken[i + 1][0] if i + 1 < len(taken) else len(t)
        predicted[j:min(j + 2, end)] = z2[k]  # z2 at an odd node, where it is continuous
        if j < len(t):
            carried[j] += 0.5 * float(np.sum(z2[k] ** 2)) * TS
    assert np.max(np.abs(z1 - predicted)) < 1e-12 * np.max(np.abs(z2)), float(np.max(np.abs(z1 - predicted)))
    # z1 is constant between nodes (every arrival and expiry falls on one): ∫ ½|z1|² exactly
    delivered = np.concatenate([[0.0], np.cumsum(0.5 * np.sum(z1[:-1] ** 2, axis=1) * DT)])
    carried = np.cumsum(carried)
    assert np.all(delivered <= carried * (1 + 1e-12)), float(np.max(delivered - carried))
    assert delivered[-1] >= carried[-3] * (1 - 1e-12)  # a packet taken two nodes before the end is spent
    # the engine's own budget agrees: sent (midpoint rule, z2 smooth between its even-node jumps)
    # minus the backward channel's energy E2 is what was delivered
    odd = np.arange(1, len(t) - 1, 2)
    sent = float(np.sum(0.5 * np.sum(z2[odd] ** 2, axis=1)) * 2 * DT)
    engine = sent - float(res.signal("storage.channel_backward")[-1])
    assert abs(engine - delivered[-1]) < 1e-4 * delivered[-1], (engine, delivered[-1])
    # hold = "last" on the same packets gives out far more than they carried
    res, _ = _backward_run(tmp_path, "last")
    z1 = res.signal("z1")
    given = float(np.sum(0.5 * np.sum(z1[:-1] ** 2, axis=1)) * DT)
    assert given > 1.5 * carried[-1], (given, carried[-1])


def _gap(sc: Any, cont: Any) -> float:
    res = netrobots.simulate(sc)
    return float(np.max(np.abs(res.signal("q", robot=0) - cont.signal("q", robot=0))))


@pytest.mark.parametrize("hold", ["last", "energy"])
def test_without_loss_the_packet_loop_tends_to_the_continuous_one_at_first_order(hold: str) -> None:
    """No loss, no jitter: halving T_s halves max |q − q_continuous| (the hold's T_s/2 lag);
    the energy hold is then the zero-order hold."""
    cont = netrobots.simulate(netrobots.preset("ch5.scattering").set("t_final", 3.0))
    gaps = []
    for ts in (8e-3, 4e-3, 2e-3):
        link = {"sample_period": ts, "hold": hold}
        sc = netrobots.preset("ch5.scattering").update({"t_final": 3.0, "setpoint.link_forward": link,
                                                        "setpoint.link_backward": link})
        gaps.append(_gap(sc, cont))
    ratios = [a / b for a, b in zip(gaps, gaps[1:])]
    assert all(1.7 < r < 2.3 for r in ratios), (gaps, ratios)


@pytest.mark.parametrize(("path", "value"), [
    ("setpoint.link_forward.loss.p", 1.5), ("setpoint.link_forward.loss.p", -0.1),
    ("setpoint.link_backward.loss.p", float("nan")), ("setpoint.link_forward.sample_period", 1e-4),
    ("setpoint.link_backward.jitter.max", -1e-3), ("setpoint.link_forward.hold", "sometimes"),
])
def test_bad_link_values_are_refused_naming_the_field(path: str, value: Any) -> None:
    with pytest.raises(InvalidInput) as e:
        netrobots.preset("ch5.scattering_lossy").set(path, value)
    assert path in str(e.value), str(e.value)


def test_the_audit_closes_and_the_continuous_channel_holds_energy() -> None:
    """Without a link the scattering loop's terminals hold less than they dissipated: R = −E,
    the energy in flight ≥ 0 (E never negative), closure at the integrator's accuracy (1.8e-8 of the dissipated
    energy over 5 s; docs/chapters/ch5.md: 1.7e-8 over 20 s)."""
    res = netrobots.simulate(netrobots.preset("ch5.scattering").set("t_final", 5.0))
    a = lossy.audit(res)
    assert a["closure"] < 1e-7 * a["scale"] and a["pair"]["min"] >= -a["tol"] and not np.isfinite(a["pair"]["first"]), a
    assert "forward" not in a and not lossy._generated(a)
    assert a["residual_max"] <= a["tol"]


@pytest.mark.parametrize("name", LOSSY)
def test_the_lossy_claims_pass(name: str) -> None:
    res = netrobots.simulate(netrobots.preset(name))
    rp.Context.clear()
    measured, passed = rp.CLAIMS[name].check(res, rp.Context(name, res))
    assert passed, measured
    assert "hold = \"energy\"" in measured and "generated energy" in measured


def test_small_lossy_maps(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """2 × 2 runs each: the maps run when named, with their bound and summary."""
    monkeypatch.setattr(lossy, "_LOSS", [0.0, 0.3])
    monkeypatch.setattr(lossy, "_TM", [0.1, 0.5])
    monkeypatch.setattr(lossy, "_LOSSY_T", 4.0)
    monkeypatch.setattr(lossy, "_TS", [1e-3, 0.2])
    monkeypatch.setattr(lossy, "_K2S", [130.0, 550.0])
    monkeypatch.setattr(lossy, "_PACKETS_T", 4.0)
    out = tmp_path / "m"
    summary = rp.reproduce(out=out, only="map.lossy_ch5,map.packets_ch5", verbose=False, workers=1)
    by = {m["name"]: m for m in summary["maps"]}
    assert by["map.lossy_ch5"]["error"] is None and by["map.lossy_ch5"]["runs"] == 4, by["map.lossy_ch5"]
    assert by["map.lossy_ch5"]["inside"] == 2 and "p = 30%" in by["map.lossy_ch5"]["measured"]
    assert by["map.packets_ch5"]["error"] is None and by["map.packets_ch5"]["runs"] == 4, by["map.packets_ch5"]
    assert by["map.packets_ch5"]["inside"] == 2 and "per link period" in by["map.packets_ch5"]["measured"]
    for key in by:
        assert (out / "maps" / f"{key}.png").exists()
