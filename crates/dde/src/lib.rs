//! Fixed-step RK4 for delay systems: a continuous state plus *channels* that one part of the
//! system writes at `t` and another reads at `t − T(t)`.
//!
//! This crate knows nothing about robots. A simulation builds a [`Layout`] (channels and the
//! readers that see them through their own [`Delay`]), implements [`System`] (right-hand side
//! and channel outputs, both reading delayed values through [`Delayed`]), and drives an
//! [`Integrator`] with [`Params`]. A run ends with a [`Status`] — `Finished` or
//! `Diverged { t_secs, reason }` — and user mistakes are [`DdeError`]s, not panics.
//!
//! ```
//! use netrobots_dde::test_problems::ScalarLag;
//! use netrobots_dde::{Integrator, Params, Status};
//! // x'(t) = -x(t - 0.3137), x = 1 for t <= 0, against the method of steps
//! let mut p = ScalarLag::new(0.3137, 5.0)?;
//! let mut integ = Integrator::new(p.layout(), Params { dt_secs: 0.01, ..Params::default() })?;
//! assert_eq!(integ.run(&mut p, &[1.0], 5.0)?, Status::Finished);
//! assert!((integ.state()[0] - p.exact(5.0)).abs() < 1e-10);
//! # Ok::<(), netrobots_dde::DdeError>(())
//! ```
//!
//! # How a network uses it
//! One channel per signal an agent publishes (vector-valued: `q_i`, `s_i`, a wave variable),
//! one reader per directed edge with the delay of that link. The right-hand side of agent `i`
//! reads its neighbours through their readers at every RK4 stage. Signals that depend on other
//! agents' delayed signals (wave variables, relayed estimates) are [`ChannelKind::Algebraic`]
//! channels, computed by [`System::outputs`] from the state and delayed reads; they may form
//! loops around the network as long as every loop contains a positive delay — guaranteed,
//! since every read is at least one step in the past.
//!
//! # The method
//! Classic RK4 with a fixed step (Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.1); delayed
//! values at stage times come from a ring buffer holding, per step, the cubic through each
//! channel's values at `θ = 0, 1/3, 2/3, 1`, the inner values computed on a Hermite interpolant
//! of the state (HNW §II.6; Bellen & Zennaro, *Numerical Methods for Delay Differential
//! Equations*, ch. 3–4), or, in a fixed step after a smooth one, from the quartic through one
//! evaluation at the step's midpoint, its ends and two samples of the previous step. Delays shorter than one step are refused
//! ([`DdeError::DelayShorterThanStep`] names the channel), so the scheme stays explicit. The
//! buffer holds `ceil(T_M / dt) + 3` intervals plus the breaking points that fit in one window.
//! Steps allocate nothing; the history and the recording are sized in [`Integrator::reset`].
//!
//! # Breaking points and their depth
//! A zero or constant history makes a received signal jump when the first transmission
//! arrives, and every delay carries the initial breaks of the derivatives forward. If such a
//! time falls inside a step, RK4 drops to first order. The integrator therefore computes the
//! breaking points before the run and lands a shortened step on each, keeping the regular grid
//! `t_n = n dt` in between (so output times stay regular):
//! - constant delays: `ξ + T` for every earlier break `ξ`, i.e. sums of delays;
//! - time-varying delays: the root of `t − T(t) = ξ` ([`DelayModel::arrival_secs`]; unique
//!   because the rate bound is `< 1`, found by bisection on `[ξ + T_min, ξ + T_M]`).
//!
//! Each break carries the order of the lowest discontinuous derivative. Reading a channel
//! with a discontinuity of order `k` gives the reader's state order `k + 1` (integration
//! smooths) and any algebraic channel order `k` (it may pass the read straight through). A
//! break is propagated while the read channel's order is at most
//! [`Params::max_break_order`] (default 3). Order-`j` jumps of the state left inside a step
//! cost a local `O(h^j)` error once, so landing `x', x'', x'''` is what fourth order needs;
//! with the default also `x''''` is landed. For state channels this means all sums of up to
//! four delays with a zero/constant history, and three with an initial-state or function history
//! (one that meets the channel's value at `t = 0`, so only a derivative jumps). Breaking
//! points closer than `1e-9 dt` to a grid node are merged into the node.
//!
//! # Algebraic channels and jumps
//! Jumps of algebraic channels never smooth out — a wave reflected at a resistor comes back
//! with a (smaller) jump every round trip — so their breaks are propagated to the end of the
//! run, bounded only by [`Params::max_breaking_points`] (a setup error beyond it). Declare
//! which algebraic channels each reader feeds ([`Layout::set_reader_feeds`]): otherwise every
//! reader is assumed to feed every algebraic channel, which is safe but, with time-varying
//! delays, multiplies the compositions of delays (exponential growth) instead of following
//! each wave around its loop (linear growth). At a
//! breaking point the integrator evaluates both one-sided limits: stage 4 and the new node's
//! derivative and outputs read *left* limits, the next step's first stage and outputs read
//! *right* limits, and the history stores the two values as the end of one interval and the
//! start of the next. No interpolant ever straddles a jump, so the method keeps its order
//! through them (see the delay-line energy test), and recorded channel values at a break are
//! right limits.
//!
//! # Clocks: sampled-data systems
//! A system with a digital controller declares its sample instants with
//! [`Layout::add_clock`] (`t_k = offset + k T_s`). The integrator lands a step on every tick,
//! on the grid or off it, calls [`System::sample`] there once (the controller samples what it
//! has and sets what it holds until the next tick) and evaluates the right limits, as at a
//! breaking point; channels the clock holds (a controller's output sent on) also get a landed
//! step where each tick arrives at each reader. Between events RK4 keeps its order
//! (`tests/sampled.rs`: a zero-order-hold loop against its exact discretisation, a held
//! channel through a time-varying delay integrated exactly).
//!
//! # Packet links
//! A reader may have a packet link instead of a continuous delay line
//! ([`Layout::set_reader_link`], the [`links`] crate): the sender's channel is sampled at the
//! link's `k T_s`, packets arrive through the reader's delay plus jitter unless lost, and the
//! reader sees the packet in use, latched from the sender's history at its send time. Every
//! arrival and expiry is landed like a breaking point (an arrival at a clock's tick counts
//! first: the tick's sample sees it), so a reading constant between events keeps RK4's order
//! (`tests/links.rs`: a zero-order hold of the delayed samples and a replayed trace with
//! losses, each integrated exactly; the link tends to the continuous channel as `T_s → 0`).
//!
//! # Modules
//! - [`test_problems`]: problems with exact solutions, shared by tests and benchmarks.

mod breaks;
mod channel;
mod delay;
mod error;
mod history;
mod integrator;
mod system;
mod table;
pub mod test_problems;

pub use channel::{ChannelId, ChannelKind, ClockId, History, Layout, PastFn, ReaderId, ReaderLink};
pub use delay::{Delay, DelayModel, PiecewiseLinear};
pub use error::{DdeError, Divergence};
pub use integrator::{
    Integrator, LINK_LOG_CHANGES, LinkColumns, LinkLog, LinkSample, Params, Recording, Status,
    StepOutcome, Tolerance,
};
pub use netrobots_links as links;
pub use system::{Delayed, Outputs, System};
pub use table::Table;
