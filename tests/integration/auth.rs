//! API keys over a real socket: /v1 needs a bearer key once any is
//! configured; health stays open; /metrics per configuration; with no key
//! the server refuses to listen beyond loopback unless told otherwise.

use crate::support::problem;
use crate::support::server::{small_config, small_job, start};
use reqwest::StatusCode;
use ridgeline::config::Config;
use serde_json::Value;
use std::process::Command;

const KEY: &str = "test-key-0123456789abcdef";
const OTHER_KEY: &str = "second-key-0123456789abcdef";

fn keyed_config() -> Config {
    let mut config = small_config();
    config.keys.api_keys = vec![KEY.into(), OTHER_KEY.into()];
    config
}

async fn unauthorized(r: reqwest::Response) -> (String, Value) {
    let challenge = r
        .headers()
        .get("www-authenticate")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    (challenge, problem(r, StatusCode::UNAUTHORIZED).await)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn v1_routes_need_a_key_when_keys_are_configured() {
    let mut s = start(keyed_config()).await;
    for path in [
        "/v1/jobs",
        "/v1/algorithms",
        "/v1/terrains",
        "/v1/jobs/job-1",
    ] {
        let (challenge, body) = unauthorized(s.get(path).await).await;
        assert!(
            challenge.starts_with("Bearer realm=\"ridgeline\""),
            "{challenge}"
        );
        assert_eq!(body["type"], "urn:ridgeline:problem:unauthorized");
        assert!(
            body["detail"].as_str().unwrap_or("").contains("Bearer"),
            "{body}"
        );
    }
    // A POST is refused before its body is looked at.
    let (_, _) = unauthorized(s.post_json("/v1/jobs", &small_job()).await).await;

    // Wrong keys, including a prefix of the right one and another scheme.
    for wrong in ["nope", &KEY[..KEY.len() - 1], &format!("{KEY}x")] {
        s.key = Some(wrong.to_string());
        let (challenge, body) = unauthorized(s.get("/v1/algorithms").await).await;
        assert!(challenge.contains("invalid_token"), "{challenge}");
        assert!(body["detail"].as_str().unwrap_or("").contains("not valid"));
    }
    s.key = None;
    let basic = s
        .client
        .get(s.url("/v1/algorithms"))
        .basic_auth("user", Some(KEY))
        .send()
        .await
        .expect("GET");
    assert_eq!(basic.status(), StatusCode::UNAUTHORIZED);

    // Either configured key works; the scheme is case-insensitive.
    s.key = Some(KEY.into());
    assert_eq!(s.get("/v1/algorithms").await.status(), StatusCode::OK);
    s.key = Some(OTHER_KEY.into());
    assert_eq!(s.get("/v1/jobs").await.status(), StatusCode::OK);
    let lower = s
        .client
        .get(s.url("/v1/algorithms"))
        .header("authorization", format!("bearer {KEY}"))
        .send()
        .await
        .expect("GET");
    assert_eq!(lower.status(), StatusCode::OK);
    let job = s.post_json("/v1/jobs", &small_job()).await;
    assert_eq!(job.status(), StatusCode::ACCEPTED);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn health_docs_and_metrics_stay_open_by_default() {
    let s = start(keyed_config()).await;
    for path in ["/livez", "/readyz", "/metrics", "/openapi.json"] {
        assert_eq!(s.get(path).await.status(), StatusCode::OK, "{path}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metrics_can_require_the_key() {
    let mut s = start({
        let mut config = keyed_config();
        config.keys.metrics_require_key = true;
        config
    })
    .await;
    let (challenge, _) = unauthorized(s.get("/metrics").await).await;
    assert!(challenge.starts_with("Bearer realm=\"ridgeline\""));
    assert_eq!(s.get("/livez").await.status(), StatusCode::OK);
    s.key = Some(KEY.into());
    assert_eq!(s.get("/metrics").await.status(), StatusCode::OK);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn without_keys_everything_is_open() {
    let s = start(small_config()).await;
    assert_eq!(s.get("/v1/algorithms").await.status(), StatusCode::OK);
    assert_eq!(s.get("/metrics").await.status(), StatusCode::OK);
    // A key sent anyway is ignored.
    let r = s
        .client
        .get(s.url("/v1/jobs"))
        .bearer_auth("whatever")
        .send()
        .await
        .expect("GET");
    assert_eq!(r.status(), StatusCode::OK);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn keys_come_from_a_file_too() {
    let dir = std::env::temp_dir().join(format!("ridgeline-auth-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let file = dir.join("keys");
    std::fs::write(&file, format!("# operators\n\n{KEY}  # ci\n")).expect("write");
    let mut s = start({
        let mut config = small_config();
        config.keys.api_keys_file = Some(file);
        config
    })
    .await;
    assert_eq!(s.get("/v1/jobs").await.status(), StatusCode::UNAUTHORIZED);
    s.key = Some(KEY.into());
    assert_eq!(s.get("/v1/jobs").await.status(), StatusCode::OK);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn openapi_documents_the_bearer_scheme() {
    let api: Value = serde_json::from_str(&ridgeline::api::openapi_json()).expect("json");
    let scheme = &api["components"]["securitySchemes"]["bearer"];
    assert_eq!(scheme["type"], "http");
    assert_eq!(scheme["scheme"], "bearer");
    let create = &api["paths"]["/v1/jobs"]["post"];
    assert_eq!(create["security"], serde_json::json!([{"bearer": []}]));
    assert!(create["responses"]["401"].is_object());
    assert_eq!(
        api["paths"]["/livez"]["get"]["security"],
        serde_json::json!([])
    );
    assert!(api["paths"]["/livez"]["get"]["responses"]["401"].is_null());
    assert_eq!(
        api["paths"]["/metrics"]["get"]["security"],
        serde_json::json!([{}, {"bearer": []}])
    );
    assert!(api["paths"]["/metrics"]["get"]["responses"]["401"].is_object());
}

/// `ridgeline serve` with the given environment; returns (exit ok, stderr).
fn serve_briefly(args: &[&str], env: &[(&str, &str)]) -> (bool, String) {
    let mut command = Command::new(env!("CARGO_BIN_EXE_ridgeline"));
    command.arg("serve").args(args).args(["--store", "memory"]);
    for var in [
        "RIDGELINE_API_KEYS",
        "RIDGELINE_API_KEYS_FILE",
        "RIDGELINE_ALLOW_UNAUTHENTICATED",
        "RIDGELINE_BIND",
    ] {
        command.env_remove(var);
    }
    command.envs(env.iter().copied());
    command
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped());
    let mut child = command.spawn().expect("run ridgeline");
    // A server that wrongly starts would never exit: stop it and fail.
    let until = std::time::Instant::now() + std::time::Duration::from_secs(30);
    while child.try_wait().expect("wait").is_none() {
        if std::time::Instant::now() > until {
            let _ = child.kill();
            let _ = child.wait();
            panic!("ridgeline serve {args:?} started instead of refusing");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let out = child.wait_with_output().expect("output");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn refuses_to_listen_beyond_loopback_without_keys() {
    let (ok, stderr) = serve_briefly(&["--bind", "0.0.0.0:0"], &[]);
    assert!(!ok);
    assert!(
        stderr.contains("refusing to listen on 0.0.0.0:0 without API keys"),
        "{stderr}"
    );
    assert!(stderr.contains("--allow-unauthenticated"), "{stderr}");
    // The same through the environment.
    let (ok, stderr) = serve_briefly(&[], &[("RIDGELINE_BIND", "[::]:0")]);
    assert!(!ok);
    assert!(stderr.contains("without API keys"), "{stderr}");
}

#[test]
fn refuses_unreadable_key_files_and_short_keys() {
    let (ok, stderr) = serve_briefly(&["--api-keys-file", "/nonexistent/ridgeline-keys"], &[]);
    assert!(!ok);
    assert!(stderr.contains("cannot read --api-keys-file"), "{stderr}");
    let (ok, stderr) = serve_briefly(&[], &[("RIDGELINE_API_KEYS", "short")]);
    assert!(!ok);
    assert!(stderr.contains("shorter than 16"), "{stderr}");
}

#[test]
fn healthcheck_fails_when_nothing_listens() {
    // Bind and drop a listener to find a port nobody serves.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("port")
        .port();
    let out = Command::new(env!("CARGO_BIN_EXE_ridgeline"))
        .args([
            "healthcheck",
            "--bind",
            &format!("0.0.0.0:{port}"),
            "--timeout-seconds",
            "1",
        ])
        .output()
        .expect("run");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains(&format!("127.0.0.1:{port}")));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn healthcheck_passes_against_a_live_server() {
    let s = start(keyed_config()).await;
    let addr = s.base.trim_start_matches("http://").to_string();
    let out = tokio::task::spawn_blocking(move || {
        Command::new(env!("CARGO_BIN_EXE_ridgeline"))
            .args(["healthcheck", "--bind", &addr])
            .output()
    })
    .await
    .expect("join")
    .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
