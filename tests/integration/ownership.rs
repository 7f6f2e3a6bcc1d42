//! Runs and terrains belong to the API key that made them, over a real
//! socket: another key gets 404 for each of them (as for an id that does
//! not exist), cannot fly over them or replay their idempotency keys, and
//! does not see them listed; an admin key sees everything; each key has
//! its share of the queue.

use crate::support::server::{small_config, small_job, start, Server};
use crate::support::{header, pointers, problem};
use reqwest::StatusCode;
use ridgeline::api::key_id;
use ridgeline::config::Config;
use serde_json::{json, Value};

const A: &str = "owner-a-key-0123456789abcdef";
const B: &str = "owner-b-key-0123456789abcdef";
const ADMIN: &str = "admin-key-0123456789abcdef";

fn owners_config() -> Config {
    let mut config = small_config();
    config.keys.api_keys = vec![A.into(), B.into()];
    config.keys.admin_api_keys = vec![ADMIN.into()];
    config
}

fn ids(page: &Value) -> Vec<String> {
    page["items"]
        .as_array()
        .map(|items| {
            items
                .iter()
                .filter_map(|i| i["id"].as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default()
}

async fn keyed_post(s: &Server, path: &str, body: &Value, key: &str) -> reqwest::Response {
    let mut request = s
        .client
        .post(s.url(path))
        .json(body)
        .header("idempotency-key", key);
    if let Some(api_key) = &s.key {
        request = request.bearer_auth(api_key);
    }
    request.send().await.expect("POST")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_key_cannot_see_touch_or_list_another_keys_runs_and_terrains() {
    let mut s = start(owners_config()).await;
    s.key = Some(A.into());
    let job = s.run_job(&small_job()).await;
    let job_id = job["id"].as_str().expect("id").to_string();
    assert_eq!(job["owner"], key_id(A).as_str(), "{job}");
    assert!(key_id(A).as_str().starts_with("key-") && key_id(A) != key_id(B));
    let study = s
        .accepted(
            "/v1/studies",
            &json!({"scenario": "paper-s1", "algorithms": ["nqsma"], "runs": 1,
                    "population": 8, "iterations": 3}),
        )
        .await;
    let study_id = study["id"].as_str().expect("id").to_string();
    s.wait_finished(&format!("/v1/studies/{study_id}"), 60)
        .await;
    let r = s
        .post_json(
            "/v1/terrains",
            &json!({"synthetic": {"width": 1000, "height": 1000, "cell_size": 10,
                                  "peaks": 3, "max_height": 100, "seed": 1}}),
        )
        .await;
    assert_eq!(r.status(), StatusCode::CREATED);
    let terrain: Value = r.json().await.expect("terrain");
    let terrain_id = terrain["id"].as_str().expect("id").to_string();
    assert_eq!(terrain["owner"], key_id(A).as_str());
    let keyed = keyed_post(&s, "/v1/jobs", &small_job(), "nightly-1").await;
    assert_eq!(keyed.status(), StatusCode::ACCEPTED);
    let a_keyed: Value = keyed.json().await.expect("job");

    // Key B: every one of A's resources is "not found", read or written.
    s.key = Some(B.into());
    let hidden = [
        format!("/v1/jobs/{job_id}"),
        format!("/v1/jobs/{job_id}/path"),
        format!("/v1/jobs/{job_id}/path?format=geojson"),
        format!("/v1/jobs/{job_id}/convergence"),
        format!("/v1/jobs/{job_id}/events"),
        format!("/v1/jobs/{job_id}/map.svg"),
        format!("/v1/jobs/{job_id}/profile.svg"),
        format!("/v1/jobs/{job_id}/convergence.svg"),
        format!("/v1/studies/{study_id}"),
        format!("/v1/studies/{study_id}/convergence.svg"),
        format!("/v1/terrains/{terrain_id}"),
        format!("/v1/terrains/{terrain_id}/elevation?points=100,100"),
        format!("/v1/terrains/{terrain_id}/preview.svg"),
    ];
    let absent = [
        "/v1/jobs/job-999".to_string(),
        "/v1/studies/study-999".to_string(),
        "/v1/terrains/terrain-999".to_string(),
    ];
    for path in hidden.iter().chain(&absent) {
        let body = problem(s.get(path).await, StatusCode::NOT_FOUND).await;
        assert_eq!(
            body["type"], "urn:ridgeline:problem:not-found",
            "{path}: {body}"
        );
    }
    // Another key's record reads exactly as one that does not exist.
    let theirs = problem(s.get(&hidden[0]).await, StatusCode::NOT_FOUND).await;
    let none = problem(s.get("/v1/jobs/job-999").await, StatusCode::NOT_FOUND).await;
    assert_eq!(
        theirs["detail"].as_str().map(|d| d.replace(&job_id, "ID")),
        none["detail"].as_str().map(|d| d.replace("job-999", "ID"))
    );
    for path in [
        format!("/v1/jobs/{job_id}"),
        format!("/v1/studies/{study_id}"),
        format!("/v1/terrains/{terrain_id}"),
    ] {
        problem(s.delete(&path).await, StatusCode::NOT_FOUND).await;
    }
    assert!(ids(&s.get_json("/v1/jobs").await).is_empty());
    assert!(ids(&s.get_json("/v1/studies").await).is_empty());
    let b_terrains = ids(&s.get_json("/v1/terrains").await);
    assert!(!b_terrains.contains(&terrain_id), "{b_terrains:?}");
    assert!(
        b_terrains.iter().any(|t| t == "builtin:paper"),
        "built-ins are everyone's"
    );
    // Nor can B fly over A's terrain, or evaluate a path on it.
    let over_a = json!({"scenario": {"terrain": terrain_id, "start": [60.0, 60.0, 150.0],
        "goal": [900.0, 900.0, 150.0], "waypoints": 4,
        "altitude": {"reference": "absolute", "min": 120.0, "max": 400.0}}});
    let refused = problem(
        s.post_json("/v1/jobs", &over_a).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert_eq!(pointers(&refused), ["/scenario/terrain"], "{refused}");
    // The same idempotency key under B is B's own: a new job, not A's replayed.
    let keyed = keyed_post(&s, "/v1/jobs", &small_job(), "nightly-1").await;
    assert_eq!(keyed.status(), StatusCode::ACCEPTED);
    let b_keyed: Value = keyed.json().await.expect("job");
    assert_ne!(b_keyed["id"], a_keyed["id"]);
    assert_eq!(b_keyed["owner"], key_id(B).as_str());
    assert_eq!(
        ids(&s.get_json("/v1/jobs").await),
        [b_keyed["id"].as_str().unwrap_or("")]
    );

    // The admin key sees and lists everyone's; A still sees its own.
    s.key = Some(ADMIN.into());
    assert_eq!(s.get_json(&hidden[0]).await["owner"], key_id(A).as_str());
    let all = ids(&s.get_json("/v1/jobs").await);
    assert_eq!(all.len(), 3, "{all:?}");
    assert!(ids(&s.get_json("/v1/terrains").await).contains(&terrain_id));
    s.key = Some(A.into());
    let a_jobs = ids(&s.get_json("/v1/jobs").await);
    assert_eq!(a_jobs, [a_keyed["id"].as_str().unwrap_or(""), &job_id]);
    assert_eq!(
        s.get(&format!("/v1/terrains/{terrain_id}")).await.status(),
        StatusCode::OK
    );
    // The request B was refused is a good one for its owner.
    s.accepted("/v1/jobs", &over_a).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_key_at_its_share_of_the_queue_gets_429_and_other_keys_still_submit() {
    let mut s = start({
        let mut config = owners_config();
        config.server.solver_threads = Some(1);
        config.keys.max_queued_per_key = 1;
        config.keys.max_terrain_bytes_per_key = 60_000;
        config
    })
    .await;
    // Long enough to keep the one solver thread busy while we submit.
    let long = json!({"scenario": "paper-s1", "population": 100, "iterations": 19000, "seed": 5});
    s.key = Some(A.into());
    let mut accepted = Vec::new();
    let mut quota = None;
    for _ in 0..4 {
        let r = s.post_json("/v1/jobs", &long).await;
        if r.status() == StatusCode::TOO_MANY_REQUESTS {
            quota = Some((
                header(&r, "retry-after"),
                problem(r, StatusCode::TOO_MANY_REQUESTS).await,
            ));
            break;
        }
        assert_eq!(r.status(), StatusCode::ACCEPTED);
        let job: Value = r.json().await.expect("job");
        accepted.push(job["id"].as_str().expect("id").to_string());
    }
    let (retry_after, refused) = quota.expect("a 429 within 4 submissions");
    assert!(!retry_after.is_empty());
    assert_eq!(refused["type"], "urn:ridgeline:problem:quota-exceeded");
    assert_eq!(refused["limit"], "max_queued_per_key");
    assert_eq!(refused["limit_value"], 1);
    // At most one waiting and one running: the quota counts queued runs.
    assert!((1..=2).contains(&accepted.len()), "{accepted:?}");
    s.key = Some(B.into());
    let r = s.post_json("/v1/jobs", &long).await;
    assert_eq!(r.status(), StatusCode::ACCEPTED, "B has a share of its own");
    let b_job: Value = r.json().await.expect("job");
    // The admin cancels everyone's.
    s.key = Some(ADMIN.into());
    for id in accepted
        .iter()
        .chain([&b_job["id"].as_str().unwrap_or("").to_string()])
    {
        assert_eq!(
            s.delete(&format!("/v1/jobs/{id}")).await.status(),
            StatusCode::ACCEPTED
        );
    }

    // Terrains: a key's bytes are its own share too.
    let hills = |width: u32| {
        json!({"synthetic": {"width": width, "height": width, "cell_size": 10,
                             "peaks": 3, "max_height": 100, "seed": 1}})
    };
    s.key = Some(A.into());
    assert_eq!(
        s.post_json("/v1/terrains", &hills(1000)).await.status(),
        StatusCode::CREATED
    );
    let full = problem(
        s.post_json("/v1/terrains", &hills(1000)).await,
        StatusCode::INSUFFICIENT_STORAGE,
    )
    .await;
    assert_eq!(full["limit"], "max_terrain_bytes_per_key", "{full}");
    assert!(
        full["detail"]
            .as_str()
            .unwrap_or("")
            .contains("this API key's"),
        "{full}"
    );
    // One larger than the whole share is invalid, not a full store.
    let huge = problem(
        s.post_json("/v1/terrains", &hills(2000)).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert_eq!(huge["limit"], "max_terrain_bytes_per_key", "{huge}");
    s.key = Some(B.into());
    assert_eq!(
        s.post_json("/v1/terrains", &hills(1000)).await.status(),
        StatusCode::CREATED
    );
}
