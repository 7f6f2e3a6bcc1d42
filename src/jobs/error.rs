//! Why the job service refused a request (the API maps each to a
//! problem+json response in `api/error.rs`).

use super::pool::QueueFull;
use super::store::StoreError;
use crate::planning::budget::BudgetRefusal;
use crate::planning::ValidationErrors;

/// Why the service refused a request.
#[derive(Debug, Clone, PartialEq)]
pub enum ServiceError {
    /// No `kind` with this id.
    NotFound { kind: &'static str, id: String },
    /// Invalid input; every problem names its field.
    Invalid(ValidationErrors),
    /// Over a configured limit: `limit` is its name, `value` its value.
    Limit {
        limit: &'static str,
        value: u64,
        errors: ValidationErrors,
    },
    /// The queue is full; try again later.
    QueueFull(QueueFull),
    /// The caller's key holds its share (`limit`, of `value`) of a
    /// resource that frees itself (queued runs); try again later (429).
    Quota {
        limit: &'static str,
        value: u64,
        detail: String,
    },
    /// A quota of stored data (`limit`, of `value`) is used up (507).
    Full {
        limit: &'static str,
        value: u64,
        detail: String,
    },
    /// The request conflicts with the resource's state.
    Conflict(String),
    /// The service is shutting down and takes no new work.
    ShuttingDown,
    /// The store failed (disk full, locked, corrupt).
    Store(StoreError),
}

impl From<StoreError> for ServiceError {
    fn from(e: StoreError) -> Self {
        ServiceError::Store(e)
    }
}

pub type ServiceResult<T> = Result<T, ServiceError>;

impl From<BudgetRefusal> for ServiceError {
    fn from(r: BudgetRefusal) -> Self {
        match r.limit {
            Some((limit, value)) => ServiceError::Limit {
                limit,
                value,
                errors: r.errors,
            },
            None => ServiceError::Invalid(r.errors),
        }
    }
}

/// 404 for the `kind` named `id` (unknown, or another key's).
pub(super) fn not_found(kind: &'static str, id: impl std::fmt::Display) -> ServiceError {
    ServiceError::NotFound {
        kind,
        id: id.to_string(),
    }
}
