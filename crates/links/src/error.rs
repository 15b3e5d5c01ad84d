//! The crate's one error type: every refusal names the user's field path (given by the
//! caller as a prefix, e.g. `edges."1->2".link`, to which this crate appends the field:
//! `edges."1->2".link.loss.p`), the value as given and the rule it breaks; errors in a trace
//! file also name `file:line`.

use std::fmt;

/// A link spec or trace was refused, or a link could not be built for its delay model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinkError {
    /// A field has an impossible value (or is given where it has no meaning).
    #[error("{path}: {value}: {reason}")]
    Invalid {
        /// The field's path: the caller's prefix, `.`, the field (`….link.jitter.max`).
        path: String,
        /// The value as given (or a short description of it).
        value: String,
        /// What the field must satisfy.
        reason: String,
    },
    /// A row of a trace file is ill-formed.
    #[error("{path}: {file}:{line}: {value}: {reason}")]
    Trace {
        /// The path of the link's `file` field.
        path: String,
        /// The file as named by the caller (or the label of an inline trace).
        file: String,
        /// 1-based line number in the file.
        line: usize,
        /// The offending text of that line (the field, or the whole line).
        value: String,
        /// What the row must satisfy.
        reason: String,
    },
}

impl LinkError {
    /// Shorthand for [`LinkError::Invalid`].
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

    /// The offending field's path.
    pub fn path(&self) -> &str {
        match self {
            Self::Invalid { path, .. } | Self::Trace { path, .. } => path,
        }
    }

    /// The rule the value breaks.
    pub fn reason(&self) -> &str {
        match self {
            Self::Invalid { reason, .. } | Self::Trace { reason, .. } => reason,
        }
    }

    /// The offending value as given (for a trace row, prefixed by `file:line: `).
    pub fn value(&self) -> String {
        match self {
            Self::Invalid { value, .. } => value.clone(),
            Self::Trace {
                file, line, value, ..
            } => format!("{file}:{line}: {value}"),
        }
    }
}

/// `prefix.field`, or `field` for an empty prefix.
pub(crate) fn join(prefix: &str, field: &str) -> String {
    if prefix.is_empty() {
        field.to_owned()
    } else {
        format!("{prefix}.{field}")
    }
}
