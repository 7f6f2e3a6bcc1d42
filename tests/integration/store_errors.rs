//! A store that cannot read a record answers a problem, never a crash:
//! a job record corrupted on disk is a 500 `store-error` for that job (and
//! listings that include it), while the rest of the service goes on.

use crate::support::header;
use crate::support::process::{free_port, Service, TempDir};
use reqwest::StatusCode;
use serde_json::{json, Value};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_corrupt_record_is_a_500_problem_and_the_service_goes_on() {
    let dir = TempDir::new("store-errors");
    let db = dir.path().join("r.db");
    let service = Service::start(&db, free_port(), &[]).await;
    let body = json!({"scenario": "paper-s1", "population": 10, "iterations": 3});
    let broken = service.submit(&body, None).await;
    let fine = service.submit(&body, None).await;
    for id in [&broken, &fine] {
        service.wait_for(id, 60, |s| s == "succeeded").await;
    }
    {
        let conn = rusqlite::Connection::open(&db).expect("open");
        conn.busy_timeout(std::time::Duration::from_secs(5))
            .expect("timeout");
        conn.execute(
            "UPDATE runs SET record = 'not json' WHERE id = ?1",
            [&broken],
        )
        .expect("corrupt");
    }
    for path in [format!("/v1/jobs/{broken}"), "/v1/jobs".to_string()] {
        let r = service
            .client
            .get(service.url(&path))
            .send()
            .await
            .expect("GET");
        assert_eq!(r.status(), StatusCode::INTERNAL_SERVER_ERROR, "{path}");
        assert_eq!(header(&r, "content-type"), "application/problem+json");
        let problem: Value = r.json().await.expect("problem");
        assert_eq!(problem["type"], "urn:ridgeline:problem:store-error");
    }
    let job = service.get_json(&format!("/v1/jobs/{fine}")).await;
    assert_eq!(job["status"], "succeeded");
    let again = service.submit(&body, None).await;
    service.wait_for(&again, 60, |s| s == "succeeded").await;
    assert_eq!(
        service
            .client
            .get(service.url("/readyz"))
            .send()
            .await
            .expect("GET")
            .status(),
        StatusCode::OK
    );
    service.kill();
}

/// A job finishing while another connection holds the SQLite file's write
/// lock (as a full disk or a lost database would refuse the write): the
/// finish is retried until the store takes it, /readyz says 503 while it
/// cannot, and the job ends `succeeded` with the uninterrupted result, not
/// stranded `running`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_finish_the_store_refuses_is_written_once_it_can_be() {
    use crate::support::process::{assert_same_result, expected, job_body};
    let dir = TempDir::new("store-refuses");
    let db = dir.path().join("r.db");
    let service = Service::start(&db, free_port(), &[]).await;
    let id = service.submit(&job_body(41, "gwo", 1200), None).await;
    service.wait_for(&id, 60, |s| s == "running").await;
    // Hold the write lock for longer than the store's 5 s busy timeout.
    let path = db.clone();
    let (locked_tx, locked_rx) = std::sync::mpsc::channel();
    let (release_tx, release_rx) = std::sync::mpsc::channel::<()>();
    let holder = std::thread::spawn(move || {
        let conn = rusqlite::Connection::open(&path).expect("open");
        conn.execute_batch("BEGIN IMMEDIATE").expect("lock");
        locked_tx.send(()).expect("tell");
        let _ = release_rx.recv();
        conn.execute_batch("COMMIT").expect("unlock");
    });
    locked_rx.recv().expect("locked");
    let ready = |service: &Service| {
        let url = service.url("/readyz");
        let client = service.client.clone();
        async move { client.get(url).send().await.expect("GET").status() }
    };
    let until = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while ready(&service).await != StatusCode::SERVICE_UNAVAILABLE {
        assert!(
            std::time::Instant::now() < until,
            "the refused write never showed in /readyz"
        );
        tokio::time::sleep(std::time::Duration::from_millis(100)).await;
    }
    let job = service.get_json(&format!("/v1/jobs/{id}")).await;
    assert_eq!(job["status"], "running", "{job}");
    release_tx.send(()).expect("release");
    holder.join().expect("holder");
    let job = service.wait_for(&id, 60, |s| s == "succeeded").await;
    let want = tokio::task::spawn_blocking(|| expected(41, "gwo", 1200))
        .await
        .expect("library run");
    assert_same_result(&job, &want);
    assert_eq!(ready(&service).await, StatusCode::OK);
    service.kill();
}
