//! What the integration tests share: the service in-process ([`server`]),
//! the real binary on a SQLite file ([`process`]), the OpenMetrics parser,
//! and response checks.
#![allow(dead_code)]

pub mod openmetrics;
pub mod postgres;
pub mod process;
pub mod server;
pub mod sse;

use reqwest::{Response, StatusCode};
use serde_json::Value;

pub fn header(r: &Response, name: &str) -> String {
    r.headers()
        .get(name)
        .unwrap_or_else(|| panic!("no {name} header"))
        .to_str()
        .expect("ascii")
        .to_string()
}

/// Asserts an RFC 9457 problem with `status` (content type, request id,
/// `type`, `title`, `detail`) and returns its body.
pub async fn problem(r: Response, status: StatusCode) -> Value {
    assert_eq!(r.status(), status);
    assert_eq!(header(&r, "content-type"), "application/problem+json");
    assert!(!header(&r, "x-request-id").is_empty());
    let body: Value = r.json().await.expect("problem body");
    assert_eq!(body["status"], status.as_u16());
    for field in ["type", "title", "detail"] {
        assert!(body[field].is_string(), "{field} missing: {body}");
    }
    body
}

/// The `pointer`s of a validation problem's `errors`.
pub fn pointers(problem: &Value) -> Vec<String> {
    problem["errors"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|e| e["pointer"].as_str().unwrap_or("").to_string())
                .collect()
        })
        .unwrap_or_default()
}

/// The constraints a path report says are violated, in order.
pub fn violated(report: &Value) -> Vec<String> {
    report["feasibility"]["violations"]
        .as_array()
        .expect("violations")
        .iter()
        .map(|x| x["constraint"].as_str().expect("name").to_string())
        .collect()
}

/// A file of the shared real-DEM directory.
pub fn data(name: &str) -> Vec<u8> {
    std::fs::read(ridgeline::terrain::data_dir().join(name)).expect("shared data file")
}
