//! No crash loops: a job (or study) the real binary dies under twice while
//! it runs (SIGKILL, as an OOM kill would) ends `failed` on the third
//! start, saying why, instead of running, and killing the service, again.

use crate::support::process::{free_port, Service, TempDir};
use reqwest::StatusCode;
use serde_json::{json, Value};
use std::path::Path;
use std::time::{Duration, Instant};

/// Evaluations enough for runs that last minutes (they never finish here).
const ARGS: &[&str] = &["--max-evaluations", "100000000"];

async fn start(db: &Path) -> Service {
    Service::start(db, free_port(), ARGS).await
}

/// Polls `path` until `done` accepts it (at most `secs` seconds).
async fn until(service: &Service, path: &str, secs: u64, done: impl Fn(&Value) -> bool) -> Value {
    let deadline = Instant::now() + Duration::from_secs(secs);
    loop {
        let v = service.get_json(path).await;
        if done(&v) {
            return v;
        }
        assert!(Instant::now() < deadline, "{path}: {v}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// Waits until the study's one run (a job the API does not show) has
/// started its `attempt`-th time, read from the store's file.
async fn until_run_started(db: &Path, attempt: i64) {
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let conn = rusqlite::Connection::open(db).expect("open the database");
        let run: Option<(String, i64)> = conn
            .query_row(
                "SELECT status, attempts FROM runs WHERE kind = 'study_run'",
                [],
                |row| Ok((row.get(0)?, row.get(1)?)),
            )
            .ok();
        if run == Some(("running".to_string(), attempt)) {
            return;
        }
        assert!(Instant::now() < deadline, "the study's run: {run:?}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

fn running(v: &Value) -> bool {
    v["status"] == "running"
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn work_the_service_keeps_dying_under_fails_on_the_third_start() {
    let dir = TempDir::new("crash-loop");
    let db = dir.path().join("r.db");
    let mut service = start(&db).await;
    let job = service
        .submit(
            &json!({"scenario": "paper-s1", "population": 60, "iterations": 50_000, "seed": 7}),
            None,
        )
        .await;
    let r = service
        .post(
            "/v1/studies",
            &json!({"scenario": "paper-s1", "algorithms": ["woa"], "runs": 1,
                    "population": 30, "iterations": 100_000}),
            None,
        )
        .await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let study: Value = r.json().await.expect("study");
    let study = format!("/v1/studies/{}", study["id"].as_str().expect("id"));
    let job = format!("/v1/jobs/{job}");

    // One solver thread: the job runs first, the study waits.
    for attempt in 1..=2 {
        let now = until(&service, &job, 60, running).await;
        assert_eq!(now["attempts"], attempt, "{now}");
        service.kill();
        service = start(&db).await;
    }
    let failed = until(&service, &job, 60, |j| j["status"] != "queued").await;
    assert_eq!(failed["status"], "failed", "{failed}");
    assert_eq!(failed["attempts"], 2);
    assert_eq!(
        failed["error"],
        "the service stopped twice while running this job; it is not run again (max_attempts = 2)"
    );

    // Then the study gets the solver thread, and the same end: its one
    // run is a job the service dies under twice, which fails the study.
    // The study started once (it fanned out); its run is what restarts.
    for attempt in 1..=2 {
        let now = until(&service, &study, 60, running).await;
        assert_eq!(now["attempts"], 1, "{now}");
        until_run_started(&db, attempt).await;
        service.kill();
        service = start(&db).await;
    }
    let failed = until(&service, &study, 60, |s| s["status"] != "running").await;
    assert_eq!(failed["status"], "failed", "{failed}");
    assert_eq!(
        failed["error"],
        "run 0 of woa failed: the service stopped twice while running this study run; \
         it is not run again (max_attempts = 2)",
        "{failed}"
    );
    // Still the same job, failed for good: it does not run again.
    let again = service.get_json(&job).await;
    assert_eq!(again["status"], "failed");
    service.kill();
}
