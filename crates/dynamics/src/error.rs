use thiserror::Error;

/// Errors raised while validating a system, a state or an input.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DynamicsError {
    /// A parameter is out of its valid range (non-positive mass, NaN, …).
    #[error("invalid parameter `{field}`: {reason}")]
    InvalidParameter {
        /// Dotted path of the offending field, e.g. `quads[1].link_length`.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A state is malformed (wrong length, non-unit quaternion, NaN, …).
    #[error("invalid state `{field}`: {reason}")]
    InvalidState {
        /// Dotted path of the offending field, e.g. `links[0].direction`.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// An input is malformed (wrong number of quadrotors, NaN, …).
    #[error("invalid input `{field}`: {reason}")]
    InvalidInput {
        /// Dotted path of the offending field, e.g. `wrench.thrust`.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// An unknown preset name.
    #[error("unknown preset `{0}` (known: hover1, hover3, race1, race3)")]
    UnknownPreset(String),
}

impl DynamicsError {
    pub(crate) fn param(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::InvalidParameter {
            field: field.into(),
            reason: reason.into(),
        }
    }
    pub(crate) fn state(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::InvalidState {
            field: field.into(),
            reason: reason.into(),
        }
    }
    pub(crate) fn input(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::InvalidInput {
            field: field.into(),
            reason: reason.into(),
        }
    }
}
