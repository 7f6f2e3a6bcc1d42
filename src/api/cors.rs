//! Cross-origin requests, opt-in (`--cors-origins`): browser dashboards on
//! other origins may call the API only when an operator lists them. Without
//! the setting no CORS header is sent, so browsers keep the same-origin rule.

use axum::http::{header, HeaderName, HeaderValue, Method};
use std::time::Duration;
use tower_http::cors::{AllowOrigin, CorsLayer};

/// How long a browser may cache a preflight answer.
const PREFLIGHT_MAX_AGE: Duration = Duration::from_secs(600);

/// The CORS layer for `origins` (`*` for any, or exact origins such as
/// `https://fleet.example.com`); `None` when the list is empty.
pub fn layer(origins: &[String]) -> Result<Option<CorsLayer>, String> {
    if origins.is_empty() {
        return Ok(None);
    }
    let allow = if origins.iter().any(|o| o == "*") {
        if origins.len() > 1 {
            return Err("--cors-origins: `*` allows every origin; list it alone".into());
        }
        AllowOrigin::any()
    } else {
        AllowOrigin::list(
            origins
                .iter()
                .map(|o| origin(o))
                .collect::<Result<Vec<_>, _>>()?,
        )
    };
    Ok(Some(
        CorsLayer::new()
            .allow_origin(allow)
            .allow_methods([Method::GET, Method::POST, Method::DELETE])
            .allow_headers([
                header::AUTHORIZATION,
                header::CONTENT_TYPE,
                header::CONTENT_ENCODING,
                HeaderName::from_static("idempotency-key"),
                HeaderName::from_static("last-event-id"),
                HeaderName::from_static("x-request-id"),
            ])
            .expose_headers([
                header::LOCATION,
                header::RETRY_AFTER,
                header::CONTENT_DISPOSITION,
                HeaderName::from_static("x-request-id"),
            ])
            .max_age(PREFLIGHT_MAX_AGE),
    ))
}

/// An origin as browsers send it: `scheme://host[:port]`, nothing after.
fn origin(text: &str) -> Result<HeaderValue, String> {
    let refuse = |why: &str| Err(format!("--cors-origins: {text:?} is not an origin ({why})"));
    let Some((scheme, rest)) = text.split_once("://") else {
        return refuse("expected scheme://host[:port]");
    };
    if scheme != "http" && scheme != "https" {
        return refuse("the scheme must be http or https");
    }
    if rest.is_empty() || rest.contains(['/', '?', '#', '@', ' ']) {
        return refuse("only a host and port may follow the scheme, no path");
    }
    // Browsers send origins serialised: a lower-case host and no default
    // port. Any other spelling would never match, so it is refused.
    if rest.chars().any(|c| c.is_ascii_uppercase()) {
        return refuse("write the host in lower case, as browsers send it");
    }
    let default_port = if scheme == "https" { ":443" } else { ":80" };
    if rest.ends_with(default_port) {
        return refuse("leave out the default port, as browsers do");
    }
    HeaderValue::from_str(text).or_else(|_| refuse("not a header value"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn origins_are_exact_scheme_host_and_port() {
        assert!(origin("https://fleet.example.com").is_ok());
        assert!(origin("http://127.0.0.1:5173").is_ok());
        assert!(origin("https://fleet.example.com:8443").is_ok());
        for bad in [
            "fleet.example.com",
            "ftp://fleet.example.com",
            "https://fleet.example.com/",
            "https://fleet.example.com/ui",
            "https://",
            "https://user@fleet.example.com",
            "https://Fleet.example.com",
            "https://fleet.example.com:443",
            "http://fleet.example.com:80",
        ] {
            let e = origin(bad).expect_err(bad);
            assert!(e.contains("--cors-origins") && e.contains(bad), "{e}");
        }
    }

    #[test]
    fn off_without_origins_and_star_stands_alone() {
        assert!(layer(&[]).expect("empty").is_none());
        assert!(layer(&["*".into()]).expect("star").is_some());
        assert!(layer(&["*".into(), "https://a.example".into()]).is_err());
        assert!(layer(&["https://a.example".into(), "nope".into()]).is_err());
    }
}
