//! /metrics over a real socket: the exposition parses, names routes by
//! template (never raw paths), and its counters move with traffic and jobs;
//! `--log-format json` writes one JSON object a line.

use crate::support::openmetrics::metric;
use crate::support::server::{small_config, small_job, start};
use reqwest::StatusCode;
use std::time::{Duration, Instant};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn exposition_parses_and_has_every_family() {
    let s = start(small_config()).await;
    let m = s.metrics().await;
    let names: std::collections::HashSet<&str> = m.iter().map(|s| s.name.as_str()).collect();
    for name in [
        "ridgeline_build_info",
        "ridgeline_queue_depth",
        "ridgeline_queue_capacity",
        "ridgeline_running",
        "ridgeline_solver_threads",
        "ridgeline_jobs",
        "ridgeline_objective_evaluations_total",
        "process_cpu_seconds_total",
        "process_resident_memory_bytes",
        "process_virtual_memory_bytes",
        "process_threads",
        "process_open_fds",
        "process_max_fds",
        "process_start_time_seconds",
    ] {
        assert!(names.contains(name), "{name} missing from {names:?}");
    }
    assert_eq!(
        metric(
            &m,
            "ridgeline_build_info",
            &[("version", env!("CARGO_PKG_VERSION"))]
        ),
        1.0
    );
    assert!(!names.contains("ridgeline_objective_evaluations_per_second"));
    // This test's process: its solver threads at least, and real memory.
    assert!(metric(&m, "process_threads", &[]) >= 2.0);
    assert!(metric(&m, "process_resident_memory_bytes", &[]) > 1e6);
    assert!(metric(&m, "process_open_fds", &[]) <= metric(&m, "process_max_fds", &[]));
    assert_eq!(metric(&m, "ridgeline_solver_threads", &[]), 2.0);
    assert_eq!(metric(&m, "ridgeline_queue_capacity", &[]), 64.0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn request_counters_use_route_templates() {
    let s = start(small_config()).await;
    let labels = [
        ("method", "GET"),
        ("route", "/v1/jobs/{id}"),
        ("status", "404"),
    ];
    let before = metric(&s.metrics().await, "ridgeline_http_requests_total", &labels);
    for id in ["job-991", "job-992", "job-993"] {
        assert_eq!(
            s.get(&format!("/v1/jobs/{id}")).await.status(),
            StatusCode::NOT_FOUND
        );
    }
    assert_eq!(
        s.get("/no/such/route").await.status(),
        StatusCode::NOT_FOUND
    );
    let m = s.metrics().await;
    assert_eq!(
        metric(&m, "ridgeline_http_requests_total", &labels) - before,
        3.0
    );
    assert!(
        metric(
            &m,
            "ridgeline_http_requests_total",
            &[("route", "unmatched")]
        ) >= 1.0
    );
    // Latency histogram by template.
    assert_eq!(
        metric(
            &m,
            "ridgeline_http_request_duration_seconds_count",
            &[("route", "/v1/jobs/{id}")]
        ),
        3.0
    );
    // No raw path or id ever becomes a label value.
    for sample in &m {
        for (_, v) in &sample.labels {
            assert!(
                !v.contains("job-99") && !v.contains("/no/such"),
                "{sample:?}"
            );
        }
    }
    // The /metrics scrapes themselves are counted.
    assert!(
        metric(
            &m,
            "ridgeline_http_requests_total",
            &[("route", "/metrics")]
        ) >= 1.0
    );
}

/// The evaluations counter counts a running job's evaluations as it goes,
/// never falls, and ends at the finished job's count.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn evaluations_counter_counts_running_jobs_and_never_falls() {
    let s = start(small_config()).await;
    let long = serde_json::json!({"scenario": "paper-s1", "population": 20, "iterations": 90000, "seed": 3});
    let job = s.accepted("/v1/jobs", &long).await;
    let path = format!("/v1/jobs/{}", job["id"].as_str().expect("id"));
    let until = Instant::now() + Duration::from_secs(60);
    let mut last = 0.0;
    let seen_running = loop {
        let job = s.get_json(&path).await;
        let progress = job["progress"]["evaluations"].as_f64().unwrap_or(0.0);
        let counted = metric(
            &s.metrics().await,
            "ridgeline_objective_evaluations_total",
            &[],
        );
        assert!(counted >= last, "the counter fell from {last} to {counted}");
        last = counted;
        if job["status"] == "running" && progress > 0.0 {
            // Read after the job's progress, so it has counted at least that.
            assert!(counted >= progress, "{counted} < {progress} while running");
            break progress;
        }
        assert!(Instant::now() < until, "the job did not start");
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    assert_eq!(s.delete(&path).await.status(), StatusCode::ACCEPTED);
    let done = s.wait_finished(&path, 60).await;
    let evaluations = done["progress"]["evaluations"]
        .as_f64()
        .expect("evaluations");
    assert!(evaluations >= seen_running);
    let until = Instant::now() + Duration::from_secs(5);
    loop {
        let counted = metric(
            &s.metrics().await,
            "ridgeline_objective_evaluations_total",
            &[],
        );
        assert!(counted >= last, "the counter fell from {last} to {counted}");
        last = counted;
        if counted == evaluations {
            break;
        }
        assert!(
            counted < evaluations,
            "{counted} counts more than the job's {evaluations}"
        );
        assert!(Instant::now() < until, "the finished job is not counted");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn job_counters_move_after_a_job() {
    let s = start(small_config()).await;
    let m = s.metrics().await;
    assert_eq!(
        metric(
            &m,
            "ridgeline_finished_total",
            &[("kind", "job"), ("state", "succeeded")]
        ),
        0.0
    );
    let r = s.post_json("/v1/jobs", &small_job()).await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let job: serde_json::Value = r.json().await.expect("json");
    let id = job["id"].as_str().expect("id");
    let done = s.wait_finished(&format!("/v1/jobs/{id}"), 60).await;
    let evaluations = done["progress"]["evaluations"]
        .as_f64()
        .expect("evaluations");
    assert!(evaluations > 0.0);

    // The finished job is counted right after its final state is stored.
    let until = Instant::now() + Duration::from_secs(5);
    let m = loop {
        let m = s.metrics().await;
        if metric(
            &m,
            "ridgeline_finished_total",
            &[("kind", "job"), ("state", "succeeded")],
        ) == 1.0
        {
            break m;
        }
        assert!(Instant::now() < until, "finished job not counted");
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    assert_eq!(
        metric(&m, "ridgeline_objective_evaluations_total", &[]),
        evaluations
    );
    assert_eq!(metric(&m, "ridgeline_jobs", &[("state", "succeeded")]), 1.0);
    assert_eq!(metric(&m, "ridgeline_jobs", &[("state", "queued")]), 0.0);
    assert_eq!(
        metric(
            &m,
            "ridgeline_run_duration_seconds_count",
            &[("kind", "job")]
        ),
        1.0
    );
    assert_eq!(
        metric(&m, "ridgeline_run_evaluations_sum", &[("kind", "job")]),
        evaluations
    );
    assert_eq!(
        metric(
            &m,
            "ridgeline_http_requests_total",
            &[("method", "POST"), ("route", "/v1/jobs"), ("status", "202")]
        ),
        1.0
    );
}

#[test]
fn json_logs_are_one_object_a_line() {
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_ridgeline"))
        .args(["serve", "--bind", "127.0.0.1:0", "--log-format", "json"])
        .args(["--store", "memory"])
        .env("RIDGELINE_API_KEYS", "log-test-key-0123456789")
        .env_remove("RIDGELINE_LOG")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run ridgeline");
    let stderr = child.stderr.take().expect("stderr");
    let mut lines = BufReader::new(stderr).lines();
    // The start-up events, up to and including "ridgeline listening".
    let mut events = Vec::new();
    while let Some(Ok(line)) = lines.next() {
        let done = line.contains("ridgeline listening");
        events.push(line);
        if done || events.len() >= 20 {
            break;
        }
    }
    let _ = child.kill();
    let _ = child.wait();
    assert!(events.len() >= 2, "{events:?}");
    for line in &events {
        let v: serde_json::Value =
            serde_json::from_str(line).unwrap_or_else(|e| panic!("{e}: {line}"));
        assert!(v["timestamp"].is_string() && v["level"].is_string(), "{v}");
        assert!(v["message"].is_string(), "{v}");
    }
    let last = events.last().map(String::as_str).unwrap_or_default();
    let listening: serde_json::Value = serde_json::from_str(last).expect("json");
    assert_eq!(listening["message"], "ridgeline listening");
    assert!(listening["address"]
        .as_str()
        .unwrap_or("")
        .starts_with("127.0.0.1:"));
}
