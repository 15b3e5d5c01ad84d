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
    """Over 40 seeds, 2 × 1001 packets each with p = 0.3: the lost counts' mean within 4 standard
    errors of n p, their variance within the chi-square 0.1 %–99.9 % band of n p (1 − p)."""
    p, seeds = 0.3, list(range(40))
    sc = netrobots.preset("ch5.scattering_lossy").update({
        "t_final": 1.0, "setpoint.link_forward.loss.p": p, "setpoint.link_backward.loss.p": p})
    df = netrobots.sweep(sc, {"seed": seeds}, workers=1, verbose=False)
    n = df["packets_sent"].to_numpy(float)
    assert np.all(n == n[0]) and n[0] == 2 * 1001, n[:3]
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


def _trace(path: Path, *, p: float, t_final: float, seed: int) -> list[tuple[float, float | None]]:
    """A backward-channel trace written here: packets at s_k = 0.5 ms + k ms, delay 0.2 s plus a
    jitter of 0–4 whole periods, each lost with probability p (our own generator)."""
    rng = np.random.default_rng(seed)
    rows: list[tuple[float, float | None]] = []
    lines = ["sequence,send_time,arrival_time"]
    k = 0
    while (s := 0.5e-3 + k * 1e-3) <= t_final:
        a = None if rng.random() < p else s + 0.2 + int(rng.integers(0, 5)) * 1e-3
        rows.append((s, a))
        lines.append(f"{k},{s!r}," + ("" if a is None else repr(a)))
        k += 1
    path.write_text("\n".join(lines) + "\n")
    return rows


def _backward_energies(tmp_path: Path, hold: str) -> tuple[np.ndarray, np.ndarray]:
    """(delivered, carried) at every recorded node: the energy the backward wave gave the robot,
    ``∫ ½|z1|²`` (z1 is constant between the nodes: every arrival and expiry falls on one), and
    the energy of the packets that had arrived, ``Σ ½|z2(s_k)|² T_s`` (z2 read at the send
    times, odd nodes of the 0.5 ms grid, where it is continuous: its jumps follow the forward
    delay 0.3005 s onto even nodes)."""
    t_final = 2.0
    rows = _trace(tmp_path / "backward.csv", p=0.3, t_final=t_final, seed=5)
    sc = netrobots.preset("ch5.scattering").update({
        "t_final": t_final, "dt": 5e-4, "record_every": 1,
        "setpoint.delay_forward.value": 0.3005,
        "setpoint.link_backward": {"kind": "trace", "file": str(tmp_path / "backward.csv"), "sample_period": 1e-3,
                                   "order": "latest", "hold": hold}})
    res = netrobots.simulate(sc)
    assert res.status == "finished"
    t, z1, z2 = res.t, res.signal("z1"), res.signal("z2")
    dt = 5e-4
    delivered = np.concatenate([[0.0], np.cumsum(0.5 * np.sum(z1[:-1] ** 2, axis=1) * dt)])
    node = {round(s / dt): a for s, a in rows}
    energy = np.zeros_like(t)
    for i, a in node.items():
        if a is not None and i < len(t):
            j = int(np.searchsorted(t, a - 1e-9))  # the node of the arrival
            if j < len(t):
                energy[j] += 0.5 * float(np.sum(z2[i] ** 2)) * 1e-3
    return delivered, np.cumsum(energy)


def test_the_energy_hold_never_delivers_more_than_the_packets_carried(tmp_path: Path) -> None:
    """Secchi et al.'s tank: the output's energy is the packets' taken in minus what the tank
    holds, so ∫ ½|z1|² ≤ Σ_{arrived} ½|z2(s_k)|² T_s at every t. The zero-order hold breaks the
    bound (it pays for the lost packets' slots with the held ones), so the check can fail."""
    delivered, carried = _backward_energies(tmp_path, "energy")
    scale = float(carried[-1])
    assert scale > 0 and np.all(delivered <= carried + 1e-12 * scale), float(np.max(delivered - carried))
    assert delivered[-1] > 0.9 * carried[-1]  # the tank gives out nearly all it was given (no jitter waste)
    delivered, carried = _backward_energies(tmp_path, "last")
    assert np.max(delivered - carried) > 0.1 * float(carried[-1]), float(np.max(delivered - carried))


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
    the energy in flight ≥ 0 (E never negative), closure at the integrator's accuracy."""
    res = netrobots.simulate(netrobots.preset("ch5.scattering").set("t_final", 5.0))
    a = lossy.audit(res)
    assert a["closure"] < 1e-9 * a["scale"] and a["channel_min"] >= -a["tol"] and not np.isfinite(a["first"]), a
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
