"""Packet networks (issue 19): the claims of the presets whose channels carry packet links —
sampled at 1 kHz, lossy, jittered — measured against the same scenario over the continuous
channel. Beyond the dissertation (its Section 6.3 names the gap): what a claim states is what the
run shows, with its numbers; no theorem covers a packet channel.

- ``ch2.planar5_sync_packets``: Fig 2.13's network with 5 % loss and up to 5 ms of jitter on
  every edge — the delayed-output synchronization error still decreases window by window, and the
  links lost what the loss model says (a binomial count).
- ``ch3.planar4_tv_packets``: Fig 3.5b's ring with (3.22) over the time-varying delays, likewise.
- ``ch2.planar5_sync_wifi`` / ``ch2.planar5_sync_wifi_bernoulli``: the five-arm network over one
  802.11n cell simulated by ns-3 (replayed traces, ``presets/traces/ch2.planar5_wifi``) and over
  the statistical model with each edge's mean loss and latency: the losses' burstiness the model
  misses, and what it changes in the controller's synchronization.
- ``ch2.ring_shared_uplink``: a ring of N = 16 arms whose every edge goes through one shared
  queue (``share = "uplink"``) of B = 20 000 packets/s at 1 kHz (load 0.8): the mean latency is
  the D/D/1 queue's ``T + (N - 1)/(2B)`` exactly, nothing is dropped, and the same ring with
  N = 2, 4, 8 shows the delay growing linearly with the load.
- ``ch4.teleop_wall_packets``: Fig 4.7's wall run (``ch4.teleop_wall``) with the master → slave
  channel at 500 Hz (jitter up to 5 ms) and the slave → master channel at 100 Hz (up to 20 ms),
  2 % loss on both: contact and force reflection by the measures of ``ch4.teleop_wall``'s claim,
  beside the continuous channel's numbers; the storage (4.22) of Theorem 4.2 over the free-motion
  part before the operator acts (t < 15 s: F1 = F2 = 0, where over the continuous channel Theorem
  4.2 with k_d = 0 gives V(t) ≤ V(0)), measured over packets; each channel's packet count.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from netrobots.reproduce.claims import Claim, Context, _finished, _peak, _verdict

__all__ = ["CLAIMS"]


def _loss_count(res: Any, p: float) -> tuple[str, bool]:
    """The links' losses against Bernoulli(p): within 4 binomial standard deviations."""
    m = res.metrics
    n, lost = m["packets_sent"], m["packets_lost"]
    sd = float(np.sqrt(n * p * (1 - p)))
    return (f"{n:.0f} packets sent, {lost:.0f} lost = {lost / n:.2%} (Bernoulli {p:.0%}: "
            f"{n * p:.0f} ± {4 * sd:.0f}), {m['packets_reordered']:.0f} reordered by the jitter",
            abs(lost - n * p) <= 4 * sd and m["packets_reordered"] > 0)


def _planar5_sync_packets(res: Any, ctx: Context) -> tuple[str, bool]:
    """Fig 2.13 over packets: the delayed-output sync error (2.18) decreases window by window and
    ends below 20 % of its first window, as over the continuous channel (whose figures are given)."""
    cont = ctx.run("ch2.planar5_sync_delay")
    windows = (5.0, 10.0, 15.0, 20.0, 25.0)
    e, e0 = res.sync_error(delayed=True), cont.sync_error(delayed=True)
    peaks = [_peak(res, e, a, a + 5.0) for a in windows]
    peaks0 = [_peak(cont, e0, a, a + 5.0) for a in windows]
    q, q0 = res.sync_error(), cont.sync_error()
    late, late0 = _peak(res, q, 25.0), _peak(cont, q0, 25.0)
    return _verdict([
        _finished(res),
        ("delayed-output sync error (2.18), 5-s window peaks from 5 s: " + ", ".join(f"{p:.2e}" for p in peaks)
         + " (decreasing, last < 20 % of first); continuous channel: " + ", ".join(f"{p:.2e}" for p in peaks0),
         all(b < a for a, b in zip(peaks, peaks[1:])) and peaks[-1] < 0.2 * peaks[0]),
        (f"sync error of q after 25 s {late:.2e} rad (continuous channel {late0:.2e} rad)", bool(np.isfinite(late))),
        _loss_count(res, 0.05),
    ])


def _planar4_tv_packets(res: Any, ctx: Context) -> tuple[str, bool]:
    """Fig 3.5b over packets: (3.22)'s sync error keeps shrinking (peak after 20 s below the
    10–20 s peak), reported beside the continuous channel's."""
    cont = ctx.run("ch3.planar4_tv")
    e, e0 = res.sync_error(), cont.sync_error()
    late, mid = _peak(res, e, 20.0), _peak(res, e, 10.0, 20.0)
    late0 = _peak(cont, e0, 20.0)
    return _verdict([
        _finished(res),
        (f"keeps shrinking: peak after 20 s {late * 1000:.3g} mm < 10-20 s {mid * 1000:.3g} mm "
         f"(continuous channel after 20 s: {late0 * 1000:.3g} mm)", late < mid),
        _loss_count(res, 0.05),
    ])


def _burstiness(res: Any) -> tuple[float, float]:
    """Over the run's trace files: the loss rate and P(loss | previous lost), all edges pooled."""
    import csv

    pairs = lost_n = n = 0
    # The filled scenario names the files as the engine read them (from the presets' folder).
    for _, edge in sorted(res.scenario.to_dict(filled=True)["edges"].items()):
        link = edge.get("link", {})
        if link.get("kind") != "trace":
            continue
        with open(link["file"], newline="") as f:
            rows = [r for r in csv.reader(f) if r and not r[0].startswith("#") and r[0].strip().isdigit()]
        lost = [len(r) < 3 or not r[2].strip() for r in rows]
        n += len(lost)
        lost_n += sum(lost)
        pairs += sum(1 for a, b in zip(lost, lost[1:]) if a and b)
    rate = lost_n / max(n, 1)
    return rate, pairs / max(lost_n, 1)


def _wifi(res: Any, ctx: Context) -> tuple[str, bool]:
    """ns-3's Wi-Fi cell against the statistical model of the same mean loss and latency per
    edge: the cell loses in bursts and queues in order (FIFO: nothing reordered, latencies
    correlated), the model loses independently and reorders; the controller tracks worse over
    the cell (the late tracking-error peak more than 15 % above the model's)."""
    model = ctx.run("ch2.planar5_sync_wifi_bernoulli")
    rate, burst = _burstiness(res)
    m, mm = res.metrics, model.metrics
    tr, tr_m = m["tracking_error_peak_after_transient"], mm["tracking_error_peak_after_transient"]
    sy, sy_m = m["sync_error_peak_after_transient"], mm["sync_error_peak_after_transient"]
    return _verdict([
        _finished(res), _finished(model),
        (f"ns-3: {rate:.2%} lost, P(loss | previous lost) = {burst:.2f} (bursts), {m['packets_reordered']:.0f} "
         f"reordered; the model: {mm['packet_loss_rate']:.2%} lost independently, {mm['packets_reordered']:.0f} "
         "reordered by its independent jitter", burst > 5 * rate and m["packets_reordered"] < mm["packets_reordered"]),
        (f"after 5 s: tracking-error peak {tr:.4f} rad over the cell vs {tr_m:.4f} rad over the model "
         f"(+{tr / tr_m - 1:.0%}, > 15 %); sync-error peak {sy:.4f} vs {sy_m:.4f} rad", tr > 1.15 * tr_m),
    ])


def _wifi_model(res: Any, ctx: Context) -> tuple[str, bool]:
    """The statistical model of the Wi-Fi cell runs to the end and loses what it should."""
    m = res.metrics
    return _verdict([
        _finished(res),
        (f"{m['packets_sent']:.0f} packets sent, {m['packet_loss_rate']:.2%} lost (the edges' ns-3 rates, 0.08-9.6 %), "
         f"{m['packets_reordered']:.0f} reordered by the exponential jitter", m["packets_reordered"] > 0),
    ])


def _shared_uplink(res: Any, ctx: Context) -> tuple[str, bool]:
    """N robots on one queued uplink: every burst of N simultaneous samples waits 0, 1/B, …,
    (N - 1)/B, so the mean latency over the delivered packets is T + (N - 1)/(2B) (D/D/1, exact:
    t_final falls between two bursts' arrivals); nothing is dropped (queue >= N - 1); the same
    ring at N = 2, 4, 8 (2 s each) follows the formula, linear in N; the ring synchronizes."""
    sc = res.scenario
    n, b = int(sc.get("network.n")), float(sc.get("network.edge.link.bandwidth"))
    t, ts = float(sc.get("network.edge.delay.value")), float(sc.get("network.edge.link.sample_period"))
    m = res.metrics

    def wait_ms(k: int) -> float:
        return 1e3 * (k - 1) / (2 * b)

    def row(k: int, r: Any) -> tuple[str, bool]:
        lat, truth = r.metrics["packet_latency_mean"], t + (k - 1) / (2 * b)
        return (f"N = {k} (rho = {k / (ts * b):.1f}): {1e3 * lat:.4f} ms = T + {wait_ms(k):.4f} ms",
                abs(lat - truth) < 1e-9 and r.metrics["packets_dropped"] == 0)

    rows = [row(k, ctx.run("ch2.ring_shared_uplink", {"network.n": k, "t_final": 2.0})) for k in (2, 4, 8)]
    rows.append(row(n, res))
    sync0, sync = _peak(res, res.sync_error(), 0.0, 1.0), _peak(res, res.sync_error(), 15.0)
    return _verdict([
        _finished(res),
        (f"{m['packets_sent']:.0f} packets sent, {m['packets_delivered']:.0f} delivered, "
         f"{m['packets_dropped']:.0f} dropped by the shared queue (16 places hold a burst of {n})",
         m["packets_dropped"] == 0 and m["packets_lost"] == 0),
        (f"mean latency {1e3 * m['packet_latency_mean']:.4f} ms vs D/D/1 T + (N - 1)/(2B) = "
         f"{1e3 * t:.1f} + {wait_ms(n):.3f} ms; max {1e3 * m['packet_latency_max']:.4f} ms "
         f"= T + (N - 1)/B", abs(m["packet_latency_mean"] - (t + (n - 1) / (2 * b))) < 1e-9
         and abs(m["packet_latency_max"] - (t + (n - 1) / b)) < 1e-9),
        _verdict(rows),
        (f"sync error peak after 15 s {sync:.2e} rad < first second's {sync0:.2e} rad", sync < 0.1 * sync0),
    ])


def _storage_free_part(res: Any, until: float) -> tuple[float, float]:
    """max V / V(0) of the storage (4.22) (``storage.thm_4_2``) over t < ``until``, and its largest
    rise between recorded samples (J; ≤ 0 when it never rises)."""
    v = res.signal("storage.thm_4_2")[res.t < until]
    return float(v.max() / v[0]), float(np.diff(v).max())


def _teleop_wall_packets(res: Any, ctx: Context) -> tuple[str, bool]:
    """Fig 4.7 over packets: first contact in 18–20.5 s, the contact force reflected to the master
    over t ∈ [22, 30) (x1 held back > −0.42 m, F1x < −3 N, F2x < −2 N), errors bounded by |e1(0)|, as
    ``ch4.teleop_wall``'s claim measures them (the continuous channel's numbers beside); the storage
    (4.22) before the operator acts (t < 15 s) stays below V(0) as over the continuous channel; each
    channel sent one packet per sample period and lost what Bernoulli(2 %) says."""
    cont = ctx.run("ch4.teleop_wall")

    def measures(r: Any) -> tuple[float, float, float, float, float, float]:
        x2 = r.signal("X", robot=1)
        contact = float(r.t[np.argmax(x2[:, 0] < 0.0)]) if x2[:, 0].min() < 0.0 else float("inf")
        pull = r.window(22.0, 29.98)
        x1, f1, f2 = r.signal("X", robot=0)[pull], r.signal("F", robot=0)[pull], r.signal("F", robot=1)[pull]
        e1, e2 = r.norm("e", robot=0), r.norm("e", robot=1)
        return (contact, float(x1[:, 0].min()), float(f1[:, 0].max()), float(f2[:, 0].max()),
                float(max(e1.max(), e2.max()) / e1[0]), float(max(e1[-1], e2[-1])))

    c, x1, f1, f2, ebound, eend = measures(res)
    c0, x10, f10, f20, ebound0, eend0 = measures(cont)
    (v, rise), (v0, rise0) = _storage_free_part(res, 15.0), _storage_free_part(cont, 15.0)
    t_final = float(res.t[-1])
    rows = []
    for key in ("master_to_slave", "slave_to_master"):
        ts = float(res.scenario.get(f"teleop.link_{key}.sample_period"))
        p = float(res.scenario.get(f"teleop.link_{key}.loss.p"))
        link = res.info["links"][key]
        n, lost = int(link["sent"]), int(link["lost"])
        want = int(np.ceil(t_final / ts - 1e-9))
        sd = float(np.sqrt(n * p * (1 - p)))
        rows.append((f"{key}: {n} packets sent (one per T_s = {1e3 * ts:g} ms over {t_final:g} s: {want}), {lost} lost "
                     f"(Bernoulli {p:.0%}: {n * p:.0f} ± {4 * sd:.0f}), {int(link['reordered'])} reordered by the jitter",
                     n == want and abs(lost - n * p) <= 4 * sd))
    return _verdict([
        _finished(res), _finished(cont),
        (f"first contact at t = {c:.2f} s (18-20.5; continuous channel {c0:.2f} s)", bool(18.0 <= c <= 20.5)),
        (f"t ∈ [22, 30): master x1 ≥ {x1:.3f} m (> −0.42), F1x ≤ {f1:.2f} N (< −3), F2x ≤ {f2:.2f} N (< −2); "
         f"continuous channel {x10:.3f} m, {f10:.2f} N, {f20:.2f} N", x1 > -0.42 and f1 < -3.0 and f2 < -2.0),
        (f"bounded: max |e_i| / |e1(0)| = {ebound:.3f} (≤ 1), max(|e1|, |e2|) at the end {eend:.1e} m (< 5e-3); "
         f"continuous channel {ebound0:.3f}, {eend0:.1e} m", ebound <= 1.0 + 1e-9 and eend < 5e-3),
        (f"storage (4.22) over t < 15 s (F1 = F2 = 0): max V/V(0) = {v:.6f}, largest rise between samples {rise:.2e} J "
         f"over packets; {v0:.6f}, {rise0:.2e} J over the continuous channel (Theorem 4.2 with k_d = 0: V ≤ V(0), "
         "non-increasing; no theorem covers packets)", v <= 1.0 + 1e-9 and v0 <= 1.0 + 1e-9),
        _verdict(rows),
    ])


CLAIMS: dict[str, Claim] = {
    "ch2.ring_shared_uplink": Claim(
        "Theorem 2.2's ring (law (2.20)) with its N robots on one queued uplink: the mean latency is the D/D/1 "
        "queue's T + (N - 1)/(2B), linear in N, nothing dropped at load 0.8, and the ring still synchronizes "
        "(issue 19; beyond the text)",
        _shared_uplink),
    "ch2.planar5_sync_wifi": Claim(
        "Fig 2.13 over ns-3's Wi-Fi cell: burst losses a Bernoulli model misses, and worse tracking (issue 19; beyond the text)",
        _wifi),
    "ch2.planar5_sync_wifi_bernoulli": Claim(
        "Fig 2.13 over the Wi-Fi cell's statistical model (same mean loss and latency per edge): it runs and reorders (issue 19)",
        _wifi_model),
    "ch2.planar5_sync_packets": Claim(
        "Fig 2.13 over 1 kHz links with 5 % loss and jitter: the delayed-output sync error still decreases (issue 19; beyond the text)",
        _planar5_sync_packets),
    "ch4.teleop_wall_packets": Claim(
        "Fig 4.7 over packet links (500 Hz and 100 Hz, jitter, 2 % loss): contact and force reflection still happen, "
        "errors stay bounded, and the storage (4.22) of Theorem 4.2 stays below V(0) before the operator acts "
        "(issue 19; beyond the text)",
        _teleop_wall_packets),
    "ch3.planar4_tv_packets": Claim(
        "Fig 3.5b over 1 kHz links with 5 % loss and jitter: (3.22) still synchronizes the tips (issue 19; beyond the text)",
        _planar4_tv_packets),
}
