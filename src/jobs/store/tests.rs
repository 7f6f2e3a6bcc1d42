//! One suite, run against every store: what a [`MemoryStore`] does, a
//! [`SqliteStore`] and a [`PgStore`] do the same (and keep it across a
//! reopen). The PostgreSQL runs need a server (see `test_db`).

use super::test_db::TestDatabase;
use super::*;
use crate::jobs::ids::{JobId, StudyId, TerrainId, Token};
use crate::jobs::model::{RunInfo, Study, StudyProgress};
use crate::jobs::owner::Owner;
use crate::jobs::run::{Run, RunId, RunKind};
use crate::jobs::time::Timestamp;
use crate::optim::{AlgorithmSpec, Budget, NoObserver};
use crate::planning::{
    plan, preset, run_study, Initialization, PlanResult, PlanSettings, Planner, Scenario, StudySpec,
};
use crate::terrain::Terrain;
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

/// Runs `check` on a fresh store of each kind (PostgreSQL on a database
/// of its own); a failure's output names the store.
fn each_store(check: impl Fn(&dyn Store)) {
    eprintln!("store: memory");
    check(&MemoryStore::default());
    eprintln!("store: sqlite");
    let dir = TempDir::new("suite");
    let sqlite = SqliteStore::open(dir.path().join("nested/r.db")).expect("open");
    check(&sqlite);
    eprintln!("store: postgres");
    let db = TestDatabase::new();
    let pg = db.open();
    check(&pg);
}

/// Queued and running runs of `kind` with their results and recipes,
/// oldest first: what a restart finds.
fn unfinished(store: &dyn Store, kind: RunKind) -> StoreResult<Vec<(Run, Recipe)>> {
    let mut found = Vec::new();
    for listed in store
        .list_runs(kind, None, None, None, 1000)?
        .items
        .into_iter()
        .rev()
    {
        if listed.info().status.is_finished() {
            continue;
        }
        let id = listed.id();
        found.push((
            store.run(id)?.expect("listed"),
            store.recipe(id)?.expect("recipe"),
        ));
    }
    Ok(found)
}

/// [`unfinished`] plan jobs, as jobs.
fn unfinished_jobs(store: &dyn Store) -> StoreResult<Vec<(Job, JobRecipe)>> {
    Ok(unfinished(store, RunKind::Plan)?
        .into_iter()
        .map(|(run, recipe)| {
            (
                run.into_job().expect("a job"),
                recipe.into_job().expect("a job's"),
            )
        })
        .collect())
}

/// [`unfinished`] studies, as studies.
fn unfinished_studies(store: &dyn Store) -> StoreResult<Vec<(Study, StudyRecipe)>> {
    Ok(unfinished(store, RunKind::Study)?
        .into_iter()
        .map(|(run, recipe)| {
            (
                run.into_study().expect("a study"),
                recipe.into_study().expect("a study's"),
            )
        })
        .collect())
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
        symmetries: crate::planning::Symmetry::identity_only(),
        budgets: Vec::new(),
        instances: Vec::new(),
    }
}

fn job(id: JobId, status: JobStatus) -> Job {
    let mut run = RunInfo {
        status,
        ..RunInfo::queued(None, "paper-s1".into(), TerrainId::User(Token::Serial(1)))
    };
    if status.is_finished() {
        run.finish(status);
    }
    Job::new(id, run, AlgorithmSpec::default())
}

fn study(id: StudyId, status: JobStatus) -> Study {
    let mut run = RunInfo::queued(
        Some("cmp".into()),
        "paper-s2".into(),
        TerrainId::builtin("paper"),
    );
    if status.is_finished() {
        run.finish(status);
    }
    Study {
        id,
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

fn ids(page: &Page<Job>) -> Vec<String> {
    page.items.iter().map(|j| j.id.to_string()).collect()
}

/// The instant `text` writes.
fn at(text: &str) -> Timestamp {
    text.parse().expect("an RFC 3339 instant")
}

/// The ids `made` holds at positions `at`, as written.
fn pick(made: &[String], at: &[usize]) -> Vec<String> {
    at.iter().map(|&i| made[i].clone()).collect()
}

/// A study of [`study_recipe`], queued in `store`.
fn queue_study(store: &dyn Store) -> Study {
    store
        .insert_study(
            &mut |id| study(id, JobStatus::Queued),
            &study_recipe(),
            None,
        )
        .expect("study")
}

/// A study id no store has made.
fn unknown_study() -> StudyId {
    "study-0193d5e2-0000-7000-8000-000000000999"
        .parse()
        .expect("a study id")
}

fn unknown_job() -> JobId {
    JobId::fresh()
}

/// The sequence number of the newest job (of two or more): the cursor
/// after a page of one.
fn newest_seq(store: &dyn Store) -> u64 {
    let page = store.list_jobs(None, None, None, 1).expect("list");
    cursor(&page).expect("two jobs or more")
}

fn cursor(page: &Page<Job>) -> Option<u64> {
    page.next_cursor.as_deref().and_then(|c| c.parse().ok())
}

#[test]
fn pages_newest_first_with_a_cursor_and_a_filter() {
    each_store(|store| {
        let mut made = Vec::new();
        for i in 0..5 {
            let status = if i % 2 == 0 {
                JobStatus::Succeeded
            } else {
                JobStatus::Queued
            };
            let job = store
                .insert_job(&mut |id| job(id, status), &recipe(), None)
                .expect("insert");
            made.push(job.id.to_string());
        }
        let first = store.list_jobs(None, None, None, 2).expect("list");
        assert_eq!(ids(&first), pick(&made, &[4, 3]));
        let second = store
            .list_jobs(None, None, cursor(&first), 2)
            .expect("list");
        assert_eq!(ids(&second), pick(&made, &[2, 1]));
        let last = store
            .list_jobs(None, None, cursor(&second), 2)
            .expect("list");
        assert_eq!(ids(&last), pick(&made, &[0]));
        assert!(last.next_cursor.is_none());
        let done = store
            .list_jobs(Some(JobStatus::Succeeded), None, None, 10)
            .expect("list");
        assert_eq!(ids(&done), pick(&made, &[4, 2, 0]));
        let exact = store
            .list_jobs(Some(JobStatus::Queued), None, None, 2)
            .expect("list");
        assert_eq!(ids(&exact), pick(&made, &[3, 1]));
        assert!(exact.next_cursor.is_none());
        assert!(store.job(unknown_job()).expect("read").is_none());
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
        guided_share: crate::planning::GUIDED_SHARE,
        symmetries: crate::planning::Symmetry::identity_only(),
        budgets: Vec::new(),
        instances: Vec::new(),
    };
    let report = run_study(&paper_problem("paper-s2"), "paper-s2", &spec).expect("study");
    each_store(|store| {
        let mut made = Vec::new();
        for i in 0..3 {
            let s = store
                .insert_study(
                    &mut |id| study(id, JobStatus::Queued),
                    &study_recipe(),
                    None,
                )
                .expect("insert");
            made.push(s.id);
            if i != 1 {
                store
                    .update_study(s.id, &mut |st| {
                        st.run.finish(JobStatus::Succeeded);
                        st.result = Some(report.clone());
                    })
                    .expect("update");
            }
        }
        let study_ids = |page: &Page<Study>| -> Vec<String> {
            page.items.iter().map(|s| s.id.to_string()).collect()
        };
        let first = store.list_studies(None, None, None, 2).expect("list");
        let names: Vec<String> = made.iter().map(StudyId::to_string).collect();
        assert_eq!(study_ids(&first), pick(&names, &[2, 1]));
        let cursor = first
            .next_cursor
            .as_deref()
            .map(|c| c.parse().expect("seq"));
        let rest = store.list_studies(None, None, cursor, 2).expect("list");
        assert_eq!(study_ids(&rest), pick(&names, &[0]));
        assert!(rest.next_cursor.is_none());
        let done = store
            .list_studies(Some(JobStatus::Succeeded), None, None, 10)
            .expect("list");
        assert_eq!(study_ids(&done), pick(&names, &[2, 0]));
        assert!(done.items.iter().all(|s| s.result.is_none()), "no tables");
        let kept = store.study(made[2]).expect("read").expect("exists");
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
            .update_job(made.id, &mut |j| {
                j.run.start();
                j.run.finish(JobStatus::Succeeded);
                j.stop_reason = Some(result.stop_reason);
                j.result = Some(result.clone());
                j.run.label = Some("leg 3".into());
            })
            .expect("update")
            .expect("exists");
        assert_eq!(store.job(made.id).expect("read"), Some(finished.clone()));
        let listed = store.list_jobs(None, None, None, 10).expect("list");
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
            guided_share: crate::planning::GUIDED_SHARE,
            symmetries: crate::planning::Symmetry::identity_only(),
            budgets: Vec::new(),
            instances: Vec::new(),
        };
        let report = run_study(&paper_problem("paper-s2"), "paper-s2", &spec).expect("study");
        let done = store
            .update_study(s.id, &mut |st| {
                st.run.finish(JobStatus::Succeeded);
                st.progress.completed_runs = 2;
                st.result = Some(report.clone());
            })
            .expect("update")
            .expect("exists");
        assert_eq!(store.study(s.id).expect("read"), Some(done));

        let grid = Arc::new(
            crate::terrain::flat(3, 2, 5.0, 1.5)
                .expect("flat")
                .rename("plain"),
        );
        let t = store
            .insert_terrain(&new_terrain(&grid), &TerrainQuota::NONE)
            .expect("insert");
        let back = store.terrain(&t.id).expect("read").expect("exists");
        assert_eq!(back, t);
        assert_eq!(back.info, grid.info());
        let heights = store.terrain_grid(&t.id).expect("read").expect("exists");
        assert_eq!(heights.heights(), grid.heights());

        let key = KeyRecord {
            scope: KeyScope::Studies,
            key: "k-1".into(),
            fingerprint: "ab".repeat(32),
            resource: s.id.to_string(),
            created_at: at("2026-01-01T00:00:00.000Z"),
            replaces: None,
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
            created_at: Timestamp::now(),
            replaces: None,
        };
        let made = store
            .insert_job(&mut |id| job(id, JobStatus::Queued), &recipe(), Some(&key))
            .expect("insert");
        let kept = store
            .idempotency_key(KeyScope::Jobs, "retry-me")
            .expect("read")
            .expect("kept");
        assert_eq!(kept.resource, made.id.to_string());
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
        assert_eq!(kept.resource, s.id.to_string());
    });
}

#[test]
fn a_key_used_meanwhile_is_kept_and_nothing_else_is_stored() {
    each_store(|store| {
        let first = KeyRecord {
            scope: KeyScope::Jobs,
            key: "race".into(),
            fingerprint: "ab".repeat(32),
            resource: String::new(),
            created_at: at("2026-12-20T10:00:00.000Z"),
            replaces: None,
        };
        let made = store
            .insert_job(
                &mut |id| job(id, JobStatus::Queued),
                &recipe(),
                Some(&first),
            )
            .expect("first use");
        // A second replica that also saw the key unused.
        let second = KeyRecord {
            fingerprint: "cd".repeat(32),
            created_at: at("2026-12-20T10:00:00.001Z"),
            ..first.clone()
        };
        let refused = store
            .insert_job(
                &mut |id| job(id, JobStatus::Queued),
                &recipe(),
                Some(&second),
            )
            .expect_err("taken");
        assert!(refused.key_taken, "{refused:?}");
        let jobs = store.list_jobs(None, None, None, 10).expect("list");
        assert_eq!(ids(&jobs), [made.id.to_string()], "no second job");
        let kept = store
            .idempotency_key(KeyScope::Jobs, "race")
            .expect("read")
            .expect("kept");
        assert_eq!(
            (kept.fingerprint, kept.resource),
            (first.fingerprint.clone(), made.id.to_string())
        );
        // Replacing the use it saw (an expired one) is allowed.
        let later = KeyRecord {
            created_at: at("2026-12-21T10:00:00.000Z"),
            replaces: Some(first.created_at),
            ..second
        };
        let again = store
            .insert_job(
                &mut |id| job(id, JobStatus::Queued),
                &recipe(),
                Some(&later),
            )
            .expect("replaces the expired use");
        let kept = store
            .idempotency_key(KeyScope::Jobs, "race")
            .expect("read")
            .expect("kept");
        assert_eq!(kept.resource, again.id.to_string());
    });
}

#[test]
fn unfinished_work_comes_back_oldest_first_with_its_recipe() {
    each_store(|store| {
        let mut made = Vec::new();
        for status in [JobStatus::Running, JobStatus::Succeeded, JobStatus::Queued] {
            let job = store
                .insert_job(&mut |id| job(id, status), &recipe(), None)
                .expect("insert");
            made.push(job.id.to_string());
        }
        store
            .insert_study(
                &mut |id| study(id, JobStatus::Running),
                &study_recipe(),
                None,
            )
            .expect("insert");
        let jobs = unfinished_jobs(store).expect("jobs");
        let ids: Vec<String> = jobs.iter().map(|(j, _)| j.id.to_string()).collect();
        assert_eq!(ids, pick(&made, &[0, 2]));
        assert_eq!(jobs[0].1, recipe());
        let studies = unfinished_studies(store).expect("studies");
        assert_eq!(studies.len(), 1);
        assert_eq!(studies[0].1, study_recipe());
    });
}

#[test]
fn retention_keeps_the_newest_finished_of_each_kind() {
    each_store(|store| {
        let mut jobs = Vec::new();
        let mut studies = Vec::new();
        for _ in 0..2 {
            let j = store
                .insert_job(&mut |id| job(id, JobStatus::Succeeded), &recipe(), None)
                .expect("job");
            jobs.push(j.id);
            let s = store
                .insert_study(
                    &mut |id| study(id, JobStatus::Succeeded),
                    &study_recipe(),
                    None,
                )
                .expect("study");
            studies.push(s.id);
        }
        let retention = Retention {
            keep: 1,
            ..Retention::default()
        };
        assert_eq!(store.prune(&retention).expect("prune"), 2);
        assert!(store.job(jobs[0]).expect("read").is_none());
        assert!(
            store.job(jobs[1]).expect("read").is_some(),
            "the newest job"
        );
        assert!(store.study(studies[0]).expect("read").is_none());
        assert!(
            store.study(studies[1]).expect("read").is_some(),
            "the newest study, although a job is newer"
        );
    });
}

#[test]
fn prunes_the_oldest_finished_and_the_expired() {
    each_store(|store| {
        let mut made = Vec::new();
        for status in [
            JobStatus::Succeeded,
            JobStatus::Running,
            JobStatus::Failed,
            JobStatus::Cancelled,
            JobStatus::Succeeded,
        ] {
            let job = store
                .insert_job(&mut |id| job(id, status), &recipe(), None)
                .expect("insert");
            made.push(job.id);
        }
        let names: Vec<String> = made.iter().map(JobId::to_string).collect();
        let last_seq = newest_seq(store);
        // The fifth finished long ago: time retention takes it, count keeps
        // the fourth.
        store
            .update_job(made[4], &mut |j| {
                j.run.timestamps.finished_at = Some(at("2000-01-01T00:00:00.000Z"))
            })
            .expect("update");
        let key = |key: &str, id: &str, when: Timestamp| KeyRecord {
            scope: KeyScope::Jobs,
            key: key.into(),
            fingerprint: "f".into(),
            resource: id.into(),
            created_at: when,
            replaces: None,
        };
        let now = Timestamp::now();
        store
            .set_idempotency_key(&key("a", &names[0], now))
            .expect("key");
        store
            .set_idempotency_key(&key("b", &names[3], now))
            .expect("key");
        store
            .set_idempotency_key(&key("old", &names[1], at("2000-01-01T00:00:00.000Z")))
            .expect("key");
        let forgotten = store
            .prune(&Retention {
                keep: 1,
                finished_before: Some(at("2020-01-01T00:00:00.000Z")),
                keys_before: Some(at("2020-01-01T00:00:00.000Z")),
            })
            .expect("prune");
        assert_eq!(forgotten, 3);
        let left = store.list_jobs(None, None, None, 10).expect("list");
        assert_eq!(ids(&left), pick(&names, &[3, 1]));
        assert!(store.job(made[0]).expect("read").is_none());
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
        // A pruned job's id names nothing new, and new jobs list first.
        let next = store
            .insert_job(&mut |id| job(id, JobStatus::Queued), &recipe(), None)
            .expect("insert");
        assert!(!made.contains(&next.id));
        assert!(
            newest_seq(store) > last_seq,
            "a pruned job's number is not reused"
        );
        let left = store.list_jobs(None, None, None, 10).expect("list");
        let mut expected = vec![next.id.to_string()];
        expected.extend(pick(&names, &[3, 1]));
        assert_eq!(ids(&left), expected);
    });
}

fn new_terrain(grid: &Arc<Terrain>) -> NewTerrain {
    NewTerrain {
        grid: Arc::clone(grid),
        geo: None,
        created_at: at("2026-01-01T00:00:00.000Z"),
        owner: None,
    }
}

/// [`new_terrain`] uploaded by the key `key-kept`.
fn owned_terrain(grid: &Arc<Terrain>) -> NewTerrain {
    NewTerrain {
        owner: Some(Owner::new("key-kept")),
        ..new_terrain(grid)
    }
}

fn builtin_record(name: &str, grid: &Terrain) -> TerrainRecord {
    TerrainRecord {
        id: TerrainId::builtin(name),
        builtin: true,
        created_at: Timestamp::UNIX_EPOCH,
        info: grid.info(),
        geo: None,
        owner: None,
    }
}

/// Stores an unfinished job flying over `terrain`.
fn job_over(store: &dyn Store, terrain: &TerrainId, status: JobStatus) -> Job {
    let mut template = job(unknown_job(), status);
    template.run.terrain = terrain.clone();
    store
        .insert_job(
            &mut |id| Job {
                id,
                ..template.clone()
            },
            &recipe(),
            None,
        )
        .expect("insert")
}

#[test]
fn terrains_in_use_or_built_in_stay() {
    each_store(|store| {
        let grid = Arc::new(crate::terrain::flat(3, 3, 1.0, 0.0).expect("flat"));
        store
            .put_builtin_terrain(&builtin_record("flat", &grid), Arc::clone(&grid))
            .expect("builtin");
        let t = store
            .insert_terrain(&new_terrain(&grid), &TerrainQuota::NONE)
            .expect("insert");
        assert!(
            matches!(t.id, TerrainId::User(Token::Random(_))),
            "{}",
            t.id
        );
        // The built-in holds row 1, but the serial `terrain-1` is not it.
        let serial = TerrainId::User(Token::Serial(1));
        assert!(store.terrain(&serial).expect("read").is_none());
        assert!(store.terrain_grid(&serial).expect("read").is_none());
        assert_eq!(store.delete_terrain(&serial), Err(DeleteError::NotFound));
        let user = job_over(store, &t.id, JobStatus::Running);
        assert_eq!(
            store.delete_terrain(&TerrainId::builtin("flat")),
            Err(DeleteError::Builtin)
        );
        assert_eq!(
            store.delete_terrain(&t.id),
            Err(DeleteError::InUse(user.id.to_string()))
        );
        store
            .update_job(user.id, &mut |j| j.run.finish(JobStatus::Succeeded))
            .expect("update");
        assert_eq!(store.delete_terrain(&t.id), Ok(()));
        assert_eq!(store.delete_terrain(&t.id), Err(DeleteError::NotFound));
        assert!(store.terrain_grid(&t.id).expect("read").is_none());
        // A built-in registered again keeps its place, and its grid.
        store
            .put_builtin_terrain(&builtin_record("flat", &grid), Arc::clone(&grid))
            .expect("builtin");
        let page = store.list_terrains(None, None, 10).expect("list");
        let listed: Vec<String> = page.items.iter().map(|t| t.id.to_string()).collect();
        assert_eq!(listed, ["builtin:flat"]);
        let builtin = store
            .terrain_grid(&TerrainId::builtin("flat"))
            .expect("read");
        assert!(builtin.is_some_and(|g| Arc::ptr_eq(&g, &grid)));
    });
}

#[test]
fn ids_have_one_spelling_in_every_store() {
    each_store(|store| {
        let grid = Arc::new(crate::terrain::flat(3, 3, 1.0, 0.0).expect("flat"));
        let made: Vec<TerrainId> = (0..3)
            .map(|_| {
                store
                    .insert_terrain(&new_terrain(&grid), &TerrainQuota::NONE)
                    .expect("insert")
                    .id
            })
            .collect();
        // A queued job flies over the third; its id upper-cased names
        // nothing, so nothing can delete it under that name either.
        let queued = job_over(store, &made[2], JobStatus::Queued);
        let shouted = made[2]
            .to_string()
            .to_uppercase()
            .replace("TERRAIN", "terrain");
        assert!(shouted.parse::<TerrainId>().is_err(), "{shouted}");
        assert_eq!(
            store.delete_terrain(&made[2]),
            Err(DeleteError::InUse(queued.id.to_string()))
        );
        assert!(store.terrain(&made[2]).expect("read").is_some());
        assert_eq!(store.delete_terrain(&made[1]), Ok(()));
        // The job is found by its id as written, and by nothing else.
        let written = queued.id.to_string();
        let id: JobId = written.parse().expect("id");
        assert_eq!(store.job(id).expect("read").map(|j| j.id), Some(queued.id));
        for alias in [written.to_uppercase(), written.replace('-', "")] {
            assert!(alias.parse::<JobId>().is_err(), "{alias}");
        }
        for unknown in [
            unknown_job(),
            JobId(Token::Serial(1)),
            JobId(Token::Serial(u64::MAX)),
        ] {
            assert!(store.job(unknown).expect("read").is_none());
            assert!(store
                .update_job(unknown, &mut |_| panic!("no such job"))
                .expect("update")
                .is_none());
        }
    });
}

#[test]
fn uploaded_terrains_stay_within_their_quota() {
    each_store(|store| {
        let grid = Arc::new(crate::terrain::flat(10, 10, 1.0, 0.0).expect("flat"));
        let bytes = 10 * 10 * 4;
        // Built-ins are not counted.
        store
            .put_builtin_terrain(&builtin_record("flat", &grid), Arc::clone(&grid))
            .expect("builtin");
        let quota = TerrainQuota {
            max_terrains: 2,
            max_bytes: 3 * bytes,
            ..TerrainQuota::NONE
        };
        let made: Vec<TerrainId> = (0..2)
            .map(|_| {
                store
                    .insert_terrain(&new_terrain(&grid), &quota)
                    .expect("within the quota")
                    .id
            })
            .collect();
        assert_eq!(
            store.terrain_usage(None).expect("usage"),
            TerrainUsage {
                count: 2,
                bytes: 2 * bytes
            }
        );
        assert_eq!(
            store.insert_terrain(&new_terrain(&grid), &quota),
            Err(InsertTerrainError::Full {
                limit: "max_terrains",
                value: 2,
                used: 2
            })
        );
        let roomy = TerrainQuota {
            max_terrains: 10,
            ..quota
        };
        store
            .insert_terrain(&new_terrain(&grid), &roomy)
            .expect("a third fits the bytes");
        assert_eq!(
            store.insert_terrain(&new_terrain(&grid), &roomy),
            Err(InsertTerrainError::Full {
                limit: "max_terrain_bytes",
                value: 3 * bytes,
                used: 3 * bytes
            })
        );
        // Deleting one makes room again.
        assert_eq!(store.delete_terrain(&made[1]), Ok(()));
        store
            .insert_terrain(&new_terrain(&grid), &roomy)
            .expect("room again");
        assert_eq!(store.terrain_usage(None).expect("usage").count, 3);
    });
}

#[test]
fn each_owner_lists_counts_and_fills_its_own_share() {
    let a = Owner::new("key-aaaa");
    let b = Owner::new("key-bbbb");
    each_store(|store| {
        let owned = |owner: Option<&Owner>, status: JobStatus| {
            let mut template = job(unknown_job(), status);
            template.run.owner = owner.cloned();
            store
                .insert_job(
                    &mut |id| Job {
                        id,
                        ..template.clone()
                    },
                    &recipe(),
                    None,
                )
                .expect("insert")
        };
        let made: Vec<String> = [
            owned(Some(&a), JobStatus::Queued),
            owned(None, JobStatus::Queued),
            owned(Some(&b), JobStatus::Queued),
            owned(Some(&a), JobStatus::Succeeded),
        ]
        .iter()
        .map(|j| j.id.to_string())
        .collect();
        let mut s = study(StudyId::fresh(), JobStatus::Queued);
        s.run.owner = Some(b.clone());
        store
            .insert_study(&mut |id| Study { id, ..s.clone() }, &study_recipe(), None)
            .expect("study");
        let listed =
            |owner: Option<&Owner>| ids(&store.list_jobs(None, owner, None, 10).expect("list"));
        assert_eq!(listed(Some(&a)), pick(&made, &[3, 0]));
        assert_eq!(listed(Some(&b)), pick(&made, &[2]));
        assert_eq!(listed(None), pick(&made, &[3, 2, 1, 0]));
        let a_succeeded = store
            .list_jobs(Some(JobStatus::Succeeded), Some(&a), None, 10)
            .expect("list");
        assert_eq!(ids(&a_succeeded), pick(&made, &[3]));
        // A page of one owner's runs pages on through that owner's only.
        let first = store.list_jobs(None, Some(&a), None, 1).expect("list");
        let rest = store
            .list_jobs(None, Some(&a), cursor(&first), 1)
            .expect("list");
        assert_eq!(
            (ids(&first), ids(&rest)),
            (pick(&made, &[3]), pick(&made, &[0]))
        );
        assert_eq!(rest.next_cursor, None);
        let studies = |owner: Option<&Owner>| {
            store
                .list_studies(None, owner, None, 10)
                .expect("list")
                .items
                .len()
        };
        assert_eq!(
            (studies(Some(&a)), studies(Some(&b)), studies(None)),
            (0, 1, 1)
        );
        assert_eq!(store.queued_runs(Some(&a)).expect("count"), 1);
        assert_eq!(store.queued_runs(Some(&b)).expect("count"), 2);
        assert_eq!(store.queued_runs(None).expect("count"), 4);

        // Terrains: the built-ins are everyone's, uploads their owner's,
        // and the per-key quota holds each key to its share.
        let grid = Arc::new(crate::terrain::flat(10, 10, 1.0, 0.0).expect("flat"));
        store
            .put_builtin_terrain(&builtin_record("flat", &grid), Arc::clone(&grid))
            .expect("builtin");
        let quota = TerrainQuota {
            max_terrains_per_key: 2,
            ..TerrainQuota::NONE
        };
        let upload = |owner: &Owner| {
            let new = NewTerrain {
                owner: Some(owner.clone()),
                ..new_terrain(&grid)
            };
            store.insert_terrain(&new, &quota)
        };
        let first = upload(&a).expect("a's first");
        assert_eq!(first.owner.as_ref(), Some(&a));
        upload(&a).expect("a's second");
        assert_eq!(
            upload(&a),
            Err(InsertTerrainError::Full {
                limit: "max_terrains_per_key",
                value: 2,
                used: 2
            })
        );
        upload(&b).expect("b has room of its own");
        store
            .insert_terrain(&new_terrain(&grid), &quota)
            .expect("no owner, no per-key share");
        let terrains = |owner: Option<&Owner>| -> Vec<String> {
            let page = store.list_terrains(owner, None, 10).expect("list");
            page.items.iter().map(|t| t.id.to_string()).collect()
        };
        let flat = "builtin:flat".to_string();
        let a_sees = terrains(Some(&a));
        assert_eq!(a_sees.len(), 3, "{a_sees:?}");
        assert!(a_sees.contains(&flat) && a_sees.contains(&first.id.to_string()));
        assert_eq!(terrains(Some(&b)).len(), 2);
        assert_eq!(terrains(None).len(), 5);
        assert_eq!(store.terrain_usage(Some(&a)).expect("usage").count, 2);
        assert_eq!(store.terrain_usage(None).expect("usage").count, 4);
        assert_eq!(
            store
                .terrain(&first.id)
                .expect("read")
                .and_then(|t| t.owner),
            Some(a.clone())
        );
    });
}

#[test]
fn attempts_are_kept_with_the_run() {
    each_store(|store| {
        let made = store
            .insert_job(&mut |id| job(id, JobStatus::Queued), &recipe(), None)
            .expect("insert");
        assert_eq!(made.run.attempts, 0);
        let started = store
            .update_job(made.id, &mut |j| {
                assert!(j.run.start());
            })
            .expect("update")
            .expect("exists");
        assert_eq!(started.run.attempts, 1);
        let (back, _) = unfinished_jobs(store).expect("unfinished").remove(0);
        assert_eq!(back.run.attempts, 1);
        assert_eq!(
            store.list_jobs(None, None, None, 1).expect("list").items[0]
                .run
                .attempts,
            1
        );
        let s = store
            .insert_study(
                &mut |id| study(id, JobStatus::Queued),
                &study_recipe(),
                None,
            )
            .expect("insert");
        store
            .update_study(s.id, &mut |st| {
                st.run.start();
            })
            .expect("update");
        store
            .update_study(s.id, &mut |st| {
                st.run.status = JobStatus::Queued;
                st.run.start();
            })
            .expect("update");
        assert_eq!(
            store
                .study(s.id)
                .expect("read")
                .expect("exists")
                .run
                .attempts,
            2
        );
        let listed = store.list_studies(None, None, None, 1).expect("list");
        assert_eq!(listed.items[0].run.attempts, 2);
    });
}

fn webhook(id: &str) -> PendingWebhook {
    PendingWebhook {
        id: id.into(),
        url: "http://127.0.0.1:9/hook".into(),
        event: "job.succeeded".into(),
        body: format!("{{\"id\":\"{id}\"}}").into_bytes(),
        created_at: at("2026-12-15T00:00:00Z"),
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

/// A file at schema `version`, made by the real migrations up to it.
fn sqlite_file_at(path: &std::path::Path, version: i64) -> rusqlite::Connection {
    let conn = rusqlite::Connection::open(path).expect("conn");
    sqlite::schema::migrate_to(&conn, version).expect("migrate");
    conn
}

#[test]
fn sqlite_migrates_a_version_1_file_to_the_outbox() {
    let dir = TempDir::new("migrate");
    let path = dir.path().join("r.db");
    drop(sqlite_file_at(&path, 1));
    let store = SqliteStore::open(&path).expect("migrate");
    store.insert_webhook(&webhook("dlv_1")).expect("outbox");
    drop(store);
    let conn = rusqlite::Connection::open(&path).expect("conn");
    let version: i64 = conn
        .query_row("PRAGMA user_version", [], |row| row.get(0))
        .expect("version");
    assert_eq!(version, sqlite::schema::SCHEMA_VERSION);
}

#[test]
fn sqlite_migrates_a_version_2_file() {
    let dir = TempDir::new("migrate-2");
    let path = dir.path().join("r.db");
    let grid = Arc::new(crate::terrain::flat(5, 4, 2.0, 3.0).expect("flat"));
    {
        // What version 2 wrote: serial ids, no attempts, no terrain sizes
        // or statistics, and scenarios could name terrain-1 as `terrain-01`.
        let conn = sqlite_file_at(&path, 2);
        conn.execute(
            r#"INSERT INTO terrains (seq, id, builtin, created_at, meta, heights)
               VALUES (1, 'terrain-1', 0, '2026-01-01T00:00:00.000Z',
                   '{"name":"flat","cols":5,"rows":4,"cell_size":2.0,"origin":[0.0,0.0],"filled_cells":0}',
                   ?1)"#,
            [encoding::heights_blob(grid.heights())],
        )
        .expect("terrain");
        for (seq, status) in [(1, JobStatus::Running), (2, JobStatus::Queued)] {
            let id = JobId(Token::Serial(seq));
            let record = encoding::to_json(&job(id, status)).expect("record");
            conn.execute(
                "INSERT INTO jobs (seq, id, status, terrain, record, recipe)
                 VALUES (?1, ?2, ?3, 'terrain-01',
                     json_set(json_remove(?4, '$.attempts'), '$.terrain', 'terrain-01'),
                     json_set(?5, '$.scenario.terrain', 'terrain-01'))",
                rusqlite::params![
                    seq as i64,
                    id.to_string(),
                    status.as_str(),
                    record,
                    encoding::to_json(&recipe()).expect("recipe")
                ],
            )
            .expect("job");
        }
        conn.execute("UPDATE sequences SET next = 3 WHERE name = 'jobs'", [])
            .expect("sequence");
    }
    let store = SqliteStore::open(&path).expect("migrate");
    let unfinished = unfinished_jobs(&store).expect("jobs");
    // A new job gets a random id, and lists after the serial ones.
    let new = job_over(&store, &TerrainId::builtin("paper"), JobStatus::Queued);
    assert!(matches!(new.id.0, Token::Random(_)), "{}", new.id);
    assert_eq!(
        ids(&store.list_jobs(None, None, None, 10).expect("list")),
        [new.id.to_string(), "job-2".into(), "job-1".into()]
    );
    let attempts: Vec<u32> = unfinished.iter().map(|(j, _)| j.run.attempts).collect();
    assert_eq!(attempts, [1, 0], "the running job was stopped once");
    let serial = TerrainId::User(Token::Serial(1));
    for (job, recipe) in &unfinished {
        assert_eq!(job.run.terrain, serial);
        assert_eq!(recipe.scenario.terrain, "terrain-1");
    }
    let ids: Vec<String> = unfinished.iter().map(|(j, _)| j.id.to_string()).collect();
    assert_eq!(ids, ["job-1", "job-2"], "serial ids still name their jobs");
    assert!(store.job(JobId(Token::Serial(2))).expect("read").is_some());
    assert_eq!(
        store.delete_terrain(&serial),
        Err(DeleteError::InUse("job-1".into()))
    );
    let record = store.terrain(&serial).expect("read").expect("kept");
    assert_eq!(
        record.info,
        grid.info(),
        "statistics computed from the heights"
    );
    assert_eq!(store.terrain_usage(None).expect("usage").bytes, 5 * 4 * 4);
}

/// What a version 6 build kept: a finished plan job with its result, a
/// queued one, a finished study with its table, and a running study with
/// two runs (one finished, with its result), made in that order.
fn version_6_runs() -> (Vec<Run>, StudyRecipe) {
    let spec = StudySpec {
        algorithms: vec![AlgorithmSpec::default()],
        runs: 1,
        seed: 1,
        budget: Budget::new(5, 2),
        initialization: Initialization::Guided,
        polish: false,
        guided_share: crate::planning::GUIDED_SHARE,
        symmetries: crate::planning::Symmetry::identity_only(),
        budgets: Vec::new(),
        instances: Vec::new(),
    };
    let report = run_study(&paper_problem("paper-s2"), "paper-s2", &spec).expect("study");
    let mut done = job(JobId::fresh(), JobStatus::Succeeded);
    done.result = Some(result());
    let queued = job(JobId::fresh(), JobStatus::Queued);
    let mut ended = study(StudyId::fresh(), JobStatus::Succeeded);
    ended.result = Some(report);
    let mut running = study(StudyId::fresh(), JobStatus::Queued);
    let recipe = study_recipe();
    let mut runs = crate::jobs::fan_out::fan_out(&mut running, &recipe);
    runs.truncate(2);
    runs[0].run.finish(JobStatus::Succeeded);
    runs[0].result = Some(result());
    let mut made = vec![
        Run::Job(done),
        Run::Job(queued),
        Run::Study(ended),
        Run::Study(running),
    ];
    made.extend(runs.into_iter().map(Run::Job));
    (made, recipe)
}

#[test]
fn sqlite_migrates_version_6_jobs_and_studies_into_one_table_of_runs() {
    let dir = TempDir::new("migrate-6");
    let path = dir.path().join("r.db");
    let (made, recipe) = version_6_runs();
    {
        // Version 6 kept jobs (plan jobs and the runs of studies, results
        // in a column) and studies (the table inside the record) apart,
        // numbered by a sequence each.
        let conn = sqlite_file_at(&path, 6);
        let (mut jobs, mut studies) = (0, 0);
        for run in &made {
            let info = run.info();
            let status = info.status.as_str();
            let finished = encoding::finished_at(info);
            match run {
                Run::Job(job) => {
                    jobs += 1;
                    let study_recipe = encoding::to_json(&JobRecipe {
                        scenario: recipe.scenario.clone(),
                    });
                    conn.execute(
                        "INSERT INTO jobs (seq, id, status, terrain, finished_at, record, result,
                             recipe, attempts, study)
                         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, 0, ?9)",
                        rusqlite::params![
                            jobs,
                            job.id.to_string(),
                            status,
                            info.terrain.to_string(),
                            finished,
                            encoding::to_json(&job.summary()).expect("record"),
                            job.result
                                .as_ref()
                                .map(|r| encoding::to_json(r).expect("result")),
                            if job.study_run.is_some() {
                                study_recipe.expect("recipe")
                            } else {
                                encoding::to_json(&self::recipe()).expect("recipe")
                            },
                            job.study_run.map(|r| r.study.to_string())
                        ],
                    )
                    .expect("job");
                }
                Run::Study(study) => {
                    studies += 1;
                    conn.execute(
                        "INSERT INTO studies (seq, id, status, terrain, finished_at, record,
                             recipe, attempts)
                         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
                        rusqlite::params![
                            studies,
                            study.id.to_string(),
                            status,
                            info.terrain.to_string(),
                            finished,
                            encoding::to_json(study).expect("record"),
                            encoding::to_json(&recipe).expect("recipe"),
                            info.attempts
                        ],
                    )
                    .expect("study");
                }
            }
        }
        conn.execute_batch(&format!(
            "UPDATE sequences SET next = {} WHERE name = 'jobs';
             UPDATE sequences SET next = {} WHERE name = 'studies';",
            jobs + 1,
            studies + 1
        ))
        .expect("sequences");
    }
    let store = SqliteStore::open(&path).expect("migrate");
    check_migrated_runs(&store, &made, &recipe);
}

/// What a store migrated from [`version_6_runs`] must hold: every run as it
/// was, listed newest first by kind, the queued ones claimed in their
/// requests' order, and new runs numbered after them.
fn check_migrated_runs(store: &dyn Store, made: &[Run], recipe: &StudyRecipe) {
    for run in made {
        assert_eq!(store.run(run.id()).expect("read").as_ref(), Some(run));
    }
    let Run::Study(running) = &made[3] else {
        panic!("the fourth run is a study")
    };
    assert_eq!(
        store.study_recipe(running.id).expect("read").as_ref(),
        Some(recipe)
    );
    let listed = |kind| -> Vec<RunId> {
        let page = store.list_runs(kind, None, None, None, 10).expect("list");
        page.items.iter().map(Run::id).collect()
    };
    let ids: Vec<RunId> = made.iter().map(Run::id).collect();
    assert_eq!(listed(RunKind::Plan), [ids[1], ids[0]], "newest first");
    assert_eq!(listed(RunKind::Study), [ids[3], ids[2]]);
    assert_eq!(listed(RunKind::StudyRun), [ids[5], ids[4]]);
    // The queued job was made before the study's queued run: claimed first.
    let lease = lease("r", u64::MAX);
    let first = store.claim(&lease).expect("claim").expect("queued");
    assert_eq!(RunId::from(first.job.id), ids[1]);
    let second = store.claim(&lease).expect("claim").expect("queued");
    assert_eq!(RunId::from(second.job.id), ids[5]);
    assert_eq!(second.recipe.scenario, recipe.scenario);
    // A new run is numbered after every migrated one.
    let new = job_over(store, &TerrainId::builtin("paper"), JobStatus::Queued);
    assert_eq!(listed(RunKind::Plan)[0], RunId::from(new.id));
}

#[test]
fn sqlite_migrates_records_it_cannot_read_as_they_are() {
    let dir = TempDir::new("migrate-6-corrupt");
    let path = dir.path().join("r.db");
    let (job_id, study_id) = (JobId::fresh(), StudyId::fresh());
    {
        let conn = sqlite_file_at(&path, 6);
        conn.execute(
            "INSERT INTO jobs (seq, id, status, terrain, record, recipe)
             VALUES (1, ?1, 'queued', 'builtin:paper', 'not json', '{}')",
            [job_id.to_string()],
        )
        .expect("job");
        conn.execute(
            "INSERT INTO studies (seq, id, status, terrain, record, recipe)
             VALUES (1, ?1, 'succeeded', 'builtin:paper', 'not json either', '{}')",
            [study_id.to_string()],
        )
        .expect("study");
    }
    let store =
        SqliteStore::open(&path).expect("a record it cannot read does not stop the upgrade");
    assert!(store.job(job_id).is_err(), "still an error of its own");
    assert!(store.study(study_id).is_err());
    let kept: String = rusqlite::Connection::open(&path)
        .expect("conn")
        .query_row(
            "SELECT record FROM runs WHERE id = ?1",
            [study_id.to_string()],
            |row| row.get(0),
        )
        .expect("kept");
    assert_eq!(kept, "not json either");
}

#[test]
fn sqlite_opens_without_reading_any_heights() {
    let dir = TempDir::new("lazy");
    let path = dir.path().join("r.db");
    let grid = Arc::new(crate::terrain::flat(4, 4, 1.0, 0.0).expect("flat"));
    let mut made = Vec::new();
    {
        let store = SqliteStore::open(&path).expect("open");
        for _ in 0..2 {
            let t = store
                .insert_terrain(&new_terrain(&grid), &TerrainQuota::NONE)
                .expect("terrain");
            made.push(t.id);
        }
        let conn = rusqlite::Connection::open(&path).expect("conn");
        // Heights no grid can be made of: reading them would fail.
        conn.execute("UPDATE terrains SET heights = x'00' WHERE seq = 1", [])
            .expect("damage");
    }
    let store = SqliteStore::open(&path).expect("open without decoding");
    assert_eq!(
        store
            .list_terrains(None, None, 10)
            .expect("list")
            .items
            .len(),
        2
    );
    let damaged = &made[0];
    assert_eq!(
        store.terrain(damaged).expect("metadata").map(|t| t.info),
        Some(grid.info())
    );
    assert!(store.terrain_grid(damaged).is_err(), "decoded on demand");
    assert!(store.terrain_grid(&made[1]).expect("read").is_some());
}

#[test]
fn sqlite_keeps_everything_across_a_reopen() {
    let dir = TempDir::new("reopen");
    let path = dir.path().join("r.db");
    let grid = Arc::new(crate::terrain::flat(4, 3, 2.0, 7.0).expect("flat"));
    let (kept_job, kept_terrain) = {
        let store = SqliteStore::open(&path).expect("open");
        store
            .put_builtin_terrain(&builtin_record("flat", &grid), Arc::clone(&grid))
            .expect("builtin");
        let kept_terrain = store
            .insert_terrain(&owned_terrain(&grid), &TerrainQuota::NONE)
            .expect("terrain")
            .id;
        let job = store
            .insert_job(&mut |id| job(id, JobStatus::Queued), &recipe(), None)
            .expect("job");
        store
            .update_job(job.id, &mut |j| {
                j.run.start();
            })
            .expect("start");
        store.insert_webhook(&webhook("dlv_kept")).expect("webhook");
        (job.id, kept_terrain)
    };
    let store = SqliteStore::open(&path).expect("reopen");
    assert_eq!(
        store.pending_webhooks(10).expect("outbox"),
        vec![webhook("dlv_kept")]
    );
    let unfinished = unfinished_jobs(&store).expect("jobs");
    assert_eq!(unfinished.len(), 1);
    assert_eq!(unfinished[0].0.run.attempts, 1);
    assert_eq!(unfinished[0].0.id, kept_job);
    let t = store.terrain(&kept_terrain).expect("read").expect("kept");
    assert_eq!(t.info, grid.info());
    assert_eq!(t.owner, Some(Owner::new("key-kept")));
    assert_eq!(
        store
            .terrain_usage(Some(&Owner::new("key-kept")))
            .expect("usage")
            .count,
        1
    );
    let heights = store.terrain_grid(&t.id).expect("read").expect("kept");
    assert_eq!(heights.heights(), grid.heights());
    // Built-ins are not kept (they come from the code) until registered again.
    assert!(store
        .terrain(&TerrainId::builtin("flat"))
        .expect("read")
        .is_none());
    let next = store
        .insert_job(&mut |id| job(id, JobStatus::Queued), &recipe(), None)
        .expect("job");
    assert_eq!(
        ids(&store.list_jobs(None, None, None, 10).expect("list")),
        [next.id.to_string(), kept_job.to_string()],
        "a new job after the kept one"
    );
}

#[test]
fn sqlite_refuses_a_newer_schema_and_a_file_that_is_not_a_database() {
    let dir = TempDir::new("schema");
    let path = dir.path().join("r.db");
    drop(SqliteStore::open(&path).expect("open"));
    {
        let conn = rusqlite::Connection::open(&path).expect("conn");
        conn.pragma_update(None, "user_version", sqlite::schema::SCHEMA_VERSION + 1)
            .expect("version");
    }
    let e = SqliteStore::open(&path).expect_err("newer schema");
    assert!(e.message.contains("newer"), "{e}");
    let junk = dir.path().join("junk.db");
    std::fs::write(&junk, vec![b'x'; 8192]).expect("junk");
    assert!(SqliteStore::open(&junk).is_err());
}

#[test]
fn postgres_keeps_everything_across_a_reopen() {
    let db = TestDatabase::new();
    let grid = Arc::new(crate::terrain::flat(4, 3, 2.0, 7.0).expect("flat"));
    let (kept_job, kept_terrain) = {
        let store = db.open();
        store
            .put_builtin_terrain(&builtin_record("flat", &grid), Arc::clone(&grid))
            .expect("builtin");
        let kept_terrain = store
            .insert_terrain(&owned_terrain(&grid), &TerrainQuota::NONE)
            .expect("terrain")
            .id;
        let job = store
            .insert_job(&mut |id| job(id, JobStatus::Queued), &recipe(), None)
            .expect("job");
        store
            .update_job(job.id, &mut |j| {
                j.run.start();
            })
            .expect("start");
        store.insert_webhook(&webhook("dlv_kept")).expect("webhook");
        let key = KeyRecord {
            scope: KeyScope::Jobs,
            key: "kept".into(),
            fingerprint: "ef".repeat(32),
            resource: job.id.to_string(),
            created_at: Timestamp::now(),
            replaces: None,
        };
        store.set_idempotency_key(&key).expect("key");
        (job.id, kept_terrain)
    };
    let store = db.open();
    assert_eq!(
        store.pending_webhooks(10).expect("outbox"),
        vec![webhook("dlv_kept")]
    );
    let unfinished = unfinished_jobs(&store).expect("jobs");
    assert_eq!(unfinished.len(), 1);
    assert_eq!(unfinished[0].0.run.attempts, 1);
    assert_eq!(unfinished[0].1, recipe());
    assert_eq!(unfinished[0].0.id, kept_job);
    let t = store.terrain(&kept_terrain).expect("read").expect("kept");
    assert_eq!(t.info, grid.info());
    assert_eq!(t.owner, Some(Owner::new("key-kept")));
    assert_eq!(
        store
            .terrain_usage(Some(&Owner::new("key-kept")))
            .expect("usage")
            .count,
        1
    );
    let heights = store.terrain_grid(&t.id).expect("read").expect("kept");
    assert_eq!(heights.heights(), grid.heights());
    let key = store
        .idempotency_key(KeyScope::Jobs, "kept")
        .expect("read")
        .expect("kept");
    assert_eq!(key.resource, kept_job.to_string());
    // Built-ins are not kept (they come from the code) until registered
    // again, and then take their old place.
    assert!(store
        .terrain(&TerrainId::builtin("flat"))
        .expect("read")
        .is_none());
    store
        .put_builtin_terrain(&builtin_record("flat", &grid), Arc::clone(&grid))
        .expect("builtin");
    let listed: Vec<String> = store
        .list_terrains(None, None, 10)
        .expect("list")
        .items
        .iter()
        .map(|t| t.id.to_string())
        .collect();
    assert_eq!(listed, [kept_terrain.to_string(), "builtin:flat".into()]);
    let next = store
        .insert_job(&mut |id| job(id, JobStatus::Queued), &recipe(), None)
        .expect("job");
    assert_eq!(
        ids(&store.list_jobs(None, None, None, 10).expect("list")),
        [next.id.to_string(), kept_job.to_string()],
        "a new job after the kept one"
    );
}

#[test]
fn postgres_refuses_a_newer_schema_and_a_database_that_is_not_ours() {
    let db = TestDatabase::new();
    drop(db.open());
    assert_eq!(
        db.scalar("SELECT max(version) FROM schema_migrations"),
        super::postgres::schema::SCHEMA_VERSION
    );
    db.execute(&format!(
        "INSERT INTO schema_migrations (version) VALUES ({})",
        super::postgres::schema::SCHEMA_VERSION + 1
    ));
    let e = PgStore::open(db.url(), &TestDatabase::options()).expect_err("newer schema");
    assert!(e.message.contains("newer") && !e.transient, "{e}");

    // Someone else's `jobs` table: the first migration fails, and leaves nothing.
    let other = TestDatabase::new();
    other.execute("CREATE TABLE jobs (x integer)");
    let e = PgStore::open(other.url(), &TestDatabase::options()).expect_err("not ours");
    assert!(
        e.message.contains("migrating the schema to version 1"),
        "{e}"
    );
    assert_eq!(
        other.scalar(
            "SELECT count(*) FROM pg_class WHERE relname IN ('schema_migrations', 'terrains')"
        ),
        0,
        "the failed migration rolled back"
    );
}

#[test]
fn postgres_migrates_once_when_two_stores_open_one_database_at_once() {
    let db = TestDatabase::new();
    let start = std::sync::Barrier::new(2);
    let made: Vec<JobId> = std::thread::scope(|scope| {
        let openers: Vec<_> = (0..2)
            .map(|_| {
                scope.spawn(|| {
                    start.wait();
                    let store = db.open();
                    store
                        .insert_job(&mut |id| job(id, JobStatus::Queued), &recipe(), None)
                        .expect("insert")
                        .id
                })
            })
            .collect();
        openers
            .into_iter()
            .map(|t| t.join().expect("opened"))
            .collect()
    });
    assert_ne!(made[0], made[1]);
    let store = db.open();
    for id in made {
        assert!(store.job(id).expect("read").is_some(), "{id}");
    }
    assert_eq!(
        db.scalar("SELECT count(*) FROM schema_migrations"),
        super::postgres::schema::SCHEMA_VERSION
    );
}

#[test]
fn postgres_uploads_from_two_stores_stay_within_the_quota() {
    let db = TestDatabase::new();
    let stores = [db.open(), db.open()];
    let grid = Arc::new(crate::terrain::flat(10, 10, 1.0, 0.0).expect("flat"));
    let quota = TerrainQuota {
        max_terrains: 5,
        ..TerrainQuota::NONE
    };
    let stored: usize = std::thread::scope(|scope| {
        let uploaders: Vec<_> = (0..6)
            .map(|i| {
                let store = &stores[i % 2];
                let grid = &grid;
                scope.spawn(move || {
                    (0..3)
                        .filter(|_| match store.insert_terrain(&new_terrain(grid), &quota) {
                            Ok(_) => true,
                            Err(InsertTerrainError::Full { .. }) => false,
                            Err(e) => panic!("{e:?}"),
                        })
                        .count()
                })
            })
            .collect();
        uploaders
            .into_iter()
            .map(|t| t.join().expect("uploads"))
            .sum()
    });
    assert_eq!(stored, 5);
    assert_eq!(stores[0].terrain_usage(None).expect("usage").count, 5);
}

#[test]
fn postgres_updates_are_atomic_across_stores() {
    let db = TestDatabase::new();
    let stores = [db.open(), db.open()];
    let made = stores[0]
        .insert_job(&mut |id| job(id, JobStatus::Queued), &recipe(), None)
        .expect("insert");
    std::thread::scope(|scope| {
        for i in 0..4 {
            let store = &stores[i % 2];
            scope.spawn(move || {
                for _ in 0..10 {
                    store
                        .update_job(made.id, &mut |j| j.run.attempts += 1)
                        .expect("update");
                }
            });
        }
    });
    let job = stores[1].job(made.id).expect("read").expect("exists");
    assert_eq!(job.run.attempts, 40, "no update was lost");
}

#[test]
fn postgres_reads_the_serial_ids_of_earlier_builds() {
    let db = TestDatabase::new();
    let grid = Arc::new(crate::terrain::flat(3, 3, 1.0, 0.0).expect("flat"));
    {
        let store = db.open();
        let t = store
            .insert_terrain(&new_terrain(&grid), &TerrainQuota::NONE)
            .expect("terrain");
        job_over(&store, &t.id, JobStatus::Queued);
    }
    // What earlier builds wrote: ids from the sequences, in the id
    // columns, the records and the terrain references alike.
    db.execute("UPDATE terrains SET id = 'terrain-' || seq");
    db.execute(
        "UPDATE runs SET id = 'job-' || seq, terrain = 'terrain-1',
             record = jsonb_set(jsonb_set(record::jsonb, '{id}', to_jsonb('job-' || seq)),
                                '{terrain}', '\"terrain-1\"')::text",
    );
    let store = db.open();
    let (job, terrain) = (JobId(Token::Serial(1)), TerrainId::User(Token::Serial(1)));
    let read = store
        .job(job)
        .expect("read")
        .expect("found by its serial id");
    assert_eq!((read.id, &read.run.terrain), (job, &terrain));
    assert!(store.terrain(&terrain).expect("read").is_some());
    assert!(store.terrain_grid(&terrain).expect("read").is_some());
    assert_eq!(
        store.delete_terrain(&terrain),
        Err(DeleteError::InUse("job-1".into()))
    );
    let lease = Lease {
        replica: "r".into(),
        claim: "c".into(),
        expires_at_ms: u64::MAX,
    };
    match store.claim(&lease).expect("claim") {
        Some(claimed) => assert_eq!(claimed.job.id, job),
        other => panic!("claimed {other:?}"),
    }
    let new = job_over(&store, &terrain, JobStatus::Queued);
    assert!(matches!(new.id.0, Token::Random(_)), "{}", new.id);
    assert_eq!(
        ids(&store.list_jobs(None, None, None, 10).expect("list")),
        [new.id.to_string(), "job-1".into()]
    );
}

#[test]
fn postgres_migrates_version_4_jobs_and_studies_into_one_table_of_runs() {
    let db = TestDatabase::new();
    let (made, recipe) = version_6_runs();
    // Version 4 kept jobs (plan jobs and the runs of studies) and studies
    // apart, numbered by a sequence each, results in a column of their own.
    db.migrate_to(4);
    let (mut jobs, mut studies) = (0i64, 0i64);
    for run in &made {
        let info = run.info();
        let (record, result) = encoding::run_columns(run).expect("columns");
        let (table, seq, recipe) = match run {
            Run::Job(job) => {
                jobs += 1;
                let recipe = match job.study_run {
                    Some(_) => JobRecipe {
                        scenario: recipe.scenario.clone(),
                    },
                    None => self::recipe(),
                };
                ("jobs", jobs, encoding::to_json(&recipe).expect("recipe"))
            }
            Run::Study(_) => {
                studies += 1;
                (
                    "studies",
                    studies,
                    encoding::to_json(&recipe).expect("recipe"),
                )
            }
        };
        db.execute_with(
            &format!(
                "INSERT INTO {table} (seq, id, status, terrain, finished_at, record, result, recipe)
                 VALUES ($1, $2, $3, $4, $5, $6, $7, $8)"
            ),
            &[
                &seq,
                &run.id().to_string(),
                &info.status.as_str(),
                &info.terrain.to_string(),
                &encoding::finished_at(info),
                &record,
                &result,
                &recipe,
            ],
        );
        if let Some(study) = run.study() {
            db.execute_with(
                "UPDATE jobs SET study = $2 WHERE id = $1",
                &[&run.id().to_string(), &study.to_string()],
            );
        }
    }
    db.execute(&format!(
        "SELECT setval('job_numbers', {jobs}); SELECT setval('study_numbers', {studies});"
    ));
    check_migrated_runs(&db.open(), &made, &recipe);
}

#[test]
fn postgres_migrates_records_it_cannot_read_as_they_are() {
    let db = TestDatabase::new();
    db.migrate_to(4);
    let (job_id, study_id) = (JobId::fresh(), StudyId::fresh());
    db.execute_with(
        "INSERT INTO jobs (seq, id, status, terrain, record, recipe)
         VALUES (1, $1, 'queued', 'builtin:paper', 'not json', '{}')",
        &[&job_id.to_string()],
    );
    db.execute_with(
        "INSERT INTO studies (seq, id, status, terrain, record, recipe)
         VALUES (1, $1, 'succeeded', 'builtin:paper', 'not json either', '{}')",
        &[&study_id.to_string()],
    );
    let store = db.open();
    assert!(store.job(job_id).is_err(), "still an error of its own");
    assert!(store.study(study_id).is_err());
    assert_eq!(db.scalar("SELECT count(*) FROM runs"), 2);
}

#[test]
fn postgres_lists_and_reads_terrains_without_their_heights() {
    let db = TestDatabase::new();
    let store = db.open();
    let grid = Arc::new(crate::terrain::flat(4, 4, 1.0, 0.0).expect("flat"));
    let made: Vec<TerrainId> = (0..2)
        .map(|_| {
            store
                .insert_terrain(&new_terrain(&grid), &TerrainQuota::NONE)
                .expect("terrain")
                .id
        })
        .collect();
    // Heights no grid can be made of: reading them would fail.
    db.execute("UPDATE terrains SET heights = '\\x00' WHERE seq = 1");
    assert_eq!(
        store
            .list_terrains(None, None, 10)
            .expect("list")
            .items
            .len(),
        2
    );
    let damaged = &made[0];
    assert_eq!(
        store.terrain(damaged).expect("metadata").map(|t| t.info),
        Some(grid.info())
    );
    assert!(store.terrain_grid(damaged).is_err(), "decoded on demand");
    assert!(store.terrain_grid(&made[1]).expect("read").is_some());
}

#[test]
fn postgres_out_of_reach_is_a_transient_error_without_the_password() {
    let url: DatabaseUrl = "postgres://ridge:pw-secret@127.0.0.1:1/none"
        .parse()
        .expect("url");
    let options = PgOptions {
        connect_timeout: std::time::Duration::from_millis(300),
        ..TestDatabase::options()
    };
    let e = PgStore::open(&url, &options).expect_err("nothing listens on port 1");
    assert!(e.transient, "{e}");
    assert!(!e.message.contains("pw-secret"), "{e}");
}

/// What a handler does: store calls from async code, then the drop.
async fn use_postgres_from_async_code() {
    let db = TestDatabase::new();
    let store = db.open();
    let grid = Arc::new(crate::terrain::flat(3, 3, 1.0, 0.0).expect("flat"));
    let t = store
        .insert_terrain(&new_terrain(&grid), &TerrainQuota::NONE)
        .expect("terrain");
    let made = job_over(&store, &t.id, JobStatus::Queued);
    tokio::task::yield_now().await;
    let started = store
        .update_job(made.id, &mut |j| {
            j.run.start();
        })
        .expect("update")
        .expect("exists");
    assert_eq!(started.run.attempts, 1);
    assert_eq!(
        ids(&store.list_jobs(None, None, None, 10).expect("list")),
        [made.id.to_string()]
    );
    assert!(store.terrain_grid(&t.id).expect("grid").is_some());
    // The running job flies over the terrain.
    assert_eq!(
        store.delete_terrain(&t.id),
        Err(DeleteError::InUse(made.id.to_string()))
    );
    assert!(store.is_ready());
    assert_eq!(store.prune(&Retention::default()).expect("prune"), 0);
    // Dropping the pool closes its clients, which must not happen here either.
    drop(store);
}

#[tokio::test]
async fn postgres_works_inside_a_current_thread_runtime() {
    use_postgres_from_async_code().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn postgres_works_inside_a_multi_thread_runtime() {
    use_postgres_from_async_code().await;
}

fn lease(replica: &str, expires_at_ms: u64) -> Lease {
    Lease {
        replica: replica.into(),
        claim: format!("{replica}-claim"),
        expires_at_ms,
    }
}

/// The claimed job's id, as the API spells it.
fn claimed_id(claimed: &Claimed) -> String {
    claimed.job.id.to_string()
}

#[test]
fn claims_take_the_oldest_queued_run_once_and_mark_it_running() {
    each_store(|store| {
        let first = store
            .insert_job(&mut |id| job(id, JobStatus::Queued), &recipe(), None)
            .expect("job");
        std::thread::sleep(std::time::Duration::from_millis(3));
        let second = queue_study(store);
        std::thread::sleep(std::time::Duration::from_millis(3));
        store
            .insert_job(&mut |id| job(id, JobStatus::Cancelled), &recipe(), None)
            .expect("finished job");
        let third = store
            .insert_job(&mut |id| job(id, JobStatus::Queued), &recipe(), None)
            .expect("job");
        assert_eq!(store.queued_runs(None).expect("count"), 3);

        let a = lease("a", 1_000);
        let Some(Claimed {
            job: claimed,
            recipe: with,
        }) = store.claim(&a).expect("claim")
        else {
            panic!("the oldest run is the first job");
        };
        assert_eq!(claimed.id, first.id);
        assert_eq!(with, recipe());
        assert_eq!(claimed.run.status, JobStatus::Running);
        assert_eq!(claimed.run.attempts, 1);
        assert_eq!(claimed.run.lease, Some(a.clone()));
        assert!(claimed.run.timestamps.started_at.is_some());
        assert_eq!(store.job(first.id).expect("read"), Some(claimed.clone()));
        assert!(claimed.run.is_held_under(&a) && !claimed.run.is_held_under(&lease("b", 1_000)));
        let another_claim = Lease {
            claim: "a-later-claim".into(),
            ..a.clone()
        };
        assert!(
            !claimed.run.is_held_under(&another_claim),
            "a claim is its own"
        );
        assert!(claimed.run.is_claimed_by("a"));

        // The study, older than the last job, fans out, and its runs take
        // its turn: the first is claimed before the last job.
        let next = store.claim(&lease("b", 2_000)).expect("claim");
        let first_run = next.expect("a run").job;
        let started = store.study(second.id).expect("read").expect("study");
        assert_eq!(started.run.status, JobStatus::Running);
        assert_eq!((started.run.attempts, started.run.lease.clone()), (1, None));
        assert!(started.run.timestamps.started_at.is_some());
        let runs = store.study_runs(second.id, false).expect("runs");
        let order: Vec<_> = runs
            .iter()
            .map(|j| j.study_run.map(|r| (r.algorithm, r.run)))
            .collect();
        assert_eq!(
            order,
            [(0, 0), (0, 1), (1, 0), (1, 1)].map(Some),
            "one job per algorithm × run, in table order"
        );
        for run in &runs {
            let r = run.study_run.expect("a study's run");
            assert_eq!((r.study, r.max_evaluations), (second.id, Some(500)));
            assert_eq!(run.algorithm, study_recipe().algorithms[r.algorithm]);
            assert_eq!(run.run.seed, crate::planning::run_seed(0, r.run));
            let claimed = run.id == first_run.id;
            assert_eq!(run.run.status == JobStatus::Running, claimed);
            assert_eq!(run.run.scenario, "paper-s2");
            assert_eq!(run.run.callback_url, None);
        }
        // The runs are claimed in table order, each with the study's
        // scenario, then the last job.
        assert_eq!(first_run.id, runs[0].id);
        for expected in &runs[1..] {
            let claimed = store.claim(&a).expect("claim").expect("a run");
            assert_eq!(claimed.job.id, expected.id);
            assert_eq!(claimed.recipe.scenario, study_recipe().scenario);
            assert!(claimed.job.run.is_held_under(&a));
        }
        let last = store.claim(&a).expect("claim").expect("the last job");
        assert_eq!(last.job.id, third.id);
        assert_eq!(
            store.claim(&a).expect("claim"),
            None,
            "a finished job is never claimed"
        );
        assert_eq!(store.queued_runs(None).expect("count"), 0);
        let listed = store.list_jobs(None, None, None, 20).expect("list");
        assert_eq!(listed.items.len(), 3, "listings leave a study's runs out");
        assert!(store
            .study_runs(unknown_study(), false)
            .expect("none")
            .is_empty());

        // Its end ends the lease.
        let ended = store
            .update_job(first.id, &mut |j| j.run.finish(JobStatus::Succeeded))
            .expect("finish")
            .expect("exists");
        assert_eq!(ended.run.lease, None);
        assert!(!ended.run.is_held_under(&a) && !ended.run.is_claimed_by("a"));
    });
}

#[test]
fn a_study_on_instances_at_two_budgets_fans_out_each_run_with_its_instance() {
    each_store(|store| {
        let base = study_recipe();
        let mut moved = base.scenario.clone();
        moved.start[0] += 50.0;
        let recipe = StudyRecipe {
            evaluations: None,
            budgets: vec![200, 500],
            instances: vec![base.scenario.clone(), moved.clone()],
            ..base
        };
        let study = store
            .insert_study(
                &mut |id| {
                    let mut made = study(id, JobStatus::Queued);
                    // As the service queues it: iterations the largest budget buys at most.
                    made.run.iterations = 500;
                    made.progress.total_runs = 16;
                    made
                },
                &recipe,
                None,
            )
            .expect("study");
        assert_eq!(
            store.study_recipe(study.id).expect("read"),
            Some(recipe.clone())
        );
        let a = lease("a", 1_000);
        let mut claimed = Vec::new();
        while let Some(c) = store.claim(&a).expect("claim") {
            claimed.push(c);
        }
        // (instance, budget, algorithm, run) order, each run with the
        // scenario of its instance and the iterations its budget buys.
        assert_eq!(claimed.len(), 16);
        for (i, c) in claimed.iter().enumerate() {
            let r = c.job.study_run.expect("a study's run");
            let want = (i / 8, [200, 500][(i / 4) % 2], (i / 2) % 2, i % 2);
            let got = (
                r.instance,
                r.max_evaluations.expect("budget"),
                r.algorithm,
                r.run,
            );
            assert_eq!(got, want);
            assert_eq!(c.job.run.iterations as u64, want.1);
            let scenario = if r.instance == 0 {
                &recipe.scenario
            } else {
                &moved
            };
            assert_eq!(&c.recipe.scenario, scenario, "run {i}");
            assert_eq!(
                store.recipe(c.job.id.into()).expect("read"),
                Some(Recipe::Job(JobRecipe {
                    scenario: scenario.clone()
                }))
            );
        }
    });
}

#[test]
fn a_studys_runs_go_with_it_and_stay_out_of_counts() {
    each_store(|store| {
        let kept = queue_study(store);
        let dropped = queue_study(store);
        let a = lease("a", u64::MAX);
        let first = store.claim(&a).expect("claim").expect("a run");
        assert_eq!(first.job.study_run.map(|r| r.study), Some(kept.id));
        // One run claimed, three queued: the count is of what clients
        // queued, the study that is still queued; the work waiting counts
        // the runs too.
        assert_eq!(store.queued_runs(None).expect("count"), 1);
        assert_eq!(store.queued_study_runs().expect("count"), 3);
        assert_eq!(
            store
                .list_jobs(None, None, None, 10)
                .expect("list")
                .items
                .len(),
            0
        );
        let mut claimed = vec![first.job.id];
        for _ in 0..3 {
            let run = store.claim(&a).expect("claim").expect("a run");
            assert_eq!(run.job.study_run.map(|r| r.study), Some(kept.id));
            claimed.push(run.job.id);
        }
        // The first study's runs all claimed, the second fans out.
        let later = store.claim(&a).expect("claim").expect("a run");
        assert_eq!(later.job.study_run.map(|r| r.study), Some(dropped.id));
        let running: Vec<JobId> = store
            .running_jobs()
            .expect("running")
            .iter()
            .map(|j| j.id)
            .collect();
        assert_eq!(running[..4], claimed, "the reaper sees a study's runs");
        assert_eq!(running[4], later.job.id);
        // A study the queue refuses is forgotten with its runs.
        assert_eq!(store.study_runs(dropped.id, false).expect("runs").len(), 4);
        store.remove_run(dropped.id.into()).expect("remove");
        assert!(store
            .study_runs(dropped.id, false)
            .expect("runs")
            .is_empty());
        assert!(store.job(later.job.id).expect("read").is_none());

        // Its runs end; retention counts the study alone, and forgets its
        // runs with it.
        let runs = store.study_runs(kept.id, false).expect("runs");
        assert_eq!(runs.len(), 4);
        let planned = result();
        for r in &runs {
            store
                .update_job(r.id, &mut |j| {
                    j.run.finish(JobStatus::Succeeded);
                    j.result = Some(planned.clone());
                })
                .expect("finish");
        }
        let with = store.study_runs(kept.id, true).expect("runs");
        assert!(with.iter().all(|j| j.result.as_ref() == Some(&planned)));
        assert!(store
            .study_runs(kept.id, false)
            .expect("runs")
            .iter()
            .all(|j| j.result.is_none()));
        let keep_one = Retention {
            keep: 1,
            ..Retention::default()
        };
        assert_eq!(
            store.prune(&keep_one).expect("prune"),
            0,
            "runs are not counted"
        );
        assert_eq!(store.study_runs(kept.id, false).expect("runs").len(), 4);
        store
            .update_study(kept.id, &mut |s| s.run.finish(JobStatus::Succeeded))
            .expect("finish");
        let nothing = Retention {
            keep: 0,
            ..Retention::default()
        };
        assert_eq!(store.prune(&nothing).expect("prune"), 1);
        assert!(store.study_runs(kept.id, false).expect("runs").is_empty());
        assert!(store.job(runs[0].id).expect("read").is_none());
    });
}

#[test]
fn a_studys_runs_are_cancelled_in_one_step() {
    each_store(|store| {
        let s = queue_study(store);
        let a = lease("a", u64::MAX);
        let running = store.claim(&a).expect("claim").expect("a run").job;
        let done = store.claim(&a).expect("claim").expect("a run").job;
        store
            .update_job(done.id, &mut |j| j.run.finish(JobStatus::Succeeded))
            .expect("finish");
        assert_eq!(
            store.cancel_study_runs(s.id).expect("cancel"),
            [running.id],
            "the run left running, for its replica to stop"
        );
        let runs = store.study_runs(s.id, false).expect("runs");
        let states: Vec<_> = runs
            .iter()
            .map(|j| (j.run.status, j.cancel_requested))
            .collect();
        assert_eq!(
            states,
            [
                (JobStatus::Running, true),
                (JobStatus::Succeeded, false),
                (JobStatus::Cancelled, true),
                (JobStatus::Cancelled, true),
            ]
        );
        assert!(runs[2].run.timestamps.finished_at.is_some());
        assert!(
            runs[0].run.is_held_under(&a),
            "a running run keeps its lease"
        );
        assert!(store
            .cancel_study_runs(unknown_study())
            .expect("none")
            .is_empty());
    });
}

#[test]
fn replicas_claiming_at_once_never_take_the_same_run() {
    each_store(|store| {
        // Studies among the jobs: each fans out once, into 4 runs.
        let mut studies = Vec::new();
        for i in 0..24 {
            if i % 8 == 3 {
                let s = store
                    .insert_study(
                        &mut |id| study(id, JobStatus::Queued),
                        &study_recipe(),
                        None,
                    )
                    .expect("study");
                studies.push(s.id);
            }
            store
                .insert_job(&mut |id| job(id, JobStatus::Queued), &recipe(), None)
                .expect("job");
        }
        let taken = std::sync::Mutex::new(Vec::new());
        std::thread::scope(|scope| {
            for r in 0..6 {
                let taken = &taken;
                scope.spawn(move || {
                    let me = lease(&format!("r{r}"), u64::MAX);
                    while let Some(claimed) = store.claim(&me).expect("claim") {
                        taken.lock().expect("taken").push(claimed_id(&claimed));
                    }
                });
            }
        });
        let mut taken = taken.into_inner().expect("taken");
        taken.sort();
        let before = taken.len();
        taken.dedup();
        assert_eq!((before, taken.len()), (36, 36), "each run claimed once");
        for id in studies {
            assert_eq!(store.study_runs(id, false).expect("runs").len(), 4);
        }
    });
}

#[test]
fn a_webhook_is_held_by_one_replica_until_its_hold_expires() {
    each_store(|store| {
        for id in ["dlv_1", "dlv_2", "dlv_3"] {
            store.insert_webhook(&webhook(id)).expect("insert");
        }
        let far = crate::jobs::time::unix_ms() + 60_000;
        let names = |ws: Vec<PendingWebhook>| ws.into_iter().map(|w| w.id).collect::<Vec<_>>();
        let a = names(store.claim_webhooks(&lease("a", far), 2).expect("claim"));
        assert_eq!(a, ["dlv_1", "dlv_2"]);
        let b = names(store.claim_webhooks(&lease("b", far), 10).expect("claim"));
        assert_eq!(b, ["dlv_3"], "b never gets a's");
        assert!(store
            .claim_webhooks(&lease("b", far), 10)
            .expect("claim")
            .is_empty());
        // A hold that has expired (its replica died) is free again.
        store.remove_webhook("dlv_3").expect("remove");
        let past = lease("c", 1);
        store.insert_webhook(&webhook("dlv_4")).expect("insert");
        assert_eq!(
            names(store.claim_webhooks(&past, 10).expect("claim")),
            ["dlv_4"]
        );
        assert_eq!(
            names(store.claim_webhooks(&lease("d", far), 10).expect("claim")),
            ["dlv_4"]
        );
        assert_eq!(store.pending_webhook_count().expect("count"), 3);
    });
}
