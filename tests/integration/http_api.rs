//! The HTTP API over a real socket: each test starts the service on
//! 127.0.0.1:0 with its own store and solver pool (`support::server`).

use crate::support::server::{small_config, start, Server};
use crate::support::{header, pointers, problem, violated};
use reqwest::StatusCode;
use ridgeline::config::Config;
use ridgeline::optim::{AlgorithmSpec, Budget, NoObserver};
use ridgeline::planning::{plan, preset, PlanSettings, Planner, Scenario};
use serde_json::{json, Value};
use std::sync::Arc;
use std::time::{Duration, Instant};

impl Server {
    /// Submits a job, expecting 202 + Location, and returns it.
    async fn submit(&self, body: &Value) -> Value {
        self.accepted("/v1/jobs", body).await
    }

    /// Polls a job until `done(status)`, for at most `secs` seconds.
    async fn wait_for(&self, id: &str, secs: u64, done: impl Fn(&str) -> bool) -> Value {
        self.poll(&format!("/v1/jobs/{id}"), secs, done).await
    }

    /// Waits up to two minutes for a job to end, however it ends.
    async fn wait_job(&self, id: &str) -> Value {
        self.wait_finished(&format!("/v1/jobs/{id}"), 120).await
    }

    /// Submits [`endless_job`] and waits until it runs; returns its id.
    async fn run_endless_job(&self) -> String {
        let job = self.submit(&endless_job()).await;
        let id = job["id"].as_str().expect("id").to_string();
        self.wait_for(&id, 60, |st| st == "running").await;
        id
    }
}

/// `config` on one solver thread with no evaluation or memory limit to
/// speak of, so one long job holds the whole pool (its convergence record
/// would outgrow the memory limit, but the tests stop it long before).
fn one_thread(config: Config) -> Config {
    let mut config = config;
    config.server.solver_threads = Some(1);
    config.limits.max_evaluations = u64::MAX / 4;
    config.limits.max_job_memory_mb = 1 << 30;
    config
}

/// A job that runs until it is cancelled (or its deadline passes): the most
/// iterations a job may ask for, 30 million evaluations.
fn endless_job() -> Value {
    let iterations = ridgeline::api::MAX_ITERATIONS;
    json!({"scenario": "paper-s1", "population": 30, "iterations": iterations})
}

fn paper_s1() -> Planner {
    let p = preset("paper-s1").expect("preset");
    let t = ridgeline::terrain::builtin("paper").expect("terrain");
    Planner::new(Arc::new(
        Scenario::new(p.scenario, Arc::new(t)).expect("scenario"),
    ))
    .expect("planner")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn job_round_trip_matches_the_library() {
    let s = start(small_config()).await;
    let request = json!({"scenario": "paper-s1", "population": 20, "iterations": 20, "seed": 7, "label": "t1"});
    let job = s.submit(&request).await;
    assert_eq!(job["status"], "queued");
    assert_eq!(job["algorithm"]["name"], "nqsma");
    let id = job["id"].as_str().expect("id").to_string();
    let done = s.wait_job(&id).await;
    assert_eq!(done["status"], "succeeded", "{done}");
    assert_eq!(done["stop_reason"], "iterations_completed");
    assert!(done["started_at"].is_string() && done["finished_at"].is_string());
    assert_eq!(done["progress"]["iteration"], 20);

    let path = s.get_json(&format!("/v1/jobs/{id}/path")).await;
    let convergence = s.get_json(&format!("/v1/jobs/{id}/convergence")).await;
    assert_eq!(
        convergence["convergence"].as_array().map(Vec::len),
        Some(21)
    );

    // Same request and seed through the library: the identical path.
    let settings = PlanSettings::job(AlgorithmSpec::default(), Budget::new(20, 20), 7);
    let expected = plan(&paper_s1(), &settings, &mut NoObserver).expect("plan");
    let got: Vec<[f64; 3]> = serde_json::from_value(path["path"].clone()).expect("path");
    assert_eq!(got, expected.path);
    assert_eq!(path["cost"].as_f64(), Some(expected.report.breakdown.total));

    // Listing with a status filter and pagination.
    let second = s.submit(&request).await;
    s.wait_job(second["id"].as_str().expect("id")).await;
    let page = s.get_json("/v1/jobs?status=succeeded&limit=1").await;
    assert_eq!(page["items"].as_array().map(Vec::len), Some(1));
    assert_eq!(page["items"][0]["id"], second["id"]);
    let cursor = page["next_cursor"].as_str().expect("cursor");
    let next = s
        .get_json(&format!(
            "/v1/jobs?status=succeeded&limit=1&cursor={cursor}"
        ))
        .await;
    assert_eq!(next["items"][0]["id"], job["id"]);
    assert!(next.get("next_cursor").is_none());
    let queued = s.get_json("/v1/jobs?status=queued").await;
    assert_eq!(queued["items"].as_array().map(Vec::len), Some(0));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uploaded_terrain_then_a_job_with_every_algorithm() {
    let s = start(small_config()).await;
    let asc = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/hugo_site.asc"),
    )
    .expect("hugo_site.asc");
    let r = s
        .client
        .post(s.url("/v1/terrains?name=hugo"))
        .header("content-type", "text/plain")
        .body(asc)
        .send()
        .await
        .expect("upload");
    assert_eq!(r.status(), StatusCode::CREATED);
    let location = header(&r, "location");
    let terrain: Value = r.json().await.expect("terrain");
    let tid = terrain["id"].as_str().expect("id").to_string();
    assert_eq!(location, format!("/v1/terrains/{tid}"));
    assert_eq!(
        (terrain["cols"].as_u64(), terrain["rows"].as_u64()),
        (Some(76), Some(55))
    );
    assert_eq!(terrain["name"], "hugo");
    assert!(terrain["filled_cells"].as_u64().unwrap_or(0) > 0);
    let again = s.get_json(&location).await;
    assert_eq!(again["id"], terrain["id"]);

    let elevation = s
        .get_json(&format!(
            "/v1/terrains/{tid}/elevation?points=100,100;400,300"
        ))
        .await;
    let z = elevation["samples"][0]["z"].as_f64().expect("z");
    assert!((1600.0..1750.0).contains(&z), "{z}");
    let line = s
        .get_json(&format!(
            "/v1/terrains/{tid}/elevation?line=10,10,740,530&samples=5"
        ))
        .await;
    assert_eq!(line["samples"].as_array().map(Vec::len), Some(5));
    let outside = s
        .get(&format!("/v1/terrains/{tid}/elevation?points=5000,5000"))
        .await;
    problem(outside, StatusCode::UNPROCESSABLE_ENTITY).await;

    let scenario = json!({
        "terrain": tid,
        "start": [60.0, 60.0, 1760.0],
        "goal": [690.0, 480.0, 1780.0],
        "waypoints": 4,
        "altitude": {"reference": "absolute", "min": 1650.0, "max": 1900.0},
        "obstacles": [{"type": "sphere", "center": [375.0, 270.0, 1760.0], "radius": 40.0}]
    });
    let mut ids = Vec::new();
    for name in AlgorithmSpec::NAMES {
        let job = s
            .submit(&json!({"scenario": scenario, "algorithm": {"name": name}, "population": 12, "iterations": 10}))
            .await;
        assert_eq!(job["scenario"], "custom");
        ids.push(job["id"].as_str().expect("id").to_string());
    }
    for id in &ids {
        let job = s.wait_job(id).await;
        assert_eq!(job["status"], "succeeded", "{job}");
        let path = s.get_json(&format!("/v1/jobs/{id}/path")).await;
        assert_eq!(path["path"].as_array().map(Vec::len), Some(6));
    }

    problem(
        s.delete("/v1/terrains/builtin:paper").await,
        StatusCode::CONFLICT,
    )
    .await;
    assert_eq!(s.delete(&location).await.status(), StatusCode::NO_CONTENT);
    problem(s.get(&location).await, StatusCode::NOT_FOUND).await;
    let gone = s
        .post_json("/v1/jobs", &json!({"scenario": scenario}))
        .await;
    let body = problem(gone, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(pointers(&body), ["/scenario/terrain"]);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn json_terrains_and_paginated_listing() {
    let s = start(small_config()).await;
    let r = s
        .post_json(
            "/v1/terrains",
            &json!({"name": "hills", "synthetic": {"width": 500, "height": 400, "cell_size": 10, "peaks": 3, "max_height": 120, "seed": 3}}),
        )
        .await;
    assert_eq!(r.status(), StatusCode::CREATED);
    let hills: Value = r.json().await.expect("json");
    assert_eq!(
        (hills["cols"].as_u64(), hills["rows"].as_u64()),
        (Some(51), Some(41))
    );
    let r = s
        .post_json(
            "/v1/terrains",
            &json!({"grid": {"cols": 2, "rows": 2, "cell_size": 5, "origin": [10, 20], "heights": [1, 2, 3, 4]}}),
        )
        .await;
    assert_eq!(r.status(), StatusCode::CREATED);
    let grid: Value = r.json().await.expect("json");
    assert_eq!(grid["stats"]["max"], 4.0);
    let e = s
        .get_json(&format!(
            "/v1/terrains/{}/elevation?points=12.5,22.5",
            grid["id"].as_str().expect("id")
        ))
        .await;
    assert_eq!(e["samples"][0]["z"], 2.5);

    let page = s.get_json("/v1/terrains?limit=2").await;
    assert_eq!(page["items"][0]["id"], grid["id"]);
    assert_eq!(page["items"][1]["id"], hills["id"]);
    let cursor = page["next_cursor"].as_str().expect("cursor");
    let rest = s
        .get_json(&format!("/v1/terrains?limit=20&cursor={cursor}"))
        .await;
    let paper = rest["items"]
        .as_array()
        .expect("items")
        .iter()
        .find(|t| t["id"] == "builtin:paper")
        .expect("the built-in paper terrain is listed after the uploads");
    assert_eq!(paper["builtin"], true);

    let bad = s
        .post_json(
            "/v1/terrains",
            &json!({"grid": {"cols": 2, "rows": 2, "cell_size": 5, "heights": [1, 2, 3]}}),
        )
        .await;
    problem(bad, StatusCode::UNPROCESSABLE_ENTITY).await;
    let both = s.post_json("/v1/terrains", &json!({"name": "x"})).await;
    problem(both, StatusCode::UNPROCESSABLE_ENTITY).await;
    let huge = s
        .post_json("/v1/terrains", &json!({"synthetic": {"width": 100000, "height": 100000, "cell_size": 1, "peaks": 1, "max_height": 1, "seed": 0}}))
        .await;
    let body = problem(huge, StatusCode::PAYLOAD_TOO_LARGE).await;
    assert_eq!(body["limit"], "max_dem_cells");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancelling_a_long_job_keeps_its_best_path() {
    let s = start(one_thread(Config::default())).await;
    let id = s.run_endless_job().await;
    // Wait for a few iterations, then cancel.
    let until = Instant::now() + Duration::from_secs(30);
    while s.get_json(&format!("/v1/jobs/{id}")).await["progress"]["iteration"]
        .as_u64()
        .unwrap_or(0)
        < 3
    {
        assert!(Instant::now() < until);
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let r = s.delete(&format!("/v1/jobs/{id}")).await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let asked: Value = r.json().await.expect("json");
    assert_eq!(asked["cancel_requested"], true);
    let done = s.wait_for(&id, 10, |st| st == "cancelled").await;
    assert_eq!(done["stop_reason"], "cancelled");
    let iterations = done["result"]["iterations"].as_u64().expect("iterations");
    assert!((3..1_000_000).contains(&iterations), "{iterations}");
    let path = s.get_json(&format!("/v1/jobs/{id}/path")).await;
    assert_eq!(path["path"].as_array().map(Vec::len), Some(12));
    assert_eq!(path["stop_reason"], "cancelled");
    problem(
        s.delete(&format!("/v1/jobs/{id}")).await,
        StatusCode::CONFLICT,
    )
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn full_queue_is_503_and_reads_answer_while_the_pool_is_saturated() {
    const QUEUE: usize = 199;
    let s = start(one_thread({
        let mut config = Config::default();
        config.server.queue_length = QUEUE;
        config
    }))
    .await;
    let long_id = s.run_endless_job().await;
    // 1 running + 199 queued = 200 jobs in flight.
    let mut queued = Vec::new();
    for i in 0..QUEUE {
        let job = s
            .submit(&json!({"scenario": "paper-s2", "population": 10, "iterations": 5, "seed": i}))
            .await;
        assert_eq!(job["status"], "queued");
        queued.push(job["id"].as_str().expect("id").to_string());
    }
    let full = s
        .post_json("/v1/jobs", &json!({"scenario": "paper-s1"}))
        .await;
    let retry = header(&full, "retry-after");
    assert!(retry.parse::<u64>().expect("seconds") > 0);
    let body = problem(full, StatusCode::SERVICE_UNAVAILABLE).await;
    assert_eq!(body["limit"], "queue_length");
    assert_eq!(body["limit_value"], QUEUE);

    // Status reads keep answering, and answer the same, while the pool works.
    let started = Instant::now();
    for i in 0..100 {
        let id = &queued[i % queued.len()];
        let a = s.get_json(&format!("/v1/jobs/{id}")).await;
        let b = s.get_json(&format!("/v1/jobs/{id}")).await;
        assert_eq!(a, b);
        assert_eq!(a["status"], "queued");
    }
    let list = s.get_json("/v1/jobs?status=queued&limit=100").await;
    assert_eq!(list["items"].as_array().map(Vec::len), Some(100));
    let ready = s.get_json("/readyz").await;
    assert_eq!(ready["pool"]["running"], 1);
    assert_eq!(ready["pool"]["queued"], QUEUE);
    assert!(
        started.elapsed() < Duration::from_secs(10),
        "{:?}",
        started.elapsed()
    );

    // Cancelling queued jobs is immediate and frees the queue.
    for id in &queued {
        let r = s.delete(&format!("/v1/jobs/{id}")).await;
        assert_eq!(r.status(), StatusCode::ACCEPTED);
        let job: Value = r.json().await.expect("json");
        assert_eq!(job["status"], "cancelled");
        assert!(job.get("result").is_none());
    }
    assert_eq!(
        s.delete(&format!("/v1/jobs/{long_id}")).await.status(),
        StatusCode::ACCEPTED
    );
    s.wait_for(&long_id, 30, |st| st == "cancelled").await;
    let until = Instant::now() + Duration::from_secs(30);
    while s.get_json("/readyz").await["pool"]["queued"] != 0 {
        assert!(Instant::now() < until, "queue did not drain");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    s.submit(&json!({"scenario": "paper-s1", "population": 10, "iterations": 2}))
        .await;
}

/// `(event, data)` pairs of a server-sent event stream.
fn parse_sse(text: &str) -> Vec<(String, Value)> {
    crate::support::sse::events(text)
        .into_iter()
        .map(|(event, _, data)| (event, data))
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn event_stream_reports_progress_and_ends_with_the_final_status() {
    let s = start(small_config()).await;
    let job = s
        .submit(&json!({"scenario": "paper-s1", "population": 30, "iterations": 400}))
        .await;
    let id = job["id"].as_str().expect("id");
    let r = s.get(&format!("/v1/jobs/{id}/events")).await;
    assert_eq!(r.status(), StatusCode::OK);
    assert!(header(&r, "content-type").starts_with("text/event-stream"));
    let text = tokio::time::timeout(Duration::from_secs(120), r.text())
        .await
        .expect("stream ended")
        .expect("body");
    let events = parse_sse(&text);
    assert!(events.len() >= 3, "{text}");
    assert_eq!(events[0].0, "status");
    let (last_kind, last) = events.last().expect("events");
    assert_eq!(last_kind, "status");
    assert_eq!(last["status"], "succeeded");
    assert_eq!(last["stop_reason"], "iterations_completed");
    let iterations: Vec<u64> = events
        .iter()
        .filter(|(k, _)| k == "progress")
        .map(|(_, d)| d["iteration"].as_u64().expect("iteration"))
        .collect();
    assert!(!iterations.is_empty(), "{text}");
    assert!(iterations.windows(2).all(|w| w[0] < w[1]), "{iterations:?}");
    assert!(*iterations.last().expect("some") <= 400);
    // A finished job's stream is its final status alone.
    let again = s
        .get(&format!("/v1/jobs/{id}/events"))
        .await
        .text()
        .await
        .expect("body");
    let events = parse_sse(&again);
    assert_eq!(events.len(), 1);
    assert_eq!(events[0].1["status"], "succeeded");
}

/// Reads `r`'s body until it holds a complete `progress` event.
async fn until_a_progress_event(mut r: reqwest::Response) -> String {
    let mut text = String::new();
    while !text.contains("event: progress") || !text.ends_with("\n\n") {
        let chunk = tokio::time::timeout(Duration::from_secs(60), r.chunk())
            .await
            .expect("an event within 60 s")
            .expect("body")
            .expect("the stream ended before a progress event");
        text.push_str(std::str::from_utf8(&chunk).expect("UTF-8"));
    }
    text
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_event_stream_resumes_after_its_last_event_id() {
    let s = start(small_config()).await;
    let job = s
        .submit(&json!({"scenario": "paper-s1", "population": 20, "iterations": 90000}))
        .await;
    let id = job["id"].as_str().expect("id");
    let events_url = s.url(&format!("/v1/jobs/{id}/events"));
    let resume_from = |last_id: &str| {
        s.client
            .get(&events_url)
            .header("Last-Event-ID", last_id)
            .send()
    };
    let r = s.get(&format!("/v1/jobs/{id}/events")).await;
    assert_eq!(r.status(), StatusCode::OK);
    // Gateways must pass events on, not buffer the response.
    assert_eq!(header(&r, "x-accel-buffering"), "no");
    let first = crate::support::sse::with_ids(&until_a_progress_event(r).await);
    let (kind, last_id, progress) = first.last().expect("events");
    assert_eq!(kind, "progress");
    let iteration = progress["iteration"].as_u64().expect("iteration");
    assert_eq!(*last_id, format!("1-running-{iteration}"));
    assert!(first.iter().all(|(_, id, _)| !id.is_empty()));

    // Reconnecting with the last id: no status again (still running), only
    // later iterations.
    let r = resume_from(last_id).await.expect("GET");
    assert_eq!(r.status(), StatusCode::OK);
    let resumed = crate::support::sse::with_ids(&until_a_progress_event(r).await);
    assert_eq!(resumed[0].0, "progress", "{resumed:?}");
    assert!(resumed[0].2["iteration"].as_u64().expect("iteration") > iteration);

    // Cancelled: a stream resumed from a progress id ends with the final
    // status; one resumed from that status's id has nothing left to send.
    assert_eq!(
        s.delete(&format!("/v1/jobs/{id}")).await.status(),
        StatusCode::ACCEPTED
    );
    let text = resume_from(last_id)
        .await
        .expect("GET")
        .text()
        .await
        .expect("body");
    let tail = crate::support::sse::with_ids(&text);
    let (kind, end_id, end) = tail.last().expect("events");
    assert_eq!(
        (kind.as_str(), end["status"].as_str()),
        ("status", Some("cancelled")),
        "{text}"
    );
    assert_eq!(end_id, "1-cancelled");
    let after_end = resume_from(end_id)
        .await
        .expect("GET")
        .text()
        .await
        .expect("body");
    assert!(
        crate::support::sse::with_ids(&after_end).is_empty(),
        "{after_end}"
    );

    // An id this API never sends resumes nothing: the whole stream.
    let whole = resume_from("null")
        .await
        .expect("GET")
        .text()
        .await
        .expect("body");
    let whole = crate::support::sse::with_ids(&whole);
    assert_eq!(whole.len(), 1, "{whole:?}");
    assert_eq!(whole[0].1, "1-cancelled");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_bad_input_is_a_problem() {
    let s = start({
        let mut config = small_config();
        config.limits.max_body_bytes = 4096;
        config
    })
    .await;
    let post_raw = |body: &'static str, content_type: &'static str| {
        s.client
            .post(s.url("/v1/jobs"))
            .header("content-type", content_type)
            .body(body)
            .send()
    };
    let malformed = post_raw("{\"scenario\": ", "application/json")
        .await
        .expect("send");
    problem(malformed, StatusCode::BAD_REQUEST).await;
    let wrong_type = post_raw("{\"scenario\": \"paper-s1\"}", "text/plain")
        .await
        .expect("send");
    problem(wrong_type, StatusCode::UNSUPPORTED_MEDIA_TYPE).await;
    let no_type = s
        .client
        .post(s.url("/v1/jobs"))
        .body("{}")
        .send()
        .await
        .expect("send");
    problem(no_type, StatusCode::UNSUPPORTED_MEDIA_TYPE).await;

    let unknown = s
        .post_json(
            "/v1/jobs",
            &json!({"scenario": "paper-s1", "colour": "red"}),
        )
        .await;
    let body = problem(unknown, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(pointers(&body), ["/colour"], "{body}");
    let inner = s
        .post_json(
            "/v1/jobs",
            &json!({"scenario": {"terrain": "builtin:paper", "start": [100, 500, 100], "goal": [500, 100, 300],
                                 "altitude": {"reference": "absolute", "min": 50, "max": 450, "extra": 1}}}),
        )
        .await;
    let body = problem(inner, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(pointers(&body), ["/scenario/altitude/extra"], "{body}");
    let invalid = s
        .post_json(
            "/v1/jobs",
            &json!({"scenario": {"terrain": "builtin:paper", "start": [100, 500, 100], "goal": [500, 100, 300],
                                 "waypoints": 0, "altitude": {"reference": "absolute", "min": 50, "max": 450}}}),
        )
        .await;
    let body = problem(invalid, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(pointers(&body), ["/scenario/waypoints"], "{body}");
    let param = s
        .post_json(
            "/v1/jobs",
            &json!({"scenario": "paper-s1", "algorithm": {"name": "nqsma", "alpha": 7}}),
        )
        .await;
    let body = problem(param, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(pointers(&body), ["/algorithm/alpha"], "{body}");
    let preset = s
        .post_json("/v1/jobs", &json!({"scenario": "paper-s9"}))
        .await;
    let body = problem(preset, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(pointers(&body), ["/scenario"]);
    let too_small = s
        .post_json(
            "/v1/jobs",
            &json!({"scenario": "paper-s1", "algorithm": "dbo", "population": 3}),
        )
        .await;
    let body = problem(too_small, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(pointers(&body), ["/population"]);

    let over = s
        .post_json(
            "/v1/jobs",
            &json!({"scenario": "paper-s1", "population": 1000, "iterations": 5000}),
        )
        .await;
    let body = problem(over, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(body["limit"], "max_evaluations");
    assert_eq!(body["limit_value"], 2_000_000);
    assert!(
        body["detail"].as_str().unwrap_or("").contains("2000000"),
        "{body}"
    );

    let big = "x".repeat(10_000);
    let large = s
        .post_json("/v1/jobs", &json!({"scenario": "paper-s1", "label": big}))
        .await;
    let body = problem(large, StatusCode::PAYLOAD_TOO_LARGE).await;
    assert_eq!(body["limit"], "max_body_bytes");

    problem(s.get("/v1/jobs/job-999").await, StatusCode::NOT_FOUND).await;
    problem(s.get("/v1/jobs/nonsense").await, StatusCode::NOT_FOUND).await;
    problem(s.get("/v1/studies/study-5").await, StatusCode::NOT_FOUND).await;
    problem(s.get("/v1/terrains/terrain-5").await, StatusCode::NOT_FOUND).await;
    problem(s.get("/v1/nowhere").await, StatusCode::NOT_FOUND).await;
    problem(
        s.delete("/v1/algorithms").await,
        StatusCode::METHOD_NOT_ALLOWED,
    )
    .await;
    problem(s.get("/v1/jobs?limit=0").await, StatusCode::BAD_REQUEST).await;
    problem(
        s.get("/v1/jobs?status=bogus").await,
        StatusCode::BAD_REQUEST,
    )
    .await;
    problem(s.get("/v1/jobs?cursor=abc").await, StatusCode::BAD_REQUEST).await;
    problem(
        s.get("/v1/terrains/builtin:paper/elevation?line=0,0,1,1&samples=1000000")
            .await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    // A job with no result yet has no path.
    let job = s
        .submit(&json!({"scenario": "paper-s1", "population": 10, "iterations": 2}))
        .await;
    let id = job["id"].as_str().expect("id");
    s.wait_job(id).await;
    assert_eq!(
        s.get(&format!("/v1/jobs/{id}/path")).await.status(),
        StatusCode::OK
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn study_reports_the_cli_table() {
    let s = start(small_config()).await;
    let r = s
        .post_json(
            "/v1/studies",
            &json!({"scenario": "paper-s1", "algorithms": ["nqsma", {"name": "gwo"}], "runs": 3, "population": 10, "iterations": 8, "seed": 4}),
        )
        .await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let location = header(&r, "location");
    let study: Value = r.json().await.expect("json");
    assert_eq!(study["progress"]["total_runs"], 6);
    let done = s.poll(&location, 60, |st| st == "succeeded").await;
    assert_eq!(done["progress"]["completed_runs"], 6);
    let spec = ridgeline::planning::StudySpec {
        algorithms: vec![
            AlgorithmSpec::default(),
            AlgorithmSpec::from_name("gwo").expect("gwo"),
        ],
        runs: 3,
        seed: 4,
        // Equal evaluations by default: what 8 iterations of 10 nominally buy.
        budget: Budget::new(10, 90).with_max_evaluations(90),
        initialization: ridgeline::planning::Initialization::Guided,
        polish: false,
        guided_share: ridgeline::planning::GUIDED_SHARE,
        symmetries: ridgeline::planning::Symmetry::identity_only(),
        budgets: Vec::new(),
        instances: Vec::new(),
    };
    let expected = ridgeline::planning::run_study(&paper_s1(), "paper-s1", &spec).expect("study");
    let rows = done["result"]["algorithms"].as_array().expect("rows");
    assert_eq!(rows.len(), 2);
    for (row, want) in rows.iter().zip(&expected.algorithms) {
        assert_eq!(row["algorithm"], want.algorithm);
        assert_eq!(row["best"].as_f64(), Some(want.best));
        assert_eq!(row["mean"].as_f64(), Some(want.mean));
        assert_eq!(row["feasible_runs"], want.feasible_runs);
    }
    let over = s
        .post_json(
            "/v1/studies",
            &json!({"scenario": "paper-s1", "runs": 1000}),
        )
        .await;
    let body = problem(over, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(body["limit"], "max_study_runs");

    // The listing shows the study without its table, and filters by status.
    let listed = s.get_json("/v1/studies?status=succeeded&limit=5").await;
    let items = listed["items"].as_array().expect("items");
    assert_eq!(items.len(), 1);
    assert_eq!(items[0]["id"], done["id"]);
    assert_eq!(items[0]["progress"], done["progress"]);
    assert!(items[0].get("result").is_none(), "{listed}");
    assert!(listed.get("next_cursor").is_none());
    let none = s.get_json("/v1/studies?status=queued").await;
    assert_eq!(none["items"], json!([]));
    let bad = problem(s.get("/v1/studies?limit=0").await, StatusCode::BAD_REQUEST).await;
    assert!(
        bad["detail"].as_str().expect("detail").contains("limit"),
        "{bad}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_study_on_generated_instances_at_two_budgets_reports_tables_and_rankings() {
    let s = start(small_config()).await;
    let body = json!({"scenario": "paper-s1", "algorithms": ["gwo", "woa"], "runs": 2,
                      "population": 10, "budgets": [300, 150],
                      "instances": {"count": 2, "seed": 3}, "seed": 5});
    let study = s.accepted("/v1/studies", &body).await;
    assert_eq!(study["progress"]["total_runs"], 2 * 2 * 2 * 2);
    let location = format!("/v1/studies/{}", study["id"].as_str().expect("id"));
    let done = s.poll(&location, 120, |st| st == "succeeded").await;
    let result = &done["result"];
    let cells: Vec<(u64, u64)> = result["tables"]
        .as_array()
        .expect("tables")
        .iter()
        .map(|t| {
            (
                t["instance"].as_u64().unwrap(),
                t["max_evaluations"].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(cells, [(0, 150), (0, 300), (1, 150), (1, 300)]);
    // What the library makes on one machine from the same instances.
    let planner = paper_s1();
    let instances = ridgeline::planning::generate_instances(
        planner.scenario(),
        &ridgeline::planning::InstancesSpec { count: 2, seed: 3 },
    )
    .expect("instances");
    let spec = ridgeline::planning::StudySpec {
        algorithms: vec![
            AlgorithmSpec::from_name("gwo").expect("gwo"),
            AlgorithmSpec::from_name("woa").expect("woa"),
        ],
        runs: 2,
        seed: 5,
        budget: Budget::new(10, 300).with_max_evaluations(300),
        initialization: ridgeline::planning::Initialization::Guided,
        polish: false,
        guided_share: ridgeline::planning::GUIDED_SHARE,
        symmetries: ridgeline::planning::Symmetry::identity_only(),
        budgets: vec![150, 300],
        instances,
    };
    let mut expected = ridgeline::planning::run_study(&planner, "paper-s1", &spec).expect("study");
    expected.compare_with("gwo").expect("reference");
    expected.drop_timings();
    let mut got: ridgeline::planning::StudyReport =
        serde_json::from_value(result.clone()).expect("a report");
    got.drop_timings();
    assert_eq!(got, expected);
    assert_eq!(got.rankings.len(), 2);

    // Each bad budget or instance count is named.
    let refused = [
        (json!({"budgets": [100, 100]}), "/budgets/1"),
        (json!({"budgets": [100], "evaluations": 100}), "/budgets"),
        (json!({"budgets": [1, 2, 3, 4, 5]}), "/budgets"),
        (json!({"budgets": [0, 10]}), "/budgets/0"),
        (
            json!({"budget": "iterations", "evaluations": 500}),
            "/budget",
        ),
        (json!({"instances": {"count": 0}}), "/instances/count"),
        (json!({"instances": {"count": 101}}), "/instances/count"),
        (json!({"instances": {"count": 2, "extra": 1}}), "/instances"),
    ];
    for (extra, pointer) in refused {
        let mut body = json!({"scenario": "paper-s1", "algorithms": ["gwo"], "runs": 1,
                              "population": 10, "iterations": 5});
        for (k, v) in extra.as_object().expect("fields") {
            body[k] = v.clone();
        }
        let p = problem(
            s.post_json("/v1/studies", &body).await,
            StatusCode::UNPROCESSABLE_ENTITY,
        )
        .await;
        let named = p["errors"].as_array().into_iter().flatten().any(|e| {
            e["pointer"]
                .as_str()
                .is_some_and(|q| q.starts_with(pointer))
        });
        assert!(named, "{body}: {p}");
    }
    // The paper's iteration budget, on request.
    let paper = json!({"scenario": "paper-s1", "algorithms": ["lshade"], "runs": 1,
                       "population": 10, "iterations": 5, "budget": "iterations"});
    let study = s.accepted("/v1/studies", &paper).await;
    let location = format!("/v1/studies/{}", study["id"].as_str().expect("id"));
    let done = s.poll(&location, 60, |st| st == "succeeded").await;
    assert!(done["result"].get("max_evaluations").is_none(), "{done}");
    assert_eq!(done["result"]["iterations"], 5);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn studies_are_cancelled_whether_queued_or_running() {
    let s = start(one_thread(Config::default())).await;
    let long = json!({"scenario": "paper-s1", "algorithms": ["gwo"], "runs": 2,
                      "population": 30, "iterations": 1_000_000});
    let running = s.accepted("/v1/studies", &long).await;
    let running = format!("/v1/studies/{}", running["id"].as_str().expect("id"));
    s.poll(&running, 60, |st| st == "running").await;
    // One solver thread: the next study waits in the queue.
    let queued = s.accepted("/v1/studies", &long).await;
    let queued = format!("/v1/studies/{}", queued["id"].as_str().expect("id"));

    let r = s.delete(&queued).await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let now: Value = r.json().await.expect("json");
    assert_eq!(now["status"], "cancelled", "a queued study stops at once");
    assert_eq!(now["cancel_requested"], true);

    let r = s.delete(&running).await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let asked: Value = r.json().await.expect("json");
    assert_eq!(asked["cancel_requested"], true);
    let done = s.poll(&running, 30, |st| st == "cancelled").await;
    assert!(
        done.get("result").is_none(),
        "no table of cut-short runs: {done}"
    );
    assert_eq!(done["progress"]["completed_runs"], 0);
    assert!(done["finished_at"].is_string());

    problem(s.delete(&running).await, StatusCode::CONFLICT).await;
    problem(
        s.delete("/v1/studies/study-99").await,
        StatusCode::NOT_FOUND,
    )
    .await;
    let listed = s.get_json("/v1/studies?status=cancelled").await;
    assert_eq!(
        listed["items"].as_array().map(Vec::len),
        Some(2),
        "{listed}"
    );
    // The pool is free again: a short job runs.
    let job = s
        .submit(&json!({"scenario": "paper-s1", "population": 10, "iterations": 2}))
        .await;
    let finished = s.wait_job(job["id"].as_str().expect("id")).await;
    assert_eq!(finished["status"], "succeeded");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn catalogue_operations_and_docs() {
    let s = start(small_config()).await;
    let algorithms = s.get_json("/v1/algorithms").await;
    assert_eq!(
        algorithms.as_array().map(Vec::len),
        Some(AlgorithmSpec::NAMES.len())
    );
    let scenarios = s.get_json("/v1/scenarios").await;
    assert_eq!(scenarios[0]["name"], "paper-s1");
    assert_eq!(scenarios[0]["scenario"]["terrain"], "builtin:paper");
    assert_eq!(s.get_json("/livez").await["status"], "ok");
    assert_eq!(s.get_json("/readyz").await["status"], "ok");
    let doc = s.get_json("/openapi.json").await;
    assert!(doc["paths"]["/v1/jobs"]["post"].is_object());
    let docs = s.get("/docs/").await;
    assert_eq!(docs.status(), StatusCode::OK);
    assert!(docs.text().await.expect("html").contains("swagger"));
    // A request id is made up when absent and echoed when given.
    let r = s
        .client
        .get(s.url("/livez"))
        .header("x-request-id", "abc-123")
        .send()
        .await
        .expect("get");
    assert_eq!(header(&r, "x-request-id"), "abc-123");
}

#[test]
fn committed_openapi_document_is_current() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("openapi/openapi.json");
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    let generated = ridgeline::api::openapi_json();
    assert!(
        committed.trim_end() == generated.trim_end(),
        "openapi/openapi.json is stale: run `cargo run -- openapi > openapi/openapi.json`"
    );
    let doc: Value = serde_json::from_str(&generated).expect("json");
    assert!(
        doc["openapi"].as_str().unwrap_or("").starts_with("3.1"),
        "{}",
        doc["openapi"]
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_past_its_deadline_stops_with_its_best_path() {
    let s = start(one_thread({
        let mut config = Config::default();
        config.limits.job_deadline_seconds = 1;
        config
    }))
    .await;
    let job = s.submit(&endless_job()).await;
    let done = s.wait_job(job["id"].as_str().expect("id")).await;
    assert_eq!(done["status"], "succeeded", "{done}");
    assert_eq!(done["stop_reason"], "deadline");
    assert_eq!(done["result"]["path"].as_array().map(Vec::len), Some(12));
}

/// `ridgeline` with no command serves HTTP and stops cleanly on SIGTERM.
#[test]
fn the_binary_serves_by_default_and_stops_on_sigterm() {
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};
    // The default store is SQLite: keep its file out of the repository.
    let dir = std::env::temp_dir().join(format!("ridgeline-default-{}", std::process::id()));
    let mut child = Command::new(env!("CARGO_BIN_EXE_ridgeline"))
        .env("RIDGELINE_BIND", "127.0.0.1:0")
        .env("RIDGELINE_SOLVER_THREADS", "1")
        .env("RIDGELINE_DATABASE", dir.join("ridgeline.db"))
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn ridgeline");
    let stderr = child.stderr.take().expect("stderr");
    let mut lines = BufReader::new(stderr).lines();
    let address = loop {
        let line = lines.next().expect("a log line").expect("utf-8");
        if let Some(rest) = line.split("address=").nth(1) {
            break rest.split_whitespace().next().expect("address").to_string();
        }
    };
    let runtime = tokio::runtime::Runtime::new().expect("runtime");
    let status = runtime.block_on(async {
        let r = reqwest::get(format!("http://{address}/livez"))
            .await
            .expect("GET");
        r.status()
    });
    assert_eq!(status, StatusCode::OK);
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(killed.success());
    let exit = child.wait().expect("wait");
    assert!(exit.success(), "{exit:?}");
    let rest: Vec<String> = lines.map_while(Result::ok).collect();
    assert!(rest.iter().any(|l| l.contains("shutting down")), "{rest:?}");
    assert!(
        dir.join("ridgeline.db").exists(),
        "the default SQLite store"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn event_stream_of_a_cancelled_job_ends_with_cancelled() {
    let s = start(one_thread(Config::default())).await;
    let id = s.run_endless_job().await;
    let stream = s.get(&format!("/v1/jobs/{id}/events")).await;
    let cancel_url = s.url(&format!("/v1/jobs/{id}"));
    let client = s.client.clone();
    tokio::spawn(async move {
        tokio::time::sleep(Duration::from_millis(300)).await;
        client.delete(cancel_url).send().await.expect("DELETE");
    });
    let text = tokio::time::timeout(Duration::from_secs(60), stream.text())
        .await
        .expect("stream ended")
        .expect("body");
    let events = parse_sse(&text);
    assert_eq!(events[0].1["status"], "running");
    assert!(events.iter().any(|(k, _)| k == "progress"), "{text}");
    let (kind, last) = events.last().expect("events");
    assert_eq!(kind, "status");
    assert_eq!(last["status"], "cancelled");
    assert_eq!(last["stop_reason"], "cancelled");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_repeated_idempotency_key_returns_the_same_job() {
    let s = start(small_config()).await;
    let body = json!({"scenario": "paper-s1", "population": 10, "iterations": 3});
    let post = |body: Value, key: &'static str| {
        s.client
            .post(s.url("/v1/jobs"))
            .header("idempotency-key", key)
            .json(&body)
            .send()
    };
    let first = post(body.clone(), "fleet-42").await.expect("POST");
    assert_eq!(first.status(), StatusCode::ACCEPTED);
    let first: Value = first.json().await.expect("job");
    let again = post(body.clone(), "fleet-42").await.expect("POST");
    assert_eq!(again.status(), StatusCode::ACCEPTED);
    assert_eq!(
        header(&again, "location"),
        format!("/v1/jobs/{}", first["id"].as_str().expect("id"))
    );
    let again: Value = again.json().await.expect("job");
    assert_eq!(again["id"], first["id"]);
    let other = post(json!({"scenario": "paper-s2"}), "fleet-42")
        .await
        .expect("POST");
    let problem_body = problem(other, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(pointers(&problem_body), ["Idempotency-Key"]);
    let fresh = post(body, "fleet-43").await.expect("POST");
    let fresh: Value = fresh.json().await.expect("job");
    assert_ne!(fresh["id"], first["id"]);
    let all = s.get_json("/v1/jobs").await;
    assert_eq!(all["items"].as_array().map(Vec::len), Some(2));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn evaluations_score_given_paths_and_name_bad_points() {
    let s = start(small_config()).await;
    // The straight line through paper-s1 hits the hill and the columns.
    let r = s
        .post_json(
            "/v1/evaluations",
            &json!({"scenario": "paper-s1", "path": [[100, 500, 100], [500, 100, 300]]}),
        )
        .await;
    assert_eq!(r.status(), StatusCode::OK);
    let v: Value = r.json().await.expect("json");
    assert_eq!(v["feasibility"]["feasible"], false);
    assert_eq!(violated(&v), ["terrain_clearance", "obstacles"]);
    // Same numbers as the library.
    let p = paper_s1();
    let lib = ridgeline::planning::evaluate_given_path(
        p.scenario(),
        &[[100.0, 500.0, 100.0], [500.0, 100.0, 300.0]],
    )
    .expect("valid");
    assert_eq!(v["breakdown"]["total"].as_f64(), Some(lib.breakdown.total));

    let r = s
        .post_json(
            "/v1/evaluations",
            &json!({"scenario": "paper-s1", "path": [[100, 500, 100], [5000, 100, 300], [500, 100, 300]]}),
        )
        .await;
    assert_eq!(r.status(), StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(header(&r, "content-type"), "application/problem+json");
    let problem: Value = r.json().await.expect("json");
    assert_eq!(problem["errors"][0]["pointer"], "/path/1");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn studies_plan_in_the_frames_asked_for() {
    use ridgeline::planning::Symmetry;
    let s = start(small_config()).await;
    let r = s
        .post_json(
            "/v1/studies",
            &json!({"scenario": "paper-s1", "algorithms": ["gwo"], "runs": 8,
                    "population": 10, "iterations": 5, "seed": 3, "symmetries": "all"}),
        )
        .await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let location = header(&r, "location");
    let done = s.poll(&location, 60, |st| st == "succeeded").await;
    let names: Vec<&str> = Symmetry::ALL.iter().map(|s| s.name()).collect();
    assert_eq!(done["result"]["symmetries"], json!(names));
    let spec = ridgeline::planning::StudySpec {
        algorithms: vec![AlgorithmSpec::from_name("gwo").expect("gwo")],
        runs: 8,
        seed: 3,
        budget: Budget::new(10, 5),
        initialization: ridgeline::planning::Initialization::Guided,
        polish: false,
        guided_share: ridgeline::planning::GUIDED_SHARE,
        symmetries: Symmetry::ALL.to_vec(),
        budgets: Vec::new(),
        instances: Vec::new(),
    };
    let expected = ridgeline::planning::run_study(&paper_s1(), "paper-s1", &spec).expect("study");
    let costs: Vec<f64> =
        serde_json::from_value(done["result"]["algorithms"][0]["final_costs"].clone())
            .expect("costs");
    assert_eq!(costs, expected.algorithms[0].final_costs);

    for (scenario, symmetries, pointer) in [
        ("paper-s1", json!(["identity", "flip"]), "/symmetries/1"),
        ("paper-s1", json!("some"), "/symmetries"),
        ("paper-s1", json!([]), "/symmetries"),
        ("paper-s1", json!(3), "/symmetries"),
        // The default 10 runs do not share out over 8 frames.
        ("paper-s1", json!("all"), "/runs"),
        // A mirror changes the spherical encoding's heading window.
        (
            "spso-christmas",
            json!(["rot180", "mirror_x"]),
            "/symmetries/1",
        ),
    ] {
        let bad = s
            .post_json(
                "/v1/studies",
                &json!({"scenario": scenario, "symmetries": symmetries}),
            )
            .await;
        let body = problem(bad, StatusCode::UNPROCESSABLE_ENTITY).await;
        assert_eq!(
            body["errors"][0]["pointer"], pointer,
            "{symmetries}: {body}"
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn equal_evaluation_studies_report_rank_sums_against_the_reference() {
    let s = start(small_config()).await;
    let r = s
        .post_json(
            "/v1/studies",
            &json!({"scenario": "paper-s1", "algorithms": ["nqsma", "lshade"], "runs": 4,
                    "population": 10, "evaluations": 300, "reference": "lshade", "seed": 2}),
        )
        .await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let location = header(&r, "location");
    let done = s.poll(&location, 60, |st| st == "succeeded").await;
    let result = &done["result"];
    assert_eq!(result["max_evaluations"], 300);
    assert_eq!(result["reference"], "lshade");
    let rows = result["algorithms"].as_array().expect("rows");
    for row in rows {
        // Every run stops at the first iteration that reaches 300 evaluations.
        let e = row["mean_evaluations"].as_f64().expect("evaluations");
        assert!((300.0..310.0).contains(&e), "{row}");
        assert_eq!(row["final_costs"].as_array().expect("costs").len(), 4);
    }
    assert!(rows[0]["rank_sum"]["p_value"].is_number());
    // 4 runs each: exact unless two final costs tie.
    let method = rows[0]["rank_sum"]["method"].as_str().expect("method");
    assert!(["exact", "normal"].contains(&method), "{method}");
    // One algorithm tested: Holm leaves its p-value as it is.
    assert_eq!(rows[0]["p_value_holm"], rows[0]["rank_sum"]["p_value"]);
    let a12 = rows[0]["a12"].as_f64().expect("a12");
    assert!((0.0..=1.0).contains(&a12), "{a12}");
    assert!(rows[1].get("rank_sum").is_none());
    assert!(rows[1].get("p_value_holm").is_none() && rows[1].get("a12").is_none());

    let bad = s
        .post_json(
            "/v1/studies",
            &json!({"scenario": "paper-s1", "algorithms": ["nqsma"], "reference": "woa"}),
        )
        .await;
    assert_eq!(bad.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let problem: Value = bad.json().await.expect("json");
    assert_eq!(problem["errors"][0]["pointer"], "/reference");
}
