//! The job service: the facade the API calls. It checks budgets against
//! the configured limits and keeps idempotency; records live in the
//! [`Store`], and the [`Runner`] takes queued runs from it and runs them
//! (on this replica or on any other on the same store).
//!
//! Submitting only stores a queued record and wakes the runner, so the
//! queue is the store's: every replica's submissions, bounded by
//! `queue_length` in all. After a restart the runner queues again
//! whatever the dead process was running (runs are deterministic, so they
//! end as they would have), except runs the service kept dying under
//! (`max_attempts`). Queued work holds its scenario's description; its
//! problem, and the terrain grid under it, are built when it starts
//! (through the terrain cache).

use super::events::JobEvents;
use super::ids::{JobId, StudyId, TerrainId};
use super::model::{
    stored_bytes, Job, JobStatus, LoadedTerrain, Page, RunInfo, Study, StudyProgress,
    TerrainRecord, TerrainView,
};
use super::owner::{Caller, Owner};
use super::pool::{PoolStats, QueueFull, SolverPool};
use super::runner::{LiveState, Reaped, ReplicaSettings, Runner};
use super::store::{
    cancel_run, DeleteError, InsertTerrainError, JobRecipe, KeyRecord, KeyScope, NewTerrain, Store,
    StoreError, StudyRecipe, TerrainQuota, TerrainUsage,
};
use super::terrain_cache::CacheStats;
use super::time::Timestamp;
use crate::optim::AlgorithmSpec;
use crate::planning::budget::{self, BudgetLimits, BudgetRefusal, RunShape};
use crate::planning::{Initialization, Scenario, ValidationErrors};
use crate::terrain::GeoFrame;
use crate::terrain::{self, Terrain};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;
use tokio::sync::watch;

/// Limits enforced on every request (the settings give them).
#[derive(Clone, Debug)]
pub struct Limits {
    pub max_evaluations: u64,
    pub max_dem_cells: usize,
    pub max_body_bytes: usize,
    pub job_deadline: Duration,
    pub retained_jobs: usize,
    pub max_study_runs: usize,
    pub max_elevation_samples: usize,
    /// Finished jobs and studies are forgotten this long after they end.
    pub retention: Option<Duration>,
    /// How long an `Idempotency-Key` is remembered.
    pub idempotency_window: Duration,
    /// Estimated peak memory of one job or study ([`crate::optim::run_bytes`]).
    pub max_job_memory_bytes: u64,
    /// Times the service may stop while a run runs before the run fails.
    pub max_attempts: u32,
    /// Budget of the cache of decoded terrain grids.
    pub terrain_cache_bytes: u64,
    /// Uploaded terrains kept, in number and in bytes of heights.
    pub max_terrains: usize,
    pub max_terrain_bytes: u64,
    /// What one API key may hold: runs waiting to be claimed, and uploaded
    /// terrains in number and bytes (admin keys are not held to these).
    pub max_queued_per_key: usize,
    pub max_terrains_per_key: usize,
    pub max_terrain_bytes_per_key: u64,
}

impl From<BudgetRefusal> for ServiceError {
    fn from(r: BudgetRefusal) -> Self {
        match r.limit {
            Some((limit, value)) => ServiceError::Limit {
                limit,
                value,
                errors: r.errors,
            },
            None => ServiceError::Invalid(r.errors),
        }
    }
}

/// Why the service refused a request.
#[derive(Debug, Clone, PartialEq)]
pub enum ServiceError {
    /// No `kind` with this id.
    NotFound { kind: &'static str, id: String },
    /// Invalid input; every problem names its field.
    Invalid(ValidationErrors),
    /// Over a configured limit: `limit` is its name, `value` its value.
    Limit {
        limit: &'static str,
        value: u64,
        errors: ValidationErrors,
    },
    /// The queue is full; try again later.
    QueueFull(QueueFull),
    /// The caller's key holds its share (`limit`, of `value`) of a
    /// resource that frees itself (queued runs); try again later (429).
    Quota {
        limit: &'static str,
        value: u64,
        detail: String,
    },
    /// A quota of stored data (`limit`, of `value`) is used up (507).
    Full {
        limit: &'static str,
        value: u64,
        detail: String,
    },
    /// The request conflicts with the resource's state.
    Conflict(String),
    /// The service is shutting down and takes no new work.
    ShuttingDown,
    /// The store failed (disk full, locked, corrupt).
    Store(StoreError),
}

impl From<StoreError> for ServiceError {
    fn from(e: StoreError) -> Self {
        ServiceError::Store(e)
    }
}

pub type ServiceResult<T> = Result<T, ServiceError>;

/// What every submission has: a validated scenario and its budget.
pub struct NewRun {
    pub label: Option<String>,
    /// Preset name or `custom`.
    pub scenario_name: String,
    /// The terrain the scenario flies over, as parsed from the request.
    pub terrain: TerrainId,
    /// Validated; the solver thread plans it (guided route, problem).
    pub scenario: Arc<Scenario>,
    pub population: usize,
    pub iterations: usize,
    pub seed: u64,
    /// Webhook target, checked against the allow-list by the API.
    pub callback_url: Option<String>,
    /// Where the initial population comes from.
    pub initialization: Initialization,
    /// Whether the optimizer's path is polished.
    pub polish: bool,
    /// The API key submitting it (see [`Caller::owner`]).
    pub owner: Option<Owner>,
}

impl NewRun {
    /// Its record, queued now.
    fn queued(&self) -> RunInfo {
        RunInfo {
            population: self.population,
            iterations: self.iterations,
            seed: self.seed,
            callback_url: self.callback_url.clone(),
            initialization: self.initialization,
            polish: self.polish,
            owner: self.owner.clone(),
            ..RunInfo::queued(
                self.label.clone(),
                self.scenario_name.clone(),
                self.terrain.clone(),
            )
        }
    }
}

/// A validated job, ready to queue.
pub struct NewJob {
    pub run: NewRun,
    pub algorithm: AlgorithmSpec,
}

/// A validated study, ready to queue.
pub struct NewStudy {
    pub run: NewRun,
    pub algorithms: Vec<AlgorithmSpec>,
    /// Seeded runs per algorithm.
    pub runs: usize,
    /// Equal-evaluation budget: every run goes to this many evaluations
    /// (iterations then only bound it from above).
    pub evaluations: Option<u64>,
    /// The algorithm the others are rank-sum tested against (default: the first).
    pub reference: Option<String>,
}

pub struct JobService {
    store: Arc<dyn Store>,
    runner: Arc<Runner>,
    limits: Limits,
    /// Serialises submissions that carry an idempotency key.
    keyed_submissions: Mutex<()>,
    /// Serialises each API key's submissions (its quota check and its
    /// insert), one lock per configured key.
    owner_submissions: Mutex<HashMap<Owner, Arc<Mutex<()>>>>,
}

impl JobService {
    /// The service over `store` and `pool` as replica `replica`, with the
    /// built-in terrains registered. Nothing runs before
    /// [`JobService::start`].
    ///
    /// A store error here (registering the built-ins) is logged; readiness
    /// then reports the store.
    pub fn new(
        store: Arc<dyn Store>,
        pool: SolverPool,
        limits: Limits,
        replica: ReplicaSettings,
    ) -> Arc<JobService> {
        for name in terrain::BUILTIN_NAMES {
            if let Some(grid) = terrain::builtin(name) {
                let record = TerrainRecord {
                    id: TerrainId::builtin(name),
                    builtin: true,
                    created_at: Timestamp::now(),
                    info: grid.info(),
                    geo: None,
                    owner: None,
                };
                if let Err(e) = store.put_builtin_terrain(&record, Arc::new(grid)) {
                    tracing::error!(terrain = %record.id, error = %e, "cannot register a built-in terrain");
                }
            }
        }
        let runner = Arc::new(Runner::new(
            Arc::clone(&store),
            pool,
            limits.clone(),
            replica,
        ));
        Arc::new(JobService {
            store,
            runner,
            limits,
            keyed_submissions: Mutex::new(()),
            owner_submissions: Mutex::new(HashMap::new()),
        })
    }

    /// The store behind the service (the webhook outbox shares it).
    pub fn store(&self) -> Arc<dyn Store> {
        Arc::clone(&self.store)
    }

    /// Sets the listener told about finished jobs and studies (once; false
    /// if one was already set).
    pub fn set_events(&self, events: Arc<dyn JobEvents>) -> bool {
        self.runner.set_events(events)
    }

    /// Queues again what a dead process was running: on a store no other
    /// process uses, every running run; on a shared one, those whose lease
    /// expired. Call it after the listeners are set
    /// ([`JobService::set_events`]): recovered work may end at once (a
    /// cancellation asked for before the crash, or `max_attempts` reached).
    pub fn recover(&self) -> Result<Reaped, StoreError> {
        self.runner.reap(!self.store.is_shared())
    }

    /// Starts claiming and running queued work.
    pub fn start(&self) -> std::io::Result<()> {
        self.runner.start()
    }

    /// Gives back every run still running here (the process is exiting on
    /// purpose, after its grace period), queued again for another replica
    /// or the next start: a deliberate stop is not a crash, so it does not
    /// count towards `max_attempts`.
    pub fn release_running(&self) {
        self.runner.release_running();
    }

    /// What the cache of decoded grids holds (metrics).
    pub fn terrain_cache_stats(&self) -> CacheStats {
        self.runner.terrain_cache_stats()
    }

    /// What the uploaded terrains take in the store (metrics).
    pub fn terrain_usage(&self) -> ServiceResult<TerrainUsage> {
        Ok(self.store.terrain_usage(None)?)
    }

    /// Refuses new submissions (503) and starts no queued run from now on.
    pub fn begin_shutdown(&self) {
        self.runner.begin_shutdown();
    }

    pub fn is_shutting_down(&self) -> bool {
        self.runner.is_shutting_down()
    }

    /// True when no run is on a solver thread and none waits to start.
    pub fn is_idle(&self) -> bool {
        self.runner.is_idle()
    }

    /// Whether a submission by `caller` would be taken now: not while
    /// draining (503), not with the queue full (503), not with the
    /// caller's key at its share of the queue (429). Asked before the
    /// expensive part of validating a plan; the submission itself asks
    /// again.
    pub fn check_accepting(&self, caller: &Caller) -> ServiceResult<()> {
        self.refuse_when_draining()?;
        let queue_length = self.runner.pool_stats().queue_length;
        if self.store.queued_runs(None)? >= queue_length {
            return Err(ServiceError::QueueFull(QueueFull { queue_length }));
        }
        if let Caller::Key(owner) = caller {
            let limit = self.limits.max_queued_per_key;
            let queued = self.store.queued_runs(Some(owner))?;
            if queued >= limit {
                return Err(ServiceError::Quota {
                    limit: "max_queued_per_key",
                    value: limit as u64,
                    detail: format!(
                        "this API key has {queued} runs waiting to start, its limit \
                         max_queued_per_key = {limit}; retry once some have started"
                    ),
                });
            }
        }
        Ok(())
    }

    /// The lock of `caller`'s submissions (see [`JobService::admitted`]).
    fn submission_lock(&self, caller: &Caller) -> Option<Arc<Mutex<()>>> {
        let Caller::Key(owner) = caller else {
            return None;
        };
        let mut locks = self
            .owner_submissions
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        Some(Arc::clone(locks.entry(owner.clone()).or_default()))
    }

    fn refuse_when_draining(&self) -> ServiceResult<()> {
        if self.is_shutting_down() {
            Err(ServiceError::ShuttingDown)
        } else {
            Ok(())
        }
    }

    /// Applies retention now (the periodic sweep calls this).
    pub fn apply_retention(&self) {
        self.runner.prune();
    }

    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// This replica's solver threads and what runs on them, with the
    /// queue: the runs every replica's submissions left waiting in the
    /// store, a started study's runs each counted (what an autoscaler
    /// scales on).
    pub fn pool_stats(&self) -> PoolStats {
        let mut stats = self.runner.pool_stats();
        let queued = self
            .store
            .queued_runs(None)
            .and_then(|runs| Ok(runs + self.store.queued_study_runs()?));
        match queued {
            Ok(queued) => stats.queued = queued,
            Err(e) => tracing::warn!(error = %e, "cannot count the queued runs"),
        }
        stats
    }

    /// Who this replica is.
    pub fn replica(&self) -> &ReplicaSettings {
        self.runner.replica()
    }

    /// Ready when the store answers, the pool has threads and the service
    /// is not shutting down.
    pub fn is_ready(&self) -> bool {
        !self.is_shutting_down()
            && self.runner.is_writable()
            && self.store.is_ready()
            && self.runner.pool_stats().solver_threads > 0
    }

    // ---- budgets --------------------------------------------------------

    /// Checks what a job or study asks for against the limits
    /// ([`crate::planning::budget::check`]: population, evaluations, memory).
    pub fn check_budget(&self, shape: &RunShape<'_>) -> ServiceResult<()> {
        budget::check(shape, &self.budget_limits()).map_err(ServiceError::from)
    }

    /// What the service's limits allow one request.
    pub fn budget_limits(&self) -> BudgetLimits {
        BudgetLimits {
            max_evaluations: self.limits.max_evaluations,
            max_memory_bytes: self.limits.max_job_memory_bytes,
            runs_at_once: self.runner.pool_stats().solver_threads,
        }
    }

    // ---- jobs -----------------------------------------------------------

    /// [`JobService::submit_job`] once per idempotency key: `key` is the
    /// key with the request's fingerprint. A repeat of the same request gets
    /// the job the first one made (`true` = replayed), a different request
    /// under the key is refused.
    pub fn submit_job_once(
        self: &Arc<Self>,
        caller: &Caller,
        key: Option<(&str, &str)>,
        new: NewJob,
    ) -> ServiceResult<(Job, bool)> {
        self.submit_once(
            KeyScope::Jobs,
            caller,
            key,
            |id| match id.parse() {
                Ok(id) => self.find_job(id),
                Err(_) => Ok(None),
            },
            |key| self.submit_job_keyed(caller, new, key),
        )
    }

    /// [`JobService::submit_study`] once per idempotency key (see
    /// [`JobService::submit_job_once`]).
    pub fn submit_study_once(
        self: &Arc<Self>,
        caller: &Caller,
        key: Option<(&str, &str)>,
        new: NewStudy,
    ) -> ServiceResult<(Study, bool)> {
        self.submit_once(
            KeyScope::Studies,
            caller,
            key,
            |id| match id.parse() {
                Ok(id) => Ok(self.store.study(id)?),
                Err(_) => Ok(None),
            },
            |key| self.submit_study_keyed(caller, new, key),
        )
    }

    /// Submits once per (scope, API key, idempotency key) within the
    /// idempotency window: two API keys' idempotency keys never meet. A
    /// key whose job or study has been forgotten (retention) is free again.
    fn submit_once<T>(
        &self,
        scope: KeyScope,
        caller: &Caller,
        key: Option<(&str, &str)>,
        find: impl Fn(&str) -> ServiceResult<Option<T>>,
        submit: impl FnOnce(Option<&KeyRecord>) -> ServiceResult<T>,
    ) -> ServiceResult<(T, bool)> {
        let Some((key, fingerprint)) = key else {
            return submit(None).map(|made| (made, false));
        };
        // Stored under the owner's id; shown to the client as it sent it.
        let stored_key = match caller.owner() {
            Some(owner) => format!("{owner}/{key}"),
            None => key.to_string(),
        };
        let (shown, key) = (key, stored_key.as_str());
        // Serialised here; across replicas the store refuses a second use
        // made meanwhile (`replaces`), and the request replays the first.
        let _serial = self
            .keyed_submissions
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        let replay = |used: &KeyRecord| -> ServiceResult<Option<T>> {
            let Some(found) = find(&used.resource)? else {
                return Ok(None);
            };
            if used.fingerprint != fingerprint {
                return Err(ServiceError::Invalid(ValidationErrors::single(
                    "Idempotency-Key",
                    format!(
                        "{shown:?} was used for a different request ({})",
                        used.resource
                    ),
                )));
            }
            Ok(Some(found))
        };
        let window_start = Timestamp::ago(self.limits.idempotency_window);
        let used = self.store.idempotency_key(scope, key)?;
        if let Some(used) = used.as_ref().filter(|u| u.created_at >= window_start) {
            if let Some(found) = replay(used)? {
                return Ok((found, true));
            }
        }
        // Stored with the job or study, in the same transaction.
        let record = KeyRecord {
            scope,
            key: key.to_string(),
            fingerprint: fingerprint.to_string(),
            resource: String::new(),
            created_at: Timestamp::now(),
            replaces: used.map(|u| u.created_at),
        };
        match submit(Some(&record)) {
            Err(ServiceError::Store(e)) if e.key_taken => {
                // Another replica's use, committed meanwhile with its job.
                let used = self.store.idempotency_key(scope, key)?;
                match used.as_ref().map(&replay).transpose()?.flatten() {
                    Some(found) => Ok((found, true)),
                    None => Err(ServiceError::Conflict(format!(
                        "the idempotency key {shown:?} is being used by another request; retry"
                    ))),
                }
            }
            made => made.map(|made| (made, false)),
        }
    }

    /// Queues a job; 503-style [`ServiceError::QueueFull`] when the queue
    /// is full. The job is in the store (durably, for a persistent store)
    /// before this returns.
    pub fn submit_job(self: &Arc<Self>, caller: &Caller, new: NewJob) -> ServiceResult<Job> {
        self.submit_job_keyed(caller, new, None)
    }

    fn submit_job_keyed(
        self: &Arc<Self>,
        caller: &Caller,
        mut new: NewJob,
        key: Option<&KeyRecord>,
    ) -> ServiceResult<Job> {
        new.run.owner = caller.owner().cloned();
        self.admitted(caller, || self.queue_job(new, key))
    }

    /// Runs `queue` if the queue takes a submission by `caller` now
    /// ([`JobService::check_accepting`]), under the caller's key's lock:
    /// a key's concurrent requests cannot all pass its quota. The queue is
    /// the store's, shared by every replica: its bounds may be passed by
    /// the submissions in flight on other replicas at that moment.
    fn admitted<T>(
        &self,
        caller: &Caller,
        queue: impl FnOnce() -> ServiceResult<T>,
    ) -> ServiceResult<T> {
        let lock = self.submission_lock(caller);
        let _serial = lock
            .as_deref()
            .map(|l| l.lock().unwrap_or_else(PoisonError::into_inner));
        self.check_accepting(caller)?;
        queue()
    }

    fn queue_job(self: &Arc<Self>, new: NewJob, key: Option<&KeyRecord>) -> ServiceResult<Job> {
        self.check_budget(&RunShape {
            algorithms: std::slice::from_ref(&new.algorithm),
            population: new.run.population,
            iterations: new.run.iterations,
            dimension: new.run.scenario.largest_dimension(),
            runs: 1,
        })?;
        let recipe = JobRecipe {
            scenario: new.run.scenario.spec().clone(),
        };
        let job = self.store.insert_job(
            &mut |id| Job {
                id,
                run: new.run.queued(),
                algorithm: new.algorithm.clone(),
                progress: None,
                cancel_requested: false,
                stop_reason: None,
                error: None,
                result: None,
                study_run: None,
            },
            &recipe,
            key,
        )?;
        self.runner.wake();
        Ok(job)
    }

    /// A job with its live progress, if it has not finished.
    fn find_job(&self, id: JobId) -> ServiceResult<Option<Job>> {
        let mut job = self.store.job(id)?;
        if let Some(job) = &mut job {
            self.with_live_progress(job);
        }
        Ok(job)
    }

    fn with_live_progress(&self, job: &mut Job) {
        if job.run.status.is_finished() {
            return;
        }
        if let Some(progress) = self.runner.live_progress(job.id) {
            job.progress = Some(progress);
        }
    }

    /// The scenario a job was made from, rebuilt from the store (a job read
    /// back from a persistent store does not carry it); `None` if the job
    /// or its terrain is gone.
    pub fn stored_scenario(&self, id: JobId) -> ServiceResult<Option<Arc<Scenario>>> {
        let Some(recipe) = self.store.job_recipe(id)? else {
            return Ok(None);
        };
        Ok(self.runner.rebuild(&recipe.scenario)?.ok())
    }

    /// A job `caller` may see; 404 for one it may not, as for an unknown id.
    pub fn job(&self, caller: &Caller, id: JobId) -> ServiceResult<Job> {
        // A study's runs are the study's, not jobs of the API.
        self.find_job(id)?
            .filter(|job| job.study_run.is_none() && caller.sees(job.run.owner.as_ref()))
            .ok_or_else(|| not_found("job", id))
    }

    /// The jobs `caller` may see, newest first.
    pub fn list_jobs(
        &self,
        caller: &Caller,
        status: Option<JobStatus>,
        cursor: Option<u64>,
        limit: usize,
    ) -> ServiceResult<Page<Job>> {
        let mut page = self
            .store
            .list_jobs(status, caller.scope(), cursor, limit)?;
        for job in &mut page.items {
            self.with_live_progress(job);
        }
        Ok(page)
    }

    /// Asks a job to stop. A queued job is cancelled at once; a running one
    /// stops after its current iteration and keeps its best path.
    pub fn cancel_job(&self, caller: &Caller, id: JobId) -> ServiceResult<Job> {
        let job = self.job(caller, id)?;
        if job.run.status.is_finished() {
            return Err(ServiceError::Conflict(format!(
                "job {id} has already finished ({})",
                job.run.status.as_str()
            )));
        }
        // A queued job is cancelled now (no replica will claim it); a
        // running one stops after its current iteration: at once here,
        // within a heartbeat on another replica, which reads the request.
        let mut cancelled_now = false;
        let mut job = self
            .store
            .update_job(id, &mut |j| {
                let queued = j.run.status == JobStatus::Queued;
                cancelled_now = cancel_run(j) && queued;
            })?
            .ok_or_else(|| not_found("job", id))?;
        self.runner.stop_job(id);
        self.with_live_progress(&mut job);
        if cancelled_now {
            self.runner.job_ended(Some(job.clone()));
        }
        Ok(job)
    }

    /// Updates of a job running on this replica; `None` otherwise (read
    /// the store, where the replica running it writes its progress).
    pub fn subscribe(&self, id: JobId) -> Option<watch::Receiver<LiveState>> {
        self.runner.subscribe(id)
    }

    // ---- studies --------------------------------------------------------

    /// Queues a study (in the store before this returns).
    pub fn submit_study(self: &Arc<Self>, caller: &Caller, new: NewStudy) -> ServiceResult<Study> {
        self.submit_study_keyed(caller, new, None)
    }

    fn submit_study_keyed(
        self: &Arc<Self>,
        caller: &Caller,
        mut new: NewStudy,
        key: Option<&KeyRecord>,
    ) -> ServiceResult<Study> {
        new.run.owner = caller.owner().cloned();
        self.admitted(caller, || self.queue_study(new, key))
    }

    fn queue_study(
        self: &Arc<Self>,
        mut new: NewStudy,
        key: Option<&KeyRecord>,
    ) -> ServiceResult<Study> {
        if let Some(e) = new.evaluations {
            let limit = self.limits.max_evaluations;
            if e == 0 || e > limit {
                return Err(ServiceError::Limit {
                    limit: "max_evaluations",
                    value: limit,
                    errors: ValidationErrors::single(
                        "/evaluations",
                        format!(
                            "must be between 1 and the limit max_evaluations = {limit}, got {e}"
                        ),
                    ),
                });
            }
            // Every iteration spends at least one evaluation.
            new.run.iterations = usize::try_from(e).unwrap_or(usize::MAX);
        }
        let budget_iterations = match new.evaluations {
            // Checked as the iterations the evaluations would buy.
            Some(e) => (e / new.run.population.max(1) as u64)
                .saturating_sub(1)
                .max(1) as usize,
            None => new.run.iterations,
        };
        let total = new.algorithms.len().saturating_mul(new.runs);
        if total > self.limits.max_study_runs {
            return Err(ServiceError::Limit {
                limit: "max_study_runs",
                value: self.limits.max_study_runs as u64,
                errors: ValidationErrors::single(
                    "/runs",
                    format!(
                        "{} algorithms × {} runs = {total} runs exceeds the limit max_study_runs = {}",
                        new.algorithms.len(),
                        new.runs,
                        self.limits.max_study_runs
                    ),
                ),
            });
        }
        self.check_budget(&RunShape {
            algorithms: &new.algorithms,
            population: new.run.population,
            iterations: budget_iterations,
            dimension: new.run.scenario.largest_dimension(),
            runs: total,
        })?;
        let reference = match new.reference.take() {
            Some(r) if new.algorithms.iter().any(|a| a.name() == r) => r,
            Some(r) => {
                return Err(ServiceError::Invalid(ValidationErrors::single(
                    "/reference",
                    format!("{r:?} is not among the study's algorithms"),
                )))
            }
            None => new
                .algorithms
                .first()
                .map(|a| a.name().to_string())
                .unwrap_or_default(),
        };
        let recipe = StudyRecipe {
            scenario: new.run.scenario.spec().clone(),
            algorithms: new.algorithms.clone(),
            evaluations: new.evaluations,
            reference: reference.clone(),
        };
        let study = self.store.insert_study(
            &mut |id| Study {
                id,
                run: new.run.queued(),
                algorithms: new
                    .algorithms
                    .iter()
                    .map(|a| a.name().to_string())
                    .collect(),
                runs: new.runs,
                progress: StudyProgress {
                    completed_runs: 0,
                    total_runs: total,
                },
                cancel_requested: false,
                error: None,
                result: None,
            },
            &recipe,
            key,
        )?;
        self.runner.wake();
        Ok(study)
    }

    /// Cancels a study: a queued one at once, a running one as soon as
    /// each of its running runs has finished its current iteration, on
    /// whichever replica runs it (the runs done so far are not reported:
    /// a study's table compares complete runs).
    pub fn cancel_study(&self, caller: &Caller, id: StudyId) -> ServiceResult<Study> {
        let study = self.study(caller, id)?;
        if study.run.status.is_finished() {
            return Err(ServiceError::Conflict(format!(
                "study {id} has already finished ({})",
                study.run.status.as_str()
            )));
        }
        let mut cancelled_now = false;
        let study = self
            .store
            .update_study(id, &mut |s| {
                s.cancel_requested = true;
                if s.run.status == JobStatus::Queued {
                    s.run.finish(JobStatus::Cancelled);
                    cancelled_now = true;
                }
            })?
            .ok_or_else(|| not_found("study", id))?;
        if cancelled_now {
            self.runner.study_ended(Some(study.clone()));
            return Ok(study);
        }
        // Its runs are cancelled like jobs (a running one stops here at
        // once, on another replica at its next heartbeat); the study ends
        // cancelled when the last running one has stopped, now if none ran.
        self.runner.cancel_study_runs(id)?;
        self.runner.settle_study(id)?;
        Ok(self.store.study(id)?.unwrap_or(study))
    }

    /// The studies `caller` may see, newest first, without their tables.
    pub fn list_studies(
        &self,
        caller: &Caller,
        status: Option<JobStatus>,
        cursor: Option<u64>,
        limit: usize,
    ) -> ServiceResult<Page<Study>> {
        Ok(self
            .store
            .list_studies(status, caller.scope(), cursor, limit)?)
    }

    /// A study `caller` may see; 404 once it is unknown (never made, or
    /// forgotten by retention) and for one it may not see.
    pub fn study(&self, caller: &Caller, id: StudyId) -> ServiceResult<Study> {
        self.store
            .study(id)?
            .filter(|study| caller.sees(study.run.owner.as_ref()))
            .ok_or_else(|| not_found("study", id))
    }

    // ---- terrains -------------------------------------------------------

    /// Registers a terrain under a new id.
    pub fn register_terrain(&self, caller: &Caller, grid: Terrain) -> ServiceResult<TerrainView> {
        self.register_geo_terrain(caller, grid, None)
    }

    /// Registers a terrain with its geo-reference (if any) under a new id,
    /// within the terrain quota: a terrain larger than the whole quota is
    /// refused as invalid (422), one the stored terrains leave no room for
    /// as a full store (507).
    pub fn register_geo_terrain(
        &self,
        caller: &Caller,
        grid: Terrain,
        geo: Option<GeoFrame>,
    ) -> ServiceResult<TerrainView> {
        let quota = self.terrain_quota(caller);
        let bytes = stored_bytes(&grid.info());
        // Larger than a whole quota on its own: no deletion makes room.
        let whole = [
            (
                "max_terrain_bytes_per_key",
                quota.max_bytes_per_key,
                "for all of this API key's uploaded terrains together",
            ),
            (
                "max_terrain_bytes",
                quota.max_bytes,
                "for all uploaded terrains together",
            ),
        ];
        if let Some((limit, value, scope)) = whole.into_iter().find(|(_, v, _)| bytes > *v) {
            return Err(ServiceError::Limit {
                limit,
                value,
                errors: ValidationErrors::single(
                    "",
                    format!(
                        "the terrain's heights take {bytes} bytes, more than the limit \
                         {limit} = {value} {scope}"
                    ),
                ),
            });
        }
        let new = NewTerrain {
            grid: Arc::new(grid),
            geo,
            created_at: Timestamp::now(),
            owner: caller.owner().cloned(),
        };
        match self.store.insert_terrain(&new, &quota) {
            Ok(record) => Ok(record.view()),
            Err(InsertTerrainError::Store(e)) => Err(ServiceError::Store(e)),
            Err(InsertTerrainError::Full { limit, value, used }) => {
                let whose = terrains_of(limit);
                let detail = match limit {
                    "max_terrains" => format!(
                        "{used} uploaded terrains are stored, the limit {limit} = {value}; \
                         delete one (DELETE /v1/terrains/{{id}}) to make room"
                    ),
                    "max_terrains_per_key" => format!(
                        "this API key has {used} uploaded terrains stored, the limit {limit} = \
                         {value}; delete one (DELETE /v1/terrains/{{id}}) to make room"
                    ),
                    _ => format!(
                        "{whose} take {used} bytes; this one's {bytes} more would exceed the \
                         limit {limit} = {value}; delete some (DELETE /v1/terrains/{{id}}) to \
                         make room"
                    ),
                };
                Err(ServiceError::Full {
                    limit,
                    value,
                    detail,
                })
            }
        }
    }

    /// Stop uploads early when the quota is already used up (the store
    /// checks it again, atomically, when the terrain is stored).
    pub fn check_terrain_room(&self, caller: &Caller) -> ServiceResult<()> {
        let usage = self.store.terrain_usage(None)?;
        let quota = self.terrain_quota(caller);
        let owned = match caller {
            Caller::Key(owner) => Some(self.store.terrain_usage(Some(owner))?),
            _ => None,
        };
        match quota.refuses(usage, owned, 0) {
            Some(InsertTerrainError::Full { limit, value, used }) => Err(ServiceError::Full {
                limit,
                value,
                detail: format!(
                    "{} are at the limit {limit} = {value} ({used} stored); delete some \
                     (DELETE /v1/terrains/{{id}}) to make room",
                    terrains_of(limit)
                ),
            }),
            _ => Ok(()),
        }
    }

    /// The quota `caller`'s uploads are held to: an ordinary key's has its
    /// per-key limits, an admin's and an open service's only the totals.
    fn terrain_quota(&self, caller: &Caller) -> TerrainQuota {
        let per_key = matches!(caller, Caller::Key(_));
        TerrainQuota {
            max_terrains: self.limits.max_terrains,
            max_bytes: self.limits.max_terrain_bytes,
            max_terrains_per_key: if per_key {
                self.limits.max_terrains_per_key
            } else {
                usize::MAX
            },
            max_bytes_per_key: if per_key {
                self.limits.max_terrain_bytes_per_key
            } else {
                u64::MAX
            },
        }
    }

    /// A terrain's metadata (never its heights), if `caller` may see it:
    /// built-ins are everyone's.
    pub fn terrain(&self, caller: &Caller, id: &TerrainId) -> ServiceResult<TerrainRecord> {
        self.store
            .terrain(id)?
            .filter(|t| t.is_visible_in(caller.scope()))
            .ok_or_else(|| not_found("terrain", id))
    }

    /// A terrain `caller` may see with its grid, decoded through the cache
    /// if need be.
    pub fn load_terrain(&self, caller: &Caller, id: &TerrainId) -> ServiceResult<LoadedTerrain> {
        let record = self.terrain(caller, id)?;
        let grid = self
            .runner
            .terrain_grid(id)?
            .ok_or_else(|| not_found("terrain", id))?;
        Ok(LoadedTerrain { record, grid })
    }

    /// The built-ins and the uploads `caller` may see, newest first.
    pub fn list_terrains(
        &self,
        caller: &Caller,
        cursor: Option<u64>,
        limit: usize,
    ) -> ServiceResult<Page<TerrainView>> {
        let page = self.store.list_terrains(caller.scope(), cursor, limit)?;
        Ok(Page {
            items: page.items.iter().map(TerrainRecord::view).collect(),
            next_cursor: page.next_cursor,
        })
    }

    /// Deletes an upload `caller` may see (built-ins are read-only).
    pub fn delete_terrain(&self, caller: &Caller, id: &TerrainId) -> ServiceResult<()> {
        self.terrain(caller, id)?;
        let deleted = self.store.delete_terrain(id);
        if deleted.is_ok() {
            self.runner.forget_terrain(id);
        }
        deleted.map_err(|e| match e {
            DeleteError::NotFound => not_found("terrain", id),
            DeleteError::Builtin => {
                ServiceError::Conflict(format!("terrain {id} is built in and read-only"))
            }
            DeleteError::InUse(user) if self.run_is_visible(caller, &user) => {
                ServiceError::Conflict(format!(
                    "terrain {id} is used by {user}, which has not finished"
                ))
            }
            // Another key's run: named, it would tell that it exists.
            DeleteError::InUse(_) => ServiceError::Conflict(format!(
                "terrain {id} is used by a job or study that has not finished"
            )),
            DeleteError::Store(e) => ServiceError::Store(e),
        })
    }
}

impl JobService {
    /// Whether `caller` may see the job or study `id` names.
    fn run_is_visible(&self, caller: &Caller, id: &str) -> bool {
        if caller.scope().is_none() {
            return true;
        }
        if let Ok(job) = id.parse::<JobId>() {
            return self.job(caller, job).is_ok();
        }
        id.parse::<StudyId>()
            .is_ok_and(|study| self.study(caller, study).is_ok())
    }
}

/// Whose uploaded terrains a terrain quota's `limit` counts.
fn terrains_of(limit: &str) -> &'static str {
    if limit.ends_with("_per_key") {
        "this API key's uploaded terrains"
    } else {
        "the uploaded terrains"
    }
}

fn not_found(kind: &'static str, id: impl std::fmt::Display) -> ServiceError {
    ServiceError::NotFound {
        kind,
        id: id.to_string(),
    }
}
