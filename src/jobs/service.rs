//! The job service: the facade the API calls, over small parts that each
//! do one thing and point one way:
//!
//! - submission ([`Submission`]: a plan job or a study, each checking
//!   itself against the [`Limits`]), through [`Idempotency`] and
//!   [`Admission`] into the [`Store`];
//! - the [`Runner`], which claims queued runs from the store and runs them
//!   (on this replica or on any other on the same store), with their live
//!   progress, cancellation, events, recovery and retention;
//! - the [`TerrainRegistry`].
//!
//! Submitting only stores a queued record and wakes the runner, so the
//! queue is the store's: every replica's submissions, bounded by
//! `queue_length` in all. After a restart the runner queues again
//! whatever the dead process was running (runs are deterministic, so they
//! end as they would have), except runs the service kept dying under
//! (`max_attempts`). Queued work holds its scenario's description; its
//! problem, and the terrain grid under it, are built when it starts
//! (through the terrain cache).

use super::admission::Admission;
use super::error::{not_found, ServiceError, ServiceResult};
use super::events::JobEvents;
use super::idempotency::Idempotency;
use super::ids::{JobId, StudyId};
use super::limits::Limits;
use super::model::{Job, JobStatus, Page, Study};
use super::owner::Caller;
use super::pool::{PoolStats, SolverPool};
use super::runner::{LiveState, Reaped, ReplicaSettings, Runner};
use super::store::{cancel_run, Store, StoreError, TypedRuns};
use super::submission::{NewJob, NewStudy, Queue, Submission};
use super::terrain_cache::CacheStats;
use super::terrain_registry::TerrainRegistry;
use crate::planning::Scenario;
use std::sync::Arc;
use tokio::sync::watch;

pub struct JobService {
    store: Arc<dyn Store>,
    runner: Arc<Runner>,
    limits: Limits,
    idempotency: Idempotency,
    admission: Admission,
    terrains: TerrainRegistry,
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
        let runner = Arc::new(Runner::new(
            Arc::clone(&store),
            pool,
            limits.clone(),
            replica,
        ));
        Arc::new(JobService {
            idempotency: Idempotency::new(Arc::clone(&store), limits.idempotency_window),
            admission: Admission::new(
                Arc::clone(&store),
                Arc::clone(&runner),
                limits.max_queued_per_key,
            ),
            terrains: TerrainRegistry::new(Arc::clone(&store), Arc::clone(&runner), limits.clone()),
            store,
            runner,
            limits,
        })
    }

    /// The store behind the service (the webhook outbox shares it).
    pub fn store(&self) -> Arc<dyn Store> {
        Arc::clone(&self.store)
    }

    /// The built-in and uploaded terrains.
    pub fn terrains(&self) -> &TerrainRegistry {
        &self.terrains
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

    /// Whether a submission by `caller` would be taken now (503 while
    /// draining or with the queue full, 429 at the key's share). Asked
    /// before the expensive part of validating a plan; the submission
    /// itself asks again.
    pub fn check_accepting(&self, caller: &Caller) -> ServiceResult<()> {
        self.admission.check(caller)
    }

    /// Applies retention now (the periodic sweep calls this).
    pub fn apply_retention(&self) {
        self.runner.prune();
    }

    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// Objective evaluations of the jobs and study runs this replica has
    /// run, running ones as far as they have got.
    pub fn evaluations(&self) -> u64 {
        self.runner.evaluations()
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

    fn queue(&self) -> Queue<'_> {
        Queue {
            store: self.store.as_ref(),
            runner: &self.runner,
            limits: &self.limits,
        }
    }

    // ---- submission -----------------------------------------------------

    /// Queues a job or a study for `caller`, once per idempotency key
    /// (`key`: the key with the request's fingerprint; `true` = a repeat
    /// of the request that made it, replayed). It is in the store (durably,
    /// for a persistent store) before this returns.
    pub fn submit<S: Submission>(
        &self,
        caller: &Caller,
        key: Option<(&str, &str)>,
        mut new: S,
    ) -> ServiceResult<(S::Made, bool)> {
        new.run_mut().owner = caller.owner().cloned();
        let queue = self.queue();
        let made = self.idempotency.once(
            S::SCOPE,
            caller,
            key,
            // A key's resource is an id of the kind it was used for.
            |id| match id.parse() {
                Ok(id) => S::find(&queue, id),
                Err(_) => Ok(None),
            },
            |key| self.admission.admitted(caller, || new.queue(&queue, key)),
        )?;
        if !made.1 {
            self.runner.wake();
        }
        Ok(made)
    }

    // ---- jobs -----------------------------------------------------------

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
        NewJob::find(&self.queue(), id)?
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
            self.runner.with_live_progress(job);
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
        self.runner.with_live_progress(&mut job);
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
        NewStudy::find(&self.queue(), id)?
            .filter(|study| caller.sees(study.run.owner.as_ref()))
            .ok_or_else(|| not_found("study", id))
    }

    /// A study `caller` may see and its runs so far, without their results,
    /// in (instance, algorithm, run) order.
    pub fn study_with_runs(
        &self,
        caller: &Caller,
        id: StudyId,
    ) -> ServiceResult<(Study, Vec<Job>)> {
        let study = self.study(caller, id)?;
        let runs = self.store.study_runs(id, false)?;
        Ok((study, runs))
    }
}
