//! Real `ridgeline serve` processes sharing one PostgreSQL database: they
//! share its queue (each run claimed by one replica), a replica killed
//! with SIGKILL loses its runs to the others once its lease expires, and
//! a cancellation or an event stream works through any replica.

use crate::support::postgres::TestDatabase;
use crate::support::process::{
    assert_same_result, expected, free_port, job_body, Service, TempDir, QUICK,
};
use reqwest::StatusCode;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::ffi::OsStr;
use std::time::{Duration, Instant};

/// Short, so a killed replica's runs move on within seconds.
const LEASE_SECONDS: &str = "3";

async fn replica(db: &TestDatabase, dir: &TempDir, name: &str) -> Service {
    let store: [&OsStr; 4] = [
        "--store".as_ref(),
        "postgres".as_ref(),
        "--database-url".as_ref(),
        db.url().as_ref(),
    ];
    let log = dir.path().join(format!("{name}.log"));
    Service::start_with(
        &store,
        &log,
        free_port(),
        &[
            "--replica-id",
            name,
            "--lease-seconds",
            LEASE_SECONDS,
            // Room for a job that runs until it is cancelled.
            "--max-evaluations",
            "100000000",
        ],
    )
    .await
}

/// Every job of the first page of `/v1/jobs`, by id.
async fn jobs_by_id(service: &Service) -> BTreeMap<String, Value> {
    let page = service.get_json("/v1/jobs?limit=100").await;
    page["items"]
        .as_array()
        .expect("items")
        .iter()
        .map(|j| (j["id"].as_str().expect("id").to_string(), j.clone()))
        .collect()
}

/// Sends `kill SIGNAL` to a replica's process.
fn signal(service: &Service, signal: &str) {
    let status = std::process::Command::new("kill")
        .args([signal, &service.child.id().to_string()])
        .status()
        .expect("kill");
    assert!(status.success(), "kill {signal}");
}

fn study_body() -> Value {
    json!({"scenario": "paper-s1", "algorithms": ["gwo", "woa"], "runs": 3,
           "population": 20, "iterations": 60, "seed": 7})
}

/// The study of [`study_body`] on one machine, through the library.
fn expected_study() -> ridgeline::planning::StudyReport {
    study_on_one_machine(3, 20, 60, ridgeline::planning::Symmetry::identity_only())
}

/// The table `rows` of a study's JSON is `want`'s, but for wall times.
fn assert_same_table(rows: &Value, want: &ridgeline::planning::StudyReport) {
    let rows = rows.as_array().expect("rows");
    assert_eq!(rows.len(), want.algorithms.len());
    for (row, want) in rows.iter().zip(&want.algorithms) {
        // Everything but the wall time, which no two machines share.
        let mut want = serde_json::to_value(want).expect("json");
        let mut row = row.clone();
        for v in [&mut want, &mut row] {
            v.as_object_mut().expect("row").remove("mean_seconds");
        }
        assert_eq!(row, want, "the study's table is the one-machine table");
    }
}

/// A study of gwo and woa on paper-s1, seed 7, through the library.
fn study_on_one_machine(
    runs: usize,
    population: usize,
    iterations: usize,
    symmetries: Vec<ridgeline::planning::Symmetry>,
) -> ridgeline::planning::StudyReport {
    use ridgeline::optim::{AlgorithmSpec, Budget};
    let p = ridgeline::planning::preset("paper-s1").expect("preset");
    let terrain = ridgeline::terrain::builtin("paper").expect("terrain");
    let planner = ridgeline::planning::Planner::new(std::sync::Arc::new(
        ridgeline::planning::Scenario::new(p.scenario, std::sync::Arc::new(terrain))
            .expect("scenario"),
    ))
    .expect("planner");
    let spec = ridgeline::planning::StudySpec {
        algorithms: vec![
            AlgorithmSpec::from_name("gwo").expect("gwo"),
            AlgorithmSpec::from_name("woa").expect("woa"),
        ],
        runs,
        seed: 7,
        // The service's default: equal evaluations, what the iterations
        // nominally buy, with as many iterations as that at most.
        budget: {
            let evaluations = (population * (iterations + 1)) as u64;
            Budget::new(population, evaluations as usize).with_max_evaluations(evaluations)
        },
        initialization: ridgeline::planning::Initialization::Guided,
        polish: false,
        guided_share: ridgeline::planning::GUIDED_SHARE,
        symmetries,
        budgets: Vec::new(),
        instances: Vec::new(),
    };
    let mut report = ridgeline::planning::run_study(&planner, "paper-s1", &spec).expect("study");
    report.compare_with("gwo").expect("reference");
    report
}

/// Three replicas take 60 jobs and a study; one is SIGKILLed while it runs
/// some of them. Every job succeeds once, with the result an uninterrupted
/// run gives, and the study's table is the one-machine table.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn three_replicas_share_the_queue_and_a_killed_one_loses_nothing() {
    let db = TestDatabase::new();
    let dir = TempDir::new("replicas-kill");
    let a = replica(&db, &dir, "a").await;
    let b = replica(&db, &dir, "b").await;
    let c = replica(&db, &dir, "c").await;
    let mut submitted = Vec::new();
    let study = {
        let r = b.post("/v1/studies", &study_body(), None).await;
        assert_eq!(r.status(), StatusCode::ACCEPTED);
        let study: Value = r.json().await.expect("json");
        study["id"].as_str().expect("id").to_string()
    };
    for seed in 0..60u64 {
        let to = [&a, &b, &c][seed as usize % 3];
        let id = to.submit(&job_body(seed, "gwo", QUICK), None).await;
        submitted.push((seed, id));
    }
    // Kill b while it holds at least one running job: frozen first
    // (SIGSTOP), so the jobs it holds cannot end between the look and the kill.
    let until = Instant::now() + Duration::from_secs(120);
    let held_by_b = loop {
        signal(&b, "-STOP");
        let held: Vec<String> = jobs_by_id(&a)
            .await
            .into_iter()
            .filter(|(_, j)| j["status"] == "running" && j["lease"]["replica"] == "b")
            .map(|(id, _)| id)
            .collect();
        if !held.is_empty() {
            break held;
        }
        signal(&b, "-CONT");
        assert!(Instant::now() < until, "b never ran a job");
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    b.kill();

    for (_, id) in &submitted {
        a.wait_for(id, 300, |s| s == "succeeded").await;
    }
    let done = c
        .poll(&format!("/v1/studies/{study}"), 300, |s| s == "succeeded")
        .await;
    let jobs = jobs_by_id(&c).await;
    assert_eq!(jobs.len(), 60, "each job once");
    for (seed, id) in &submitted {
        let job = c
            .get_json(&format!("/v1/jobs/{id}?include=convergence"))
            .await;
        assert_eq!(job["status"], "succeeded");
        assert!(job.get("lease").is_none(), "a finished run holds no lease");
        let want = tokio::task::spawn_blocking({
            let seed = *seed;
            move || expected(seed, "gwo", QUICK)
        })
        .await
        .expect("library run");
        assert_same_result(&job, &want);
        // Run again from scratch if b was running it, else run once.
        let runs = if held_by_b.contains(id) { 2 } else { 1 };
        assert_eq!(job["attempts"], runs, "{id}");
    }
    let want = tokio::task::spawn_blocking(expected_study)
        .await
        .expect("library study");
    assert_same_table(&done["result"]["algorithms"], &want);
    a.kill();
    c.kill();
}

/// The replicas that run a run of a study at some moment until the study
/// ends, read from the database every few milliseconds.
fn replicas_running_runs_of(url: &str, study: &str) -> std::collections::BTreeSet<String> {
    let mut client = postgres::Client::connect(url, postgres::NoTls).expect("connect");
    let mut seen = std::collections::BTreeSet::new();
    let until = Instant::now() + Duration::from_secs(300);
    loop {
        let rows = client
            .query(
                "SELECT record::json->'lease'->>'replica' FROM runs
                 WHERE study = $1 AND status = 'running'",
                &[&study],
            )
            .expect("runs");
        seen.extend(rows.iter().filter_map(|r| r.get::<_, Option<String>>(0)));
        let ended: bool = client
            .query_one(
                "SELECT status NOT IN ('queued', 'running') FROM runs WHERE id = $1",
                &[&study],
            )
            .expect("study")
            .get(0);
        if ended {
            return seen;
        }
        assert!(Instant::now() < until, "the study never ended");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// A study's runs are units of work of their own: two replicas run runs of
/// one study, each in its frame, and it ends with the one-machine table.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_studys_runs_spread_over_the_replicas() {
    let db = TestDatabase::new();
    let dir = TempDir::new("replicas-study");
    let a = replica(&db, &dir, "a").await;
    let b = replica(&db, &dir, "b").await;
    let body = json!({"scenario": "paper-s1", "algorithms": ["gwo", "woa"], "runs": 4,
                      "population": 30, "iterations": 300, "seed": 7,
                      "symmetries": ["identity", "mirror_x", "transpose", "rot270"]});
    let r = a.post("/v1/studies", &body, None).await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let study: Value = r.json().await.expect("json");
    let id = study["id"].as_str().expect("id").to_string();
    let seen = tokio::task::spawn_blocking({
        let (url, id) = (db.url().to_string(), id.clone());
        move || replicas_running_runs_of(&url, &id)
    })
    .await
    .expect("watch");
    assert_eq!(
        seen.into_iter().collect::<Vec<_>>(),
        ["a", "b"],
        "both replicas ran runs of the study"
    );
    let done = b
        .poll(&format!("/v1/studies/{id}"), 60, |s| s == "succeeded")
        .await;
    assert_eq!(done["progress"]["completed_runs"], 8, "{done}");
    let jobs = a.get_json("/v1/jobs").await;
    assert_eq!(
        jobs["items"],
        json!([]),
        "a study's runs are not listed as jobs"
    );
    let want = tokio::task::spawn_blocking(|| {
        use ridgeline::planning::Symmetry::*;
        study_on_one_machine(4, 30, 300, vec![Identity, MirrorX, Transpose, Rot270])
    })
    .await
    .expect("library study");
    assert_same_table(&done["result"]["algorithms"], &want);
    assert_eq!(
        done["result"]["symmetries"],
        json!(["identity", "mirror_x", "transpose", "rot270"])
    );
    a.kill();
    b.kill();
}

/// A job runs on one replica; an event stream opened on a second follows
/// it, and a DELETE sent to the third stops it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_is_followed_and_cancelled_through_other_replicas() {
    let db = TestDatabase::new();
    let dir = TempDir::new("replicas-cancel");
    let replicas = [
        replica(&db, &dir, "a").await,
        replica(&db, &dir, "b").await,
        replica(&db, &dir, "c").await,
    ];
    let id = replicas[0]
        .submit(&job_body(3, "nqsma", 1_000_000), None)
        .await;
    let running = replicas[0].wait_for(&id, 60, |s| s == "running").await;
    let owner = running["lease"]["replica"]
        .as_str()
        .expect("a running job names its replica")
        .to_string();
    let others: Vec<&Service> = ["a", "b", "c"]
        .iter()
        .zip(&replicas)
        .filter(|(name, _)| **name != owner)
        .map(|(_, s)| s)
        .collect();
    let (watcher, canceller) = (others[0], others[1]);

    let mut events = watcher
        .client
        .get(watcher.url(&format!("/v1/jobs/{id}/events")))
        .timeout(Duration::from_secs(120))
        .send()
        .await
        .expect("event stream");
    assert_eq!(events.status(), StatusCode::OK);
    let mut text = String::new();
    // Progress the owner wrote, read through the watcher.
    let until = Instant::now() + Duration::from_secs(30);
    while text.matches("event: progress").count() < 2 {
        assert!(Instant::now() < until, "no progress through {text}");
        let chunk = events.chunk().await.expect("chunk").expect("open stream");
        text.push_str(&String::from_utf8_lossy(&chunk));
    }

    let r = canceller
        .client
        .delete(canceller.url(&format!("/v1/jobs/{id}")))
        .send()
        .await
        .expect("delete");
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    while let Some(chunk) = events.chunk().await.expect("chunk") {
        text.push_str(&String::from_utf8_lossy(&chunk));
    }
    let last_status = text
        .split("\n\n")
        .filter(|e| e.contains("event: status"))
        .last()
        .expect("a final status event")
        .to_string();
    assert!(last_status.contains("\"cancelled\""), "{last_status}");
    let job = canceller.get_json(&format!("/v1/jobs/{id}")).await;
    assert_eq!(job["status"], "cancelled");
    assert_eq!(job["stop_reason"], "cancelled");
    assert!(job["result"]["path"].is_array(), "keeps its best path");
    for s in replicas {
        s.kill();
    }
}

/// The same keyed request sent to three replicas at once makes one job,
/// and every replica answers with it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_idempotency_key_is_one_job_across_replicas() {
    let db = TestDatabase::new();
    let dir = TempDir::new("replicas-key");
    let a = replica(&db, &dir, "a").await;
    let b = replica(&db, &dir, "b").await;
    let c = replica(&db, &dir, "c").await;
    let body = job_body(11, "gwo", 50);
    for round in 0..5 {
        let key = format!("same-{round}");
        let (ra, rb, rc) = tokio::join!(
            a.post("/v1/jobs", &body, Some(&key)),
            b.post("/v1/jobs", &body, Some(&key)),
            c.post("/v1/jobs", &body, Some(&key)),
        );
        let locations: BTreeMap<String, u16> = [ra, rb, rc]
            .iter()
            .map(|r| (crate::support::header(r, "location"), r.status().as_u16()))
            .collect();
        assert_eq!(locations.len(), 1, "one job for {key}: {locations:?}");
    }
    assert_eq!(jobs_by_id(&a).await.len(), 5);
    for s in [a, b, c] {
        s.kill();
    }
}
