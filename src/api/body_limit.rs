//! Refuses a declared body over `max_body_bytes` before it is read.
//!
//! hyper sends `100 Continue` to an `Expect: 100-continue` request only
//! when the body is first polled, so answering 413 from the
//! `Content-Length` header alone spares the client sending, and the server
//! reading, a body that would be refused anyway. Bodies without a length
//! (chunked) are still cut at the limit while they are read (`ApiBytes`).

use super::error::ApiError;
use axum::extract::{Request, State};
use axum::http::header::CONTENT_LENGTH;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

/// The 413 of a body over the limit, however it was noticed.
pub fn too_large(limit: usize) -> ApiError {
    ApiError::payload_too_large(
        "max_body_bytes",
        limit as u64,
        format!("the request body is larger than the limit max_body_bytes = {limit} bytes"),
    )
}

/// Middleware: 413 when `Content-Length` exceeds `limit`, without touching the body.
pub async fn refuse_declared_oversize(
    State(limit): State<usize>,
    request: Request,
    next: Next,
) -> Response {
    let declared = request
        .headers()
        .get(CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.trim().parse::<u64>().ok());
    match declared {
        Some(length) if length > limit as u64 => too_large(limit).into_response(),
        _ => next.run(request).await,
    }
}
