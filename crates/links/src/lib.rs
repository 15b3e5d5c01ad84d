//! Packet links for netrobots channels: the discrete network between a sender's continuous
//! signal and its receiver — sampling, loss, jitter, reordering, a bandwidth-limited queue,
//! the receiver's hold — or the replay of a measured per-packet trace.
//!
//! Today every channel of netrobots is a continuous delay line: the reader at `t` sees the
//! value sent at `t − T(t)`. A link (issue 19; the gap named in the dissertation's §6.2–6.3)
//! replaces that with packets: the sender samples at `s_k = offset + k T_s`, packet `k`
//! arrives at `a_k` with `a_k − T(a_k) = d_k` (its departure after any queueing) plus its
//! jitter, unless lost or dropped, and the receiver uses one received packet at a time. What
//! the receiver reads is a **send time** `s*`: the integrator reads the sender's continuous
//! history there, so as `T_s → 0` (no loss, jitter or queue) `s* → t − T(t)` and the packet
//! channel tends to the continuous one.
//!
//! This crate knows nothing of the integrator or the scenario format:
//! - [`LinkSpec`] is the `link` table as Rust values; [`LinkSpec::validate`] checks every field
//!   once, naming the user's path (`edges."1->2".link.loss.p`), and gives a [`LinkConfig`]
//!   (or `None`: the continuous channel, unchanged);
//! - [`Link`] is one channel's link over its delay model ([`LinkDelay`]): [`Link::read`] gives
//!   the [`Reading`] at `(t, side)`, [`Link::next_event_after`] the next instant it may change,
//!   [`Link::counters`] the packet counts;
//! - [`EnergyHold`] is the value-level tank of `hold = "energy"`;
//! - [`shared::share_queues`] computes, once per scenario, the departures of the channels
//!   whose links name one `share` (one FIFO server for several channels: delay grows with
//!   load) and puts them into their configs;
//! - [`rng`] holds the generator and the seed derivation, [`trace`] the CSV format.
//!
//! # How the integrator is meant to use it
//! One [`Link`] per reader (directed edge) whose `link` table validates to a config, seeded by
//! [`LinkConfig::seed_for`]`(scenario.seed, channel name)`.
//! - **Breaking points.** At the start of each step `[t, t + h]` ask
//!   `next_event_after(t, t + h)`; if it returns `e`, shorten the step to land on `e` (as for
//!   the delay breaking points). Between events every reading is constant, so RK4 keeps its
//!   order; at an event, read [`Side::Left`] for the step ending there and [`Side::Right`] for
//!   the step starting there.
//! - **Values.** When the reading names a packet not seen before, read the sender's history at
//!   its `send_secs` — its age then is at most [`Link::max_latency_secs`], so the history needs
//!   `T_M + J_max + Q/B`, not more — and **latch** the value: under `hold = "last"` a packet
//!   may stay in use arbitrarily long during a loss burst, beyond any history window.
//!   [`Reading::NothingYet`] → the channel's history, as the continuous reader before its
//!   first arrival; [`Reading::Expired`] → zero for waves and torques, the latched value for
//!   positions carried in the same packet.
//! - **Recording.** [`Counters`] per channel, and [`Reading::age_secs`] as a signal.
//!
//! Links are independent and own their generator, so results do not depend on thread count.
//!
//! ```
//! use std::sync::Arc;
//! use netrobots_links::{ConstantDelay, Link, LinkSpec, Loss, Reading, Side};
//! let spec = LinkSpec { sample_period_secs: 1e-3, loss: Loss::Bernoulli { p: 0.1 }, ..LinkSpec::default() };
//! let config = spec.validate("edges.\"1->2\".link", 1e-3)?.expect("a packet link");
//! let seed = config.seed_for(0, "1->2");
//! let mut link = Link::new("edges.\"1->2\".link", &config, Arc::new(ConstantDelay(0.05)), seed)?;
//! let mut t = 0.0;
//! while t < 1.0 {
//!     let h = link.next_event_after(t, t + 1e-3).map_or(1e-3, |e| e - t);
//!     t += h;
//!     if let Reading::Packet(p) = link.read(t, Side::Right) {
//!         assert!(t - p.send_secs >= 0.05 - 1e-12);
//!     }
//! }
//! let c = link.counters();
//! assert!(c.lost > 50 && c.delivered + c.lost <= c.sent);
//! # Ok::<(), netrobots_links::LinkError>(())
//! ```

mod delay;
mod error;
mod hold;
mod link;
pub mod rng;
pub mod shared;
mod spec;
pub mod trace;

pub use delay::{ConstantDelay, FnDelay, LinkDelay, arrival_by_bisection};
pub use error::LinkError;
pub use hold::EnergyHold;
pub use link::{Counters, Link, MAX_IN_FLIGHT, Packet, Reading, Side};
pub use spec::{Hold, Jitter, LinkConfig, LinkSpec, Loss, Order, TraceSource};
