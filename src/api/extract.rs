//! Extractors whose rejections are problem details, never axum's text/plain.

use super::error::{ApiError, ApiResult};
use super::AppState;
use crate::jobs::{JobId, StudyId, TerrainId};
use crate::planning::ValidationErrors;
use axum::body::Bytes;
use axum::extract::rejection::{BytesRejection, PathRejection, QueryRejection};
use axum::extract::{FromRequest, FromRequestParts, Request};
use axum::http::{header, HeaderMap};
use serde::de::DeserializeOwned;

/// `axum::extract::Query` with problem-details rejections.
#[derive(Debug, FromRequestParts)]
#[from_request(via(axum::extract::Query), rejection(ApiError))]
pub struct ApiQuery<T>(pub T);

/// `axum::extract::Path` with problem-details rejections.
#[derive(Debug, FromRequestParts)]
#[from_request(via(axum::extract::Path), rejection(ApiError))]
pub struct ApiPath<T>(pub T);

impl From<QueryRejection> for ApiError {
    fn from(r: QueryRejection) -> Self {
        ApiError::bad_request(format!("invalid query string: {}", r.body_text()))
    }
}

impl From<PathRejection> for ApiError {
    fn from(r: PathRejection) -> Self {
        ApiError::bad_request(format!("invalid path: {}", r.body_text()))
    }
}

/// A resource's `{id}` path segment, parsed into its typed id. Any text
/// that is not an id of the kind (`job-01`, an upper-cased UUID, `nonsense`) is
/// 404 like an id that is unknown: ids have one spelling, no aliases.
#[derive(Debug)]
pub struct IdPath<T>(pub T);

/// An id kind named in paths.
pub trait PathId: std::str::FromStr + Send {
    /// What 404s call it (`no job with id ...`).
    const KIND: &'static str;
}

impl PathId for JobId {
    const KIND: &'static str = "job";
}

impl PathId for StudyId {
    const KIND: &'static str = "study";
}

impl PathId for TerrainId {
    const KIND: &'static str = "terrain";
}

impl<S: Send + Sync, T: PathId> FromRequestParts<S> for IdPath<T> {
    type Rejection = ApiError;

    async fn from_request_parts(
        parts: &mut axum::http::request::Parts,
        state: &S,
    ) -> ApiResult<Self> {
        let ApiPath(text) = ApiPath::<String>::from_request_parts(parts, state).await?;
        text.parse()
            .map(IdPath)
            .map_err(|_| ApiError::not_found(format!("no {} with id {text:?}", T::KIND)))
    }
}

/// The raw body, within the configured size limit (413 beyond it).
pub struct ApiBytes(pub Bytes);

impl FromRequest<AppState> for ApiBytes {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> ApiResult<Self> {
        Bytes::from_request(req, state)
            .await
            .map(ApiBytes)
            .map_err(|r| body_rejection(r, state))
    }
}

/// The DEM file body of a terrain upload, within `max_upload_bytes` counted
/// after gzip decompression (413 naming that limit beyond it). It is read
/// chunk by chunk into one buffer sized from `Content-Length` when given, so
/// the file is held once, and a gzip bomb stops at the limit.
pub struct UploadBytes(pub Bytes);

impl FromRequest<AppState> for UploadBytes {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> ApiResult<Self> {
        use futures_util::StreamExt;
        let limit = state.service.limits().max_upload_bytes;
        // After decompression no length is declared; then grow as needed.
        let declared = req
            .headers()
            .get(header::CONTENT_LENGTH)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.trim().parse::<usize>().ok())
            .unwrap_or(0);
        let mut buffer = Vec::with_capacity(declared.min(limit));
        let mut chunks = req.into_body().into_data_stream();
        while let Some(chunk) = chunks.next().await {
            let chunk = chunk.map_err(|e| {
                ApiError::bad_request(format!("could not read the request body: {e}"))
            })?;
            if buffer.len() + chunk.len() > limit {
                return Err(super::body_limit::upload_too_large(limit));
            }
            buffer.extend_from_slice(&chunk);
        }
        Ok(UploadBytes(Bytes::from(buffer)))
    }
}

fn body_rejection(r: BytesRejection, state: &AppState) -> ApiError {
    let limit = state.service.limits().max_body_bytes;
    if r.status() == axum::http::StatusCode::PAYLOAD_TOO_LARGE {
        super::body_limit::too_large(limit)
    } else {
        ApiError::bad_request(format!(
            "could not read the request body: {}",
            r.body_text()
        ))
    }
}

/// A JSON body: `Content-Type: application/json` required (415 otherwise),
/// malformed JSON is 400, a body of the wrong shape (unknown field, wrong
/// type, missing field) is 422 with the field's JSON pointer.
pub struct ApiJson<T>(pub T);

impl<T: DeserializeOwned> FromRequest<AppState> for ApiJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> ApiResult<Self> {
        let body = KeyedJson::<T>::from_request(req, state).await?;
        Ok(ApiJson(body.value))
    }
}

/// [`ApiJson`] plus the request's `Idempotency-Key` (1–255 visible ASCII
/// characters) with a fingerprint of the body, to tell a retry from a
/// different request under the same key.
pub struct KeyedJson<T> {
    pub value: T,
    /// The key and the body's fingerprint ([`fingerprint`]), when the
    /// header is present.
    pub key: Option<(String, String)>,
}

/// SHA-256 (lower-case hex) of the canonical form of a JSON body: object
/// keys sorted, no whitespace, numbers as serde_json writes them. The same
/// request therefore has the same fingerprint whatever its formatting or
/// key order, across restarts and Rust versions (it is persisted with the
/// key).
pub fn fingerprint(body: &serde_json::Value) -> String {
    use sha2::{Digest, Sha256};
    let mut canonical = String::new();
    write_canonical(body, &mut canonical);
    Sha256::digest(canonical.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn write_canonical(value: &serde_json::Value, out: &mut String) {
    use serde_json::Value;
    match value {
        Value::Object(map) => {
            let mut entries: Vec<_> = map.iter().collect();
            entries.sort_by(|a, b| a.0.cmp(b.0));
            out.push('{');
            for (i, (key, value)) in entries.into_iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&Value::String(key.clone()).to_string());
                out.push(':');
                write_canonical(value, out);
            }
            out.push('}');
        }
        Value::Array(items) => {
            out.push('[');
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                write_canonical(item, out);
            }
            out.push(']');
        }
        scalar => out.push_str(&scalar.to_string()),
    }
}

/// Header naming a submission, so a retried POST does not queue it twice.
pub const IDEMPOTENCY_KEY: &str = "idempotency-key";

impl<T: DeserializeOwned> FromRequest<AppState> for KeyedJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> ApiResult<Self> {
        require_json(req.headers())?;
        let key = match req.headers().get(IDEMPOTENCY_KEY) {
            None => None,
            Some(v) => {
                let key = v
                    .to_str()
                    .ok()
                    .filter(|k| {
                        (1..=255).contains(&k.len()) && k.bytes().all(|b| b.is_ascii_graphic())
                    })
                    .ok_or_else(|| {
                        ApiError::bad_request(
                            "Idempotency-Key must be 1-255 visible ASCII characters",
                        )
                    })?;
                Some(key.to_string())
            }
        };
        let ApiBytes(bytes) = ApiBytes::from_request(req, state).await?;
        let value = parse_json(&bytes)?;
        let key = match key {
            None => None,
            // The body parsed as T, so it is valid JSON.
            Some(k) => {
                let body: serde_json::Value = parse_json(&bytes)?;
                Some((k, fingerprint(&body)))
            }
        };
        Ok(KeyedJson { value, key })
    }
}

/// The media type of a request, lower case, without parameters.
pub fn media_type(headers: &HeaderMap) -> Option<String> {
    let value = headers.get(header::CONTENT_TYPE)?.to_str().ok()?;
    let essence = value.split(';').next().unwrap_or("").trim();
    Some(essence.to_ascii_lowercase())
}

/// True for `application/json` and `application/*+json`.
pub fn is_json(media: &str) -> bool {
    media == "application/json" || (media.starts_with("application/") && media.ends_with("+json"))
}

fn require_json(headers: &HeaderMap) -> ApiResult<()> {
    match media_type(headers) {
        Some(m) if is_json(&m) => Ok(()),
        Some(m) => Err(ApiError::unsupported_media_type(format!(
            "expected Content-Type application/json, got {m}"
        ))),
        None => Err(ApiError::unsupported_media_type(
            "expected Content-Type application/json, got none",
        )),
    }
}

/// Parses a JSON body, naming the offending field on a shape error.
pub fn parse_json<T: DeserializeOwned>(bytes: &[u8]) -> ApiResult<T> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let value = serde_path_to_error::deserialize::<_, T>(&mut de).map_err(|e| {
        let pointer = pointer_of(e.path());
        let inner = e.into_inner();
        classify(inner, &pointer)
    })?;
    de.end()
        .map_err(|e| ApiError::malformed_json(e.to_string()))?;
    Ok(value)
}

/// Deserializes a part of a request already parsed as JSON; `prefix` is its
/// pointer (e.g. `/scenario`).
pub fn from_value<T: DeserializeOwned>(value: serde_json::Value, prefix: &str) -> ApiResult<T> {
    serde_path_to_error::deserialize::<_, T>(value).map_err(|e| {
        let pointer = format!("{prefix}{}", pointer_of(e.path()));
        ApiError::validation(ValidationErrors::single(
            pointer,
            e.into_inner().to_string(),
        ))
    })
}

fn classify(e: serde_json::Error, pointer: &str) -> ApiError {
    use serde_json::error::Category;
    match e.classify() {
        Category::Data => ApiError::validation(ValidationErrors::single(
            if pointer.is_empty() { "" } else { pointer },
            e.to_string(),
        )),
        // `1e999` is valid JSON but no f64: a bad value of its field, not
        // bad syntax (serde_json files it under Syntax, and has no code to
        // test, only its message).
        Category::Syntax if e.to_string().starts_with("number out of range") => {
            ApiError::validation(ValidationErrors::single(
                pointer,
                format!("must be a finite number (at most about ±1.8e308): {e}"),
            ))
        }
        Category::Syntax | Category::Eof | Category::Io => {
            ApiError::malformed_json(format!("the body is not valid JSON: {e}"))
        }
    }
}

/// RFC 6901 pointer of a serde path (`""` for the root).
fn pointer_of(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut pointer = String::new();
    for segment in path.iter() {
        let token = match segment {
            Segment::Seq { index } => index.to_string(),
            Segment::Map { key } => key.replace('~', "~0").replace('/', "~1"),
            Segment::Enum { variant } => variant.replace('~', "~0").replace('/', "~1"),
            Segment::Unknown => continue,
        };
        pointer.push('/');
        pointer.push_str(&token);
    }
    pointer
}
