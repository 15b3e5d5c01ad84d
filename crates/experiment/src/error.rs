//! The typed error of the engine: every failure caused by a scenario names the field path
//! (`robots.0.controller.K_t`, `edges.1->2.delay.mean`), the offending value and the reason.

use std::fmt;

/// A scenario could not be read, validated, built or run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A field is missing, has the wrong type, or an impossible value.
    #[error("{path}: {value}: {reason}")]
    Invalid {
        /// Dotted path of the field (`dt`, `robots.0.controller.K_t`, `edges.1->2.delay`).
        path: String,
        /// The value as given (or a short description of it).
        value: String,
        /// What the field must satisfy.
        reason: String,
    },
    /// The integrator refused the system or failed while running: a fault of the engine
    /// (a bug if it happens after validation), not of the user's input.
    #[error("integrator: {0}")]
    Integrator(#[from] netrobots_dde::DdeError),
    /// Another fault of a chapter's engine after validation (not of the user's input).
    #[error("engine: {0}")]
    Fault(String),
}

impl SimError {
    /// Shorthand for [`SimError::Invalid`].
    pub fn invalid(
        path: impl Into<String>,
        value: impl fmt::Display,
        reason: impl Into<String>,
    ) -> Self {
        Self::Invalid {
            path: path.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// The offending field's path (empty for faults of the engine).
    pub fn path(&self) -> &str {
        match self {
            Self::Invalid { path, .. } => path,
            Self::Integrator(_) | Self::Fault(_) => "",
        }
    }

    /// Whether the user's input is at fault (else the engine is).
    pub fn is_invalid_input(&self) -> bool {
        matches!(self, Self::Invalid { .. })
    }
}

/// Formats a float vector briefly (at most 8 entries) for error messages.
pub fn show_vec(v: &[f64]) -> String {
    let mut s = String::from("[");
    for (i, x) in v.iter().take(8).enumerate() {
        if i > 0 {
            s.push_str(", ");
        }
        s.push_str(&x.to_string());
    }
    if v.len() > 8 {
        s.push_str(&format!(", … ({} entries)", v.len()));
    }
    s.push(']');
    s
}
