//! Why a robot description was refused.

/// A robot description that could not be used. Every variant names the offending field, so the
/// message alone tells a person what to edit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DescriptionError {
    /// The text is not TOML, or does not have the shape of a description (a missing, unknown or
    /// mistyped field). The message comes from the TOML parser and names the key and line.
    #[error("robot description does not parse: {message}")]
    Parse {
        /// The parser's explanation.
        message: String,
    },
    /// A field parsed but its value is physically impossible.
    #[error("robot description: {field}: {reason}")]
    Invalid {
        /// Dotted path of the field, e.g. `geometry.l2`.
        field: String,
        /// What is wrong with it, with the value.
        reason: String,
    },
}

impl DescriptionError {
    pub(crate) fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Invalid {
            field: field.into(),
            reason: reason.into(),
        }
    }

    /// The dotted path of the field at fault, when one is known.
    pub fn field(&self) -> Option<&str> {
        match self {
            Self::Invalid { field, .. } => Some(field),
            Self::Parse { .. } => None,
        }
    }
}
