//! What job and study documents carry and how they travel, over a real
//! socket: the convergence curve only when asked, thinned curves,
//! compressed responses, CORS only when configured, and a study's event
//! stream with its resumption.

use crate::support::server::{small_config, start, Server};
use reqwest::StatusCode;
use serde_json::{json, Value};
use std::io::Read;
use std::time::Duration;

async fn problem(r: reqwest::Response, status: StatusCode) -> Value {
    assert_eq!(r.status(), status);
    r.json().await.expect("problem json")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_document_leaves_the_curve_out_unless_asked() {
    let s = start(small_config()).await;
    let job = s
        .run_job(&json!({"scenario": "paper-s1", "population": 10, "iterations": 40, "seed": 5}))
        .await;
    let id = job["id"].as_str().expect("id");
    assert_eq!(job["status"], "succeeded");
    assert!(job["result"]["path"].is_array());
    assert!(job["result"].get("convergence").is_none(), "{job}");

    let full = s
        .get_json(&format!("/v1/jobs/{id}?include=convergence"))
        .await;
    let curve = full["result"]["convergence"].as_array().expect("curve");
    assert_eq!(curve.len(), 41);
    // The rest of the document is the same.
    let mut without = full.clone();
    without["result"]
        .as_object_mut()
        .expect("result")
        .remove("convergence");
    assert_eq!(without, job);

    let r = s.get(&format!("/v1/jobs/{id}?include=everything")).await;
    let p = problem(r, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(p["errors"][0]["pointer"], "include", "{p}");

    // Thinned on request: the first and the last point always among them.
    let thin = s
        .get_json(&format!("/v1/jobs/{id}/convergence?points=5"))
        .await;
    let points = thin["convergence"].as_array().expect("points");
    let iterations: Vec<u64> = points
        .iter()
        .map(|p| p["iteration"].as_u64().expect("iteration"))
        .collect();
    assert_eq!(iterations, [0, 10, 20, 30, 40]);
    assert_eq!(points[4], curve[40]);
    let all = s
        .get_json(&format!("/v1/jobs/{id}/convergence?points=1000"))
        .await;
    assert_eq!(all["convergence"].as_array().map(Vec::len), Some(41));
    for bad in ["1", "0", "1000001"] {
        let r = s
            .get(&format!("/v1/jobs/{id}/convergence?points={bad}"))
            .await;
        let p = problem(r, StatusCode::UNPROCESSABLE_ENTITY).await;
        assert_eq!(p["errors"][0]["pointer"], "points", "{p}");
    }
}

async fn get_encoded(s: &Server, path: &str, encoding: &str) -> reqwest::Response {
    s.client
        .get(s.url(path))
        .header("accept-encoding", encoding)
        .send()
        .await
        .expect("GET")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn responses_are_compressed_when_the_client_accepts_it() {
    let s = start(small_config()).await;
    let plain = s.get("/openapi.json").await;
    assert!(plain.headers().get("content-encoding").is_none());
    let plain = plain.bytes().await.expect("body");

    let gzip = get_encoded(&s, "/openapi.json", "gzip").await;
    assert_eq!(gzip.headers()["content-encoding"], "gzip");
    let packed = gzip.bytes().await.expect("body");
    let mut unpacked = Vec::new();
    flate2::read::GzDecoder::new(&packed[..])
        .read_to_end(&mut unpacked)
        .expect("gzip");
    assert_eq!(unpacked, plain);
    assert!(
        packed.len() * 4 < plain.len(),
        "{} of {}",
        packed.len(),
        plain.len()
    );

    let zstd = get_encoded(&s, "/openapi.json", "zstd").await;
    assert_eq!(zstd.headers()["content-encoding"], "zstd");
    let packed = zstd.bytes().await.expect("body");
    assert_eq!(zstd::decode_all(&packed[..]).expect("zstd"), plain);

    // Event streams are never compressed: a compressor would hold events back.
    let job = s
        .accepted(
            "/v1/jobs",
            &json!({"scenario": "paper-s1", "population": 10, "iterations": 5}),
        )
        .await;
    let id = job["id"].as_str().expect("id");
    let events = get_encoded(&s, &format!("/v1/jobs/{id}/events"), "gzip").await;
    assert_eq!(events.status(), StatusCode::OK);
    assert!(events.headers().get("content-encoding").is_none());
    let text = events.text().await.expect("events");
    assert!(text.contains("event: status"), "{text}");
}

async fn preflight(s: &Server, origin: &str) -> reqwest::Response {
    s.client
        .request(reqwest::Method::OPTIONS, s.url("/v1/jobs"))
        .header("origin", origin)
        .header("access-control-request-method", "POST")
        .header(
            "access-control-request-headers",
            "content-type,idempotency-key",
        )
        .send()
        .await
        .expect("OPTIONS")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cross_origin_requests_are_answered_only_for_listed_origins() {
    let closed = start(small_config()).await;
    let r = closed
        .client
        .get(closed.url("/v1/jobs"))
        .header("origin", "https://fleet.example.com")
        .send()
        .await
        .expect("GET");
    assert_eq!(r.status(), StatusCode::OK);
    assert!(r.headers().get("access-control-allow-origin").is_none());

    let mut config = small_config();
    config.server.cors_origins = vec!["https://fleet.example.com".into()];
    let open = start(config).await;
    let r = preflight(&open, "https://fleet.example.com").await;
    assert!(r.status().is_success(), "{}", r.status());
    assert_eq!(
        r.headers()["access-control-allow-origin"],
        "https://fleet.example.com"
    );
    let allowed = r.headers()["access-control-allow-headers"]
        .to_str()
        .expect("header")
        .to_ascii_lowercase();
    assert!(allowed.contains("idempotency-key"), "{allowed}");
    let r = open
        .client
        .get(open.url("/v1/jobs"))
        .header("origin", "https://fleet.example.com")
        .send()
        .await
        .expect("GET");
    assert_eq!(
        r.headers()["access-control-allow-origin"],
        "https://fleet.example.com"
    );
    let r = preflight(&open, "https://elsewhere.example.com").await;
    assert!(r.headers().get("access-control-allow-origin").is_none());
}

async fn stream(
    s: &Server,
    path: &str,
    last_event_id: Option<&str>,
) -> Vec<(String, String, Value)> {
    let mut request = s.client.get(s.url(path));
    if let Some(id) = last_event_id {
        request = request.header("last-event-id", id);
    }
    let r = request.send().await.expect("GET");
    assert_eq!(r.status(), StatusCode::OK);
    assert_eq!(r.headers()["x-accel-buffering"], "no");
    let text = tokio::time::timeout(Duration::from_secs(120), r.text())
        .await
        .expect("the stream ends within 120 s")
        .expect("body");
    crate::support::sse::with_ids(&text)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_study_event_stream_reports_runs_and_resumes_after_its_last_event_id() {
    let s = start(small_config()).await;
    let study = s
        .accepted(
            "/v1/studies",
            &json!({"scenario": "paper-s1", "algorithms": ["gwo", "woa"], "runs": 3,
                    "population": 30, "iterations": 4000, "seed": 2}),
        )
        .await;
    let id = study["id"].as_str().expect("id");
    let path = format!("/v1/studies/{id}/events");
    let whole = stream(&s, &path, None).await;

    let (kind, first_id, first) = &whole[0];
    assert_eq!(kind, "status");
    assert_eq!(first["id"], id);
    assert!(
        first.get("result").is_none(),
        "status events carry no table"
    );
    assert_ne!(
        first_id, "succeeded",
        "the study ended before its stream began"
    );
    let (kind, last_id, last) = whole.last().expect("events");
    assert_eq!((kind.as_str(), last_id.as_str()), ("status", "succeeded"));
    assert_eq!(last["status"], "succeeded");

    let progress: Vec<&Value> = whole
        .iter()
        .filter(|(kind, _, _)| kind == "progress")
        .map(|(_, _, data)| data)
        .collect();
    assert!(!progress.is_empty(), "{whole:?}");
    // Each progress event has more runs done than the one before, and the
    // last one before the end has them all.
    let done: Vec<u64> = progress
        .iter()
        .map(|p| p["completed_runs"].as_u64().expect("completed"))
        .collect();
    assert!(done.windows(2).all(|w| w[0] < w[1]), "{done:?}");
    let final_progress = progress.last().expect("progress");
    assert_eq!(final_progress["completed_runs"], 6);
    assert_eq!(final_progress["total_runs"], 6);
    let algorithms = final_progress["algorithms"].as_array().expect("algorithms");
    let names: Vec<&str> = algorithms
        .iter()
        .map(|a| a["algorithm"].as_str().expect("name"))
        .collect();
    assert_eq!(names, ["gwo", "woa"]);
    for a in algorithms {
        assert_eq!(
            (a["completed_runs"].as_u64(), a["runs"].as_u64()),
            (Some(3), Some(3))
        );
        assert!(a["best_cost"].as_f64().is_some_and(f64::is_finite), "{a}");
    }
    for (kind, id, data) in &whole {
        if kind == "progress" {
            assert_eq!(*id, format!("running-{}", data["completed_runs"]));
        }
    }

    // Resumed from an early progress id: the rest of the runs, then the end.
    let resumed = stream(&s, &path, Some("running-0")).await;
    let kinds: Vec<&str> = resumed.iter().map(|(k, _, _)| k.as_str()).collect();
    assert_eq!(kinds, ["progress", "status"], "{resumed:?}");
    assert_eq!(resumed[0].2["completed_runs"], 6);
    // Resumed from the end: nothing left. An id this API never sends: the end.
    assert!(stream(&s, &path, Some("succeeded")).await.is_empty());
    let fresh = stream(&s, &path, Some("null")).await;
    assert_eq!(fresh.len(), 1, "{fresh:?}");
    assert_eq!(fresh[0].1, "succeeded");

    let r = s
        .get("/v1/studies/study-0193d5e2-4b7a-7c1e-9f3a-2d6b8e0c4a52/events")
        .await;
    assert_eq!(r.status(), StatusCode::NOT_FOUND);
}
