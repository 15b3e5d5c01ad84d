//! The `link` table of a channel (issue 19), as every chapter reads it: [`LinkTable`] (serde,
//! unknown fields refused, its errors naming the path like any other table) → [`reader_link`]
//! (checked once, by `netrobots_links::LinkSpec::validate`, naming the user's path:
//! `edges."1->2".link.loss.p`) → the [`ReaderLink`] the chapter puts on the channel's reader,
//! seeded from the scenario's top-level `seed` and the channel's name.
//!
//! ```toml
//! link = { sample_period = 1e-3, loss = { kind = "bernoulli", p = 0.05 },
//!          jitter = { kind = "uniform", max = 0.01 }, order = "latest", hold = "last" }
//! link = { kind = "trace", file = "measured.csv" }   # replay a per-packet trace
//! link = { sample_period = 1e-3, bandwidth = 2e4, queue = 16, share = "uplink" }  # one queue for all
//! ```
//!
//! A `share` is scheduled over the whole scenario's channels by the chapter
//! (`netrobots_links::shared::share_queues`, Chapters 2–3); [`check_over`] and [`attach`] see
//! the link's departures once the chapter has put them in (before, a share is refused).
//!
//! Fields and units: docs/scenario.md ("Packet links"); the model of each: the
//! `netrobots_links` crate.

use netrobots_dde::ReaderLink;
use netrobots_dde::links::{Hold, Jitter, LinkSpec, Loss, Order, TraceSource};
use serde::{Deserialize, Serialize};

use crate::error::SimError;

/// A channel's `link` table as written. Every field optional; absent (or `sample_period = 0`
/// without a trace) is the continuous channel.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkTable {
    /// `"packets"` (default: the models below) or `"trace"` (replay `file`).
    #[serde(default)]
    pub kind: LinkKind,
    /// A trace file (CSV: sequence, send time, arrival time or empty when lost), with
    /// `kind = "trace"`; a relative path is taken from the working directory (the Python
    /// reader of a TOML file makes it relative to the file).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// s: the sender samples at `offset + k sample_period`; 0 = continuous.
    #[serde(default)]
    pub sample_period: f64,
    /// s, default 0.
    #[serde(default)]
    pub offset: f64,
    /// `{ kind = "bernoulli", p }` or `{ kind = "gilbert_elliott", p_good_bad, p_bad_good,
    /// loss_good, loss_bad }`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loss: Option<LossTable>,
    /// `{ kind = "uniform", max }`, `{ kind = "exponential", mean, max }` or `{ kind =
    /// "table", samples }` (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jitter: Option<JitterTable>,
    /// `"latest"` (default) or `"arrival"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub order: Option<OrderWord>,
    /// `"last"` (default), `"zero"` or `"energy"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hold: Option<HoldWord>,
    /// packets/s; absent = unlimited.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bandwidth: Option<f64>,
    /// packets waiting for the link, with `bandwidth`; default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub queue: Option<usize>,
    /// The name of a queue shared with other channels (with `bandwidth`): every link naming it
    /// goes through one FIFO server (Chapters 2–3's edges; `netrobots_links::shared`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub share: Option<String>,
    /// The link's own seed; absent = derived from the scenario's `seed` and the channel name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
}

/// `link.kind`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkKind {
    /// The statistical models.
    #[default]
    Packets,
    /// Replay `file`.
    Trace,
}

/// `link.loss`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum LossTable {
    /// No loss.
    None,
    /// Independent losses.
    Bernoulli {
        /// In `[0, 1]`.
        p: f64,
    },
    /// Bursts (two-state Markov chain).
    GilbertElliott {
        /// P(good → bad) per packet.
        p_good_bad: f64,
        /// P(bad → good) per packet.
        p_bad_good: f64,
        /// Loss probability when good.
        loss_good: f64,
        /// Loss probability when bad.
        loss_bad: f64,
    },
}

/// `link.jitter` (s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum JitterTable {
    /// None.
    None,
    /// Uniform on `[0, max)`.
    Uniform {
        /// s.
        max: f64,
    },
    /// Exponential of mean `mean`, truncated at `max`.
    Exponential {
        /// s.
        mean: f64,
        /// s.
        max: f64,
    },
    /// One of `samples`, equally likely.
    Table {
        /// s.
        samples: Vec<f64>,
    },
}

/// `link.order`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OrderWord {
    /// The newest by sequence number.
    Latest,
    /// The last to arrive.
    Arrival,
}

/// `link.hold`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HoldWord {
    /// Zero-order hold.
    Last,
    /// One sample period, then zero (waves, torques).
    Zero,
    /// Energy-bounded reconstruction.
    Energy,
}

impl LinkTable {
    /// As the links crate's spec (nothing checked yet); `path` names the `file` field.
    fn spec(&self, path: &str) -> Result<LinkSpec, SimError> {
        let trace = match (self.kind, &self.file) {
            (LinkKind::Trace, Some(f)) => Some(TraceSource::File(f.into())),
            (LinkKind::Trace, None) => {
                return Err(SimError::invalid(
                    format!("{path}.file"),
                    "missing",
                    "kind = \"trace\" replays a file: give file = \"trace.csv\"",
                ));
            }
            (LinkKind::Packets, Some(f)) => {
                return Err(SimError::invalid(
                    format!("{path}.file"),
                    f,
                    "a trace file is replayed with kind = \"trace\"",
                ));
            }
            (LinkKind::Packets, None) => None,
        };
        Ok(LinkSpec {
            sample_period_secs: self.sample_period,
            offset_secs: self.offset,
            loss: match &self.loss {
                None | Some(LossTable::None) => Loss::None,
                Some(LossTable::Bernoulli { p }) => Loss::Bernoulli { p: *p },
                Some(LossTable::GilbertElliott {
                    p_good_bad,
                    p_bad_good,
                    loss_good,
                    loss_bad,
                }) => Loss::GilbertElliott {
                    p_good_bad: *p_good_bad,
                    p_bad_good: *p_bad_good,
                    loss_good: *loss_good,
                    loss_bad: *loss_bad,
                },
            },
            jitter: match &self.jitter {
                None | Some(JitterTable::None) => Jitter::None,
                Some(JitterTable::Uniform { max }) => Jitter::Uniform { max_secs: *max },
                Some(JitterTable::Exponential { mean, max }) => Jitter::Exponential {
                    mean_secs: *mean,
                    max_secs: *max,
                },
                Some(JitterTable::Table { samples }) => Jitter::Table {
                    samples_secs: samples.clone(),
                },
            },
            order: self.order.map(|o| match o {
                OrderWord::Latest => Order::Latest,
                OrderWord::Arrival => Order::Arrival,
            }),
            hold: self.hold.map(|h| match h {
                HoldWord::Last => Hold::Last,
                HoldWord::Zero => Hold::Zero,
                HoldWord::Energy => Hold::EnergyBounded,
            }),
            bandwidth_pkts_per_sec: self.bandwidth,
            queue_pkts: self.queue,
            share: self.share.clone(),
            seed: self.seed,
            trace,
        })
    }
}

/// The reader link of a channel's `link` table at `path` (`None`: the continuous channel):
/// every field checked once, naming `path.<field>`; the seed is the table's own or derived
/// from the scenario's `seed` and `channel` (the same packets on any thread count);
/// `zero_on_expiry` says which of the channel's components read zero once a packet has
/// expired (waves, torques) rather than keep its value (positions).
pub fn reader_link(
    path: &str,
    table: &LinkTable,
    dt: f64,
    scenario_seed: u64,
    channel: &str,
    zero_on_expiry: Vec<bool>,
) -> Result<Option<ReaderLink>, SimError> {
    let spec = table.spec(path)?;
    let config = spec
        .validate(path, dt)
        .map_err(|e| SimError::invalid(e.path(), e.value(), e.reason()))?;
    Ok(config.map(|config| ReaderLink {
        seed: config.seed_for(scenario_seed, channel),
        config,
        path: path.to_owned(),
        zero_on_expiry,
    }))
}

/// Checks `link` against the delay it will run over (the delay's bounds, the packets that can
/// be in flight), naming the link's path: what [`attach`] would refuse, found at validation.
pub fn check_over(link: &ReaderLink, delay: &netrobots_dde::Delay) -> Result<(), SimError> {
    let mut layout = netrobots_dde::Layout::new();
    let dim = link.zero_on_expiry.len().max(1);
    let ch = layout
        .add_channel(
            "link check",
            dim,
            netrobots_dde::ChannelKind::Algebraic,
            netrobots_dde::History::Zero,
        )
        .expect("a fresh layout takes a channel");
    let r = layout
        .add_reader(ch, delay.clone())
        .map_err(|e| SimError::invalid(&link.path, "delay", e.to_string()))?;
    let link = ReaderLink {
        zero_on_expiry: vec![true; dim],
        ..link.clone()
    };
    attach(&mut layout, r, link)
}

/// Puts `link` on reader `r` of `layout`, mapping the link's own checks against the reader's
/// delay (its bounds, the packets in flight) to errors naming its path.
pub fn attach(
    layout: &mut netrobots_dde::Layout,
    r: netrobots_dde::ReaderId,
    link: ReaderLink,
) -> Result<(), SimError> {
    let path = link.path.clone();
    layout.set_reader_link(r, link).map_err(|e| match e {
        netrobots_dde::DdeError::Link {
            path,
            value,
            reason,
        } => SimError::invalid(path, value, reason),
        other => SimError::invalid(path, "link", other.to_string()),
    })
}

/// The packet counts of a run's links: their totals as metrics (`packets_sent`, `_lost`,
/// `_delivered`, `_reordered`, `_dropped`, `packet_loss_rate`, and over the delivered packets
/// `packet_latency_mean` / `_max`, s: arrival − send, 0 when none arrived) and per channel in
/// `info["links"]`.
pub fn link_metrics(
    counts: &[(&str, netrobots_dde::links::Counters)],
    metrics: &mut std::collections::BTreeMap<String, f64>,
    info: &mut serde_json::Value,
) {
    let mut total = [0u64; 5];
    let (mut latency_sum, mut latency_max) = (0.0, 0.0f64);
    let mut per = serde_json::Map::new();
    for (key, c) in counts {
        let v = [c.sent, c.lost, c.delivered, c.reordered, c.dropped];
        for (t, x) in total.iter_mut().zip(v) {
            *t += x;
        }
        latency_sum += c.latency_sum_secs;
        latency_max = latency_max.max(c.latency_max_secs);
        per.insert(
            (*key).to_owned(),
            serde_json::json!({"sent": c.sent, "lost": c.lost, "delivered": c.delivered,
                               "reordered": c.reordered, "dropped": c.dropped,
                               "latency_mean": c.latency_sum_secs / c.delivered.max(1) as f64,
                               "latency_max": c.latency_max_secs}),
        );
    }
    for (name, x) in ["sent", "lost", "delivered", "reordered", "dropped"]
        .iter()
        .zip(total)
    {
        metrics.insert(format!("packets_{name}"), x as f64);
    }
    let sent = total[0].max(1) as f64;
    metrics.insert(
        "packet_loss_rate".into(),
        (total[1] + total[4]) as f64 / sent,
    );
    metrics.insert(
        "packet_latency_mean".into(),
        latency_sum / total[2].max(1) as f64,
    );
    metrics.insert("packet_latency_max".into(), latency_max);
    info["links"] = serde_json::Value::Object(per);
}

/// A link reader's first value changes ([`netrobots_dde::LinkLog`]) for `info["links"][key]
/// ["log"]`: `{"t": [s], "send_t": [s], "value": [[…], …]}` — from `t[k]` on the receiver uses
/// `value[k]`, sent at `send_t[k]` (its received signal exactly, as steps).
pub fn link_log_json(log: netrobots_dde::LinkLog<'_>) -> serde_json::Value {
    let rows: Vec<_> = (0..log.len()).map(|k| log.change(k)).collect();
    serde_json::json!({
        "t": rows.iter().map(|r| r.0).collect::<Vec<_>>(),
        "send_t": rows.iter().map(|r| r.1).collect::<Vec<_>>(),
        "value": rows.iter().map(|r| r.2.to_vec()).collect::<Vec<_>>(),
    })
}

/// Each link's first value changes as [`link_log_json`], by key, for `info["links"][key]["log"]`.
pub fn link_logs<'a>(
    integ: &netrobots_dde::Integrator,
    links: &[LinkSignal<'a>],
) -> Vec<(&'a str, serde_json::Value)> {
    links
        .iter()
        .filter_map(|l| Some((l.key, link_log_json(integ.link_log(l.reader)?))))
        .collect()
}

/// One packet link's recorded samples as three signals of its receiving robot (`None`: of the
/// run): `link.<key>.sent` (the sender's channel, what a packet sent then carries),
/// `link.<key>.received` (the value the receiver uses; NaN before the first packet) in the
/// channel's `unit`, and `link.<key>.age` (s: its age, `t` − the packet's send time).
pub struct LinkSignal<'a> {
    /// The channel's name, as in `info["links"]` (`"1->2"`, `"forward"`).
    pub key: &'a str,
    /// The reader behind the link.
    pub reader: netrobots_dde::ReaderId,
    /// The robot that receives it.
    pub robot: Option<usize>,
    /// The unit of the values carried.
    pub unit: &'static str,
}

/// Appends each link's `sent`, `received` and `age` signals (see [`LinkSignal`]) from `rec`.
pub fn link_signals(
    rec: &netrobots_dde::Recording,
    links: &[LinkSignal<'_>],
    signals: &mut Vec<crate::run::Signal>,
) {
    use crate::run::Signal;
    let ns = rec.len();
    for l in links {
        let Some(dim) = (ns > 0)
            .then(|| rec.link_sample(0, l.reader).map(|s| s.sent.len()))
            .flatten()
        else {
            continue;
        };
        let (mut sent, mut received) = (Vec::with_capacity(ns * dim), Vec::with_capacity(ns * dim));
        let mut age = Vec::with_capacity(ns);
        for i in 0..ns {
            let s = rec.link_sample(i, l.reader).expect("a recorded link");
            sent.extend_from_slice(s.sent);
            received.extend_from_slice(s.received);
            age.push(s.age_secs);
        }
        let name = |what: &str| format!("link.{}.{what}", l.key);
        signals.push(Signal::new(name("sent"), l.robot, l.unit, dim, sent));
        signals.push(Signal::new(
            name("received"),
            l.robot,
            l.unit,
            dim,
            received,
        ));
        signals.push(Signal::new(name("age"), l.robot, "s", 0, age));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(v: serde_json::Value) -> LinkTable {
        serde_json::from_value(v).unwrap()
    }

    #[test]
    fn an_absent_or_continuous_table_is_no_link() {
        let l = reader_link("e.link", &LinkTable::default(), 1e-3, 0, "c", vec![true]).unwrap();
        assert!(l.is_none());
    }

    #[test]
    fn every_error_names_the_field() {
        let t = table(
            serde_json::json!({"sample_period": 1e-3, "loss": {"kind": "bernoulli", "p": 1.5}}),
        );
        let e = reader_link("edges.\"1->2\".link", &t, 1e-3, 0, "c", vec![true]).unwrap_err();
        assert_eq!(e.path(), "edges.\"1->2\".link.loss.p");
        let t = table(serde_json::json!({"kind": "trace"}));
        let e = reader_link("x.link", &t, 1e-3, 0, "c", vec![true]).unwrap_err();
        assert_eq!(e.path(), "x.link.file");
        let t = table(serde_json::json!({"sample_period": 1e-4}));
        let e = reader_link("x.link", &t, 1e-3, 0, "c", vec![true]).unwrap_err();
        assert_eq!(e.path(), "x.link.sample_period");
        assert!(
            serde_json::from_value::<LinkTable>(
                serde_json::json!({"loss": {"kind": "bernoulli", "q": 1}})
            )
            .is_err()
        );
    }

    #[test]
    fn a_share_without_its_schedule_is_refused_naming_it() {
        // A chapter that does not schedule shares (Chapters 4–5) refuses one at validation.
        let t = table(
            serde_json::json!({"sample_period": 1e-3, "bandwidth": 2000.0,
                                         "queue": 2, "share": "uplink"}),
        );
        let l = reader_link("setpoint.link_forward", &t, 1e-3, 0, "forward", vec![true])
            .unwrap()
            .unwrap();
        let delay = netrobots_dde::Delay::constant(0.05).unwrap();
        let e = check_over(&l, &delay).unwrap_err();
        assert_eq!(e.path(), "setpoint.link_forward.share");
    }

    #[test]
    fn the_seed_is_derived_per_channel_unless_given() {
        let t = table(serde_json::json!({"sample_period": 1e-3}));
        let a = reader_link("p", &t, 1e-3, 5, "1->2", vec![true])
            .unwrap()
            .unwrap();
        let b = reader_link("p", &t, 1e-3, 5, "2->1", vec![true])
            .unwrap()
            .unwrap();
        let c = reader_link("p", &t, 1e-3, 6, "1->2", vec![true])
            .unwrap()
            .unwrap();
        assert_ne!(a.seed, b.seed);
        assert_ne!(a.seed, c.seed);
        let t = table(serde_json::json!({"sample_period": 1e-3, "seed": 99}));
        let d = reader_link("p", &t, 1e-3, 5, "1->2", vec![true])
            .unwrap()
            .unwrap();
        assert_eq!(d.seed, t.seed.unwrap());
    }
}
