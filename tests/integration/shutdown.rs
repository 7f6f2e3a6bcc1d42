//! Graceful shutdown of the real binary: SIGTERM refuses new jobs (503 with
//! Retry-After) while running ones may finish within the grace period; the
//! process exits 0; a job still running past the grace is not failed and
//! finishes, with the uninterrupted result, after a restart.

use crate::support::header;
use crate::support::process::{
    assert_same_result, expected, free_port, job_body, Service, TempDir, QUICK,
};
use reqwest::StatusCode;
use serde_json::Value;
use std::time::{Duration, Instant};

/// A job that outlasts a 1 s grace period: about 7 s here (12,000
/// iterations took 0.8 s once the objective stopped early on rejected
/// candidates, which made the old 12,000 finish inside the grace).
const LONG: usize = 100_000;

/// Lets [`LONG`] past the default evaluation limit (60 × 100,001 > 2 M).
const ARGS: &[&str] = &["--max-evaluations", "10000000"];

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_running_past_the_grace_period_runs_again_after_a_restart() {
    let dir = TempDir::new("shutdown-long");
    let db = dir.path().join("r.db");
    let args = [ARGS, &["--shutdown-grace-seconds", "1"]].concat();
    let service = Service::start(&db, free_port(), &args).await;
    let long = service.submit(&job_body(21, "nqsma", LONG), None).await;
    let waiting = service.submit(&job_body(22, "gwo", QUICK), None).await;
    service.wait_for(&long, 60, |s| s == "running").await;
    service.terminate();

    // During the grace period: submissions get 503 + Retry-After, reads work.
    // (A POST that beats the signal handler is accepted, and counted.)
    let until = Instant::now() + Duration::from_secs(5);
    let mut accepted_late = 0;
    let refused = loop {
        let r = service
            .post("/v1/jobs", &job_body(23, "woa", QUICK), None)
            .await;
        if r.status() == StatusCode::SERVICE_UNAVAILABLE {
            break r;
        }
        assert_eq!(r.status(), StatusCode::ACCEPTED);
        accepted_late += 1;
        assert!(Instant::now() < until, "SIGTERM was not acted on");
        tokio::time::sleep(Duration::from_millis(10)).await;
    };
    assert_eq!(header(&refused, "content-type"), "application/problem+json");
    assert_eq!(header(&refused, "retry-after"), "5");
    let problem: Value = refused.json().await.expect("problem");
    assert_eq!(problem["type"], "urn:ridgeline:problem:shutting-down");
    let ready = service
        .client
        .get(service.url("/readyz"))
        .send()
        .await
        .expect("GET");
    assert_eq!(ready.status(), StatusCode::SERVICE_UNAVAILABLE);
    let job = service.get_json(&format!("/v1/jobs/{long}")).await;
    assert_eq!(job["status"], "running");

    let status = tokio::task::spawn_blocking(move || service.wait_exit(30))
        .await
        .expect("wait");
    assert!(status.success(), "exit status {status}");

    // After a restart both finish; neither was failed or cancelled.
    let service = Service::start(&db, free_port(), ARGS).await;
    for id in [&long, &waiting] {
        let job = service.get_json(&format!("/v1/jobs/{id}")).await;
        assert!(
            matches!(job["status"].as_str(), Some("queued" | "running")),
            "{job}"
        );
    }
    let long_job = service.wait_for(&long, 240, |s| s == "succeeded").await;
    let waiting_job = service.wait_for(&waiting, 240, |s| s == "succeeded").await;
    let listing = service.get_json("/v1/jobs?limit=100").await;
    assert_eq!(
        listing["items"].as_array().map(Vec::len),
        Some(2 + accepted_late),
        "{listing}"
    );
    let (a, b) =
        tokio::task::spawn_blocking(|| (expected(21, "nqsma", LONG), expected(22, "gwo", QUICK)))
            .await
            .expect("library runs");
    assert_same_result(&long_job, &a);
    // A deliberate stop is no crash: the attempt it cut short was given back.
    assert_eq!(long_job["attempts"], 1, "{long_job}");
    assert_same_result(&waiting_job, &b);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_finishing_within_the_grace_period_ends_before_the_exit() {
    let dir = TempDir::new("shutdown-short");
    let db = dir.path().join("r.db");
    let service = Service::start(&db, free_port(), &["--shutdown-grace-seconds", "60"]).await;
    let id = service.submit(&job_body(31, "nqsma", QUICK), None).await;
    service.wait_for(&id, 60, |s| s == "running").await;
    let signalled = Instant::now();
    service.terminate();
    let status = tokio::task::spawn_blocking(move || service.wait_exit(60))
        .await
        .expect("wait");
    assert!(status.success(), "exit status {status}");
    // It left as soon as the job was done, not at the end of the grace period.
    assert!(signalled.elapsed() < Duration::from_secs(45));

    let service = Service::start(&db, free_port(), &[]).await;
    let job = service
        .get_json(&format!("/v1/jobs/{id}?include=convergence"))
        .await;
    assert_eq!(job["status"], "succeeded", "{job}");
    let expected = tokio::task::spawn_blocking(|| expected(31, "nqsma", QUICK))
        .await
        .expect("library run");
    assert_same_result(&job, &expected);
}
