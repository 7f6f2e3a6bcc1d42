//! The error type of the optimizer core.

/// Everything that can go wrong before an optimization starts.
///
/// Runs themselves never fail: once the inputs are validated, an algorithm
/// always produces an [`Outcome`](super::Outcome).
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum OptimError {
    /// The search box is malformed (empty, non-finite, `lower > upper`, ...).
    #[error("invalid bounds: {0}")]
    InvalidBounds(String),
    /// An algorithm parameter is out of range. `field` is qualified by the
    /// algorithm name, e.g. `nqsma.alpha`.
    #[error("{field} {message}")]
    InvalidParameter {
        /// Qualified parameter name, e.g. `nqsma.alpha`.
        field: String,
        /// What is wrong, including the allowed range and the given value.
        message: String,
    },
    /// The budget is unusable, e.g. population below the algorithm's minimum.
    #[error("{field} {message}")]
    InvalidBudget {
        /// The budget field: `population`, `iterations` or `max_evaluations`.
        field: String,
        /// What is wrong, including the allowed range and the given value.
        message: String,
    },
    /// Two things that must have the same dimension do not.
    #[error("dimension mismatch: {what} has dimension {found}, expected {expected}")]
    DimensionMismatch {
        /// What was checked, e.g. `problem bounds`.
        what: String,
        /// The dimension required.
        expected: usize,
        /// The dimension found.
        found: usize,
    },
}

impl OptimError {
    pub(crate) fn parameter(field: impl Into<String>, message: impl Into<String>) -> Self {
        OptimError::InvalidParameter {
            field: field.into(),
            message: message.into(),
        }
    }

    pub(crate) fn budget(field: impl Into<String>, message: impl Into<String>) -> Self {
        OptimError::InvalidBudget {
            field: field.into(),
            message: message.into(),
        }
    }
}
