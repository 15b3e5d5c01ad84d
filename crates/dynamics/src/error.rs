//! Errors raised while building a model from user data.

/// A model could not be built: one field has an impossible value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// `field` holds `value`, which breaks `reason`.
    #[error("{field} = {value}: {reason}")]
    Invalid {
        /// Path of the offending field, e.g. `masses[1]`.
        field: String,
        /// The value as given.
        value: String,
        /// What it must satisfy.
        reason: String,
    },
}

impl ModelError {
    /// Shorthand for [`ModelError::Invalid`].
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

    /// The offending field's path.
    pub fn field(&self) -> &str {
        match self {
            Self::Invalid { field, .. } => field,
        }
    }
}
