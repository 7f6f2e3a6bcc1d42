//! API keys: bearer tokens that every `/v1` route (and, if configured,
//! `/metrics`) needs once any key is configured.
//!
//! Keys are kept only as SHA-256 digests. A presented token is hashed and
//! compared with every digest in constant time, without stopping at a
//! match, so neither the key's content nor its length shows in the timing.
//! The key that matched becomes the request's [`Caller`]: what it makes is
//! owned by the key's id ([`key_id`]), and it sees only that.

use super::error::ApiError;
use crate::config::Config;
use crate::jobs::{Caller, Owner};
use axum::extract::{FromRequestParts, Request, State};
use axum::http::request::Parts;
use axum::http::{header, HeaderValue, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use sha2::{Digest, Sha256};
use std::sync::Arc;
use subtle::{ConditionallySelectable, ConstantTimeEq};

/// Shortest key accepted: a guessable key is no key.
pub const MIN_KEY_CHARS: usize = 16;

/// The `WWW-Authenticate` challenge of a 401.
pub const CHALLENGE: &str = "Bearer realm=\"ridgeline\"";

/// A configured key, as its digest.
#[derive(Clone)]
struct KeyEntry {
    digest: [u8; 32],
    admin: bool,
}

/// The configured keys.
#[derive(Clone, Default)]
pub struct ApiKeys {
    entries: Vec<KeyEntry>,
}

impl std::fmt::Debug for ApiKeys {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let admins = self.entries.iter().filter(|e| e.admin).count();
        write!(f, "ApiKeys({} keys, {admins} admin)", self.entries.len())
    }
}

/// The id of the key whose digest is `digest`: `key-` and the digest's
/// first 16 hex digits (`printf %s "$KEY" | sha256sum | cut -c1-16`).
fn id_of_digest(digest: &[u8; 32]) -> Owner {
    let hex: String = digest[..8].iter().map(|b| format!("{b:02x}")).collect();
    Owner::new(format!("key-{hex}"))
}

/// The id a key's jobs, studies and terrains are owned by.
pub fn key_id(key: &str) -> Owner {
    id_of_digest(&Sha256::digest(key.trim().as_bytes()).into())
}

impl ApiKeys {
    /// Keys from `--api-keys` / `RIDGELINE_API_KEYS` and `--api-keys-file`,
    /// and the admin keys of `--admin-api-keys`.
    pub fn load(config: &Config) -> Result<ApiKeys, String> {
        let mut keys: Vec<String> = config
            .keys
            .api_keys
            .iter()
            .map(|k| k.expose().to_string())
            .collect();
        if let Some(path) = &config.keys.api_keys_file {
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("cannot read --api-keys-file {}: {e}", path.display()))?;
            keys.extend(parse_key_file(&text));
        }
        let mut loaded = ApiKeys::new(keys.iter().map(String::as_str))?;
        let admins = ApiKeys::new(config.keys.admin_api_keys.iter().map(|k| k.expose()))
            .map_err(|e| format!("admin {e}"))?;
        // Last, so a key listed both ways is an admin's.
        loaded.entries.extend(
            admins
                .entries
                .into_iter()
                .map(|e| KeyEntry { admin: true, ..e }),
        );
        Ok(loaded)
    }

    /// Digests of `keys` (surrounding whitespace ignored, blank ones skipped);
    /// refuses keys shorter than [`MIN_KEY_CHARS`].
    pub fn new<'a>(keys: impl IntoIterator<Item = &'a str>) -> Result<ApiKeys, String> {
        let mut entries = Vec::new();
        for (i, key) in keys.into_iter().map(str::trim).enumerate() {
            if key.is_empty() {
                continue;
            }
            if key.chars().count() < MIN_KEY_CHARS {
                return Err(format!(
                    "API key {} is shorter than {MIN_KEY_CHARS} characters \
                     (make one with `openssl rand -hex 32`)",
                    i + 1
                ));
            }
            entries.push(KeyEntry {
                digest: Sha256::digest(key.as_bytes()).into(),
                admin: false,
            });
        }
        Ok(ApiKeys { entries })
    }

    /// True when at least one key is configured (authentication is on).
    pub fn is_enabled(&self) -> bool {
        !self.entries.is_empty()
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Who `token` is, if it is one of the keys; the time taken does not
    /// depend on which key matched, whether any did, or the token's length.
    pub fn caller(&self, token: &[u8]) -> Option<Caller> {
        let presented: [u8; 32] = Sha256::digest(token).into();
        let mut matched = u32::MAX;
        for (i, entry) in self.entries.iter().enumerate() {
            let index = u32::try_from(i).unwrap_or(u32::MAX);
            matched.conditional_assign(&index, entry.digest.ct_eq(&presented));
        }
        let entry = self.entries.get(usize::try_from(matched).ok()?)?;
        let owner = id_of_digest(&entry.digest);
        Some(if entry.admin {
            Caller::Admin(owner)
        } else {
            Caller::Key(owner)
        })
    }
}

/// Keys in a key file: one a line; blank lines and `#` comments skipped.
pub fn parse_key_file(text: &str) -> Vec<String> {
    text.lines()
        .map(|line| line.split('#').next().unwrap_or("").trim())
        .filter(|line| !line.is_empty())
        .map(str::to_string)
        .collect()
}

/// What the middleware enforces.
#[derive(Clone, Debug, Default)]
pub struct AuthPolicy {
    pub keys: ApiKeys,
    /// `/metrics` needs a key too.
    pub metrics_require_key: bool,
    /// The keys could not be loaded: refuse every protected request.
    pub fail_closed: bool,
}

impl AuthPolicy {
    /// The policy of `config`. A key file that cannot be read (or holds a
    /// key that is too short) closes the protected routes rather than
    /// opening them; `ridgeline serve` checks this before it starts.
    pub fn from_config(config: &Config) -> AuthPolicy {
        let (keys, fail_closed) = match ApiKeys::load(config) {
            Ok(keys) => (keys, false),
            Err(e) => {
                tracing::error!(error = %e, "API keys unusable: refusing every /v1 request");
                (ApiKeys::default(), true)
            }
        };
        AuthPolicy {
            keys,
            metrics_require_key: config.keys.metrics_require_key,
            fail_closed,
        }
    }

    /// Whether a request for `path` needs a key.
    pub fn protects(&self, path: &str) -> bool {
        if !self.keys.is_enabled() && !self.fail_closed {
            return false;
        }
        let api = path == "/v1" || path.starts_with("/v1/");
        api || (path == "/metrics" && self.metrics_require_key)
    }
}

/// Checks made before `serve` binds: the keys load, and without keys the
/// service only listens on loopback unless told otherwise. Logs a warning
/// when serving without authentication.
pub fn preflight(config: &Config) -> Result<(), String> {
    let keys = ApiKeys::load(config)?;
    if !keys.is_enabled() {
        if !config.server.bind.ip().is_loopback() && !config.keys.allow_unauthenticated {
            return Err(format!(
                "refusing to listen on {} without API keys: anyone who can reach it could \
                 submit work. Set RIDGELINE_API_KEYS (or --api-keys-file), bind to loopback, \
                 or pass --allow-unauthenticated (RIDGELINE_ALLOW_UNAUTHENTICATED=true) to \
                 serve without authentication",
                config.server.bind
            ));
        }
        tracing::warn!(
            bind = %config.server.bind,
            "no API keys configured: /v1 routes are open to anyone who can connect"
        );
    } else {
        tracing::info!(keys = keys.len(), "API keys required on /v1 routes");
    }
    config.webhook_settings()?;
    Ok(())
}

/// The 401 problem with its challenge.
pub fn unauthorized(detail: &str, invalid_token: bool) -> Response {
    let mut response = ApiError::new(
        StatusCode::UNAUTHORIZED,
        "unauthorized",
        "Unauthorized",
        detail,
    )
    .into_response();
    let challenge = if invalid_token {
        format!("{CHALLENGE}, error=\"invalid_token\"")
    } else {
        CHALLENGE.to_string()
    };
    if let Ok(value) = HeaderValue::from_str(&challenge) {
        response
            .headers_mut()
            .insert(header::WWW_AUTHENTICATE, value);
    }
    response
}

/// The bearer token of an `Authorization` header (scheme case-insensitive).
fn bearer_token(request: &Request) -> Option<&[u8]> {
    let value = request.headers().get(header::AUTHORIZATION)?.as_bytes();
    let (scheme, token) = value.split_at_checked(7)?;
    if !scheme.eq_ignore_ascii_case(b"bearer ") {
        return None;
    }
    Some(token.trim_ascii())
}

/// Middleware: protected paths need a configured key, which becomes the
/// request's [`Caller`]; on an open service every request is
/// [`Caller::Open`].
pub async fn require_key(
    State(policy): State<Arc<AuthPolicy>>,
    mut request: Request,
    next: Next,
) -> Response {
    let caller = if policy.protects(request.uri().path()) {
        match bearer_token(&request).map(|token| policy.keys.caller(token)) {
            None => {
                return unauthorized(
                    "this route needs an API key: send `Authorization: Bearer <key>`",
                    false,
                )
            }
            Some(None) => return unauthorized("the API key is not valid", true),
            Some(Some(caller)) => caller,
        }
    } else {
        Caller::Open
    };
    request.extensions_mut().insert(caller);
    next.run(request).await
}

/// The request's [`Caller`], as [`require_key`] found it. A route the
/// middleware did not run on has none, and gets a 500 rather than an open
/// door.
#[derive(Clone, Debug)]
pub struct Authenticated(pub Caller);

impl<S: Send + Sync> FromRequestParts<S> for Authenticated {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, ApiError> {
        parts
            .extensions
            .get::<Caller>()
            .cloned()
            .map(Authenticated)
            .ok_or_else(|| ApiError::internal("the request was not authenticated"))
    }
}

/// Name of the security scheme in the OpenAPI document.
pub const SCHEME: &str = "bearer";

/// Documents the bearer scheme: a security requirement and a 401 response
/// on every `/v1` operation; `security: []` (open) on the others
/// (`/livez`, `/readyz`, `/ui`; `/openapi.json` and `/docs` are not in
/// the document), except `/metrics`, open or keyed (`[{}, {bearer: []}]`:
/// `--metrics-require-key` decides; it documents its own 401).
pub fn document(api: &mut utoipa::openapi::OpenApi) {
    use utoipa::openapi::security::{
        HttpAuthScheme, HttpBuilder, SecurityRequirement, SecurityScheme,
    };
    use utoipa::openapi::{ContentBuilder, HeaderBuilder, Ref, ResponseBuilder};
    let scheme = HttpBuilder::new()
        .scheme(HttpAuthScheme::Bearer)
        .description(Some(
            "An API key from RIDGELINE_API_KEYS or --api-keys-file, sent as \
             `Authorization: Bearer <key>`. Needed on every /v1 route once any key is \
             configured (and on /metrics with --metrics-require-key).",
        ))
        .build();
    api.components
        .get_or_insert_with(Default::default)
        .add_security_scheme(SCHEME, SecurityScheme::Http(scheme));
    let unauthorized = ResponseBuilder::new()
        .description("Missing or wrong API key")
        .content(
            super::error::PROBLEM_JSON,
            ContentBuilder::new()
                .schema(Some(Ref::from_schema_name("Problem")))
                .example(Some(serde_json::json!({
                    "type": "urn:ridgeline:problem:unauthorized",
                    "title": "Unauthorized",
                    "status": 401,
                    "detail": "this route needs an API key: send `Authorization: Bearer <key>`"
                })))
                .build(),
        )
        .header(
            "WWW-Authenticate",
            HeaderBuilder::new()
                .schema(Some(
                    utoipa::openapi::ObjectBuilder::new()
                        .schema_type(utoipa::openapi::Type::String),
                ))
                .description(Some(CHALLENGE))
                .build(),
        )
        .build();
    let bearer = || SecurityRequirement::new(SCHEME, Vec::<String>::new());
    for (path, item) in api.paths.paths.iter_mut() {
        let protected = path == "/v1" || path.starts_with("/v1/");
        let security = match path.as_str() {
            _ if protected => vec![bearer()],
            "/metrics" => vec![SecurityRequirement::default(), bearer()],
            _ => Vec::new(),
        };
        let operations = [
            &mut item.get,
            &mut item.put,
            &mut item.post,
            &mut item.delete,
            &mut item.patch,
            &mut item.head,
            &mut item.options,
            &mut item.trace,
        ];
        for operation in operations.into_iter().flatten() {
            operation.security = Some(security.clone());
            if !protected {
                continue;
            }
            operation
                .responses
                .responses
                .entry("401".to_string())
                .or_insert_with(|| unauthorized.clone().into());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const KEY: &str = "k-0123456789abcdef";

    #[test]
    fn accepts_only_configured_keys() {
        let keys = ApiKeys::new([KEY, "  second-key-0123456789  ", ""]).expect("keys");
        assert_eq!(keys.len(), 2);
        assert!(keys.caller(KEY.as_bytes()).is_some());
        assert!(keys.caller(b"second-key-0123456789").is_some());
        assert!(keys.caller(b"k-0123456789abcde").is_none());
        assert!(keys.caller(b"").is_none());
        assert!(ApiKeys::default().caller(b"").is_none());
    }

    #[test]
    fn a_key_is_its_owner_and_an_admin_key_an_admin() {
        let mut config = Config::default();
        config.keys.api_keys = vec![KEY.into()];
        config.keys.admin_api_keys = vec!["admin-0123456789abcdef".into()];
        let keys = ApiKeys::load(&config).expect("keys");
        assert_eq!(keys.caller(KEY.as_bytes()), Some(Caller::Key(key_id(KEY))));
        assert_eq!(
            keys.caller(b"admin-0123456789abcdef"),
            Some(Caller::Admin(key_id("admin-0123456789abcdef")))
        );
        assert_eq!(keys.caller(b"nobody-0123456789abcdef"), None);
        // `printf %s k-0123456789abcdef | sha256sum | cut -c1-16`
        let digest: [u8; 32] = Sha256::digest(KEY.as_bytes()).into();
        let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!(key_id(KEY).as_str(), format!("key-{}", &hex[..16]));
        assert_ne!(key_id(KEY), key_id("admin-0123456789abcdef"));
    }

    #[test]
    fn refuses_short_keys() {
        let e = ApiKeys::new(["short"]).expect_err("too short");
        assert!(e.contains("16"), "{e}");
    }

    #[test]
    fn key_files_skip_comments_and_blanks() {
        let text = "# ops keys\n\nk-0123456789abcdef  # ci\n  other-0123456789abcdef\n";
        assert_eq!(
            parse_key_file(text),
            vec!["k-0123456789abcdef", "other-0123456789abcdef"]
        );
    }

    #[test]
    fn protects_v1_and_optionally_metrics() {
        let mut policy = AuthPolicy {
            keys: ApiKeys::new([KEY]).expect("keys"),
            ..AuthPolicy::default()
        };
        assert!(policy.protects("/v1/jobs"));
        assert!(policy.protects("/v1"));
        assert!(!policy.protects("/v10"));
        assert!(!policy.protects("/livez"));
        assert!(!policy.protects("/metrics"));
        policy.metrics_require_key = true;
        assert!(policy.protects("/metrics"));
        assert!(!AuthPolicy::default().protects("/v1/jobs"));
    }

    #[test]
    fn refuses_open_non_loopback_binds() {
        let mut config = Config::default();
        config.server.bind = "0.0.0.0:8080".parse().expect("addr");
        let e = preflight(&config).expect_err("refused");
        assert!(e.contains("--allow-unauthenticated"), "{e}");
        let mut allowed = config.clone();
        allowed.keys.allow_unauthenticated = true;
        assert!(preflight(&allowed).is_ok());
        let mut keyed = config;
        keyed.keys.api_keys = vec![KEY.into()];
        assert!(preflight(&keyed).is_ok());
    }
}
