//! The `link` table of a channel as a Rust value ([`LinkSpec`]), and its validation into a
//! [`LinkConfig`], the input of [`crate::Link`] that is valid by construction.
//!
//! Every field is optional; an absent table, or one with `sample_period = 0` and no trace, is
//! today's continuous channel ([`LinkSpec::validate`] returns `None`). Each check lives in
//! [`LinkSpec::validate`], once, and names the field by the caller's prefix plus the field
//! (`edges."1->2".link` + `.loss.p`).
//!
//! | field (format) | Rust | unit | default | rule |
//! |---|---|---|---|---|
//! | `sample_period` | [`LinkSpec::sample_period_secs`] | s | 0 (continuous) | finite, `0` or `≥ dt` |
//! | `offset` | [`LinkSpec::offset_secs`] | s | 0 | finite, `≥ 0` |
//! | `loss` | [`LinkSpec::loss`] | – | none | probabilities in `[0, 1]` |
//! | `jitter` | [`LinkSpec::jitter`] | s | none | `max ≥ 0`, `mean > 0`, samples finite `≥ 0` |
//! | `order` | [`LinkSpec::order`] | – | `"latest"` | |
//! | `hold` | [`LinkSpec::hold`] | – | `"last"` | `"zero"` needs a sample period |
//! | `bandwidth` | [`LinkSpec::bandwidth_pkts_per_sec`] | packets/s | none (unlimited) | finite, `> 0` |
//! | `queue` | [`LinkSpec::queue_pkts`] | packets | 0 with a bandwidth | needs `bandwidth` |
//! | `share` | [`LinkSpec::share`] | – | none (own queue) | non-empty, needs `bandwidth`; see [`crate::shared`] |
//! | `seed` | [`LinkSpec::seed`] | – | derived ([`crate::rng::channel_seed`]) | |
//! | `kind = "trace"`, `file` | [`LinkSpec::trace`] | – | none | see [`crate::trace`] |

use std::path::PathBuf;
use std::sync::Arc;

use crate::error::{LinkError, join};
use crate::rng::channel_seed;
use crate::trace::Trace;

/// Which packets are lost on the link (after the queue, before the delay).
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Loss {
    /// No packet is lost.
    #[default]
    None,
    /// Each packet independently with probability `p` (format `{ kind = "bernoulli", p }`).
    Bernoulli {
        /// Loss probability, in `[0, 1]`.
        p: f64,
    },
    /// The two-state Markov chain of Gilbert (1960) and Elliott (1963): each packet is sent in
    /// state good or bad and lost with probability `loss_good` or `loss_bad`; between two
    /// consecutive packets the state switches good → bad with probability `p_good_bad` and
    /// bad → good with `p_bad_good`. The first packet's state is drawn from the stationary
    /// distribution `π_bad = p_good_bad / (p_good_bad + p_bad_good)` (good when both are 0).
    /// Long-run loss rate `π_good loss_good + π_bad loss_bad`; mean sojourn in bad
    /// `1 / p_bad_good` packets. (E. N. Gilbert, "Capacity of a burst-noise channel", *Bell
    /// Syst. Tech. J.* 39, 1960; E. O. Elliott, "Estimates of error rates for codes on
    /// burst-noise channels", *Bell Syst. Tech. J.* 42, 1963.)
    GilbertElliott {
        /// P(good → bad) per packet, in `[0, 1]`.
        p_good_bad: f64,
        /// P(bad → good) per packet, in `[0, 1]`.
        p_bad_good: f64,
        /// Loss probability in the good state, in `[0, 1]`.
        loss_good: f64,
        /// Loss probability in the bad state, in `[0, 1]`.
        loss_bad: f64,
    },
}

/// The extra delay of each packet, drawn independently per packet and added to the
/// channel's delay model (never negative).
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Jitter {
    /// None.
    #[default]
    None,
    /// Uniform on `[0, max)` (format `{ kind = "uniform", max }`); mean `max / 2`.
    Uniform {
        /// Seconds, `≥ 0`.
        max_secs: f64,
    },
    /// Exponential of parameter `mean`, truncated to `[0, max)` (conditioned, not clipped:
    /// `J = −mean ln(1 − u (1 − e^{−max/mean}))`), so the bound holds and no mass piles up at
    /// `max`. Its mean is `mean − max e^{−max/mean} / (1 − e^{−max/mean})`.
    Exponential {
        /// The untruncated mean, seconds, `> 0`.
        mean_secs: f64,
        /// Truncation, seconds, `> 0` (it bounds the latency, which sizes the buffers).
        max_secs: f64,
    },
    /// One of the samples, each with probability `1 / n` (format `{ kind = "table", samples }`):
    /// an empirical distribution, e.g. measured one-way delays minus their minimum.
    Table {
        /// Seconds, each finite and `≥ 0`, at least one.
        samples_secs: Vec<f64>,
    },
}

impl Jitter {
    /// The bound `J_max` of every draw, seconds.
    pub fn max_secs(&self) -> f64 {
        match self {
            Self::None => 0.0,
            Self::Uniform { max_secs } | Self::Exponential { max_secs, .. } => *max_secs,
            Self::Table { samples_secs } => samples_secs.iter().copied().fold(0.0, f64::max),
        }
    }
}

/// Which received packet the receiver uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Order {
    /// The newest by sequence number received so far: a packet older than the one in use is
    /// discarded on arrival (`"latest"`). The send time in use never decreases.
    #[default]
    Latest,
    /// The last to arrive, whatever its age (`"arrival"`), so reordering shows in the signal.
    Arrival,
}

/// What the receiver uses between arrivals and after losses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Hold {
    /// Zero-order hold: the packet in use is held until another replaces it (`"last"`).
    #[default]
    Last,
    /// The packet in use for one sample period `T_s` after its arrival, then zero until the
    /// next packet is taken into use (`"zero"`). For wave variables this is the "zeroing"
    /// (null-packet) strategy, which keeps a wave channel passive under loss, whereas holding
    /// the last sample can generate energy (S. Hirche and M. Buss, "Packet loss effects in
    /// passive telepresence systems", *Proc. 43rd IEEE CDC*, 2004). Zero applies to wave
    /// variables and torques; a position carried in the same packet is held (the reading is
    /// [`crate::Reading::Expired`], which still names the packet).
    Zero,
    /// Energy-bounded reconstruction of wave variables (`"energy"`): the last packet is held
    /// only as long as the energy received in packets pays for it, then zero (an energy tank
    /// filled by the packets, after C. Secchi, S. Stramigioli and C. Fantuzzi, "Dealing with
    /// unreliabilities in digital passive geometric telemanipulation", *Proc. IEEE/RSJ IROS*,
    /// 2003). The schedule of packets is that of [`Hold::Last`]; the tank needs the packets'
    /// values, so the integrator keeps one [`crate::EnergyHold`] per channel beside the link.
    EnergyBounded,
}

/// Where a trace comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum TraceSource {
    /// A CSV file (format in [`crate::trace`]), path as the caller resolved it.
    File(PathBuf),
    /// The text of a trace with a label for messages (tests, traces built in memory).
    Inline {
        /// Stands for the file name in error messages.
        label: String,
        /// The CSV text.
        text: String,
    },
}

/// The `link` table of one channel, as read from the scenario (not yet checked).
///
/// ```
/// use netrobots_links::{LinkSpec, Loss, Order};
/// let spec = LinkSpec {
///     sample_period_secs: 1e-3,
///     loss: Loss::Bernoulli { p: 0.05 },
///     order: Some(Order::Arrival),
///     ..LinkSpec::default()
/// };
/// let config = spec.validate("edges.\"1->2\".link", 1e-3).unwrap().unwrap();
/// assert_eq!(config.sample_period_secs(), 1e-3);
/// assert!(LinkSpec::default().validate("x", 1e-3).unwrap().is_none()); // continuous
/// let bad = LinkSpec { loss: Loss::Bernoulli { p: 1.5 }, ..spec };
/// let e = bad.validate("edges.\"1->2\".link", 1e-3).unwrap_err();
/// assert_eq!(e.path(), "edges.\"1->2\".link.loss.p");
/// assert_eq!(e.value(), "1.5");
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LinkSpec {
    /// Sample period `T_s`, seconds (format `sample_period`): the sender samples its output at
    /// `s_k = offset + k T_s`, `k = 0, 1, …`, and sends one packet per sample. `0` (default) =
    /// continuous channel. Must be at least the integration step `dt`.
    pub sample_period_secs: f64,
    /// Offset of the first sample, seconds, `≥ 0` (format `offset`, default 0).
    pub offset_secs: f64,
    /// Loss model (format `loss`, default none).
    pub loss: Loss,
    /// Jitter model (format `jitter`, default none).
    pub jitter: Jitter,
    /// Receiver order (format `order`, default `"latest"`).
    pub order: Option<Order>,
    /// Receiver hold (format `hold`, default `"last"`).
    pub hold: Option<Hold>,
    /// Link rate, packets per second (format `bandwidth`); absent = unlimited.
    pub bandwidth_pkts_per_sec: Option<f64>,
    /// Sender-side FIFO capacity, packets waiting for the link (format `queue`); only with a
    /// bandwidth, default 0 (a packet finding the link busy is dropped).
    pub queue_pkts: Option<usize>,
    /// The name of a queue shared with other channels (format `share`): every link naming it
    /// goes through one FIFO server of their common `bandwidth` and `queue`
    /// ([`crate::shared`]); absent = the link's own queue.
    pub share: Option<String>,
    /// The channel's own seed (format `seed`); absent = derived from the scenario seed and
    /// the channel name ([`LinkConfig::seed_for`]).
    pub seed: Option<u64>,
    /// Replay a trace instead of the random models (format `kind = "trace"`, `file`).
    pub trace: Option<TraceSource>,
}

/// A checked link: the input of [`crate::Link::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct LinkConfig {
    pub(crate) sample_period_secs: f64,
    pub(crate) offset_secs: f64,
    pub(crate) loss: Loss,
    pub(crate) jitter: Jitter,
    pub(crate) order: Order,
    pub(crate) hold: Hold,
    pub(crate) bandwidth_pkts_per_sec: Option<f64>,
    pub(crate) queue_pkts: usize,
    pub(crate) share: Option<String>,
    /// The departure of each sample `k` from the shared server (NaN: dropped), set by
    /// [`crate::shared::share_queues`].
    pub(crate) departures: Option<Arc<[f64]>>,
    pub(crate) seed: Option<u64>,
    pub(crate) trace: Option<Trace>,
}

/// `x` as a probability at `path`.
fn probability(path: String, x: f64) -> Result<f64, LinkError> {
    if (0.0..=1.0).contains(&x) {
        Ok(x)
    } else {
        Err(LinkError::invalid(
            path,
            x,
            "a probability must be in [0, 1]",
        ))
    }
}

/// `x` finite and `≥ 0` at `path`.
fn non_negative(path: String, x: f64) -> Result<f64, LinkError> {
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(LinkError::invalid(
            path,
            x,
            "must be finite and >= 0 (seconds)",
        ))
    }
}

/// `x` finite and `> 0` at `path`.
fn positive(path: String, x: f64, unit: &str) -> Result<f64, LinkError> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(LinkError::invalid(
            path,
            x,
            format!("must be finite and > 0 ({unit})"),
        ))
    }
}

impl Loss {
    fn validate(&self, path: &str) -> Result<(), LinkError> {
        match *self {
            Self::None => {}
            Self::Bernoulli { p } => {
                probability(join(path, "p"), p)?;
            }
            Self::GilbertElliott {
                p_good_bad,
                p_bad_good,
                loss_good,
                loss_bad,
            } => {
                probability(join(path, "p_good_bad"), p_good_bad)?;
                probability(join(path, "p_bad_good"), p_bad_good)?;
                probability(join(path, "loss_good"), loss_good)?;
                probability(join(path, "loss_bad"), loss_bad)?;
            }
        }
        Ok(())
    }
}

impl Jitter {
    fn validate(&self, path: &str) -> Result<(), LinkError> {
        match self {
            Self::None => {}
            Self::Uniform { max_secs } => {
                non_negative(join(path, "max"), *max_secs)?;
            }
            Self::Exponential {
                mean_secs,
                max_secs,
            } => {
                positive(join(path, "mean"), *mean_secs, "seconds")?;
                positive(join(path, "max"), *max_secs, "seconds")?;
            }
            Self::Table { samples_secs } => {
                if samples_secs.is_empty() {
                    return Err(LinkError::invalid(
                        join(path, "samples"),
                        "[]",
                        "a jitter table needs at least one sample",
                    ));
                }
                let at = join(path, "samples");
                for (i, &x) in samples_secs.iter().enumerate() {
                    non_negative(format!("{at}.{i}"), x)?;
                }
            }
        }
        Ok(())
    }
}

impl LinkSpec {
    /// Checks every field against the integration step `dt_secs` (the caller's, already
    /// checked positive), naming each field as `path.field`. `Ok(None)` is the continuous
    /// channel (no sample period and no trace); any packet field given with it is refused,
    /// since it would silently do nothing. A trace file is read and parsed here.
    pub fn validate(&self, path: &str, dt_secs: f64) -> Result<Option<LinkConfig>, LinkError> {
        let ts = self.sample_period_secs;
        let ts_path = join(path, "sample_period");
        if !(ts.is_finite() && ts >= 0.0) {
            return Err(LinkError::invalid(
                ts_path,
                ts,
                "must be finite and >= 0 (seconds; 0 = continuous channel)",
            ));
        }
        if ts > 0.0 && ts < dt_secs * (1.0 - 1e-12) {
            return Err(LinkError::invalid(
                ts_path,
                ts,
                format!("a sample period must be at least the step dt = {dt_secs} s"),
            ));
        }
        non_negative(join(path, "offset"), self.offset_secs)?;
        self.loss.validate(&join(path, "loss"))?;
        self.jitter.validate(&join(path, "jitter"))?;
        if let Some(b) = self.bandwidth_pkts_per_sec {
            positive(join(path, "bandwidth"), b, "packets per second")?;
        }
        if let (Some(q), None) = (self.queue_pkts, self.bandwidth_pkts_per_sec) {
            return Err(LinkError::invalid(
                join(path, "queue"),
                q,
                "a queue needs a bandwidth (packets wait only while the link is busy)",
            ));
        }
        if let Some(name) = &self.share {
            if name.trim().is_empty() {
                return Err(LinkError::invalid(
                    join(path, "share"),
                    format!("{name:?}"),
                    "a share is named by a non-empty string (the links naming it share one queue)",
                ));
            }
            if self.bandwidth_pkts_per_sec.is_none() && self.trace.is_none() {
                return Err(LinkError::invalid(
                    join(path, "share"),
                    format!("{name:?}"),
                    "a shared queue needs the link's bandwidth (packets/s of the one server)",
                ));
            }
        }

        if let Some(source) = &self.trace {
            // The trace gives every packet's send time and fate: the random models and the
            // queue have nothing to do.
            let unused =
                "not used with a trace (the trace gives every packet's send and arrival time)";
            if self.offset_secs != 0.0 {
                return Err(LinkError::invalid(
                    join(path, "offset"),
                    self.offset_secs,
                    unused,
                ));
            }
            if self.loss != Loss::None {
                return Err(LinkError::invalid(
                    join(path, "loss"),
                    "a loss model",
                    unused,
                ));
            }
            if self.jitter != Jitter::None {
                return Err(LinkError::invalid(
                    join(path, "jitter"),
                    "a jitter model",
                    unused,
                ));
            }
            if let Some(b) = self.bandwidth_pkts_per_sec {
                return Err(LinkError::invalid(join(path, "bandwidth"), b, unused));
            }
            if let Some(s) = self.seed {
                return Err(LinkError::invalid(join(path, "seed"), s, unused));
            }
            if let Some(s) = &self.share {
                return Err(LinkError::invalid(
                    join(path, "share"),
                    format!("{s:?}"),
                    unused,
                ));
            }
            let hold = self.hold.unwrap_or_default();
            if hold == Hold::Zero && ts == 0.0 {
                return Err(LinkError::invalid(
                    join(path, "hold"),
                    "\"zero\"",
                    "with a trace, hold = \"zero\" needs sample_period (the hold lasts one period)",
                ));
            }
            if hold == Hold::EnergyBounded && ts == 0.0 {
                return Err(LinkError::invalid(
                    join(path, "hold"),
                    "\"energy\"",
                    "with a trace, hold = \"energy\" needs sample_period (a packet's energy is its power times one period)",
                ));
            }
            let trace = Trace::load(source, &join(path, "file"))?;
            trace.check_latency(&join(path, "file"), dt_secs)?;
            return Ok(Some(LinkConfig {
                sample_period_secs: ts,
                offset_secs: 0.0,
                loss: Loss::None,
                jitter: Jitter::None,
                order: self.order.unwrap_or_default(),
                hold,
                bandwidth_pkts_per_sec: None,
                queue_pkts: 0,
                share: None,
                departures: None,
                seed: None,
                trace: Some(trace),
            }));
        }

        if ts == 0.0 {
            let continuous =
                "needs sample_period > 0 (without it the channel is continuous and has no packets)";
            let given: [(bool, &str, String); 9] = [
                (
                    self.offset_secs != 0.0,
                    "offset",
                    self.offset_secs.to_string(),
                ),
                (self.loss != Loss::None, "loss", "a loss model".into()),
                (
                    self.jitter != Jitter::None,
                    "jitter",
                    "a jitter model".into(),
                ),
                (self.order.is_some(), "order", format!("{:?}", self.order)),
                (self.hold.is_some(), "hold", format!("{:?}", self.hold)),
                (
                    self.bandwidth_pkts_per_sec.is_some(),
                    "bandwidth",
                    format!("{:?}", self.bandwidth_pkts_per_sec),
                ),
                (
                    self.queue_pkts.is_some(),
                    "queue",
                    format!("{:?}", self.queue_pkts),
                ),
                (self.seed.is_some(), "seed", format!("{:?}", self.seed)),
                (self.share.is_some(), "share", format!("{:?}", self.share)),
            ];
            if let Some((_, field, value)) = given.into_iter().find(|g| g.0) {
                return Err(LinkError::invalid(join(path, field), value, continuous));
            }
            return Ok(None);
        }

        Ok(Some(LinkConfig {
            sample_period_secs: ts,
            offset_secs: self.offset_secs,
            loss: self.loss.clone(),
            jitter: self.jitter.clone(),
            order: self.order.unwrap_or_default(),
            hold: self.hold.unwrap_or_default(),
            bandwidth_pkts_per_sec: self.bandwidth_pkts_per_sec,
            queue_pkts: self.queue_pkts.unwrap_or(0),
            share: self.share.clone(),
            departures: None,
            seed: self.seed,
            trace: None,
        }))
    }
}

impl LinkConfig {
    /// `T_s`, seconds (0 for a trace given without one).
    pub fn sample_period_secs(&self) -> f64 {
        self.sample_period_secs
    }
    /// Offset of the first sample, seconds.
    pub fn offset_secs(&self) -> f64 {
        self.offset_secs
    }
    /// The loss model.
    pub fn loss(&self) -> &Loss {
        &self.loss
    }
    /// The jitter model.
    pub fn jitter(&self) -> &Jitter {
        &self.jitter
    }
    /// The receiver's order.
    pub fn order(&self) -> Order {
        self.order
    }
    /// The receiver's hold.
    pub fn hold(&self) -> Hold {
        self.hold
    }
    /// Link rate, packets/s (`None`: unlimited).
    pub fn bandwidth_pkts_per_sec(&self) -> Option<f64> {
        self.bandwidth_pkts_per_sec
    }
    /// Queue capacity, packets.
    pub fn queue_pkts(&self) -> usize {
        self.queue_pkts
    }
    /// The share whose queue this link goes through, if any.
    pub fn share(&self) -> Option<&str> {
        self.share.as_deref()
    }
    /// The departures from the shared server of samples `0, 1, …` (NaN: dropped by the
    /// queue), once [`crate::shared::share_queues`] has computed them; `None` for a link
    /// without a share (or before).
    pub fn departures(&self) -> Option<&Arc<[f64]>> {
        self.departures.as_ref()
    }
    /// The replayed trace, if any.
    pub fn trace(&self) -> Option<&Trace> {
        self.trace.as_ref()
    }
    /// The seed of this channel: the link's own `seed`, else
    /// [`channel_seed`]`(scenario_seed, channel_name)`.
    pub fn seed_for(&self, scenario_seed: u64, channel_name: &str) -> u64 {
        self.seed
            .unwrap_or_else(|| channel_seed(scenario_seed, channel_name))
    }
}
