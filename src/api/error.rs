//! RFC 9457 problem details: the body of every 4xx and 5xx response.

use crate::jobs::ServiceError;
use crate::planning::{FieldError, ValidationErrors};
use crate::terrain::TerrainError;
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use utoipa::ToSchema;

/// Media type of problem details.
pub const PROBLEM_JSON: &str = "application/problem+json";

/// Seconds a client should wait after a 503 (full queue).
pub const RETRY_AFTER_SECONDS: u64 = 5;

/// Seconds a refused upload is told to wait (a 1″ tile decodes in a few).
pub const UPLOAD_RETRY_SECONDS: u64 = 2;

/// An RFC 9457 problem.
#[derive(Clone, Debug, PartialEq, Serialize, ToSchema)]
#[schema(example = json!({
    "type": "urn:ridgeline:problem:validation",
    "title": "Invalid request",
    "status": 422,
    "detail": "1 field is invalid",
    "errors": [{"pointer": "/scenario/waypoints", "message": "must be between 1 and 64, got 0"}]
}))]
pub struct Problem {
    /// URI naming the kind of problem (`urn:ridgeline:problem:SLUG`).
    #[serde(rename = "type")]
    pub problem_type: String,
    /// Short summary of the kind of problem.
    pub title: String,
    /// HTTP status code.
    pub status: u16,
    /// What went wrong with this request.
    pub detail: String,
    /// Offending fields, as JSON pointers into the request body (or the
    /// query parameter's name) with a message each.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<FieldError>,
    /// The configured limit that was exceeded.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limit: Option<String>,
    /// Its value.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limit_value: Option<u64>,
    /// Seconds to wait before retrying (also sent as `Retry-After`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub retry_after: Option<u64>,
}

/// An error response; every handler returns `Result<_, ApiError>`.
#[derive(Clone, Debug, PartialEq)]
pub struct ApiError(pub Box<Problem>);

pub type ApiResult<T> = Result<T, ApiError>;

impl ApiError {
    pub fn new(status: StatusCode, slug: &str, title: &str, detail: impl Into<String>) -> Self {
        ApiError(Box::new(Problem {
            problem_type: format!("urn:ridgeline:problem:{slug}"),
            title: title.to_string(),
            status: status.as_u16(),
            detail: detail.into(),
            errors: Vec::new(),
            limit: None,
            limit_value: None,
            retry_after: None,
        }))
    }

    pub fn bad_request(detail: impl Into<String>) -> Self {
        Self::new(
            StatusCode::BAD_REQUEST,
            "bad-request",
            "Bad request",
            detail,
        )
    }

    pub fn malformed_json(detail: impl Into<String>) -> Self {
        Self::new(
            StatusCode::BAD_REQUEST,
            "malformed-json",
            "Malformed JSON",
            detail,
        )
    }

    pub fn unsupported_media_type(detail: impl Into<String>) -> Self {
        Self::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported-media-type",
            "Unsupported media type",
            detail,
        )
    }

    pub fn payload_too_large(limit: &str, value: u64, detail: impl Into<String>) -> Self {
        Self::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "payload-too-large",
            "Payload too large",
            detail,
        )
        .with_limit(limit, value)
    }

    /// 503: every DEM decoding slot (`max_concurrent_uploads`) is taken.
    pub fn uploads_busy(limit: usize) -> Self {
        let mut e = Self::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "uploads-busy",
            "Uploads busy",
            format!(
                "{limit} DEM upload(s) are being read and decoded, the limit \
                 max_concurrent_uploads = {limit}; retry in {UPLOAD_RETRY_SECONDS} s"
            ),
        )
        .with_limit("max_concurrent_uploads", limit as u64);
        e.0.retry_after = Some(UPLOAD_RETRY_SECONDS);
        e
    }

    pub fn not_found(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::NOT_FOUND, "not-found", "Not found", detail)
    }

    pub fn conflict(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::CONFLICT, "conflict", "Conflict", detail)
    }

    pub fn internal(detail: impl Into<String>) -> Self {
        Self::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            "Internal server error",
            detail,
        )
    }

    /// 422 with one entry per invalid field.
    pub fn validation(errors: ValidationErrors) -> Self {
        let n = errors.errors.len();
        let detail = match n {
            1 => format!("1 field is invalid: {errors}"),
            _ => format!("{n} fields are invalid: {errors}"),
        };
        let mut e = Self::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "validation",
            "Invalid request",
            detail,
        );
        e.0.errors = errors.errors;
        e
    }

    /// 422 for a single field.
    pub fn invalid(pointer: impl Into<String>, message: impl Into<String>) -> Self {
        Self::validation(ValidationErrors::single(pointer, message))
    }

    pub fn with_limit(mut self, limit: &str, value: u64) -> Self {
        self.0.limit = Some(limit.to_string());
        self.0.limit_value = Some(value);
        self
    }

    /// Prefixes every error pointer (e.g. `/scenario`).
    pub fn under(mut self, prefix: &str) -> Self {
        for e in &mut self.0.errors {
            e.pointer = format!("{prefix}{}", e.pointer);
        }
        self
    }

    pub fn status(&self) -> StatusCode {
        StatusCode::from_u16(self.0.status).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR)
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let status = self.status();
        let retry_after = self.0.retry_after;
        let body = serde_json::to_vec(&*self.0).unwrap_or_else(|_| b"{}".to_vec());
        let mut response = (status, body).into_response();
        let headers = response.headers_mut();
        headers.insert(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
        if let Some(seconds) = retry_after {
            headers.insert(header::RETRY_AFTER, HeaderValue::from(seconds));
        }
        response
    }
}

impl From<ServiceError> for ApiError {
    fn from(e: ServiceError) -> Self {
        match e {
            ServiceError::NotFound { kind, id } => {
                ApiError::not_found(format!("no {kind} with id {id:?}"))
            }
            ServiceError::Invalid(errors) => ApiError::validation(errors),
            ServiceError::Limit {
                limit,
                value,
                errors,
            } => ApiError::validation(errors).with_limit(limit, value),
            ServiceError::QueueFull(full) => {
                let mut e = ApiError::new(
                    StatusCode::SERVICE_UNAVAILABLE,
                    "queue-full",
                    "Queue full",
                    format!(
                        "the solver queue holds its limit of {} waiting tasks (queue_length); \
                         retry in {RETRY_AFTER_SECONDS} s",
                        full.queue_length
                    ),
                )
                .with_limit("queue_length", full.queue_length as u64);
                e.0.retry_after = Some(RETRY_AFTER_SECONDS);
                e
            }
            ServiceError::Quota {
                limit,
                value,
                detail,
            } => {
                let mut e = ApiError::new(
                    StatusCode::TOO_MANY_REQUESTS,
                    "quota-exceeded",
                    "Quota exceeded",
                    detail,
                )
                .with_limit(limit, value);
                e.0.retry_after = Some(RETRY_AFTER_SECONDS);
                e
            }
            ServiceError::Full {
                limit,
                value,
                detail,
            } => ApiError::new(
                StatusCode::INSUFFICIENT_STORAGE,
                "insufficient-storage",
                "Insufficient storage",
                detail,
            )
            .with_limit(limit, value),
            ServiceError::Conflict(detail) => ApiError::conflict(detail),
            ServiceError::ShuttingDown => {
                let mut e = ApiError::new(
                    StatusCode::SERVICE_UNAVAILABLE,
                    "shutting-down",
                    "Shutting down",
                    format!(
                        "the service is shutting down and accepts no new work; retry in \
                         {RETRY_AFTER_SECONDS} s (another replica, or this one after its restart)"
                    ),
                );
                e.0.retry_after = Some(RETRY_AFTER_SECONDS);
                e
            }
            ServiceError::Store(e) if e.transient => {
                tracing::error!(error = %e, "store unavailable");
                let mut problem = ApiError::new(
                    StatusCode::SERVICE_UNAVAILABLE,
                    "store-unavailable",
                    "Store unavailable",
                    format!("the store cannot be used right now; retry in {RETRY_AFTER_SECONDS} s"),
                );
                problem.0.retry_after = Some(RETRY_AFTER_SECONDS);
                problem
            }
            ServiceError::Store(e) => {
                tracing::error!(error = %e, "store failure");
                ApiError::new(
                    StatusCode::INTERNAL_SERVER_ERROR,
                    "store-error",
                    "Store error",
                    "the store failed to read or write a record (see the service log)",
                )
            }
        }
    }
}

impl From<TerrainError> for ApiError {
    fn from(e: TerrainError) -> Self {
        match &e {
            TerrainError::TooManyCells { limit, .. } => {
                ApiError::payload_too_large("max_dem_cells", *limit as u64, e.to_string())
            }
            // Only DEM files are read with a byte limit: max_upload_bytes.
            TerrainError::TooManyBytes { limit } => {
                ApiError::payload_too_large("max_upload_bytes", *limit as u64, e.to_string())
            }
            _ => ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "invalid-terrain",
                "Invalid terrain",
                e.to_string(),
            ),
        }
    }
}

/// The problems `POST /v1/jobs` and `POST /v1/studies` answer with (for
/// the OpenAPI document).
#[allow(dead_code)]
#[derive(utoipa::IntoResponses)]
pub enum SubmitProblems {
    #[response(
        status = 400,
        description = "Malformed JSON",
        content_type = "application/problem+json"
    )]
    Malformed(Problem),
    #[response(
        status = 413,
        description = "Body over max_body_bytes",
        content_type = "application/problem+json"
    )]
    TooLarge(Problem),
    #[response(
        status = 415,
        description = "Not application/json",
        content_type = "application/problem+json"
    )]
    MediaType(Problem),
    #[response(
        status = 422,
        description = "Invalid field, a budget over a configured limit (named in `limit`), or an Idempotency-Key already used for a different request (pointer `Idempotency-Key`)",
        content_type = "application/problem+json"
    )]
    Invalid(Problem),
    #[response(
        status = 429,
        description = "The API key has its limit of queued runs waiting (`quota-exceeded`, limit `max_queued_per_key`)",
        content_type = "application/problem+json",
        headers(("Retry-After" = u64, description = "Seconds to wait before retrying"))
    )]
    Quota(Problem),
    #[response(
        status = 503,
        description = "The queue is full (`queue-full`), the service is shutting down (`shutting-down`), or the store is unavailable (`store-unavailable`)",
        content_type = "application/problem+json",
        headers(("Retry-After" = u64, description = "Seconds to wait before retrying"))
    )]
    QueueFull(Problem),
}

/// The problems of reading a job's result (for the OpenAPI document).
#[allow(dead_code)]
#[derive(utoipa::IntoResponses)]
pub enum ResultProblems {
    #[response(
        status = 404,
        description = "No such job (never submitted, or removed after the retention)",
        content_type = "application/problem+json"
    )]
    NotFound(Problem),
    #[response(
        status = 409,
        description = "The job has no result (yet)",
        content_type = "application/problem+json"
    )]
    NoResult(Problem),
}
