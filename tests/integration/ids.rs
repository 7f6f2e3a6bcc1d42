//! Ids over HTTP, on both stores: random (UUIDv7) and in one spelling, so
//! an upper-cased, unhyphenated or padded id is 404 (no aliases), and the
//! terrain "in use" check compares typed ids, so a queued job keeps its
//! terrain.

use crate::support::process::{free_port, Service, TempDir};
use crate::support::server::start;
use crate::support::{pointers, problem};
use reqwest::{Client, StatusCode};
use ridgeline::config::Config;
use ridgeline::planning::preset;
use serde_json::{json, Value};
use std::time::{Duration, Instant};

/// Keeps the one solver thread busy until cancelled.
fn endless_job() -> Value {
    json!({"scenario": "paper-s1", "population": 30, "iterations": 1_000_000})
}

async fn status_of(client: &Client, url: &str) -> (StatusCode, Value) {
    let r = client.get(url).send().await.expect("GET");
    let status = r.status();
    (status, r.json().await.unwrap_or(Value::Null))
}

/// `text` is a UUIDv7 as the API writes it: lower-case and hyphenated.
fn assert_random(text: &str) {
    let uuid = uuid::Uuid::try_parse(text).expect("a UUID");
    assert_eq!(uuid.get_version_num(), 7, "{text}");
    assert_eq!(uuid.hyphenated().to_string(), text);
}

/// The checks, against a service at `base` with one solver thread.
async fn aliases_are_not_found(base: &str) {
    let client = Client::new();
    let url = |path: &str| format!("{base}{path}");
    let r = client
        .post(url("/v1/jobs"))
        .json(&endless_job())
        .send()
        .await
        .expect("POST");
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let endless: Value = r.json().await.expect("job");
    let id = endless["id"].as_str().expect("id").to_string();
    let uuid = id.strip_prefix("job-").expect("job-UUID");
    assert_random(uuid);
    let until = Instant::now() + Duration::from_secs(60);
    while status_of(&client, &url(&format!("/v1/jobs/{id}"))).await.1["status"] != "running" {
        assert!(Instant::now() < until, "{id} never ran");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }

    for alias in [
        format!("job-{}", uuid.to_uppercase()),
        format!("job-{}", uuid.replace('-', "")),
        format!("job-0{uuid}"),
        format!("job-+{uuid}"),
        format!("{id}.0"),
    ] {
        let body = problem(
            client
                .get(url(&format!("/v1/jobs/{alias}")))
                .send()
                .await
                .expect("GET"),
            StatusCode::NOT_FOUND,
        )
        .await;
        assert!(
            body["detail"].as_str().unwrap_or("").contains(&alias),
            "{body}"
        );
        // A DELETE through an alias cancels nothing.
        let r = client
            .delete(url(&format!("/v1/jobs/{alias}")))
            .send()
            .await
            .expect("DELETE");
        problem(r, StatusCode::NOT_FOUND).await;
    }
    let (status, job) = status_of(&client, &url(&format!("/v1/jobs/{id}"))).await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(job["cancel_requested"], false, "{job}");
    for path in ["/v1/studies/study-01", "/v1/terrains/builtin:Paper"] {
        let r = client.get(url(path)).send().await.expect("GET");
        problem(r, StatusCode::NOT_FOUND).await;
    }

    // A flat 1 km square, and the paper's scenario over it, queued behind
    // the endless job.
    let grid = json!({"grid": {"cols": 11, "rows": 11, "cell_size": 100, "origin": [0, 0],
                               "heights": vec![5.0; 121]}});
    let r = client
        .post(url("/v1/terrains"))
        .json(&grid)
        .send()
        .await
        .expect("POST");
    assert_eq!(r.status(), StatusCode::CREATED);
    let terrain: Value = r.json().await.expect("terrain");
    let terrain = terrain["id"].as_str().expect("id").to_string();
    let t = terrain.strip_prefix("terrain-").expect("terrain-UUID");
    assert_random(t);
    let alias = format!("terrain-{}", t.to_uppercase());
    let mut scenario =
        serde_json::to_value(preset("paper-s1").expect("preset").scenario).expect("json");
    scenario["terrain"] = json!(alias);
    let r = client
        .post(url("/v1/jobs"))
        .json(&json!({"scenario": scenario, "population": 10, "iterations": 5}))
        .send()
        .await
        .expect("POST");
    let body = problem(r, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(pointers(&body), ["/scenario/terrain"]);
    scenario["terrain"] = json!(terrain);
    let r = client
        .post(url("/v1/jobs"))
        .json(&json!({"scenario": scenario, "population": 10, "iterations": 5}))
        .send()
        .await
        .expect("POST");
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let queued: Value = r.json().await.expect("job");
    assert_eq!(queued["status"], "queued");
    assert_eq!(queued["terrain"], json!(terrain));

    let r = client
        .delete(url(&format!("/v1/terrains/{alias}")))
        .send()
        .await
        .expect("DELETE");
    problem(r, StatusCode::NOT_FOUND).await;
    let (status, _) = status_of(&client, &url(&format!("/v1/terrains/{terrain}"))).await;
    assert_eq!(status, StatusCode::OK, "{terrain} is still there");
    let r = client
        .delete(url(&format!("/v1/terrains/{terrain}")))
        .send()
        .await
        .expect("DELETE");
    let body = problem(r, StatusCode::CONFLICT).await;
    let user = queued["id"].as_str().expect("id");
    assert!(
        body["detail"].as_str().unwrap_or("").contains(user),
        "{body}"
    );

    let r = client
        .delete(url(&format!("/v1/jobs/{id}")))
        .send()
        .await
        .expect("DELETE");
    assert_eq!(r.status(), StatusCode::ACCEPTED);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn aliases_are_not_found_in_the_memory_store() {
    let server = start({
        let mut config = Config::default();
        config.server.solver_threads = Some(1);
        config.limits.max_evaluations = u64::MAX / 4;
        config.limits.max_job_memory_mb = 1 << 30;
        config
    })
    .await;
    aliases_are_not_found(&server.base).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn aliases_are_not_found_in_the_sqlite_store() {
    let dir = TempDir::new("ids");
    let db = dir.path().join("r.db");
    let service = Service::start(
        &db,
        free_port(),
        &[
            "--max-evaluations",
            "1000000000",
            "--max-job-memory-mb",
            "100000",
        ],
    )
    .await;
    aliases_are_not_found(&service.base).await;
    service.kill();
}
