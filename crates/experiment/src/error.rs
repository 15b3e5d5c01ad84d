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
    /// Several fields are wrong, each an [`SimError::Invalid`], in document order (sections
    /// that do not depend on each other are all checked: every robot, every edge, …).
    #[error("{} (and {} more: {})", .0[0], .0.len() - 1, .0[1..].iter().map(|e| e.path()).collect::<Vec<_>>().join(", "))]
    Several(Vec<SimError>),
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
            Self::Several(errors) => errors[0].path(),
            Self::Integrator(_) | Self::Fault(_) => "",
        }
    }

    /// Whether the user's input is at fault (else the engine is).
    pub fn is_invalid_input(&self) -> bool {
        matches!(self, Self::Invalid { .. } | Self::Several(_))
    }

    /// Every wrong field, in document order (one for [`SimError::Invalid`], none for faults).
    pub fn fields(&self) -> Vec<&SimError> {
        match self {
            Self::Invalid { .. } => vec![self],
            Self::Several(errors) => errors.iter().flat_map(|e| e.fields()).collect(),
            Self::Integrator(_) | Self::Fault(_) => Vec::new(),
        }
    }
}

/// Collects the errors of sections checked side by side, so that one report names every wrong
/// field of them rather than the first only.
///
/// ```
/// use netrobots_experiment::{SimError, error::Errors};
/// let mut errors = Errors::default();
/// let a: Option<f64> = errors.keep(Err(SimError::invalid("robots.0.q0", "[1]", "needs 2 entries")));
/// let b = errors.keep(Ok::<_, SimError>(2.0));
/// let c: Option<f64> = errors.keep(Err(SimError::invalid("robots.2.model.masses.1", -1, "must be positive")));
/// assert_eq!((a, b, c), (None, Some(2.0), None));
/// let e = errors.finish().unwrap_err();
/// assert_eq!(e.path(), "robots.0.q0");
/// assert_eq!(e.fields().len(), 2);
/// ```
#[derive(Debug, Default)]
pub struct Errors(Vec<SimError>);

impl Errors {
    /// The value of `r`, or `None` with its error kept for [`Errors::finish`].
    pub fn keep<T>(&mut self, r: Result<T, SimError>) -> Option<T> {
        match r {
            Ok(v) => Some(v),
            Err(SimError::Several(errors)) => {
                self.0.extend(errors);
                None
            }
            Err(e) => {
                self.0.push(e);
                None
            }
        }
    }

    /// Whether nothing was wrong so far.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// `Ok` when nothing was wrong; the one error, or [`SimError::Several`] (a path named by
    /// several sections, e.g. a trajectory of the wrong size for every robot, is kept once,
    /// with its first reason).
    pub fn finish(mut self) -> Result<(), SimError> {
        let mut seen = std::collections::HashSet::new();
        self.0.retain(|e| seen.insert(e.path().to_owned()));
        match self.0.len() {
            0 => Ok(()),
            1 => Err(self.0.remove(0)),
            _ => Err(SimError::Several(self.0)),
        }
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
