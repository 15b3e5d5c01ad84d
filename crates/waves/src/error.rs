//! Typed errors of scenario validation and of the run ([`WavesError`]).
//!
//! Every mistake in a [`crate::SetpointScenario`] is reported with the name of the offending field
//! as spelled in the struct (`k2`, `q_d`, `external_torque.times_secs`, …), so a binding layer
//! can map it to the argument the user typed. Instability of the closed loop is **not** an
//! error: it is a [`crate::Status::Diverged`] in the result.

use netrobots_dde::DdeError;
use thiserror::Error;

/// Why a scenario could not be built or run.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum WavesError {
    /// A per-joint vector has the wrong number of entries.
    #[error("`{field}`: expected {expected} entries (one per joint), got {got}")]
    WrongLength {
        /// Field name, e.g. `"k2"`.
        field: String,
        /// The robot's number of joints.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// A number is outside its domain.
    #[error("`{field}` = {value} is invalid: {why}")]
    InvalidValue {
        /// Field name, with an index for vector entries (`"k1[2]"`).
        field: String,
        /// The rejected value.
        value: f64,
        /// What it must satisfy.
        why: &'static str,
    },
    /// A structural problem with a field (an unsorted table, an empty list, …).
    #[error("`{field}`: {why}")]
    Invalid {
        /// Field name.
        field: String,
        /// What is wrong.
        why: String,
    },
    /// The delay integrator refused the set-up (a delay shorter than `dt`, a rate ≥ 1, too
    /// many breaking points) or a callback misused a channel (a bug here).
    #[error("delay integrator: {0}")]
    Dde(#[from] DdeError),
}

impl WavesError {
    pub(crate) fn value(field: impl Into<String>, value: f64, why: &'static str) -> Self {
        Self::InvalidValue {
            field: field.into(),
            value,
            why,
        }
    }
}
