//! One suite, run against both stores: what a [`MemoryStore`] does, a
//! [`SqliteStore`] does the same (and keeps it across a reopen).

use super::*;
use crate::jobs::model::{RunInfo, StudyProgress};
use crate::optim::{AlgorithmSpec, Budget, NoObserver};
use crate::planning::plan::{plan, PlanResult, PlanSettings};
use crate::planning::presets::preset;
use crate::planning::study::{run_study, StudySpec};
use crate::planning::{Initialization, Planner, Scenario};
use std::path::PathBuf;
use std::sync::Arc;

/// A directory under the system's temp dir, removed on drop.
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> TempDir {
        use std::sync::atomic::{AtomicUsize, Ordering};
        static COUNT: AtomicUsize = AtomicUsize::new(0);
        let n = COUNT.fetch_add(1, Ordering::Relaxed);
        let dir =
            std::env::temp_dir().join(format!("ridgeline-store-{tag}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp dir");
        TempDir(dir)
    }

    pub fn path(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs `check` on a fresh store of each kind.
fn each_store(check: impl Fn(&dyn Store)) {
    check(&MemoryStore::default());
    let dir = TempDir::new("suite");
    let sqlite = SqliteStore::open(dir.path().join("nested/r.db")).expect("open");
    check(&sqlite);
}

fn recipe() -> JobRecipe {
    JobRecipe {
        scenario: preset("paper-s1").expect("preset").scenario,
    }
}

fn study_recipe() -> StudyRecipe {
    StudyRecipe {
        scenario: preset("paper-s2").expect("preset").scenario,
        algorithms: vec![
            AlgorithmSpec::default(),
            AlgorithmSpec::from_name("gwo").expect("gwo"),
        ],
        evaluations: Some(500),
        reference: "nqsma".into(),
    }
}

fn job(id: String, status: JobStatus) -> Job {
    let mut run = RunInfo {
        status,
        ..RunInfo::queued(id, None, "paper-s1".into(), "terrain-1".into())
    };
    if status.is_finished() {
        run.finish(status);
    }
    Job {
        run,
        algorithm: AlgorithmSpec::default(),
        progress: None,
        cancel_requested: false,
        stop_reason: None,
        error: None,
        result: None,
        scenario: None,
    }
}

fn study(id: String, status: JobStatus) -> Study {
    let mut run = RunInfo::queued(
        id,
        Some("cmp".into()),
        "paper-s2".into(),
        "builtin:paper".into(),
    );
    if status.is_finished() {
        run.finish(status);
    }
    Study {
        run,
        algorithms: vec!["nqsma".into(), "gwo".into()],
        runs: 2,
        progress: StudyProgress {
            completed_runs: 0,
            total_runs: 4,
        },
        cancel_requested: false,
        error: None,
        result: None,
    }
}

fn paper_problem(name: &str) -> Planner {
    let p = preset(name).expect("preset");
    let terrain = Arc::new(crate::terrain::builtin("paper").expect("paper"));
    Planner::new(Arc::new(
        Scenario::new(p.scenario, terrain).expect("scenario"),
    ))
    .expect("planner")
}

/// A real result, with an infinite cost written into it (the SPSO
/// profile's collision) to check non-finite values survive.
fn result() -> PlanResult {
    let settings = PlanSettings::job(AlgorithmSpec::default(), Budget::new(6, 3), 3);
    let mut r = plan(&paper_problem("paper-s1"), &settings, &mut NoObserver).expect("plan");
    r.convergence[0].best_cost = f64::INFINITY;
    r
}

fn ids(page: &Page<Job>) -> Vec<&str> {
    page.items.iter().map(|j| j.run.id.as_str()).collect()
}

fn cursor(page: &Page<Job>) -> Option<u64> {
    page.next_cursor.as_deref().and_then(|c| c.parse().ok())
}

#[test]
fn pages_newest_first_with_a_cursor_and_a_filter() {
    each_store(|store| {
        for i in 0..5 {
            let status = if i % 2 == 0 {
                JobStatus::Succeeded
            } else {
                JobStatus::Queued
            };
            store
                .insert_job(&mut |id| job(id, status), &recipe(), None)
                .expect("insert");
        }
        let first = store.list_jobs(None, None, 2).expect("list");
        assert_eq!(ids(&first), ["job-5", "job-4"]);
        let second = store.list_jobs(None, cursor(&first), 2).expect("list");
        assert_eq!(ids(&second), ["job-3", "job-2"]);
        let last = store.list_jobs(None, cursor(&second), 2).expect("list");
        assert_eq!(ids(&last), ["job-1"]);
        assert!(last.next_cursor.is_none());
        let done = store
            .list_jobs(Some(JobStatus::Succeeded), None, 10)
            .expect("list");
        assert_eq!(ids(&done), ["job-5", "job-3", "job-1"]);
        let exact = store
            .list_jobs(Some(JobStatus::Queued), None, 2)
            .expect("list");
        assert_eq!(ids(&exact), ["job-4", "job-2"]);
        assert!(exact.next_cursor.is_none());
        assert!(store.job("job-9").expect("read").is_none());
        assert!(store.job("jobs-1").expect("read").is_none());
    });
}

#[test]
fn studies_page_newest_first_without_their_tables() {
    let spec = StudySpec {
        algorithms: vec![AlgorithmSpec::default()],
        runs: 1,
        seed: 1,
        budget: Budget::new(5, 2),
        initialization: Initialization::Guided,
        polish: false,
    };
    let report = run_study(&paper_problem("paper-s2"), "paper-s2", &spec).expect("study");
    each_store(|store| {
        for i in 0..3 {
            let s = store
                .insert_study(
                    &mut |id| study(id, JobStatus::Queued),
                    &study_recipe(),
                    None,
                )
                .expect("insert");
            if i != 1 {
                store
                    .update_study(&s.run.id, &mut |st| {
                        st.run.finish(JobStatus::Succeeded);
                        st.result = Some(report.clone());
                    })
                    .expect("update");
            }
        }
        let study_ids = |page: &Page<Study>| -> Vec<String> {
            page.items.iter().map(|s| s.run.id.clone()).collect()
        };
        let first = store.list_studies(None, None, 2).expect("list");
        assert_eq!(study_ids(&first), ["study-3", "study-2"]);
        let cursor = first
            .next_cursor
            .as_deref()
            .map(|c| c.parse().expect("seq"));
        let rest = store.list_studies(None, cursor, 2).expect("list");
        assert_eq!(study_ids(&rest), ["study-1"]);
        assert!(rest.next_cursor.is_none());
        let done = store
            .list_studies(Some(JobStatus::Succeeded), None, 10)
            .expect("list");
        assert_eq!(study_ids(&done), ["study-3", "study-1"]);
        assert!(done.items.iter().all(|s| s.result.is_none()), "no tables");
        let kept = store.study("study-3").expect("read").expect("exists");
        assert!(kept.result.is_some(), "the table is still stored");
        assert_eq!(done.items[0], kept.summary());
    });
}

#[test]
fn every_record_round_trips() {
    each_store(|store| {
        let result = result();
        let made = store
            .insert_job(&mut |id| job(id, JobStatus::Queued), &recipe(), None)
            .expect("insert");
        let finished = store
            .update_job(&made.run.id, &mut |j| {
                j.run.start();
                j.run.finish(JobStatus::Succeeded);
                j.stop_reason = Some(result.stop_reason);
                j.result = Some(result.clone());
                j.run.label = Some("leg 3".into());
            })
            .expect("update")
            .expect("exists");
        assert_eq!(
            store.job(&made.run.id).expect("read"),
            Some(finished.clone())
        );
        let listed = store.list_jobs(None, None, 10).expect("list");
        assert_eq!(listed.items, vec![finished.summary()]);

        let s = store
            .insert_study(
                &mut |id| study(id, JobStatus::Queued),
                &study_recipe(),
                None,
            )
            .expect("insert");
        let spec = StudySpec {
            algorithms: vec![AlgorithmSpec::default()],
            runs: 2,
            seed: 1,
            budget: Budget::new(5, 2),
            initialization: Initialization::Guided,
            polish: false,
        };
        let report = run_study(&paper_problem("paper-s2"), "paper-s2", &spec).expect("study");
        let done = store
            .update_study(&s.run.id, &mut |st| {
                st.run.finish(JobStatus::Succeeded);
                st.progress.completed_runs = 2;
                st.result = Some(report.clone());
            })
            .expect("update")
            .expect("exists");
        assert_eq!(store.study(&s.run.id).expect("read"), Some(done));

        let grid = Arc::new(
            crate::terrain::flat(3, 2, 5.0, 1.5)
                .expect("flat")
                .rename("plain"),
        );
        let t = store
            .insert_terrain(&mut |id| TerrainRecord {
                id,
                builtin: false,
                created_at: "2026-01-01T00:00:00.000Z".into(),
                terrain: Arc::clone(&grid),
                geo: None,
            })
            .expect("insert");
        let back = store.terrain(&t.id).expect("read").expect("exists");
        assert_eq!(back.view(), t.view());
        assert_eq!(back.terrain.heights(), grid.heights());

        let key = KeyRecord {
            scope: KeyScope::Studies,
            key: "k-1".into(),
            fingerprint: "ab".repeat(32),
            resource: s.run.id.clone(),
            created_at: "2026-01-01T00:00:00.000Z".into(),
        };
        store.set_idempotency_key(&key).expect("key");
        assert_eq!(
            store
                .idempotency_key(KeyScope::Studies, "k-1")
                .expect("read"),
            Some(key)
        );
        assert_eq!(
            store.idempotency_key(KeyScope::Jobs, "k-1").expect("read"),
            None
        );
        assert!(store.is_ready());
    });
}

#[test]
fn a_submission_key_is_stored_with_what_it_made() {
    each_store(|store| {
        let key = KeyRecord {
            scope: KeyScope::Jobs,
            key: "retry-me".into(),
            fingerprint: "cd".repeat(32),
            resource: String::new(),
            created_at: crate::jobs::time::now_rfc3339(),
        };
        let made = store
            .insert_job(&mut |id| job(id, JobStatus::Queued), &recipe(), Some(&key))
            .expect("insert");
        let kept = store
            .idempotency_key(KeyScope::Jobs, "retry-me")
            .expect("read")
            .expect("kept");
        assert_eq!(kept.resource, made.run.id);
        assert_eq!(kept.fingerprint, key.fingerprint);
        let s = store
            .insert_study(
                &mut |id| study(id, JobStatus::Queued),
                &study_recipe(),
                Some(&KeyRecord {
                    scope: KeyScope::Studies,
                    ..key.clone()
                }),
            )
            .expect("insert");
        let kept = store
            .idempotency_key(KeyScope::Studies, "retry-me")
            .expect("read")
            .expect("kept");
        assert_eq!(kept.resource, s.run.id);
    });
}

#[test]
fn unfinished_work_comes_back_oldest_first_with_its_recipe() {
    each_store(|store| {
        for status in [JobStatus::Running, JobStatus::Succeeded, JobStatus::Queued] {
            store
                .insert_job(&mut |id| job(id, status), &recipe(), None)
                .expect("insert");
        }
        store
            .insert_study(
                &mut |id| study(id, JobStatus::Running),
                &study_recipe(),
                None,
            )
            .expect("insert");
        let jobs = store.unfinished_jobs().expect("jobs");
        let ids: Vec<&str> = jobs.iter().map(|(j, _)| j.run.id.as_str()).collect();
        assert_eq!(ids, ["job-1", "job-3"]);
        assert_eq!(jobs[0].1, recipe());
        let studies = store.unfinished_studies().expect("studies");
        assert_eq!(studies.len(), 1);
        assert_eq!(studies[0].1, study_recipe());
    });
}

#[test]
fn prunes_the_oldest_finished_and_the_expired() {
    each_store(|store| {
        for status in [
            JobStatus::Succeeded,
            JobStatus::Running,
            JobStatus::Failed,
            JobStatus::Cancelled,
            JobStatus::Succeeded,
        ] {
            store
                .insert_job(&mut |id| job(id, status), &recipe(), None)
                .expect("insert");
        }
        // job-5 finished long ago: time retention takes it, count keeps job-4.
        store
            .update_job("job-5", &mut |j| {
                j.run.timestamps.finished_at = Some("2000-01-01T00:00:00.000Z".into())
            })
            .expect("update");
        let key = |key: &str, id: &str, at: &str| KeyRecord {
            scope: KeyScope::Jobs,
            key: key.into(),
            fingerprint: "f".into(),
            resource: id.into(),
            created_at: at.into(),
        };
        let now = crate::jobs::time::now_rfc3339();
        store
            .set_idempotency_key(&key("a", "job-1", &now))
            .expect("key");
        store
            .set_idempotency_key(&key("b", "job-4", &now))
            .expect("key");
        store
            .set_idempotency_key(&key("old", "job-2", "2000-01-01T00:00:00.000Z"))
            .expect("key");
        let forgotten = store
            .prune(&Retention {
                keep: 1,
                finished_before: Some("2020-01-01T00:00:00.000Z".into()),
                keys_before: Some("2020-01-01T00:00:00.000Z".into()),
            })
            .expect("prune");
        assert_eq!(forgotten, 3);
        let left = store.list_jobs(None, None, 10).expect("list");
        assert_eq!(ids(&left), ["job-4", "job-2"]);
        assert!(store.job("job-1").expect("read").is_none());
        assert_eq!(
            store.idempotency_key(KeyScope::Jobs, "a").expect("read"),
            None
        );
        assert!(store
            .idempotency_key(KeyScope::Jobs, "b")
            .expect("read")
            .is_some());
        assert_eq!(
            store.idempotency_key(KeyScope::Jobs, "old").expect("read"),
            None
        );
        // Ids are never reused after pruning.
        let next = store
            .insert_job(&mut |id| job(id, JobStatus::Queued), &recipe(), None)
            .expect("insert");
        assert_eq!(next.run.id, "job-6");
    });
}

#[test]
fn terrains_in_use_or_built_in_stay() {
    each_store(|store| {
        let grid = Arc::new(crate::terrain::flat(3, 3, 1.0, 0.0).expect("flat"));
        let record = |id: String, builtin: bool| TerrainRecord {
            id,
            builtin,
            created_at: String::new(),
            terrain: Arc::clone(&grid),
            geo: None,
        };
        store
            .put_builtin_terrain(&record("builtin:flat".into(), true))
            .expect("builtin");
        let t = store
            .insert_terrain(&mut |id| record(id, false))
            .expect("insert");
        assert_eq!(t.id, "terrain-2");
        let mut running = job("x".into(), JobStatus::Running);
        running.run.terrain = t.id.clone();
        store
            .insert_job(
                &mut |id| Job {
                    run: RunInfo {
                        id,
                        ..running.run.clone()
                    },
                    ..running.clone()
                },
                &recipe(),
                None,
            )
            .expect("insert");
        assert_eq!(
            store.delete_terrain("builtin:flat"),
            Err(DeleteError::Builtin)
        );
        assert_eq!(
            store.delete_terrain("terrain-2"),
            Err(DeleteError::InUse("job-1".into()))
        );
        store
            .update_job("job-1", &mut |j| j.run.finish(JobStatus::Succeeded))
            .expect("update");
        assert_eq!(store.delete_terrain("terrain-2"), Ok(()));
        assert_eq!(
            store.delete_terrain("terrain-2"),
            Err(DeleteError::NotFound)
        );
        // A built-in registered again keeps its place.
        store
            .put_builtin_terrain(&record("builtin:flat".into(), true))
            .expect("builtin");
        let page = store.list_terrains(None, 10).expect("list");
        let listed: Vec<&str> = page.items.iter().map(|t| t.id.as_str()).collect();
        assert_eq!(listed, ["builtin:flat"]);
    });
}

fn webhook(id: &str) -> PendingWebhook {
    PendingWebhook {
        id: id.into(),
        url: "http://127.0.0.1:9/hook".into(),
        event: "job.succeeded".into(),
        body: format!("{{\"id\":\"{id}\"}}").into_bytes(),
        created_at: "2026-12-15T00:00:00Z".into(),
    }
}

#[test]
fn webhooks_wait_in_the_outbox_oldest_first() {
    each_store(|store| {
        for id in ["dlv_c", "dlv_a", "dlv_b"] {
            store.insert_webhook(&webhook(id)).expect("insert");
        }
        // The same delivery twice is kept once.
        store.insert_webhook(&webhook("dlv_a")).expect("again");
        assert_eq!(store.pending_webhook_count().expect("count"), 3);
        let first_two = store.pending_webhooks(2).expect("pending");
        assert_eq!(first_two, vec![webhook("dlv_c"), webhook("dlv_a")]);
        store.remove_webhook("dlv_a").expect("remove");
        store.remove_webhook("dlv_unknown").expect("remove unknown");
        let ids: Vec<String> = store
            .pending_webhooks(10)
            .expect("pending")
            .into_iter()
            .map(|w| w.id)
            .collect();
        assert_eq!(ids, ["dlv_c", "dlv_b"]);
        assert_eq!(store.pending_webhook_count().expect("count"), 2);
    });
}

#[test]
fn sqlite_migrates_a_version_1_file_to_the_outbox() {
    let dir = TempDir::new("migrate");
    let path = dir.path().join("r.db");
    drop(SqliteStore::open(&path).expect("open"));
    {
        // What the first schema looked like: no outbox.
        let conn = rusqlite::Connection::open(&path).expect("conn");
        conn.execute_batch("DROP TABLE webhooks; PRAGMA user_version = 1;")
            .expect("downgrade");
    }
    let store = SqliteStore::open(&path).expect("migrate");
    store.insert_webhook(&webhook("dlv_1")).expect("outbox");
    drop(store);
    let conn = rusqlite::Connection::open(&path).expect("conn");
    let version: i64 = conn
        .query_row("PRAGMA user_version", [], |row| row.get(0))
        .expect("version");
    assert_eq!(version, sqlite::SCHEMA_VERSION);
}

#[test]
fn sqlite_keeps_everything_across_a_reopen() {
    let dir = TempDir::new("reopen");
    let path = dir.path().join("r.db");
    let grid = Arc::new(crate::terrain::flat(4, 3, 2.0, 7.0).expect("flat"));
    {
        let store = SqliteStore::open(&path).expect("open");
        store
            .put_builtin_terrain(&TerrainRecord {
                id: "builtin:flat".into(),
                builtin: true,
                created_at: String::new(),
                terrain: Arc::clone(&grid),
                geo: None,
            })
            .expect("builtin");
        store
            .insert_terrain(&mut |id| TerrainRecord {
                id,
                builtin: false,
                created_at: "t".into(),
                terrain: Arc::clone(&grid),
                geo: None,
            })
            .expect("terrain");
        store
            .insert_job(&mut |id| job(id, JobStatus::Running), &recipe(), None)
            .expect("job");
        store.insert_webhook(&webhook("dlv_kept")).expect("webhook");
    }
    let store = SqliteStore::open(&path).expect("reopen");
    assert_eq!(
        store.pending_webhooks(10).expect("outbox"),
        vec![webhook("dlv_kept")]
    );
    assert_eq!(store.unfinished_jobs().expect("jobs").len(), 1);
    let t = store.terrain("terrain-2").expect("read").expect("kept");
    assert_eq!(t.terrain.heights(), grid.heights());
    // Built-ins are not kept (they come from the code) until registered again.
    assert!(store.terrain("builtin:flat").expect("read").is_none());
    let next = store
        .insert_job(&mut |id| job(id, JobStatus::Queued), &recipe(), None)
        .expect("job");
    assert_eq!(next.run.id, "job-2");
}

#[test]
fn sqlite_refuses_a_newer_schema_and_a_file_that_is_not_a_database() {
    let dir = TempDir::new("schema");
    let path = dir.path().join("r.db");
    drop(SqliteStore::open(&path).expect("open"));
    {
        let conn = rusqlite::Connection::open(&path).expect("conn");
        conn.pragma_update(None, "user_version", sqlite::SCHEMA_VERSION + 1)
            .expect("version");
    }
    let e = SqliteStore::open(&path).expect_err("newer schema");
    assert!(e.message.contains("newer"), "{e}");
    let junk = dir.path().join("junk.db");
    std::fs::write(&junk, vec![b'x'; 8192]).expect("junk");
    assert!(SqliteStore::open(&junk).is_err());
}
