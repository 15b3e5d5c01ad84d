//! Errors of the teleoperation crate: a scenario field with an impossible value, or a setup
//! error of the delay integrator underneath. Runs that go wrong numerically are not errors: they
//! end with [`crate::Status::Diverged`].

/// Why a [`crate::TeleopScenario`] could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TeleopError {
    /// `field` holds `value`, which breaks `reason`.
    #[error("{field} = {value}: {reason}")]
    Invalid {
        /// Path of the offending field, e.g. `slave.q0_rad` or `subtasks[1].joints[0]`.
        field: String,
        /// The value as given.
        value: String,
        /// What it must satisfy.
        reason: String,
    },
    /// The delay integrator refused the setup (e.g. a delay shorter than `dt_secs`).
    #[error("delay integrator: {0}")]
    Dde(#[from] netrobots_dde::DdeError),
}

impl TeleopError {
    /// Shorthand for [`TeleopError::Invalid`].
    pub fn invalid(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        reason: impl Into<String>,
    ) -> Self {
        Self::Invalid {
            field: field.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// The offending field's path (`None` for integrator errors).
    pub fn field(&self) -> Option<&str> {
        match self {
            Self::Invalid { field, .. } => Some(field),
            Self::Dde(_) => None,
        }
    }
}
