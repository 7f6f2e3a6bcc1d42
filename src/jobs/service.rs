//! The job service: validates budgets against the configured limits, keeps
//! records in the [`Store`], runs work on the [`SolverPool`] and streams
//! progress back to the HTTP side over watch channels.
//!
//! Live progress (iteration, best cost) stays in memory and is laid over
//! the stored record when read; the store is written on state changes only.
//! After a restart, [`JobService::recover`] queues again whatever was queued
//! or running (runs are deterministic, so they end as they would have),
//! except runs the service kept dying under (`max_attempts`). Queued work
//! holds its scenario's description; its problem, and the terrain grid
//! under it, are built when it starts (through the terrain cache). On
//! shutdown, [`JobService::begin_shutdown`] refuses new work and starts no
//! queued run; runs still going when the process exits stay `queued` or
//! `running` in the store and run again on the next start.

use super::events::JobEvents;
use super::ids::{JobId, StudyId, TerrainId};
use super::model::{
    stored_bytes, Job, JobProgress, JobStatus, LoadedTerrain, Page, RunInfo, Study, StudyProgress,
    TerrainRecord, TerrainView,
};
use super::pool::{PoolStats, QueueFull, SolverPool};
use super::store::{
    DeleteError, InsertTerrainError, JobRecipe, KeyRecord, KeyScope, NewTerrain, Retention, Store,
    StoreError, StoreResult, StudyRecipe, TerrainQuota, TerrainUsage,
};
use super::store_health::StoreHealth;
use super::terrain_cache::{CacheStats, TerrainCache};
use super::time::{now_rfc3339, rfc3339_ago};
use crate::optim::{AlgorithmSpec, Budget, Control, Progress, StopReason};
use crate::planning::budget::{self, BudgetLimits, BudgetRefusal, RunShape};
use crate::planning::plan::{plan, PlanResult, PlanSettings};
use crate::planning::study::{run_study_with, StudySpec};
use crate::planning::{Initialization, Planner, Scenario, ScenarioSpec, ValidationErrors};
use crate::terrain::GeoFrame;
use crate::terrain::{self, Terrain};
use std::collections::HashMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock, PoisonError};
use std::time::{Duration, Instant};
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
    /// Estimated peak memory of one job or study ([`crate::optim::memory`]).
    pub max_job_memory_bytes: u64,
    /// Times the service may stop while a run runs before the run fails.
    pub max_attempts: u32,
    /// Budget of the cache of decoded terrain grids.
    pub terrain_cache_bytes: u64,
    /// Uploaded terrains kept, in number and in bytes of heights.
    pub max_terrains: usize,
    pub max_terrain_bytes: u64,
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

/// What the watch channel of a live job carries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiveState {
    pub status: JobStatus,
    pub progress: Option<JobProgress>,
}

struct LiveJob {
    cancel: AtomicBool,
    updates: watch::Sender<LiveState>,
}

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
    pool: SolverPool,
    /// Decoded grids of uploaded terrains, within `--terrain-cache-mb`.
    terrain_cache: TerrainCache,
    limits: Limits,
    live: Mutex<HashMap<JobId, Arc<LiveJob>>>,
    /// The stop flag of every running study, by id.
    study_stops: Mutex<HashMap<StudyId, Arc<AtomicBool>>>,
    /// Serialises submissions that carry an idempotency key.
    keyed_submissions: Mutex<()>,
    /// Told when a job or study reaches its final state (webhooks, metrics).
    events: OnceLock<Arc<dyn JobEvents>>,
    /// Set on shutdown: no new submissions, no queued run starts.
    draining: AtomicBool,
    /// Whether lifecycle writes reach the store (readiness).
    health: StoreHealth,
}

impl JobService {
    /// The service over `store` and `pool`, with the built-in terrains registered.
    ///
    /// A store error here (registering the built-ins) is logged; readiness
    /// then reports the store.
    pub fn new(store: Arc<dyn Store>, pool: SolverPool, limits: Limits) -> Arc<JobService> {
        for name in terrain::BUILTIN_NAMES {
            if let Some(grid) = terrain::builtin(name) {
                let record = TerrainRecord {
                    id: TerrainId::builtin(name),
                    builtin: true,
                    created_at: now_rfc3339(),
                    info: grid.info(),
                    geo: None,
                };
                if let Err(e) = store.put_builtin_terrain(&record, Arc::new(grid)) {
                    tracing::error!(terrain = %record.id, error = %e, "cannot register a built-in terrain");
                }
            }
        }
        Arc::new(JobService {
            store,
            pool,
            terrain_cache: TerrainCache::new(limits.terrain_cache_bytes),
            limits,
            live: Mutex::new(HashMap::new()),
            study_stops: Mutex::new(HashMap::new()),
            keyed_submissions: Mutex::new(()),
            events: OnceLock::new(),
            draining: AtomicBool::new(false),
            health: StoreHealth::default(),
        })
    }

    /// The store behind the service (the webhook outbox shares it).
    pub fn store(&self) -> Arc<dyn Store> {
        Arc::clone(&self.store)
    }

    /// Sets the listener told about finished jobs and studies (once; false
    /// if one was already set).
    pub fn set_events(&self, events: Arc<dyn JobEvents>) -> bool {
        self.events.set(events).is_ok()
    }

    fn job_ended(&self, job: Option<Job>) {
        if let (Some(events), Some(job)) = (self.events.get(), job) {
            events.job_finished(&job);
        }
    }

    /// Queues again every job and study the store holds as queued or
    /// running (a restart), oldest first, beyond the queue's length if need
    /// be. Call it after the listeners are set ([`JobService::set_events`]):
    /// recovered work may end at once. A job or study whose cancellation
    /// was asked for is cancelled instead (and its end announced); one
    /// that can no longer be built (its terrain is gone) fails, saying why.
    /// Returns how many jobs and studies were queued again.
    pub fn recover(self: &Arc<Self>) -> Result<(usize, usize), StoreError> {
        let mut jobs = 0;
        for (job, recipe) in self.store.unfinished_jobs()? {
            let id = job.id;
            if job.cancel_requested {
                let cancelled = self
                    .store
                    .update_job(id, &mut |j| j.run.finish(JobStatus::Cancelled))?;
                self.job_ended(cancelled);
                continue;
            }
            if let Some(reason) = self.unrecoverable("job", &job.run, &recipe.scenario)? {
                let failed = self.store.update_job(id, &mut |j| {
                    j.run.finish(JobStatus::Failed);
                    j.error = Some(reason.clone());
                })?;
                self.job_ended(failed);
                continue;
            }
            self.store
                .update_job(id, &mut |j| requeue(&mut j.run, &mut j.progress))?;
            let settings = PlanSettings {
                algorithm: job.algorithm.clone(),
                budget: Budget::new(job.run.population, job.run.iterations),
                seed: job.run.seed,
                initialization: job.run.initialization,
                guided_share: crate::planning::initialization::GUIDED_SHARE,
                polish: job.run.polish,
            };
            self.queue_job(id, recipe.scenario, settings, true)
                .map_err(|_| StoreError::permanent("the solver pool refused a recovered job"))?;
            jobs += 1;
        }
        let mut studies = 0;
        for (study, recipe) in self.store.unfinished_studies()? {
            let id = study.id;
            if study.cancel_requested {
                let cancelled = self
                    .store
                    .update_study(id, &mut |s| s.run.finish(JobStatus::Cancelled))?;
                self.study_ended(cancelled);
                continue;
            }
            if let Some(reason) = self.unrecoverable("study", &study.run, &recipe.scenario)? {
                let failed = self.store.update_study(id, &mut |s| {
                    s.run.finish(JobStatus::Failed);
                    s.error = Some(reason.clone());
                })?;
                self.study_ended(failed);
                continue;
            }
            self.store.update_study(id, &mut |s| {
                requeue(&mut s.run, &mut None);
                s.progress.completed_runs = 0;
            })?;
            let mut budget = Budget::new(study.run.population, study.run.iterations);
            if let Some(e) = recipe.evaluations {
                budget = budget.with_max_evaluations(e);
            }
            let spec = StudySpec {
                algorithms: recipe.algorithms,
                runs: study.runs,
                seed: study.run.seed,
                budget,
                initialization: study.run.initialization,
                polish: study.run.polish,
                guided_share: crate::planning::initialization::GUIDED_SHARE,
            };
            self.queue_study(
                id,
                recipe.scenario,
                study.run.scenario.clone(),
                spec,
                recipe.reference,
                true,
            )
            .map_err(|_| StoreError::permanent("the solver pool refused a recovered study"))?;
            studies += 1;
        }
        Ok((jobs, studies))
    }

    /// Why a run found unfinished at start-up must not run again, if it
    /// must not: the service stopped `max_attempts` times while it ran (so
    /// running it again would likely stop the service again), or its
    /// terrain is gone. Reads the terrain's metadata only, never its heights.
    fn unrecoverable(
        &self,
        kind: &str,
        run: &RunInfo,
        scenario: &ScenarioSpec,
    ) -> Result<Option<String>, StoreError> {
        let max = self.limits.max_attempts;
        if run.status == JobStatus::Running && run.attempts >= max {
            return Ok(Some(format!(
                "the service stopped {} while running this {kind}; it is not run again \
                 (max_attempts = {max})",
                times(run.attempts)
            )));
        }
        let known = match scenario.terrain.parse::<TerrainId>() {
            Ok(id) => self.store.terrain(&id)?.is_some(),
            Err(_) => false,
        };
        Ok((!known).then(|| {
            format!(
                "cannot run again after a restart: terrain {} no longer exists",
                scenario.terrain
            )
        }))
    }

    /// Gives back the attempt of every run still running (the process is
    /// exiting on purpose, after its grace period): a deliberate stop is
    /// not a crash, so it does not count towards `max_attempts`.
    pub fn release_running(&self) {
        let release = |run: &mut RunInfo| {
            if run.status == JobStatus::Running {
                run.attempts = run.attempts.saturating_sub(1);
            }
        };
        let result = self.store.unfinished_jobs().and_then(|jobs| {
            for (job, _) in jobs {
                self.store
                    .update_job(job.id, &mut |j| release(&mut j.run))?;
            }
            for (study, _) in self.store.unfinished_studies()? {
                self.store
                    .update_study(study.id, &mut |s| release(&mut s.run))?;
            }
            Ok(())
        });
        if let Err(e) = result {
            tracing::warn!(error = %e, "cannot give back the attempts of running work");
        }
    }

    /// A stored scenario, validated again over its stored terrain
    /// (decoded through the cache); the solver thread plans it.
    /// `Err` is a store failure (it may work later); `Ok(Err(reason))` is
    /// for good: the terrain is gone, or the scenario no longer validates.
    fn rebuild(&self, spec: &ScenarioSpec) -> StoreResult<Result<Arc<Scenario>, String>> {
        let gone = || format!("terrain {} no longer exists", spec.terrain);
        let Ok(id) = spec.terrain.parse::<TerrainId>() else {
            return Ok(Err(gone()));
        };
        let Some(grid) = self.terrain_grid(&id)? else {
            return Ok(Err(gone()));
        };
        Ok(Scenario::new(spec.clone(), grid)
            .map(Arc::new)
            .map_err(|e| e.to_string()))
    }

    /// [`StoreHealth::persist`], given up at shutdown.
    fn persist<T>(&self, what: &str, write: impl FnMut() -> StoreResult<T>) -> Option<T> {
        self.health
            .persist(what, &|| self.is_shutting_down(), write)
    }

    /// A terrain's grid: built-ins from the store, which holds them; the
    /// others through the cache of decoded grids.
    fn terrain_grid(&self, id: &TerrainId) -> StoreResult<Option<Arc<Terrain>>> {
        match id {
            TerrainId::Builtin(_) => self.store.terrain_grid(id),
            TerrainId::User(_) => self.terrain_cache.get(id, || self.store.terrain_grid(id)),
        }
    }

    /// What the cache of decoded grids holds (metrics).
    pub fn terrain_cache_stats(&self) -> CacheStats {
        self.terrain_cache.stats()
    }

    /// What the uploaded terrains take in the store (metrics).
    pub fn terrain_usage(&self) -> ServiceResult<TerrainUsage> {
        Ok(self.store.terrain_usage()?)
    }

    /// Refuses new submissions (503) and starts no queued run from now on.
    pub fn begin_shutdown(&self) {
        self.draining.store(true, Ordering::Release);
    }

    pub fn is_shutting_down(&self) -> bool {
        self.draining.load(Ordering::Acquire)
    }

    /// True when no run is on a solver thread and none waits to start.
    pub fn is_idle(&self) -> bool {
        let stats = self.pool.stats();
        stats.running == 0 && stats.queued == 0
    }

    /// Whether a submission would be taken now: not while draining (503),
    /// not with the queue full (503). Asked before the expensive part of
    /// validating a plan; the submission itself asks again.
    pub fn check_accepting(&self) -> ServiceResult<()> {
        self.refuse_when_draining()?;
        let stats = self.pool.stats();
        if stats.queued >= stats.queue_length {
            return Err(ServiceError::QueueFull(QueueFull {
                queue_length: stats.queue_length,
            }));
        }
        Ok(())
    }

    fn refuse_when_draining(&self) -> ServiceResult<()> {
        if self.is_shutting_down() {
            Err(ServiceError::ShuttingDown)
        } else {
            Ok(())
        }
    }

    /// Forgets what the retention settings say (logged, never fatal).
    fn prune(&self) {
        let retention = Retention {
            keep: self.limits.retained_jobs,
            finished_before: self.limits.retention.map(rfc3339_ago),
            keys_before: Some(rfc3339_ago(self.limits.idempotency_window)),
        };
        match self.store.prune(&retention) {
            Ok(0) => {}
            Ok(n) => tracing::debug!(
                forgotten = n,
                "retention: finished jobs and studies removed"
            ),
            Err(e) => tracing::warn!(error = %e, "retention: pruning failed"),
        }
    }

    /// Applies retention now (the periodic sweep calls this).
    pub fn apply_retention(&self) {
        self.prune();
    }

    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    pub fn pool_stats(&self) -> PoolStats {
        self.pool.stats()
    }

    /// Ready when the store answers, the pool has threads and the service
    /// is not shutting down.
    pub fn is_ready(&self) -> bool {
        !self.is_shutting_down()
            && self.health.is_writable()
            && self.store.is_ready()
            && self.pool.stats().solver_threads > 0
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
            runs_at_once: self.pool.stats().solver_threads,
        }
    }

    /// The work a run may do is bounded up front by [`Self::check_budget`]
    /// and at run time by the deadline. No evaluation cap is set here: an
    /// evaluation cap is a budget the algorithms' schedules follow
    /// (`Context::progress_fraction`), so a safety cap would change results.
    fn run_budget(&self, population: usize, iterations: usize) -> Budget {
        Budget::new(population, iterations).with_deadline(Instant::now() + self.limits.job_deadline)
    }

    // ---- jobs -----------------------------------------------------------

    /// [`JobService::submit_job`] once per idempotency key: `key` is the
    /// key with the request's fingerprint. A repeat of the same request gets
    /// the job the first one made (`true` = replayed), a different request
    /// under the key is refused.
    pub fn submit_job_once(
        self: &Arc<Self>,
        key: Option<(&str, &str)>,
        new: NewJob,
    ) -> ServiceResult<(Job, bool)> {
        self.submit_once(
            KeyScope::Jobs,
            key,
            |id| match id.parse() {
                Ok(id) => self.find_job(id),
                Err(_) => Ok(None),
            },
            |key| self.submit_job_keyed(new, key),
        )
    }

    /// [`JobService::submit_study`] once per idempotency key (see
    /// [`JobService::submit_job_once`]).
    pub fn submit_study_once(
        self: &Arc<Self>,
        key: Option<(&str, &str)>,
        new: NewStudy,
    ) -> ServiceResult<(Study, bool)> {
        self.submit_once(
            KeyScope::Studies,
            key,
            |id| match id.parse() {
                Ok(id) => Ok(self.store.study(id)?),
                Err(_) => Ok(None),
            },
            |key| self.submit_study_keyed(new, key),
        )
    }

    /// Submits once per (scope, key) within the idempotency window. A key
    /// whose job or study has been forgotten (retention) is free again.
    fn submit_once<T>(
        &self,
        scope: KeyScope,
        key: Option<(&str, &str)>,
        find: impl Fn(&str) -> ServiceResult<Option<T>>,
        submit: impl FnOnce(Option<&KeyRecord>) -> ServiceResult<T>,
    ) -> ServiceResult<(T, bool)> {
        let Some((key, fingerprint)) = key else {
            return submit(None).map(|made| (made, false));
        };
        let _serial = self
            .keyed_submissions
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        let window_start = rfc3339_ago(self.limits.idempotency_window);
        if let Some(used) = self.store.idempotency_key(scope, key)? {
            if used.created_at >= window_start {
                if let Some(found) = find(&used.resource)? {
                    if used.fingerprint != fingerprint {
                        return Err(ServiceError::Invalid(ValidationErrors::single(
                            "Idempotency-Key",
                            format!(
                                "{key:?} was used for a different request ({})",
                                used.resource
                            ),
                        )));
                    }
                    return Ok((found, true));
                }
            }
        }
        // Stored with the job or study, in the same transaction.
        let record = KeyRecord {
            scope,
            key: key.to_string(),
            fingerprint: fingerprint.to_string(),
            resource: String::new(),
            created_at: now_rfc3339(),
        };
        submit(Some(&record)).map(|made| (made, false))
    }

    /// Queues a job; 503-style [`ServiceError::QueueFull`] when the queue
    /// is full. The job is in the store (durably, for a persistent store)
    /// before this returns.
    pub fn submit_job(self: &Arc<Self>, new: NewJob) -> ServiceResult<Job> {
        self.submit_job_keyed(new, None)
    }

    fn submit_job_keyed(
        self: &Arc<Self>,
        new: NewJob,
        key: Option<&KeyRecord>,
    ) -> ServiceResult<Job> {
        self.refuse_when_draining()?;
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
            },
            &recipe,
            key,
        )?;
        let settings = PlanSettings {
            algorithm: new.algorithm,
            budget: Budget::new(new.run.population, new.run.iterations),
            seed: new.run.seed,
            initialization: new.run.initialization,
            guided_share: crate::planning::initialization::GUIDED_SHARE,
            polish: new.run.polish,
        };
        if let Err(full) = self.queue_job(job.id, recipe.scenario, settings, false) {
            self.store.remove_job(job.id)?;
            return Err(ServiceError::QueueFull(full));
        }
        Ok(job)
    }

    /// Puts a stored, queued job on the pool with its live channel;
    /// `recovered` jobs may go beyond the queue's length. The queue holds
    /// the scenario's description, not its problem: a waiting job keeps no
    /// terrain grid in memory.
    fn queue_job(
        self: &Arc<Self>,
        id: JobId,
        scenario: ScenarioSpec,
        settings: PlanSettings,
        recovered: bool,
    ) -> Result<(), QueueFull> {
        let (updates, _) = watch::channel(LiveState {
            status: JobStatus::Queued,
            progress: None,
        });
        let live = Arc::new(LiveJob {
            cancel: AtomicBool::new(false),
            updates,
        });
        self.live_map().insert(id, Arc::clone(&live));
        let service = Arc::clone(self);
        let task = move || service.run_job(id, &live, &scenario, settings);
        let submitted = if recovered {
            self.pool.submit_unbounded(task);
            Ok(())
        } else {
            self.pool.submit(task)
        };
        if submitted.is_err() {
            self.live_map().remove(&id);
        }
        submitted
    }

    fn live_map(&self) -> std::sync::MutexGuard<'_, HashMap<JobId, Arc<LiveJob>>> {
        self.live.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Runs on a solver thread.
    fn run_job(
        &self,
        id: JobId,
        live: &LiveJob,
        scenario: &ScenarioSpec,
        mut settings: PlanSettings,
    ) {
        // On shutdown a queued job stays queued, to run after the restart.
        if self.is_shutting_down() {
            self.live_map().remove(&id);
            return;
        }
        // Given up (shutdown, a permanent error): it stays queued in the
        // store and runs after a restart.
        let Some(problem) = self.persist("a job's scenario", || self.rebuild(scenario)) else {
            self.live_map().remove(&id);
            return;
        };
        let problem = match problem {
            Ok(problem) => problem,
            Err(reason) => {
                let failed = self.persist("a job that cannot run", || {
                    self.store.update_job(id, &mut |j| {
                        if j.run.status == JobStatus::Queued {
                            j.run.finish(JobStatus::Failed);
                            j.error = Some(format!("cannot run: {reason}"));
                        }
                    })
                });
                if let Some(Some(job)) = failed {
                    live.updates.send_modify(|s| s.status = job.run.status);
                    if job.run.status == JobStatus::Failed {
                        self.job_ended(Some(job));
                    }
                }
                self.live_map().remove(&id);
                return;
            }
        };
        let problem = &problem;
        // Queued → running under the store's lock, unless a DELETE got there first.
        // Started only when the write that says so went through (a failed
        // attempt may have run the closure).
        let mut start = false;
        let written = self.persist("a job's start", || {
            start = false;
            self.store.update_job(id, &mut |j| start = j.run.start())
        });
        if written.is_none() || !start {
            self.live_map().remove(&id);
            return;
        }
        live.updates.send_modify(|s| s.status = JobStatus::Running);
        settings.budget = self.run_budget(settings.budget.population, settings.budget.iterations);
        let mut observer = |p: &Progress| {
            let progress = JobProgress {
                iteration: p.iteration,
                max_iterations: p.max_iterations,
                evaluations: p.evaluations,
                best_cost: p.best_cost,
            };
            // In memory only: the store is written on state changes.
            live.updates.send_modify(|s| s.progress = Some(progress));
            if live.cancel.load(Ordering::Acquire) {
                Control::Stop
            } else {
                Control::Continue
            }
        };
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            let planner = Planner::new(Arc::clone(problem))?;
            plan(&planner, &settings, &mut observer)
        }));
        match outcome {
            Ok(Ok(result)) => {
                let status = if result.stop_reason == StopReason::Cancelled {
                    JobStatus::Cancelled
                } else {
                    JobStatus::Succeeded
                };
                self.finish_job(id, live, status, Some(result), None);
            }
            Ok(Err(e)) => self.finish_job(id, live, JobStatus::Failed, None, Some(e.to_string())),
            Err(_) => self.finish_job(
                id,
                live,
                JobStatus::Failed,
                None,
                Some("internal error: the optimizer panicked".into()),
            ),
        }
    }

    fn finish_job(
        &self,
        id: JobId,
        live: &LiveJob,
        status: JobStatus,
        result: Option<PlanResult>,
        error: Option<String>,
    ) {
        // Applied again on every attempt, so it clones rather than takes.
        let written = self.persist("a finished job", || {
            self.store.update_job(id, &mut |j| {
                j.run.finish(status);
                if let Some(r) = &result {
                    j.stop_reason = Some(r.stop_reason);
                    if let Some(last) = r.convergence.last() {
                        j.progress = Some(JobProgress {
                            iteration: last.iteration,
                            max_iterations: j.run.iterations,
                            evaluations: last.evaluations,
                            best_cost: last.best_cost,
                        });
                    }
                    j.result = Some(r.clone());
                }
                j.error = error.clone();
            })
        });
        // Not written (shutdown): the record stays running and the job runs
        // again, with the same result, after the restart.
        if let Some(finished) = written {
            self.job_ended(finished);
        }
        live.updates.send_modify(|s| s.status = status);
        self.live_map().remove(&id);
        self.prune();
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
        if let Some(live) = self.live_map().get(&job.id) {
            if let Some(progress) = live.updates.borrow().progress {
                job.progress = Some(progress);
            }
        }
    }

    /// The scenario a job was made from, rebuilt from the store (a job read
    /// back from a persistent store does not carry it); `None` if the job
    /// or its terrain is gone.
    pub fn stored_scenario(&self, id: JobId) -> ServiceResult<Option<Arc<Scenario>>> {
        let Some(recipe) = self.store.job_recipe(id)? else {
            return Ok(None);
        };
        Ok(self.rebuild(&recipe.scenario)?.ok())
    }

    pub fn job(&self, id: JobId) -> ServiceResult<Job> {
        self.find_job(id)?.ok_or_else(|| not_found("job", id))
    }

    pub fn list_jobs(
        &self,
        status: Option<JobStatus>,
        cursor: Option<u64>,
        limit: usize,
    ) -> ServiceResult<Page<Job>> {
        let mut page = self.store.list_jobs(status, cursor, limit)?;
        for job in &mut page.items {
            self.with_live_progress(job);
        }
        Ok(page)
    }

    /// Asks a job to stop. A queued job is cancelled at once; a running one
    /// stops after its current iteration and keeps its best path.
    pub fn cancel_job(&self, id: JobId) -> ServiceResult<Job> {
        let job = self.job(id)?;
        if job.run.status.is_finished() {
            return Err(ServiceError::Conflict(format!(
                "job {id} has already finished ({})",
                job.run.status.as_str()
            )));
        }
        let live = self.live_map().get(&id).cloned();
        if let Some(live) = &live {
            live.cancel.store(true, Ordering::Release);
        }
        // A queued job is cancelled now (its solver task will skip it); a
        // running one is cancelled by its observer after this iteration.
        let mut cancelled_now = false;
        let mut job = self
            .store
            .update_job(id, &mut |j| {
                j.cancel_requested = true;
                if j.run.status == JobStatus::Queued {
                    j.run.finish(JobStatus::Cancelled);
                    cancelled_now = true;
                }
            })?
            .ok_or_else(|| not_found("job", id))?;
        self.with_live_progress(&mut job);
        if let (Some(live), JobStatus::Cancelled) = (&live, job.run.status) {
            live.updates
                .send_modify(|s| s.status = JobStatus::Cancelled);
        }
        if cancelled_now {
            self.job_ended(Some(job.clone()));
        }
        Ok(job)
    }

    /// Updates of a live job; `None` once it has finished (read the store).
    pub fn subscribe(&self, id: JobId) -> Option<watch::Receiver<LiveState>> {
        self.live_map().get(&id).map(|l| l.updates.subscribe())
    }

    // ---- studies --------------------------------------------------------

    /// Queues a study (in the store before this returns).
    pub fn submit_study(self: &Arc<Self>, new: NewStudy) -> ServiceResult<Study> {
        self.submit_study_keyed(new, None)
    }

    fn submit_study_keyed(
        self: &Arc<Self>,
        mut new: NewStudy,
        key: Option<&KeyRecord>,
    ) -> ServiceResult<Study> {
        self.refuse_when_draining()?;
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
        let mut budget = Budget::new(new.run.population, new.run.iterations);
        if let Some(e) = new.evaluations {
            budget = budget.with_max_evaluations(e);
        }
        let spec = StudySpec {
            algorithms: new.algorithms,
            runs: new.runs,
            seed: new.run.seed,
            budget,
            initialization: new.run.initialization,
            polish: new.run.polish,
            guided_share: crate::planning::initialization::GUIDED_SHARE,
        };
        let queued = self.queue_study(
            study.id,
            recipe.scenario,
            new.run.scenario_name,
            spec,
            reference,
            false,
        );
        if let Err(full) = queued {
            self.store.remove_study(study.id)?;
            return Err(ServiceError::QueueFull(full));
        }
        Ok(study)
    }

    /// Puts a stored, queued study on the pool (with its scenario's
    /// description, as [`Self::queue_job`] does).
    fn queue_study(
        self: &Arc<Self>,
        id: StudyId,
        scenario: ScenarioSpec,
        name: String,
        spec: StudySpec,
        reference: String,
        recovered: bool,
    ) -> Result<(), QueueFull> {
        let service = Arc::clone(self);
        let task = move || service.run_study(id, &scenario, &name, spec, &reference);
        if recovered {
            self.pool.submit_unbounded(task);
            Ok(())
        } else {
            self.pool.submit(task)
        }
    }

    /// Runs on a solver thread; the runs spread over the pool.
    fn run_study(
        &self,
        id: StudyId,
        scenario: &ScenarioSpec,
        name: &str,
        spec: StudySpec,
        reference: &str,
    ) {
        if self.is_shutting_down() {
            return;
        }
        let Some(problem) = self.persist("a study's scenario", || self.rebuild(scenario)) else {
            return;
        };
        let problem = match problem {
            Ok(problem) => problem,
            Err(reason) => {
                let failed = self.persist("a study that cannot run", || {
                    self.store.update_study(id, &mut |s| {
                        if s.run.status == JobStatus::Queued {
                            s.run.finish(JobStatus::Failed);
                            s.error = Some(format!("cannot run: {reason}"));
                        }
                    })
                });
                if let Some(Some(study)) = failed {
                    if study.run.status == JobStatus::Failed {
                        self.study_ended(Some(study));
                    }
                }
                return;
            }
        };
        let problem = &problem;
        // Registered before the start, so a cancellation that sees the
        // study running always finds its flag.
        let stop = Arc::new(AtomicBool::new(false));
        self.study_stops().insert(id, Arc::clone(&stop));
        // Removed however this ends (a panic outside the runs included).
        let registered = Deregister(|| {
            self.study_stops().remove(&id);
        });
        let mut start = false;
        let written = self.persist("a study's start", || {
            start = false;
            self.store.update_study(id, &mut |s| start = s.run.start())
        });
        if written.is_some() && start {
            self.run_started_study(id, problem, name, spec, reference, &stop);
        }
        drop(registered);
        self.prune();
    }

    fn study_stops(&self) -> std::sync::MutexGuard<'_, HashMap<StudyId, Arc<AtomicBool>>> {
        self.study_stops
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Runs a study that has just started, until it ends or `stop` is set.
    fn run_started_study(
        &self,
        id: StudyId,
        problem: &Arc<Scenario>,
        name: &str,
        mut spec: StudySpec,
        reference: &str,
        stop: &AtomicBool,
    ) {
        let cap = spec.budget.max_evaluations;
        spec.budget = self.run_budget(spec.budget.population, spec.budget.iterations);
        spec.budget.max_evaluations = cap;
        let done = AtomicUsize::new(0);
        let on_run = |_: &PlanResult| {
            let completed = done.fetch_add(1, Ordering::AcqRel) + 1;
            if let Err(e) = self
                .store
                .update_study(id, &mut |s| s.progress.completed_runs = completed)
            {
                tracing::warn!(study = %id, error = %e, "cannot store a study's progress");
            }
        };
        let stopped = || stop.load(Ordering::Acquire);
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            let planner = Planner::new(Arc::clone(problem))?;
            run_study_with(&planner, name, &spec, &on_run, &stopped)
        }));
        let (status, report, error) = match outcome {
            Ok(Ok(None)) => (JobStatus::Cancelled, None, None),
            Ok(Ok(Some(mut report))) => {
                // The reference was checked at submission; names match the table's rows.
                let _ = report.compare_with(reference);
                (JobStatus::Succeeded, Some(report), None)
            }
            Ok(Err(e)) => (JobStatus::Failed, None, Some(e.to_string())),
            Err(_) => (
                JobStatus::Failed,
                None,
                Some("internal error: the optimizer panicked".to_string()),
            ),
        };
        let written = self.persist("a finished study", || {
            self.store.update_study(id, &mut |s| {
                s.run.finish(status);
                s.result = report.clone();
                s.error = error.clone();
            })
        });
        if let Some(finished) = written {
            self.study_ended(finished);
        }
    }

    fn study_ended(&self, study: Option<Study>) {
        if let (Some(events), Some(study)) = (self.events.get(), study) {
            events.study_finished(&study);
        }
    }

    /// Cancels a study: a queued one at once, a running one as soon as
    /// each of its runs has finished its current iteration (the runs done
    /// so far are not reported: a study's table compares complete runs).
    pub fn cancel_study(&self, id: StudyId) -> ServiceResult<Study> {
        let study = self.study(id)?;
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
        // Looked up after the update: a study this update saw running had
        // registered its flag before it started.
        if study.run.status == JobStatus::Running {
            if let Some(stop) = self.study_stops().get(&id) {
                stop.store(true, Ordering::Release);
            }
        }
        if cancelled_now {
            self.study_ended(Some(study.clone()));
        }
        Ok(study)
    }

    /// Studies newest first, without their tables.
    pub fn list_studies(
        &self,
        status: Option<JobStatus>,
        cursor: Option<u64>,
        limit: usize,
    ) -> ServiceResult<Page<Study>> {
        Ok(self.store.list_studies(status, cursor, limit)?)
    }

    /// A study; 404 once it is unknown (never made, or forgotten by retention).
    pub fn study(&self, id: StudyId) -> ServiceResult<Study> {
        self.store.study(id)?.ok_or_else(|| not_found("study", id))
    }

    // ---- terrains -------------------------------------------------------

    /// Registers a terrain under a new id.
    pub fn register_terrain(&self, grid: Terrain) -> ServiceResult<TerrainView> {
        self.register_geo_terrain(grid, None)
    }

    /// Registers a terrain with its geo-reference (if any) under a new id,
    /// within the terrain quota: a terrain larger than the whole quota is
    /// refused as invalid (422), one the stored terrains leave no room for
    /// as a full store (507).
    pub fn register_geo_terrain(
        &self,
        grid: Terrain,
        geo: Option<GeoFrame>,
    ) -> ServiceResult<TerrainView> {
        let quota = self.terrain_quota();
        let bytes = stored_bytes(&grid.info());
        if bytes > quota.max_bytes {
            return Err(ServiceError::Limit {
                limit: "max_terrain_bytes",
                value: quota.max_bytes,
                errors: ValidationErrors::single(
                    "",
                    format!(
                        "the terrain's heights take {bytes} bytes, more than the limit \
                         max_terrain_bytes = {} for all uploaded terrains together",
                        quota.max_bytes
                    ),
                ),
            });
        }
        let new = NewTerrain {
            grid: Arc::new(grid),
            geo,
            created_at: now_rfc3339(),
        };
        match self.store.insert_terrain(&new, &quota) {
            Ok(record) => Ok(record.view()),
            Err(InsertTerrainError::Store(e)) => Err(ServiceError::Store(e)),
            Err(InsertTerrainError::Full { limit, value, used }) => {
                let detail = match limit {
                    "max_terrains" => format!(
                        "{used} uploaded terrains are stored, the limit max_terrains = {value}; \
                         delete one (DELETE /v1/terrains/{{id}}) to make room"
                    ),
                    _ => format!(
                        "the uploaded terrains take {used} bytes; this one's {bytes} more would \
                         exceed the limit max_terrain_bytes = {value}; delete some \
                         (DELETE /v1/terrains/{{id}}) to make room"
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
    pub fn check_terrain_room(&self) -> ServiceResult<()> {
        let usage = self.store.terrain_usage()?;
        let quota = self.terrain_quota();
        match quota.refuses(usage, 0) {
            Some(InsertTerrainError::Full { limit, value, used }) => Err(ServiceError::Full {
                limit,
                value,
                detail: format!(
                    "the uploaded terrains are at the limit {limit} = {value} ({used} stored); \
                     delete some (DELETE /v1/terrains/{{id}}) to make room"
                ),
            }),
            _ => Ok(()),
        }
    }

    fn terrain_quota(&self) -> TerrainQuota {
        TerrainQuota {
            max_terrains: self.limits.max_terrains,
            max_bytes: self.limits.max_terrain_bytes,
        }
    }

    /// A terrain's metadata (never its heights).
    pub fn terrain(&self, id: &TerrainId) -> ServiceResult<TerrainRecord> {
        self.store
            .terrain(id)?
            .ok_or_else(|| not_found("terrain", id))
    }

    /// A terrain with its grid, decoded through the cache if need be.
    pub fn load_terrain(&self, id: &TerrainId) -> ServiceResult<LoadedTerrain> {
        let record = self.terrain(id)?;
        let grid = self
            .terrain_grid(id)?
            .ok_or_else(|| not_found("terrain", id))?;
        Ok(LoadedTerrain { record, grid })
    }

    pub fn list_terrains(
        &self,
        cursor: Option<u64>,
        limit: usize,
    ) -> ServiceResult<Page<TerrainView>> {
        let page = self.store.list_terrains(cursor, limit)?;
        Ok(Page {
            items: page.items.iter().map(TerrainRecord::view).collect(),
            next_cursor: page.next_cursor,
        })
    }

    pub fn delete_terrain(&self, id: &TerrainId) -> ServiceResult<()> {
        let deleted = self.store.delete_terrain(id);
        if deleted.is_ok() {
            self.terrain_cache.forget(id);
        }
        deleted.map_err(|e| match e {
            DeleteError::NotFound => not_found("terrain", id),
            DeleteError::Builtin => {
                ServiceError::Conflict(format!("terrain {id} is built in and read-only"))
            }
            DeleteError::InUse(user) => ServiceError::Conflict(format!(
                "terrain {id} is used by {user}, which has not finished"
            )),
            DeleteError::Store(e) => ServiceError::Store(e),
        })
    }
}

fn not_found(kind: &'static str, id: impl std::fmt::Display) -> ServiceError {
    ServiceError::NotFound {
        kind,
        id: id.to_string(),
    }
}

/// "once", "twice", "3 times".
fn times(n: u32) -> String {
    match n {
        1 => "once".into(),
        2 => "twice".into(),
        n => format!("{n} times"),
    }
}

/// Back to queued, as if never started (recovery after a restart).
fn requeue(run: &mut RunInfo, progress: &mut Option<JobProgress>) {
    run.status = JobStatus::Queued;
    run.timestamps.started_at = None;
    run.timestamps.finished_at = None;
    *progress = None;
}

/// Runs its closure when dropped.
struct Deregister<F: FnMut()>(F);

impl<F: FnMut()> Drop for Deregister<F> {
    fn drop(&mut self) {
        (self.0)()
    }
}
