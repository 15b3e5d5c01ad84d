//! One sender-side FIFO server shared by several channels (`share = "name"`, issue 19): N
//! robots sending through one queued uplink, so that the delay grows with the load.
//!
//! # The model
//! Every channel whose link names the same share puts its packets into one FIFO server of rate
//! `B` (packets/s, the links' common `bandwidth`) with `Q` waiting places (their common
//! `queue`): the queue of [`crate::Link`]'s module doc (a packet departs at
//! `d = max(s, d_prev + 1/B)`; it is dropped if it cannot depart at once and `Q` accepted
//! packets are waiting; instants within `1e-9 min(1/B, T_s)` are one instant, `T_s` the
//! group's shortest period), fed by the merged stream of the group's samples in time order.
//! Samples of several channels at one instant enter in the order of the channels' names
//! (byte-wise, `"1->2" < "10->1" < "2->3"`), a fixed and documented rule: the first departs
//! at once, the `k`-th (from 0) waits `k/B`.
//!
//! Since every channel samples periodically (`s_k = offset + k T_s`) and the server's service
//! time is fixed, the departures do not depend on the packets' contents, the loss or the
//! jitter (losses happen on the link, after the queue): [`share_queues`] computes the whole
//! schedule of every group once, at validation, for the sends up to a horizon (the run's end
//! plus one period), and gives each channel its departures ([`LinkConfig::departures`]) — one
//! `f64` per sample, NaN for a packet dropped by the queue. Each link then adds its delay
//! (`a − T(a) = d`), jitter and loss as for its own queue. The memory is 8 bytes per sample of
//! the group's channels, `Σ (horizon / T_s + 1)`, bounded by [`MAX_SHARED_PACKETS`].
//!
//! # The D/D/1 truth
//! N channels of period `T_s` sampling at the same instants into a server of rate `B` with
//! `ρ = N / (T_s B) < 1` and `Q ≥ N − 1`: each burst is served before the next, the `k`-th
//! packet of a burst waits `k/B`, so the mean wait is `(N − 1) / (2B)` (the service time `1/B`
//! itself is not added: the channel's delay describes the unloaded link, see
//! [`crate::Link`]) — exact and linear in N. Offsets staggered by `1/B`: no packet waits.

use std::cmp::{Ordering, Reverse};
use std::collections::{BinaryHeap, VecDeque};
use std::sync::Arc;

use crate::error::{LinkError, join};
use crate::spec::LinkConfig;

/// Most samples (over every channel of every share) whose departures [`share_queues`] keeps:
/// 8 bytes each, 64 MiB in all.
pub const MAX_SHARED_PACKETS: usize = 1 << 23;

/// A FIFO server of fixed service time with a bounded queue: the bandwidth queue of one link,
/// or of a share. Within a busy period that starts at `b` the `n`-th packet departs at
/// `b + n/B`, computed so (not by adding `1/B` to the last departure: over a long busy period
/// that sum drifts by more than the tie tolerance).
#[derive(Debug, Clone)]
pub(crate) struct Fifo {
    /// `1/B`, seconds.
    service_secs: f64,
    /// Waiting places `Q`.
    queue: usize,
    /// Instants closer than this are one, seconds.
    tie_secs: f64,
    /// Start of the current busy period (`-inf` before the first packet), seconds.
    busy_start: f64,
    /// Packets accepted in it after the first.
    served: u64,
    /// Departures of accepted packets not yet departed at the last offer.
    waiting: VecDeque<f64>,
}

impl Fifo {
    /// A server of `service_secs` per packet with `queue` places; `period_secs` the (shortest)
    /// sample period feeding it, which sets the tie tolerance.
    pub(crate) fn new(service_secs: f64, queue: usize, period_secs: f64) -> Self {
        Self {
            service_secs,
            queue,
            tie_secs: 1e-9 * service_secs.min(period_secs),
            busy_start: f64::NEG_INFINITY,
            served: 0,
            waiting: VecDeque::with_capacity(queue + 1),
        }
    }

    /// The departure of a packet offered at `s` (offers in time order), or `None` if the queue
    /// drops it.
    pub(crate) fn offer(&mut self, s: f64) -> Option<f64> {
        // Instants closer than `tie` are one instant (a departure due at a sample time must
        // not wait for the rounding of `b + n/B` vs `k T_s`).
        let tie = self.tie_secs;
        while self.waiting.front().is_some_and(|&d| d <= s + tie) {
            self.waiting.pop_front();
        }
        let next = self.busy_start + (self.served + 1) as f64 * self.service_secs;
        if next <= s + tie {
            // The server is free: a new busy period starts with this packet.
            self.busy_start = s;
            self.served = 0;
            return Some(s);
        }
        if self.waiting.len() >= self.queue {
            return None;
        }
        self.waiting.push_back(next);
        self.served += 1;
        Some(next)
    }
}

/// One channel of a share, as [`share_queues`] takes it.
#[derive(Debug)]
pub struct SharedMember<'a> {
    /// The link table's field path (`edges."1->2".link`), naming errors.
    pub path: &'a str,
    /// The channel's name (`"1->2"`): the order of simultaneous samples.
    pub channel: &'a str,
    /// Its checked link; a config naming a share gets its departures.
    pub config: &'a mut LinkConfig,
}

/// What [`share_queues`] built for one share.
#[derive(Debug, Clone, PartialEq)]
pub struct ShareReport {
    /// The share's name.
    pub name: String,
    /// Its channels, in the order of simultaneous samples.
    pub channels: Vec<String>,
    /// Rate `B`, packets/s.
    pub bandwidth_pkts_per_sec: f64,
    /// Waiting places `Q`.
    pub queue_pkts: usize,
    /// Offered load `ρ = Σ 1/(T_s B)` over the channels.
    pub load: f64,
    /// Samples scheduled (departures kept, 8 bytes each).
    pub packets: usize,
    /// Of those, dropped by the queue.
    pub dropped: usize,
}

/// A sample waiting to be merged: `(s, rank of its channel, k)`, smallest first.
#[derive(Debug, Clone, Copy)]
struct Next(f64, usize, u64);

impl PartialEq for Next {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}
impl Eq for Next {}
impl PartialOrd for Next {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Next {
    fn cmp(&self, o: &Self) -> Ordering {
        self.0.total_cmp(&o.0).then(self.1.cmp(&o.1))
    }
}

/// Groups `members` by their links' share (members without one are left alone), checks that
/// each group agrees on `bandwidth` and `queue` (refusing the first member that differs from
/// the group's first, naming its path) and computes each group's departures for the samples
/// sent at or before `horizon_secs` (see the module doc), refusing more than
/// [`MAX_SHARED_PACKETS`] samples in all (naming the share field of the group that crosses
/// it). Returns one report per share, by name.
///
/// ```
/// use netrobots_links::{LinkSpec, shared::{SharedMember, share_queues}};
/// let spec = LinkSpec { sample_period_secs: 1e-3, bandwidth_pkts_per_sec: Some(4000.0),
///                       queue_pkts: Some(3), share: Some("uplink".into()), ..LinkSpec::default() };
/// let mut a = spec.validate("a.link", 1e-3)?.unwrap();
/// let mut b = a.clone();
/// let reports = share_queues(&mut [
///     SharedMember { path: "a.link", channel: "a", config: &mut a },
///     SharedMember { path: "b.link", channel: "b", config: &mut b },
/// ], 0.01)?;
/// assert_eq!(reports[0].load, 0.5);
/// // both sample at k ms; "a" departs at once, "b" waits 1/B = 0.25 ms
/// assert_eq!(a.departures().unwrap()[3], 3e-3);
/// assert!((b.departures().unwrap()[3] - 3.25e-3).abs() < 1e-15);
/// # Ok::<(), netrobots_links::LinkError>(())
/// ```
pub fn share_queues(
    members: &mut [SharedMember<'_>],
    horizon_secs: f64,
) -> Result<Vec<ShareReport>, LinkError> {
    let mut names: Vec<&str> = members
        .iter()
        .filter_map(|m| m.config.share.as_deref())
        .collect();
    names.sort_unstable();
    names.dedup();
    let names: Vec<String> = names.into_iter().map(str::to_owned).collect();
    let mut reports = Vec::with_capacity(names.len());
    let mut total = 0usize;
    for name in names {
        let mut group: Vec<usize> = (0..members.len())
            .filter(|&i| members[i].config.share.as_deref() == Some(name.as_str()))
            .collect();
        group.sort_by(|&a, &b| members[a].channel.cmp(members[b].channel));
        let first = &members[group[0]];
        let (bandwidth, queue) = (
            first
                .config
                .bandwidth_pkts_per_sec
                .expect("a share is validated with a bandwidth"),
            first.config.queue_pkts,
        );
        for &i in &group[1..] {
            let m = &members[i];
            let b = m.config.bandwidth_pkts_per_sec.unwrap_or(f64::NAN);
            if b.to_bits() != bandwidth.to_bits() {
                return Err(LinkError::invalid(
                    join(m.path, "bandwidth"),
                    b,
                    format!(
                        "the links of share \"{name}\" go through one server: their bandwidth must agree ({} has {bandwidth})",
                        first.path
                    ),
                ));
            }
            if m.config.queue_pkts != queue {
                return Err(LinkError::invalid(
                    join(m.path, "queue"),
                    m.config.queue_pkts,
                    format!(
                        "the links of share \"{name}\" go through one server: their queue must agree ({} has {queue})",
                        first.path
                    ),
                ));
            }
        }
        // Samples per channel: k = 0, 1, … while offset + k T_s <= horizon.
        let counts: Vec<usize> = group
            .iter()
            .map(|&i| {
                let c = &members[i].config;
                let n = ((horizon_secs - c.offset_secs) / c.sample_period_secs).floor();
                if n.is_finite() && n >= 0.0 {
                    (n as usize).saturating_add(1)
                } else {
                    0
                }
            })
            .collect();
        let packets = counts.iter().fold(0usize, |a, &c| a.saturating_add(c));
        total = total.saturating_add(packets);
        if total > MAX_SHARED_PACKETS {
            let first = &members[group[0]];
            return Err(LinkError::invalid(
                join(first.path, "share"),
                format!("\"{name}\""),
                format!(
                    "the shared queues would schedule {total} packets (8 bytes each) up to t = {horizon_secs} s, \
                     more than {MAX_SHARED_PACKETS}: fewer or slower channels, or a shorter run"
                ),
            ));
        }
        let service = 1.0 / bandwidth;
        let period = group
            .iter()
            .map(|&i| members[i].config.sample_period_secs)
            .fold(f64::INFINITY, f64::min);
        let mut fifo = Fifo::new(service, queue, period);
        let mut departures: Vec<Vec<f64>> = counts.iter().map(|&c| Vec::with_capacity(c)).collect();
        let send = |rank: usize, k: u64| {
            let c = &members[group[rank]].config;
            // The same expression as the link's own send time, so both see the same instants.
            c.offset_secs + k as f64 * c.sample_period_secs
        };
        let mut heap: BinaryHeap<Reverse<Next>> = (0..group.len())
            .filter(|&r| counts[r] > 0)
            .map(|r| Reverse(Next(send(r, 0), r, 0)))
            .collect();
        let mut dropped = 0;
        while let Some(Reverse(Next(s, r, k))) = heap.pop() {
            let d = fifo.offer(s).unwrap_or_else(|| {
                dropped += 1;
                f64::NAN
            });
            departures[r].push(d);
            if ((k + 1) as usize) < counts[r] {
                heap.push(Reverse(Next(send(r, k + 1), r, k + 1)));
            }
        }
        let load = group
            .iter()
            .map(|&i| 1.0 / (members[i].config.sample_period_secs * bandwidth))
            .sum();
        let channels = group
            .iter()
            .map(|&i| members[i].channel.to_owned())
            .collect();
        for (&i, d) in group.iter().zip(departures) {
            members[i].config.departures = Some(Arc::from(d));
        }
        reports.push(ShareReport {
            name,
            channels,
            bandwidth_pkts_per_sec: bandwidth,
            queue_pkts: queue,
            load,
            packets,
            dropped,
        });
    }
    Ok(reports)
}
