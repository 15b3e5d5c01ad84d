//! Typed errors of the integrator and the reasons a run can diverge.
//!
//! Every failure caused by user input (a bad step, a delay shorter than the step, a history of
//! the wrong length, a system that reads outside the stored window) is reported as a
//! [`DdeError`]; the crate panics only for its own bugs.

use thiserror::Error;

/// Why a run could not be set up or continued.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DdeError {
    /// A numeric parameter is out of its domain.
    #[error("parameter `{name}` = {value} is invalid: {why}")]
    InvalidParameter {
        /// Parameter name as spelled in [`crate::Params`] or the call.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// What the parameter must satisfy.
        why: &'static str,
    },
    /// A piecewise-linear [`crate::Table`] is ill-formed (no knots, unsorted or non-finite
    /// times, rows of different lengths, non-finite values).
    #[error("table is invalid: {why}")]
    InvalidTable {
        /// What is wrong with it.
        why: String,
    },
    /// A delay model is ill-formed (non-finite, negative, unsorted table, ...).
    #[error("delay model is invalid: {why}")]
    InvalidDelay {
        /// What is wrong with it.
        why: String,
    },
    /// The smallest delay of a reader is shorter than the time step. Explicit RK4 would need
    /// values inside the step being computed; this integrator refuses instead of extrapolating.
    #[error(
        "reader {reader} of channel '{channel}': minimum delay {min_delay_secs} s is shorter than \
         the step dt = {dt_secs} s; use dt <= {min_delay_secs} s"
    )]
    DelayShorterThanStep {
        /// Reader index (see [`crate::ReaderId::index`]).
        reader: usize,
        /// Name of the channel it reads.
        channel: String,
        /// Lower bound of the reader's delay.
        min_delay_secs: f64,
        /// The requested step.
        dt_secs: f64,
    },
    /// The rate bound of a delay is not below one, so `t - T(t)` may stop increasing and the
    /// delayed argument could run backwards; such delays are refused.
    #[error(
        "reader {reader} of channel '{channel}': delay rate bound {max_rate} must be < 1 \
         (t - T(t) must increase)"
    )]
    DelayRateTooHigh {
        /// Reader index.
        reader: usize,
        /// Name of the channel it reads.
        channel: String,
        /// The declared bound on |dT/dt|.
        max_rate: f64,
    },
    /// Two channels share a name.
    #[error("a channel named '{0}' already exists")]
    DuplicateChannel(String),
    /// A clock was asked to hold a state channel (see [`crate::Layout::add_clock`]).
    #[error("channel '{0}' is a state channel: only algebraic channels can be held between ticks")]
    HeldStateChannel(String),
    /// A packet link cannot be built over its reader's delay (see
    /// [`crate::Layout::set_reader_link`]).
    #[error("{path} = {value}: {reason}")]
    Link {
        /// The link field's path.
        path: String,
        /// The value, in words.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// A channel of dimension zero was requested.
    #[error("channel '{0}' must have at least one component")]
    EmptyChannel(String),
    /// A [`crate::ChannelId`] or [`crate::ReaderId`] that this layout did not hand out.
    #[error("unknown {what} id {index}")]
    UnknownId {
        /// "channel" or "reader".
        what: &'static str,
        /// The offending index.
        index: usize,
    },
    /// A slice has the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    DimensionMismatch {
        /// Which slice.
        what: String,
        /// Required length.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// The `InitialState` histories of algebraic channels that read each other did not settle.
    #[error(
        "initial-state history of channel '{channel}' did not converge (algebraic loop at t = 0)"
    )]
    HistoryNotConsistent {
        /// A channel that kept changing.
        channel: String,
    },
    /// The breaking-point schedule grew past the configured limit.
    #[error(
        "more than {limit} breaking points before t_end; raise `max_breaking_points`, lower \
         `max_break_order`, or shorten the run"
    )]
    TooManyBreakingPoints {
        /// The limit in [`crate::Params::max_breaking_points`].
        limit: usize,
    },
    /// The system read a channel at a time that is not in the stored window (a delay model
    /// whose declared bounds are wrong, or a read of an id from another layout).
    #[error(
        "read of channel '{channel}' at t = {t_secs} s outside the stored history [{from_secs}, \
         {to_secs}] s (check the delay model's bounds)"
    )]
    HistoryOutOfRange {
        /// Channel read.
        channel: String,
        /// Requested time.
        t_secs: f64,
        /// Oldest stored time.
        from_secs: f64,
        /// Newest stored time.
        to_secs: f64,
    },
    /// A read or write used a slice whose length differs from the channel dimension, or an id
    /// unknown to the layout, inside a system callback.
    #[error("system callback misused channel '{channel}': {why}")]
    BadAccess {
        /// Channel concerned (or the id when unknown).
        channel: String,
        /// What happened.
        why: &'static str,
    },
    /// With error control ([`crate::Params::tolerance`]): the error test asked for a step
    /// shorter than [`crate::Tolerance::min_step_secs`] (a stiff or non-smooth stretch the
    /// tolerance cannot be met on with explicit RK4).
    #[error(
        "at t = {t_secs} s the error test asks for a step of {h_secs:e} s, below the smallest \
         allowed step {min_step_secs:e} s: loosen the tolerance or lower the smallest step"
    )]
    StepTooSmall {
        /// The node the step starts from, seconds.
        t_secs: f64,
        /// The step the error test asked for, seconds.
        h_secs: f64,
        /// The smallest allowed step, seconds.
        min_step_secs: f64,
    },
    /// With error control: more steps fell within the longest delay than the history holds
    /// (it is sized for `T_M / dt_secs` steps, see [`crate::Params::tolerance`]).
    #[error(
        "at t = {t_secs} s more than {intervals} steps fall within the longest delay, more than \
         the history holds: loosen the tolerance or lower dt (which sizes the history)"
    )]
    HistoryFull {
        /// The end of the step that did not fit, seconds.
        t_secs: f64,
        /// The history's capacity, in steps.
        intervals: usize,
    },
    /// [`crate::Integrator::step`] was called before [`crate::Integrator::reset`] or after the
    /// run ended.
    #[error("integrator is not running: call reset() first")]
    NotRunning,
}

/// Why a run stopped early.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Divergence {
    /// A state component became NaN or infinite.
    NonFiniteState {
        /// Index into the state vector.
        index: usize,
    },
    /// A channel value became NaN or infinite.
    NonFiniteChannel {
        /// Channel index.
        channel: usize,
    },
    /// |x_i| exceeded [`crate::Params::max_abs_state`].
    BoundExceeded {
        /// Index into the state vector.
        index: usize,
        /// The offending value.
        value: f64,
    },
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NonFiniteState { index } => write!(f, "state component {index} is not finite"),
            Self::NonFiniteChannel { channel } => write!(f, "channel {channel} is not finite"),
            Self::BoundExceeded { index, value } => write!(
                f,
                "|state component {index}| = {:.4e} exceeds the divergence limit",
                value.abs()
            ),
        }
    }
}
