"""Packet networks (issue 19): the claims of the presets whose channels carry packet links —
sampled at 1 kHz, lossy, jittered — measured against the same scenario over the continuous
channel. Beyond the dissertation (its Section 6.3 names the gap): what a claim states is what the
run shows, with its numbers; no theorem covers a packet channel.

- ``ch2.planar5_sync_packets``: Fig 2.13's network with 5 % loss and up to 5 ms of jitter on
  every edge — the delayed-output synchronization error still decreases window by window, and the
  links lost what the loss model says (a binomial count).
- ``ch3.planar4_tv_packets``: Fig 3.5b's ring with (3.22) over the time-varying delays, likewise.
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


CLAIMS: dict[str, Claim] = {
    "ch2.planar5_sync_packets": Claim(
        "over 1 kHz links with 5 % loss and jitter the delayed-output sync error still decreases (issue 19)",
        _planar5_sync_packets),
    "ch3.planar4_tv_packets": Claim(
        "over 1 kHz links with 5 % loss and jitter (3.22) still synchronizes the tips (issue 19)",
        _planar4_tv_packets),
}
