//! Body size limits: `max_body_bytes` for every body but a DEM file, and
//! `max_upload_bytes` for the DEM file body of `POST /v1/terrains` (a 1″
//! SRTM tile is 25.9 MB, far over what a JSON job needs).
//!
//! A declared body over its limit is refused before it is read: hyper sends
//! `100 Continue` to an `Expect: 100-continue` request only when the body
//! is first polled, so answering 413 from the `Content-Length` header alone
//! spares the client sending, and the server reading, a body that would be
//! refused anyway. Bodies without a length (chunked) and gzip bodies (whose
//! decompressed size no header states) are cut at the limit while they are
//! read (`ApiBytes`, `UploadBytes`).

use super::error::ApiError;
use axum::extract::{Request, State};
use axum::http::header::{CONTENT_ENCODING, CONTENT_LENGTH};
use axum::http::Method;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

/// The two body limits (bytes).
#[derive(Clone, Copy, Debug)]
pub struct BodyLimits {
    /// `max_body_bytes`: JSON and every other body.
    pub body: usize,
    /// `max_upload_bytes`: a DEM file uploaded to `POST /v1/terrains`.
    pub upload: usize,
}

/// The path DEM files are uploaded to.
pub const UPLOAD_PATH: &str = "/v1/terrains";

/// The 413 of a body over `max_body_bytes`, however it was noticed.
pub fn too_large(limit: usize) -> ApiError {
    ApiError::payload_too_large(
        "max_body_bytes",
        limit as u64,
        format!("the request body is larger than the limit max_body_bytes = {limit} bytes"),
    )
}

/// The 413 of a DEM upload over `max_upload_bytes` (decompressed).
pub fn upload_too_large(limit: usize) -> ApiError {
    ApiError::payload_too_large(
        "max_upload_bytes",
        limit as u64,
        format!(
            "the uploaded DEM file is larger than the limit max_upload_bytes = {limit} bytes \
             (counted after gzip decompression)"
        ),
    )
}

/// Middleware: 413 when `Content-Length` exceeds the request's limit,
/// without touching the body. A terrain upload may be up to
/// `max_upload_bytes` here; whether it is JSON (held to `max_body_bytes`)
/// is told once it is read.
pub async fn refuse_declared_oversize(
    State(limits): State<BodyLimits>,
    request: Request,
    next: Next,
) -> Response {
    let declared = request
        .headers()
        .get(CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.trim().parse::<u64>().ok());
    let upload = *request.method() == Method::POST && request.uri().path() == UPLOAD_PATH;
    match declared {
        Some(length) if upload && length > limits.upload as u64 => {
            upload_too_large(limits.upload).into_response()
        }
        Some(length) if !upload && length > limits.body as u64 => {
            too_large(limits.body).into_response()
        }
        _ => next.run(request).await,
    }
}

/// Middleware of the upload route: a `Content-Encoding` other than `gzip`
/// or `identity` (as tower-http's decompression spells them) is a 415
/// problem, where the decompression layer would answer a bare 415.
pub async fn refuse_unknown_encoding(request: Request, next: Next) -> Response {
    match request
        .headers()
        .get(CONTENT_ENCODING)
        .map(|v| v.as_bytes())
    {
        None | Some(b"gzip") | Some(b"identity") => next.run(request).await,
        Some(other) => ApiError::unsupported_media_type(format!(
            "Content-Encoding {:?} is not supported: send the DEM file as it is, or gzipped \
             with Content-Encoding: gzip",
            String::from_utf8_lossy(other)
        ))
        .into_response(),
    }
}
