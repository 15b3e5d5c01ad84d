//! Errors raised while building a model from user data.

use std::fmt;

/// A model could not be built: one field has an impossible value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// `field` (entry `index` of it, if given) holds `value`, which breaks `reason`.
    #[error("{} = {value}: {reason}", shown(field, *index))]
    Invalid {
        /// The offending field's name, e.g. `masses`.
        field: String,
        /// The offending entry of a vector field, e.g. 1 for `masses[1]`.
        index: Option<usize>,
        /// The value as given.
        value: String,
        /// What it must satisfy.
        reason: String,
    },
}

fn shown(field: &str, index: Option<usize>) -> String {
    match index {
        Some(i) => format!("{field}[{i}]"),
        None => field.to_owned(),
    }
}

impl ModelError {
    /// Shorthand for [`ModelError::Invalid`] on a whole field.
    pub fn invalid(
        field: impl Into<String>,
        value: impl fmt::Display,
        reason: impl Into<String>,
    ) -> Self {
        Self::Invalid {
            field: field.into(),
            index: None,
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// Shorthand for [`ModelError::Invalid`] on entry `index` of a vector field.
    pub fn at(
        field: impl Into<String>,
        index: usize,
        value: impl fmt::Display,
        reason: impl Into<String>,
    ) -> Self {
        Self::Invalid {
            field: field.into(),
            index: Some(index),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// The offending field as a Python argument names it (`masses[1]`).
    pub fn field(&self) -> String {
        match self {
            Self::Invalid { field, index, .. } => shown(field, *index),
        }
    }

    /// The offending field as a dotted path below `prefix` (`robots.0.model.masses.1`).
    pub fn path_in(&self, prefix: &str) -> String {
        match self {
            Self::Invalid { field, index, .. } => match index {
                Some(i) => format!("{prefix}.{field}.{i}"),
                None => format!("{prefix}.{field}"),
            },
        }
    }
}
