//! One channel's packet link: the sender's samples, their fate on the link and the receiver's
//! choice of the packet in use, generated lazily as time advances.
//!
//! # The model
//! The sender samples its output at `s_k = offset + k T_s`, `k = 0, 1, …` (s) and sends packet
//! `k` (sequence number `k`). In order, per packet:
//! 1. **Queue** (with a bandwidth `B`, packets/s, and a queue of `Q` packets): the link
//!    starts transmitting one packet per `1/B` s, first in first out. Packet `k` would depart
//!    at `d_k = max(s_k, d_prev + 1/B)` (`d_prev`: departure of the last packet accepted). If
//!    it cannot depart at once (`d_k > s_k`) and `Q` accepted packets are already waiting at
//!    `s_k` (departure `> s_k`; one departing exactly at `s_k` has left), it is **dropped by
//!    the queue**. The wait `d_k − s_k ≤ Q/B`. Without a bandwidth, `d_k = s_k`. The
//!    transmission time `1/B` does *not* shift the arrival: the channel's delay model `T`
//!    already describes an unloaded link (propagation plus transmission); the queue adds only
//!    the wait, so load shows up as delay. Instants within `1e-9 min(1/B, T_s)` of each
//!    other are taken as one (a departure due at a sample instant does not depend on
//!    rounding). With a `share`, the server is one for every channel naming it and the
//!    departures come from its schedule ([`crate::shared`]), computed once for the run.
//! 2. **Loss**: a packet that departs is lost on the link with the probability of the loss
//!    model ([`crate::Loss`]); a lost packet still used the link's time.
//! 3. **Arrival**: `a_k = â(d_k) + j_k`, where `â(d)` is the root of `â − T(â) = d`
//!    ([`crate::LinkDelay::arrival_secs`]; `d + T` for a constant delay) and `j_k ≥ 0` the
//!    packet's jitter ([`crate::Jitter`]). Hence `T_min ≤ a_k − s_k ≤ T_M + J_max + Q/B`.
//!
//! With `T_s → 0` and neither loss, jitter nor queue, the newest packet arrived by `t` was
//! sent at `s* → t − T(t)`: the continuous channel (error `≤ T_s`, since `â` is increasing).
//!
//! # The receiver
//! At time `t` every packet with `a ≤ t` has arrived: **an arrival at the same instant as a
//! read counts as arrived** (arrival first, then sampling). At one instant the two one-sided
//! values are available ([`Side`]): [`Side::Left`] counts only `a < t` (what the integrator
//! reads at the end of a step landing on an arrival), [`Side::Right`] counts `a ≤ t`.
//! Arrivals at the same instant are processed in sequence order. On each arrival:
//! - `order = "latest"`: taken into use if its sequence number is above the one in use, else
//!   discarded; `"arrival"`: always taken into use.
//! - it counts as **reordered** if an arrived packet had a higher sequence number
//!   (RFC 4737 §3.3's reordered packet: below the next expected number), whatever the order.
//!
//! The reading ([`Reading`]) is the packet in use (whose **send time** `s*` tells the
//! integrator where to read the sender's continuous history), [`Reading::NothingYet`] before
//! the first arrival, or, with `hold = "zero"`, [`Reading::Expired`] from `T_s` after the
//! packet was taken into use (the window is `[a, a + T_s)`, lengthened by `1e-9 T_s` so that
//! the next packet of a regular stream, due at the expiry up to rounding, comes first) until
//! the next is.
//!
//! # Randomness
//! Per packet three uniforms are drawn from the channel's xoshiro256** stream, in this order
//! and whether used or not: loss, Gilbert–Elliott state transition, jitter (and one at
//! construction for the first Gilbert–Elliott state). So a packet's draws depend only on the
//! seed and its sequence number: a sweep over `loss.p` keeps the same jitter, and the packets
//! lost at `p` are a subset of those lost at any larger `p` (common random numbers).
//!
//! # Laziness and memory
//! A [`Link`] only moves forward. Reading at `t` generates the packets sent up to `t`; asking
//! for the next event in `(t, until]` generates those sent up to `until − T_min`, which for
//! `until ≤ t + T_min` (one step ahead, since `T_min ≥ dt`) is nothing beyond `t`. Packets in
//! flight sit in a binary heap sized at construction for `⌈L_max / T_s⌉ + Q + 4` packets,
//! `L_max = T_M + J_max + Q/B`, so steady state allocates nothing. A trace is sorted by
//! arrival once, at construction.
//!
//! # Counters
//! `sent`, `lost` (on the link) and `dropped` (by the queue) count packets sent by `t`;
//! `delivered` and `reordered` count arrivals by `t`, whose latencies `a − s` are summed and
//! their maximum kept ([`Counters`]).

use std::cmp::{Ordering, Reverse};
use std::collections::{BinaryHeap, VecDeque};
use std::sync::Arc;

use crate::delay::LinkDelay;
use crate::error::{LinkError, join};
use crate::rng::Xoshiro256StarStar;
use crate::shared::Fifo;
use crate::spec::{Hold, Jitter, LinkConfig, Loss, Order};

/// Most packets a link may hold in flight (a bound on the buffer sized at construction).
pub const MAX_IN_FLIGHT: usize = 1 << 22;

/// One packet as the receiver sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Packet {
    /// Sequence number (`k` for the model, the trace's `sequence` column).
    pub seq: u64,
    /// Send time `s_k`, seconds: where the integrator reads the sender's history.
    pub send_secs: f64,
    /// Arrival time `a_k`, seconds.
    pub arrival_secs: f64,
}

/// Which side of an instant a read is taken on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Side {
    /// The left limit: arrivals (and expiries) exactly at `t` have not happened yet.
    Left,
    /// The value at `t`: arrivals at `t` have happened.
    Right,
}

/// What the receiver uses at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reading {
    /// No packet has arrived yet: the integrator uses the channel's history (as the
    /// continuous channel does before its first value arrives).
    NothingYet,
    /// The value the sender had at `packet.send_secs`.
    Packet(Packet),
    /// `hold = "zero"` and the packet in use is older than `T_s`: zero for waves and torques;
    /// components that are held (a position in the same packet) keep `packet`'s value.
    Expired(Packet),
}

impl Reading {
    /// The packet in use (or last in use, when expired).
    pub fn packet(&self) -> Option<&Packet> {
        match self {
            Self::NothingYet => None,
            Self::Packet(p) | Self::Expired(p) => Some(p),
        }
    }

    /// The send time `s*` of the value in use, seconds (`None` before the first arrival or
    /// after expiry).
    pub fn send_secs(&self) -> Option<f64> {
        match self {
            Self::Packet(p) => Some(p.send_secs),
            _ => None,
        }
    }

    /// Age `t − s*` at `t_secs` of the packet in use (or last in use, when expired), seconds.
    pub fn age_secs(&self, t_secs: f64) -> Option<f64> {
        self.packet().map(|p| t_secs - p.send_secs)
    }
}

/// Packet counts of one channel (see the module doc for what is counted when).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Counters {
    /// Packets sent (samples taken) by `t`.
    pub sent: u64,
    /// Of those, lost on the link.
    pub lost: u64,
    /// Of those, dropped by a full queue.
    pub dropped: u64,
    /// Packets arrived by `t`.
    pub delivered: u64,
    /// Of those, arrived after a packet with a higher sequence number.
    pub reordered: u64,
    /// Sum of the latencies `a − s` of the packets arrived by `t`, seconds (their mean is
    /// `latency_sum_secs / delivered`).
    pub latency_sum_secs: f64,
    /// Largest latency `a − s` of the packets arrived by `t`, seconds (0 before the first).
    pub latency_max_secs: f64,
}

/// A packet in flight, ordered by `(arrival, seq)`.
#[derive(Debug, Clone, Copy)]
struct ByArrival(Packet);

impl PartialEq for ByArrival {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}
impl Eq for ByArrival {}
impl PartialOrd for ByArrival {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for ByArrival {
    fn cmp(&self, o: &Self) -> Ordering {
        self.0
            .arrival_secs
            .total_cmp(&o.0.arrival_secs)
            .then(self.0.seq.cmp(&o.0.seq))
    }
}

/// What became of a sent packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Fate {
    InFlight,
    Lost,
    Dropped,
}

/// The sender-side queue of a model link.
#[derive(Debug)]
enum Queue {
    /// No bandwidth: every packet departs when sent.
    None,
    /// The link's own server (`bandwidth`, `queue`).
    Own(Fifo),
    /// A share's server: the departure of sample `k` (NaN: dropped), computed for the whole
    /// run by [`crate::shared::share_queues`].
    Shared(Arc<[f64]>),
}

/// The random models' sender side.
#[derive(Debug)]
struct Model {
    period_secs: f64,
    offset_secs: f64,
    loss: Loss,
    jitter: Jitter,
    /// The sender-side queue: the link's own server, or a share's departures.
    queue: Queue,
    delay: Arc<dyn LinkDelay>,
    rng: Xoshiro256StarStar,
    /// Gilbert–Elliott state of the next packet.
    bad: bool,
    next_k: u64,
    /// Packets generated and not yet counted: `(send time, fate)`, in send order.
    pending: VecDeque<(f64, Fate)>,
    in_flight: InFlight,
}

/// The packets on the link, taken out by `(arrival, seq)`.
#[derive(Debug)]
enum InFlight {
    /// Without jitter the packets arrive in the order they were sent (their departures never
    /// decrease and `a − T(a) = d` is increasing in `d` for `|Ṫ| < 1`): a queue.
    Fifo(VecDeque<Packet>),
    /// With jitter they may overtake each other: a heap.
    Heap(BinaryHeap<Reverse<ByArrival>>),
}

impl InFlight {
    fn push(&mut self, p: Packet) {
        match self {
            Self::Fifo(q) => {
                debug_assert!(q.back().is_none_or(|b| ByArrival(*b) <= ByArrival(p)));
                q.push_back(p);
            }
            Self::Heap(h) => h.push(Reverse(ByArrival(p))),
        }
    }
    fn peek(&self) -> Option<Packet> {
        match self {
            Self::Fifo(q) => q.front().copied(),
            Self::Heap(h) => h.peek().map(|r| r.0.0),
        }
    }
    fn pop(&mut self) {
        match self {
            Self::Fifo(q) => {
                q.pop_front();
            }
            Self::Heap(h) => {
                h.pop();
            }
        }
    }
    fn capacity(&self) -> usize {
        match self {
            Self::Fifo(q) => q.capacity(),
            Self::Heap(h) => h.capacity(),
        }
    }
}

impl Model {
    fn send_time(&self, k: u64) -> f64 {
        self.offset_secs + k as f64 * self.period_secs
    }

    /// Generates every packet sent at or before `horizon`.
    fn generate(&mut self, horizon: f64) {
        loop {
            let k = self.next_k;
            let s = self.send_time(k);
            if s > horizon {
                return;
            }
            self.next_k += 1;
            // A link without loss or jitter draws nothing (its packets are the same).
            let random = !(matches!(self.loss, Loss::None) && matches!(self.jitter, Jitter::None));
            let (u_loss, u_switch, u_jitter) = if random {
                (
                    self.rng.next_f64(),
                    self.rng.next_f64(),
                    self.rng.next_f64(),
                )
            } else {
                (1.0, 1.0, 0.0)
            };
            let lost = match self.loss {
                Loss::None => false,
                Loss::Bernoulli { p } => u_loss < p,
                Loss::GilbertElliott {
                    p_good_bad,
                    p_bad_good,
                    loss_good,
                    loss_bad,
                } => {
                    let lost = u_loss < if self.bad { loss_bad } else { loss_good };
                    self.bad = if self.bad {
                        u_switch >= p_bad_good
                    } else {
                        u_switch < p_good_bad
                    };
                    lost
                }
            };
            let jitter = match &self.jitter {
                Jitter::None => 0.0,
                Jitter::Uniform { max_secs } => u_jitter * max_secs,
                Jitter::Exponential {
                    mean_secs,
                    max_secs,
                } => {
                    let tail = (-max_secs / mean_secs).exp();
                    (-mean_secs * (-u_jitter * (1.0 - tail)).ln_1p()).min(*max_secs)
                }
                Jitter::Table { samples_secs } => {
                    let n = samples_secs.len();
                    samples_secs[((u_jitter * n as f64) as usize).min(n - 1)]
                }
            };
            let departure = match &mut self.queue {
                Queue::None => Some(s),
                Queue::Own(fifo) => fifo.offer(s),
                Queue::Shared(departures) => {
                    // The schedule reaches past the run's end (one period); a link asked for
                    // more is used beyond the horizon it was scheduled for (a caller's bug).
                    debug_assert!(
                        (k as usize) < departures.len(),
                        "packet {k} sent at {s} s is past the shared queue's schedule"
                    );
                    departures.get(k as usize).copied().filter(|d| !d.is_nan())
                }
            };
            let Some(departure) = departure else {
                self.pending.push_back((s, Fate::Dropped));
                continue;
            };
            if lost {
                self.pending.push_back((s, Fate::Lost));
                continue;
            }
            let arrival = self.delay.arrival_secs(departure) + jitter;
            self.pending.push_back((s, Fate::InFlight));
            self.in_flight.push(Packet {
                seq: k,
                send_secs: s,
                arrival_secs: arrival,
            });
        }
    }
}

/// A replayed trace: rows in send order, delivered packets in arrival order.
#[derive(Debug)]
struct Replay {
    sends: Vec<(f64, Fate)>,
    next_send: usize,
    arrivals: Vec<Packet>,
    next_arrival: usize,
}

#[derive(Debug)]
enum Source {
    Model(Box<Model>),
    Replay(Replay),
}

/// One channel's packet link (see the module doc).
///
/// ```
/// use std::sync::Arc;
/// use netrobots_links::{ConstantDelay, Link, LinkSpec, Reading, Side};
/// // 100 Hz samples over a constant 0.05 s delay
/// let config = LinkSpec { sample_period_secs: 0.01, ..LinkSpec::default() }
///     .validate("link", 1e-3)?.unwrap();
/// let mut link = Link::new("link", &config, Arc::new(ConstantDelay(0.05)), 42)?;
/// assert_eq!(link.read(0.04, Side::Right), Reading::NothingYet);
/// assert_eq!(link.next_event_after(0.04, 0.1), Some(0.05));
/// assert_eq!(link.read(0.05, Side::Left), Reading::NothingYet);
/// assert_eq!(link.read(0.05, Side::Right).send_secs(), Some(0.0));
/// assert_eq!(link.read(0.125, Side::Right).send_secs(), Some(0.07));
/// assert_eq!(link.counters().delivered, 8);
/// # Ok::<(), netrobots_links::LinkError>(())
/// ```
#[derive(Debug)]
pub struct Link {
    source: Source,
    order: Order,
    hold: Hold,
    /// Hold window of `hold = "zero"`: `T_s`, seconds.
    hold_secs: f64,
    min_latency_secs: f64,
    max_latency_secs: f64,
    counters: Counters,
    current: Option<Packet>,
    /// When `current` was taken into use (its arrival), seconds.
    since_secs: f64,
    newest_seq: Option<u64>,
    /// The furthest `(t, side)` processed.
    at: (f64, Side),
}

impl Link {
    /// Builds the link of `config` over the channel's `delay` with the channel's `seed`
    /// ([`LinkConfig::seed_for`]); `path` (the link's field path) names errors: a delay model
    /// breaking its bounds (`T_min > 0`, `T_M ≥ T_min`, `|Ṫ| < 1`, all finite) or more than
    /// [`MAX_IN_FLIGHT`] packets possibly in flight. A trace ignores `delay` and `seed`.
    pub fn new(
        path: &str,
        config: &LinkConfig,
        delay: Arc<dyn LinkDelay>,
        seed: u64,
    ) -> Result<Self, LinkError> {
        let mut link = Self {
            source: Source::Replay(Replay {
                sends: Vec::new(),
                next_send: 0,
                arrivals: Vec::new(),
                next_arrival: 0,
            }),
            order: config.order,
            hold: config.hold,
            // One period, and a hair more so that the next packet of a regular stream, due at
            // the expiry up to rounding, arrives first.
            hold_secs: config.sample_period_secs * (1.0 + 1e-9),
            min_latency_secs: 0.0,
            max_latency_secs: 0.0,
            counters: Counters::default(),
            current: None,
            since_secs: f64::NEG_INFINITY,
            newest_seq: None,
            at: (f64::NEG_INFINITY, Side::Left),
        };
        if let Some(trace) = &config.trace {
            let sends = trace
                .rows
                .iter()
                .map(|r| {
                    let fate = if r.arrival_secs.is_some() {
                        Fate::InFlight
                    } else {
                        Fate::Lost
                    };
                    (r.send_secs, fate)
                })
                .collect();
            let mut arrivals: Vec<Packet> = trace
                .rows
                .iter()
                .filter_map(|r| {
                    r.arrival_secs.map(|a| Packet {
                        seq: r.seq,
                        send_secs: r.send_secs,
                        arrival_secs: a,
                    })
                })
                .collect();
            arrivals.sort_by_key(|p| ByArrival(*p));
            let (lo, hi) = trace.latency_bounds_secs();
            link.min_latency_secs = lo;
            link.max_latency_secs = hi;
            link.source = Source::Replay(Replay {
                sends,
                next_send: 0,
                arrivals,
                next_arrival: 0,
            });
            return Ok(link);
        }

        let (lo, hi, rate) = (
            delay.min_delay_secs(),
            delay.max_delay_secs(),
            delay.max_rate(),
        );
        if !(lo.is_finite() && hi.is_finite() && rate.is_finite())
            || lo <= 0.0
            || hi < lo
            || !(0.0..1.0).contains(&rate)
        {
            return Err(LinkError::invalid(
                path,
                format!("delay with min {lo} s, max {hi} s, rate {rate}"),
                "a packet link needs a delay with finite bounds 0 < T_min <= T_max and |dT/dt| < 1",
            ));
        }
        let period = config.sample_period_secs;
        let service = config.bandwidth_pkts_per_sec.map(|b| 1.0 / b);
        let queue = config.queue_pkts;
        let max_wait = service.map_or(0.0, |s| queue as f64 * s);
        let max_latency = hi + config.jitter.max_secs() + max_wait;
        let capacity = (max_latency / period).ceil() + queue as f64 + 4.0;
        if capacity.is_nan() || capacity > MAX_IN_FLIGHT as f64 {
            return Err(LinkError::invalid(
                join(path, "sample_period"),
                period,
                format!(
                    "up to {capacity:.0} packets could be in flight (latency up to {max_latency} s), more than {MAX_IN_FLIGHT}"
                ),
            ));
        }
        let capacity = capacity as usize;
        let mut rng = Xoshiro256StarStar::from_seed(seed);
        let u0 = rng.next_f64();
        let bad = match config.loss {
            Loss::GilbertElliott {
                p_good_bad,
                p_bad_good,
                ..
            } if p_good_bad + p_bad_good > 0.0 => u0 < p_good_bad / (p_good_bad + p_bad_good),
            _ => false,
        };
        let queue = match (service, &config.share, &config.departures) {
            (None, _, _) => Queue::None,
            (Some(service), None, _) => Queue::Own(Fifo::new(service, queue, period)),
            (Some(_), Some(_), Some(d)) => Queue::Shared(d.clone()),
            (Some(_), Some(name), None) => {
                return Err(LinkError::invalid(
                    join(path, "share"),
                    format!("{name:?}"),
                    "a shared queue is scheduled over the whole scenario's channels; this \
                     channel's scenario does not compute one (shares are supported on the \
                     edges of Chapters 2-3)",
                ));
            }
        };
        link.min_latency_secs = lo;
        link.max_latency_secs = max_latency;
        link.source = Source::Model(Box::new(Model {
            period_secs: period,
            offset_secs: config.offset_secs,
            loss: config.loss.clone(),
            jitter: config.jitter.clone(),
            queue,
            delay,
            rng,
            bad,
            next_k: 0,
            pending: VecDeque::with_capacity(16),
            in_flight: if matches!(config.jitter, Jitter::None) {
                InFlight::Fifo(VecDeque::with_capacity(capacity))
            } else {
                InFlight::Heap(BinaryHeap::with_capacity(capacity))
            },
        }));
        Ok(link)
    }

    /// Smallest possible `a − s`, seconds (`T_min`; for a trace, its smallest latency).
    pub fn min_latency_secs(&self) -> f64 {
        self.min_latency_secs
    }

    /// Largest possible `a − s`, seconds: `T_M + J_max + Q/B` (for a trace, its largest
    /// latency). Reading the sender's history at a packet's send time when it arrives needs
    /// that much history; holding it afterwards needs the value latched (see the crate doc).
    pub fn max_latency_secs(&self) -> f64 {
        self.max_latency_secs
    }

    /// Packets in flight the buffer was sized for (0 for a trace).
    pub fn capacity(&self) -> usize {
        match &self.source {
            Source::Model(m) => m.in_flight.capacity(),
            Source::Replay(_) => 0,
        }
    }

    /// The counts as of the last time read (or passed to [`Link::next_event_after`]).
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// The receiver's hold.
    pub fn hold(&self) -> Hold {
        self.hold
    }

    /// Makes sure every packet sent by `horizon` is generated.
    fn generate(&mut self, horizon: f64) {
        if let Source::Model(m) = &mut self.source {
            m.generate(horizon);
        }
    }

    /// The next packet to arrive, if known.
    fn peek_arrival(&self) -> Option<Packet> {
        match &self.source {
            Source::Model(m) => m.in_flight.peek(),
            Source::Replay(r) => r.arrivals.get(r.next_arrival).copied(),
        }
    }

    fn pop_arrival(&mut self) {
        match &mut self.source {
            Source::Model(m) => {
                m.in_flight.pop();
            }
            Source::Replay(r) => r.next_arrival += 1,
        }
    }

    /// Counts the packets sent by `t`.
    fn count_sent(&mut self, t: f64) {
        let c = &mut self.counters;
        let mut count = |fate: Fate| {
            c.sent += 1;
            match fate {
                Fate::Lost => c.lost += 1,
                Fate::Dropped => c.dropped += 1,
                Fate::InFlight => {}
            }
        };
        match &mut self.source {
            Source::Model(m) => {
                while let Some(&(s, fate)) = m.pending.front() {
                    if s > t {
                        break;
                    }
                    m.pending.pop_front();
                    count(fate);
                }
            }
            Source::Replay(r) => {
                while let Some(&(s, fate)) = r.sends.get(r.next_send) {
                    if s > t {
                        break;
                    }
                    r.next_send += 1;
                    count(fate);
                }
            }
        }
    }

    /// Processes everything that happened by `(t, side)`.
    fn advance(&mut self, t: f64, side: Side) {
        debug_assert!(
            !t.is_nan(),
            "a link is read at a number, not NaN (a bug of the caller)"
        );
        if (t, side) <= self.at {
            return;
        }
        self.at = (t, side);
        self.generate(t);
        self.count_sent(t);
        while let Some(p) = self.peek_arrival() {
            let arrived = match side {
                Side::Left => p.arrival_secs < t,
                Side::Right => p.arrival_secs <= t,
            };
            if !arrived {
                break;
            }
            self.pop_arrival();
            self.deliver(p);
        }
    }

    fn deliver(&mut self, p: Packet) {
        self.counters.delivered += 1;
        let latency = p.arrival_secs - p.send_secs;
        self.counters.latency_sum_secs += latency;
        self.counters.latency_max_secs = self.counters.latency_max_secs.max(latency);
        if self.newest_seq.is_some_and(|n| p.seq < n) {
            self.counters.reordered += 1;
        }
        self.newest_seq = Some(self.newest_seq.map_or(p.seq, |n| n.max(p.seq)));
        let take = match (self.order, self.current) {
            (Order::Arrival, _) | (Order::Latest, None) => true,
            (Order::Latest, Some(c)) => p.seq > c.seq,
        };
        if take {
            self.current = Some(p);
            self.since_secs = p.arrival_secs;
        }
    }

    /// What the receiver uses at `t_secs` on `side` (see the module doc).
    ///
    /// Reads must not go back past an event already processed: `(t, side)` pairs are
    /// processed in increasing order (`Left < Right` at one instant) and a read at an earlier
    /// point returns the state of the latest one processed, which is right as long as no event
    /// lies between the two (true inside an integrator step that lands on every event).
    pub fn read(&mut self, t_secs: f64, side: Side) -> Reading {
        self.advance(t_secs, side);
        let Some(p) = self.current else {
            return Reading::NothingYet;
        };
        if self.hold == Hold::Zero {
            let end = self.since_secs + self.hold_secs;
            let expired = match side {
                Side::Left => t_secs > end,
                Side::Right => t_secs >= end,
            };
            if expired {
                return Reading::Expired(p);
            }
        }
        Reading::Packet(p)
    }

    /// The first instant in `(t_secs, until_secs]` at which the reading may change (an
    /// arrival, or with `hold = "zero"` an expiry), for the integrator to land a step on;
    /// `None` if there is none. Processes everything up to `t_secs` (right side) first.
    /// Keep `until_secs − t_secs ≤ min_latency_secs()` (one step) so nothing is generated
    /// ahead of `t_secs`; a longer look-ahead works but buffers the packets it generates.
    /// An arrival that `order = "latest"` will discard is reported too (a harmless step).
    pub fn next_event_after(&mut self, t_secs: f64, until_secs: f64) -> Option<f64> {
        self.advance(t_secs, Side::Right);
        // Every packet arriving by `until` was sent by `until − T_min` (a margin of 1e-9
        // relative covers the rounding of `s + T`).
        self.generate(until_secs - self.min_latency_secs * (1.0 - 1e-9));
        let mut next = self.peek_arrival().map(|p| p.arrival_secs);
        if self.hold == Hold::Zero && self.current.is_some() {
            let end = self.since_secs + self.hold_secs;
            if end > t_secs {
                next = Some(next.map_or(end, |a| a.min(end)));
            }
        }
        next.filter(|&e| e <= until_secs)
    }
}
