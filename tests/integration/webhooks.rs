//! Webhooks over real sockets: a local axum receiver on 127.0.0.1:0 gets
//! the final job (or study), signed; a 500 is retried; callback hosts
//! outside the allow-list are refused at submission; a delivery pending
//! when the binary is killed is sent after its restart (the outbox).

use crate::support::openmetrics::{metric, parse_metrics};
use crate::support::problem;
use crate::support::process::{free_port, job_body, Service, TempDir, QUICK};
use crate::support::server::{small_config, small_job, start, Server};
use axum::extract::State;
use axum::http::{HeaderMap, StatusCode as AxumStatus};
use axum::routing::post;
use axum::Router;
use hmac::{Hmac, Mac};
use reqwest::StatusCode;
use ridgeline::config::Config;
use serde_json::{json, Value};
use sha2::Sha256;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const SECRET: &str = "whsec-test-0123456789";

/// One request the receiver got.
#[derive(Clone, Debug)]
struct Received {
    path: String,
    headers: HeaderMap,
    body: Vec<u8>,
}

#[derive(Clone, Default)]
struct Receiver {
    got: Arc<Mutex<Vec<Received>>>,
    /// Status answered to the n-th request (then 200).
    script: Arc<Mutex<Vec<u16>>>,
}

impl Receiver {
    fn received(&self) -> Vec<Received> {
        self.got.lock().expect("lock").clone()
    }

    async fn wait_for(&self, n: usize, secs: u64) -> Vec<Received> {
        let until = Instant::now() + Duration::from_secs(secs);
        loop {
            let got = self.received();
            if got.len() >= n {
                return got;
            }
            assert!(
                Instant::now() < until,
                "receiver got {} of {n} requests",
                got.len()
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
}

async fn record(
    State(rx): State<Receiver>,
    uri: axum::http::Uri,
    headers: HeaderMap,
    body: axum::body::Bytes,
) -> axum::response::Response {
    use axum::response::IntoResponse;
    rx.got.lock().expect("lock").push(Received {
        path: uri.path().to_string(),
        headers,
        body: body.to_vec(),
    });
    if uri.path() == "/moved" {
        return (AxumStatus::TEMPORARY_REDIRECT, [("location", "/target")]).into_response();
    }
    let status = {
        let mut script = rx.script.lock().expect("lock");
        if script.is_empty() {
            200
        } else {
            script.remove(0)
        }
    };
    AxumStatus::from_u16(status)
        .unwrap_or(AxumStatus::OK)
        .into_response()
}

/// A receiver answering `script` statuses first, and its `host:port`.
async fn receiver(script: Vec<u16>) -> (Receiver, String) {
    let rx = Receiver {
        script: Arc::new(Mutex::new(script)),
        ..Receiver::default()
    };
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr").to_string();
    let app = Router::new()
        .route("/{*path}", post(record))
        .with_state(rx.clone());
    tokio::spawn(async move {
        let _ = axum::serve(listener, app).await;
    });
    (rx, addr)
}

fn webhook_config(allowed: &str) -> Config {
    let mut config = small_config();
    config.webhooks.webhook_secret = Some(SECRET.into());
    config.webhooks.webhook_allowed_hosts = vec![allowed.into(), "hooks.example.com".into()];
    config.webhooks.webhook_max_attempts = 3;
    config.webhooks.webhook_initial_backoff_ms = 50;
    config.webhooks.webhook_timeout_ms = 5000;
    config
}

fn header<'a>(r: &'a Received, name: &str) -> &'a str {
    r.headers
        .get(name)
        .and_then(|v| v.to_str().ok())
        .unwrap_or_else(|| panic!("no {name} header"))
}

/// Checks the Stripe-style signature by recomputing the HMAC here.
fn assert_signed(r: &Received) {
    let timestamp = header(r, "ridgeline-timestamp");
    let signature = header(r, "ridgeline-signature");
    let mut mac = Hmac::<Sha256>::new_from_slice(SECRET.as_bytes()).expect("key");
    mac.update(timestamp.as_bytes());
    mac.update(b".");
    mac.update(&r.body);
    let expected: String = mac
        .finalize()
        .into_bytes()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(signature, format!("t={timestamp},v1={expected}"));
    let t: u64 = timestamp.parse().expect("unix seconds");
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .expect("clock")
        .as_secs();
    assert!(now.abs_diff(t) < 60, "timestamp {t} vs now {now}");
    assert!(ridgeline::webhooks::verify(
        SECRET.as_bytes(),
        signature,
        &r.body,
        now,
        300
    ));
    assert_standard_signed(r, timestamp);
}

/// Checks the Standard Webhooks headers: the same id and time as ours, and
/// `v1,<base64 HMAC-SHA256(secret, "<id>.<t>." + body)>` recomputed here.
fn assert_standard_signed(r: &Received, timestamp: &str) {
    use base64::Engine;
    let id = header(r, "webhook-id");
    assert_eq!(id, header(r, "ridgeline-delivery"));
    assert_eq!(header(r, "webhook-timestamp"), timestamp);
    let mut mac = Hmac::<Sha256>::new_from_slice(SECRET.as_bytes()).expect("key");
    mac.update(format!("{id}.{timestamp}.").as_bytes());
    mac.update(&r.body);
    let expected = base64::engine::general_purpose::STANDARD.encode(mac.finalize().into_bytes());
    let signature = header(r, "webhook-signature");
    assert_eq!(signature, format!("v1,{expected}"));
    let t: u64 = timestamp.parse().expect("unix seconds");
    assert!(ridgeline::webhooks::verify_standard(
        SECRET.as_bytes(),
        id,
        t,
        signature,
        &r.body,
        t,
        300
    ));
}

async fn submit(s: &Server, path: &str, body: &Value) -> Value {
    let r = s.post_json(path, body).await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    r.json().await.expect("json")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn finished_job_is_delivered_signed_and_retried_after_a_500() {
    let (rx, addr) = receiver(vec![500]).await;
    let s = start(webhook_config(&addr)).await;
    let url = format!("http://{addr}/hooks/ridgeline?source=test");
    let mut body = small_job();
    body["callback_url"] = json!(url);
    let job = submit(&s, "/v1/jobs", &body).await;
    let id = job["id"].as_str().expect("id").to_string();
    assert_eq!(job["callback_url"], url);
    let done = s.wait_finished(&format!("/v1/jobs/{id}"), 60).await;
    assert_eq!(done["status"], "succeeded");

    let got = rx.wait_for(2, 30).await;
    assert_eq!(got.len(), 2, "one failed attempt, one delivered");
    for (i, r) in got.iter().enumerate() {
        assert_eq!(r.path, "/hooks/ridgeline");
        assert_eq!(header(r, "content-type"), "application/json");
        assert_eq!(header(r, "ridgeline-event"), "job.succeeded");
        assert_eq!(header(r, "ridgeline-attempt"), (i + 1).to_string());
        assert!(header(r, "ridgeline-delivery").starts_with("dlv_"));
        assert_signed(r);
        let sent: Value = serde_json::from_slice(&r.body).expect("job json");
        assert_eq!(sent["id"], id.as_str());
        assert_eq!(sent["status"], "succeeded");
        assert!(sent["result"]["path"].is_object() || sent["result"].is_object());
    }
    // One delivery id across retries: receivers can de-duplicate.
    assert_eq!(
        header(&got[0], "ridgeline-delivery"),
        header(&got[1], "ridgeline-delivery")
    );
    // Counted (the delivered outcome follows the receiver's answer at once).
    let until = Instant::now() + Duration::from_secs(10);
    loop {
        let m = s.metrics().await;
        let delivered = metric(
            &m,
            "ridgeline_webhook_deliveries_total",
            &[("outcome", "delivered")],
        );
        if delivered == 1.0 {
            assert_eq!(
                metric(
                    &m,
                    "ridgeline_webhook_deliveries_total",
                    &[("outcome", "retried")]
                ),
                1.0
            );
            break;
        }
        assert!(Instant::now() < until, "delivery not counted");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn gives_up_after_the_last_attempt_and_follows_no_redirect() {
    let (rx, addr) = receiver(vec![503, 503, 503, 503]).await;
    let s = start({
        let mut config = webhook_config(&addr);
        config.webhooks.webhook_max_attempts = 2;
        config
    })
    .await;
    let mut failing = small_job();
    failing["callback_url"] = json!(format!("http://{addr}/failing"));
    let mut moved = small_job();
    moved["callback_url"] = json!(format!("http://{addr}/moved"));
    submit(&s, "/v1/jobs", &failing).await;
    submit(&s, "/v1/jobs", &moved).await;
    rx.wait_for(4, 60).await;
    // Both given up (counted once their rows are gone) ...
    let until = Instant::now() + Duration::from_secs(30);
    loop {
        let m = s.metrics().await;
        let failed = metric(
            &m,
            "ridgeline_webhook_deliveries_total",
            &[("outcome", "failed")],
        );
        if failed == 2.0 {
            break;
        }
        assert!(failed < 2.0 && Instant::now() < until, "failed = {failed}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    // ... after exactly their 2 attempts each; the redirect's target was
    // never called.
    let got = rx.received();
    let count = |p: &str| got.iter().filter(|r| r.path == p).count();
    assert_eq!(count("/failing"), 2);
    assert_eq!(count("/moved"), 2);
    assert_eq!(count("/target"), 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn studies_and_cancelled_jobs_call_back_too() {
    let (rx, addr) = receiver(vec![]).await;
    let s = start(webhook_config(&addr)).await;
    let study = submit(
        &s,
        "/v1/studies",
        &json!({"scenario": "paper-s1", "algorithms": ["gwo"], "runs": 1, "population": 10,
                "iterations": 5, "callback_url": format!("http://{addr}/study")}),
    )
    .await;
    let long = submit(
        &s,
        "/v1/jobs",
        &json!({"scenario": "paper-s1", "population": 20, "iterations": 90000,
                "callback_url": format!("http://{addr}/cancelled")}),
    )
    .await;
    let long_id = long["id"].as_str().expect("id");
    let r = s
        .client
        .delete(s.url(&format!("/v1/jobs/{long_id}")))
        .send()
        .await
        .expect("DELETE");
    assert!(r.status().is_success());
    let got = rx.wait_for(2, 60).await;
    let by_path = |p: &str| got.iter().find(|r| r.path == p).cloned().expect(p);
    let study_hook = by_path("/study");
    assert_eq!(header(&study_hook, "ridgeline-event"), "study.succeeded");
    assert_signed(&study_hook);
    let sent: Value = serde_json::from_slice(&study_hook.body).expect("json");
    assert_eq!(sent["id"], study["id"]);
    assert!(sent["result"]["algorithms"].is_array());
    let cancelled = by_path("/cancelled");
    assert_eq!(header(&cancelled, "ridgeline-event"), "job.cancelled");
    let sent: Value = serde_json::from_slice(&cancelled.body).expect("json");
    assert_eq!(sent["status"], "cancelled");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn callback_urls_off_the_allow_list_are_refused() {
    let s = start(webhook_config("127.0.0.1:9")).await;
    for (url, needle) in [
        ("http://127.0.0.1:10/hook", "allow-list"),
        ("http://169.254.169.254/latest/meta-data", "allow-list"),
        ("https://hooks.example.com:8443/x", "allow-list"),
        ("file:///etc/passwd", "http or https"),
        ("not a url", "absolute URL"),
        ("https://user:pw@hooks.example.com/", "credentials"),
    ] {
        for path in ["/v1/jobs", "/v1/studies"] {
            let mut body = small_job();
            body["callback_url"] = json!(url);
            let p = problem(
                s.post_json(path, &body).await,
                StatusCode::UNPROCESSABLE_ENTITY,
            )
            .await;
            assert_eq!(p["errors"][0]["pointer"], "/callback_url", "{p}");
            let message = p["errors"][0]["message"].as_str().unwrap_or("");
            assert!(message.contains(needle), "{url}: {message}");
        }
    }
    let long = format!("https://hooks.example.com/{}", "a".repeat(3000));
    let mut body = small_job();
    body["callback_url"] = json!(long);
    let p = problem(
        s.post_json("/v1/jobs", &body).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert!(p["errors"][0]["message"]
        .as_str()
        .unwrap_or("")
        .contains("2048"));
    // A listed host is accepted (port 9 refuses connections: nothing leaves the machine).
    body["callback_url"] = json!("http://127.0.0.1:9/hook");
    assert_eq!(
        s.post_json("/v1/jobs", &body).await.status(),
        StatusCode::ACCEPTED
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn without_an_allow_list_callbacks_are_refused() {
    let s = start(small_config()).await;
    let mut body = small_job();
    body["callback_url"] = json!("http://127.0.0.1:9000/hook");
    let p = problem(
        s.post_json("/v1/jobs", &body).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert_eq!(p["errors"][0]["pointer"], "/callback_url");
    assert!(p["errors"][0]["message"]
        .as_str()
        .unwrap_or("")
        .contains("not configured"));
}

/// The real binary on SQLite with webhooks to `allowed`, retrying after
/// `backoff_ms`.
async fn binary_with_webhooks(db: &std::path::Path, allowed: &str, backoff_ms: &str) -> Service {
    let args = [
        "--webhook-secret",
        SECRET,
        "--webhook-allowed-hosts",
        allowed,
        "--webhook-initial-backoff-ms",
        backoff_ms,
        "--webhook-max-attempts",
        "5",
    ];
    Service::start(db, free_port(), &args).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_pending_delivery_survives_a_kill_and_is_sent_after_the_restart() {
    let dir = TempDir::new("webhook-outbox");
    let db = dir.path().join("w.db");
    // The first attempt gets a 500; the retry would wait a minute.
    let (rx, addr) = receiver(vec![500]).await;
    let service = binary_with_webhooks(&db, &addr, "60000").await;
    let mut body = small_job();
    body["callback_url"] = json!(format!("http://{addr}/outbox"));
    let id = service.submit(&body, None).await;
    service.wait_for(&id, 60, |s| s == "succeeded").await;
    let first = rx.wait_for(1, 30).await;
    assert_eq!(header(&first[0], "ridgeline-attempt"), "1");
    service.kill();

    // Restarted with a short backoff: the outbox sends it again at once,
    // under the same delivery id, and the receiver's 200 ends it.
    let service = binary_with_webhooks(&db, &addr, "50").await;
    let got = rx.wait_for(2, 30).await;
    let again = &got[1];
    assert_signed(again);
    assert_eq!(again.path, "/outbox");
    assert_eq!(
        header(again, "ridgeline-delivery"),
        header(&first[0], "ridgeline-delivery")
    );
    assert_eq!(header(again, "ridgeline-event"), "job.succeeded");
    assert_eq!(again.body, first[0].body, "the body as first signed");
    let job: Value = serde_json::from_slice(&again.body).expect("job json");
    assert_eq!(job["id"], id.as_str());
    // Delivered means removed: the metric says so, and a further restart
    // sends nothing more.
    let until = Instant::now() + Duration::from_secs(10);
    loop {
        let text = service
            .client
            .get(service.url("/metrics"))
            .send()
            .await
            .expect("metrics")
            .text()
            .await
            .expect("text");
        let samples = parse_metrics(&text);
        let delivered = metric(
            &samples,
            "ridgeline_webhook_deliveries_total",
            &[("outcome", "delivered")],
        );
        if delivered == 1.0 {
            break;
        }
        assert!(Instant::now() < until, "no delivery counted");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    service.kill();
    // Counted only once its outbox row was gone.
    assert_eq!(outbox_rows(&db), 0, "the delivered webhook left the outbox");
    let service = binary_with_webhooks(&db, &addr, "50").await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    service.kill();
    assert_eq!(rx.received().len(), 2, "sent once more only");
    assert_eq!(outbox_rows(&db), 0);
}

/// Webhooks pending in the outbox of the SQLite file `db`.
fn outbox_rows(db: &std::path::Path) -> i64 {
    let conn = rusqlite::Connection::open(db).expect("open the database");
    conn.query_row("SELECT count(*) FROM webhooks", [], |row| row.get(0))
        .expect("count the outbox")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn work_recovered_after_a_kill_still_calls_back() {
    let dir = TempDir::new("webhook-recovered");
    let db = dir.path().join("w.db");
    let (rx, addr) = receiver(vec![]).await;
    let service = binary_with_webhooks(&db, &addr, "50").await;
    // One solver thread: the long job runs while the short one waits.
    let mut long = job_body(21, "gwo", QUICK);
    long["callback_url"] = json!(format!("http://{addr}/long"));
    let mut short = small_job();
    short["callback_url"] = json!(format!("http://{addr}/short"));
    let long_id = service.submit(&long, None).await;
    service.wait_for(&long_id, 60, |s| s == "running").await;
    let short_id = service.submit(&short, None).await;
    service.kill();
    assert!(rx.received().is_empty(), "nothing had finished");

    // Both run again after the restart and both call back.
    let service = binary_with_webhooks(&db, &addr, "50").await;
    let got = rx.wait_for(2, 120).await;
    let mut seen: Vec<(String, String)> = got
        .iter()
        .map(|r| {
            let job: Value = serde_json::from_slice(&r.body).expect("job json");
            (r.path.clone(), job["id"].as_str().unwrap_or("").to_string())
        })
        .collect();
    seen.sort();
    assert_eq!(
        seen,
        vec![
            ("/long".to_string(), long_id),
            ("/short".to_string(), short_id)
        ]
    );
    assert!(got
        .iter()
        .all(|r| header(r, "ridgeline-event") == "job.succeeded"));
    service.kill();
}
