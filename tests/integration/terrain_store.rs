//! Terrains off the heap and under quota: the real binary starts over a
//! store of many terrains without decoding one (its RSS stays near an
//! empty store's, `ridgeline_terrains_decoded_total` stays 0), decodes a
//! terrain when a request or a recovered job needs it, and uploads beyond
//! `--max-terrains` / `--max-terrain-bytes` get 507 (422 for a terrain
//! larger than the whole quota).

use crate::support::openmetrics;
use crate::support::problem;
use crate::support::process::{free_port, Service, TempDir};
use crate::support::server::{small_config, start};
use reqwest::StatusCode;
use ridgeline::jobs::{
    Job, JobRecipe, NewTerrain, RunInfo, SqliteStore, Store, TerrainId, TerrainQuota, TypedRuns,
};
use ridgeline::optim::AlgorithmSpec;
use ridgeline::planning::preset;
use serde_json::{json, Value};
use std::path::Path;
use std::sync::Arc;

/// Terrains of 1001 × 1001 cells (4 MB of heights each).
const TERRAINS: usize = 24;

/// Resident memory of a process now (bytes), from /proc.
fn rss(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).expect("status");
    let kib: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmRSS");
    kib * 1024
}

async fn metric(service: &Service, name: &str) -> f64 {
    let r = service
        .client
        .get(service.url("/metrics"))
        .send()
        .await
        .expect("GET");
    let samples = openmetrics::parse_metrics(&r.text().await.expect("text"));
    assert!(samples.iter().any(|s| s.name == name), "no {name}");
    openmetrics::metric(&samples, name, &[])
}

/// A store of [`TERRAINS`] terrains (the i-th flat at height i) and one
/// queued job over the last: the terrains' ids and the job's.
fn fill(db: &Path) -> (Vec<TerrainId>, String) {
    let store = SqliteStore::open(db).expect("store");
    let mut made = Vec::new();
    for i in 0..TERRAINS {
        let grid = ridgeline::terrain::flat(1001, 1001, 1.0, i as f64).expect("flat");
        let new = NewTerrain {
            grid: Arc::new(grid),
            geo: None,
            created_at: "2026-12-15T00:00:00.000Z".parse().expect("instant"),
            owner: None,
        };
        let id = store
            .insert_terrain(&new, &TerrainQuota::NONE)
            .expect("terrain")
            .id;
        made.push(id);
    }
    let last = made[TERRAINS - 1].clone();
    let mut scenario = preset("paper-s1").expect("preset").scenario;
    scenario.terrain = last.to_string();
    let run = RunInfo {
        population: 10,
        iterations: 5,
        seed: 1,
        ..RunInfo::queued(None, "custom".into(), last.clone())
    };
    let job = store
        .insert_job(
            &mut |id| Job::new(id, run.clone(), AlgorithmSpec::default()),
            &JobRecipe { scenario },
            None,
        )
        .expect("job");
    (made, job.id.to_string())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn start_up_decodes_no_terrain_and_recovery_only_the_one_its_job_flies() {
    let dir = TempDir::new("terrain-store");
    // An empty store: the baseline.
    let empty = Service::start(&dir.path().join("empty.db"), free_port(), &[]).await;
    let baseline = rss(empty.child.id());
    empty.kill();

    let db = dir.path().join("r.db");
    let (terrains, job_id) = tokio::task::spawn_blocking({
        let db = db.clone();
        move || fill(&db)
    })
    .await
    .expect("fill");
    // Stopped with jobs queued: the job runs after the start, alone.
    let service = Service::start(&db, free_port(), &["--max-terrain-bytes", "1000000000"]).await;
    let after_start = rss(service.child.id());
    let heights = (TERRAINS * 1001 * 1001 * 4) as u64;
    assert!(
        after_start < baseline + heights / 4,
        "RSS {after_start} after start, {baseline} for an empty store, {heights} bytes of heights"
    );
    let listing = service.get_json("/v1/terrains?limit=100").await;
    assert_eq!(
        listing["items"].as_array().map(Vec::len),
        Some(TERRAINS + ridgeline::terrain::BUILTIN_NAMES.len())
    );
    // The newest upload first among the uploads, with its statistics.
    let newest = listing["items"]
        .as_array()
        .and_then(|items| items.iter().find(|t| t["builtin"] == false))
        .expect("an upload");
    assert_eq!(newest["stats"]["max"], json!((TERRAINS - 1) as f64));

    // The recovered job decodes its own terrain, and only that one.
    let job = service.wait_for(&job_id, 60, |s| s == "succeeded").await;
    assert_eq!(job["terrain"], json!(terrains[TERRAINS - 1].to_string()));
    assert_eq!(
        metric(&service, "ridgeline_terrains_decoded_total").await,
        1.0
    );
    assert_eq!(
        metric(&service, "ridgeline_terrains_stored").await,
        TERRAINS as f64
    );
    // A request for another decodes that one; a second request hits the cache.
    for _ in 0..2 {
        let heights = service
            .get_json(&format!(
                "/v1/terrains/{}/elevation?points=10,10",
                terrains[0]
            ))
            .await;
        assert_eq!(heights["samples"][0]["z"], json!(0.0));
    }
    assert_eq!(
        metric(&service, "ridgeline_terrains_decoded_total").await,
        2.0
    );
    let cached = metric(&service, "ridgeline_terrain_cache_bytes").await;
    assert!(cached >= 2.0 * 4_004_004.0, "{cached}");
    assert!(rss(service.child.id()) < baseline + heights / 4);
    service.kill();

    // With no work to recover, a start decodes nothing at all.
    let service = Service::start(&db, free_port(), &[]).await;
    assert_eq!(
        metric(&service, "ridgeline_terrains_decoded_total").await,
        0.0
    );
    assert_eq!(metric(&service, "ridgeline_terrain_cache_bytes").await, 0.0);
    assert!(rss(service.child.id()) < baseline + heights / 4);
    service.kill();
}

/// A JSON grid of `cols` × 2 cells.
fn grid(cols: usize) -> Value {
    json!({"grid": {"cols": cols, "rows": 2, "cell_size": 1, "origin": [0, 0],
                    "heights": vec![1.0; 2 * cols]}})
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uploads_beyond_the_quota_get_507_naming_the_limit() {
    // Heights are 4 bytes a cell: 100 × 2 cells take 800 bytes.
    let s = start({
        let mut config = small_config();
        config.limits.max_terrains = 3;
        config.limits.max_terrain_bytes = 2000;
        config
    })
    .await;
    let upload = |cols| {
        let body = grid(cols);
        let s = &s;
        async move { s.post_json("/v1/terrains", &body).await }
    };
    let first = upload(100).await;
    assert_eq!(first.status(), StatusCode::CREATED);
    let first: Value = first.json().await.expect("terrain");
    // Too large on its own: no deletion would make room.
    let body = problem(upload(300).await, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(body["limit"], "max_terrain_bytes", "{body}");
    assert_eq!(body["limit_value"], 2000);
    assert_eq!(upload(100).await.status(), StatusCode::CREATED);
    // 1600 bytes stored: 800 more would exceed 2000.
    let body = problem(upload(100).await, StatusCode::INSUFFICIENT_STORAGE).await;
    assert_eq!(body["type"], "urn:ridgeline:problem:insufficient-storage");
    assert_eq!(body["limit"], "max_terrain_bytes", "{body}");
    assert!(
        body["detail"].as_str().unwrap_or("").contains("1600"),
        "{body}"
    );
    assert_eq!(upload(10).await.status(), StatusCode::CREATED);
    // Three stored: full by count.
    let body = problem(upload(10).await, StatusCode::INSUFFICIENT_STORAGE).await;
    assert_eq!(body["limit"], "max_terrains", "{body}");
    assert_eq!(body["limit_value"], 3);
    // Deleting one makes room.
    let r = s
        .delete(&format!(
            "/v1/terrains/{}",
            first["id"].as_str().expect("id")
        ))
        .await;
    assert_eq!(r.status(), StatusCode::NO_CONTENT);
    assert_eq!(upload(100).await.status(), StatusCode::CREATED);
    let listing = s.get_json("/v1/terrains").await;
    let uploaded = listing["items"]
        .as_array()
        .expect("items")
        .iter()
        .filter(|t| t["builtin"] == false)
        .count();
    assert_eq!(uploaded, 3);
    // Built-ins stay usable whatever the quota.
    let job = s
        .run_job(&json!({"scenario": "paper-s1", "population": 10, "iterations": 2}))
        .await;
    assert_eq!(job["status"], "succeeded");
}
