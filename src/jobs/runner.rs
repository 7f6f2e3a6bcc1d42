//! The runner: takes queued runs from the store and runs them.
//!
//! Every replica on a store runs one. Its scheduler thread claims the
//! oldest queued job whenever a solver thread is free ([`Store::claim`]:
//! queued → running under this replica's lease, one replica per run; a
//! study is fanned out into one job per run, see `jobs/fan_out.rs`),
//! renews the lease of every run it holds once a second
//! (writing their progress and reading back a cancellation asked of any
//! replica), and queues again the runs whose lease expired: their replica
//! died, so another one runs them from scratch (runs are deterministic, so
//! they end as they would have), up to `max_attempts` starts per run.
//!
//! Live progress stays in memory between heartbeats (watch channels the
//! event streams follow). A write a run's lifecycle depends on (its end,
//! a failure) is retried until the store takes it, the process shuts
//! down, or the run's lease has expired, when it is another replica's.

use super::events::JobEvents;
use super::fan_out::{study_outcome, study_report, StudyOutcome};
use super::ids::{JobId, StudyId, TerrainId};
use super::limits::Limits;
use super::model::{Job, JobProgress, JobStatus, Lease, RunInfo, Study, StudyRun};
use super::pool::{PoolStats, SolverPool};
use super::store::{JobRecipe, Retention, Store, StoreError, StoreResult, TypedRuns};
use super::store_health::StoreHealth;
use super::terrain_cache::{CacheStats, TerrainCache};
use super::time::{unix_ms, Timestamp};
use crate::optim::{Budget, Control, Progress, StopReason};
use crate::planning::{
    plan, PlanResult, PlanSettings, Planner, Scenario, ScenarioSpec, StudyReport, Symmetry,
};
use crate::terrain::Terrain;
use std::collections::HashMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, OnceLock, PoisonError};
use std::time::{Duration, Instant};
use tokio::sync::watch;

/// How often the scheduler renews leases and writes progress: progress
/// another replica reads is at most this old.
pub const HEARTBEAT: Duration = Duration::from_secs(1);
/// How often an idle scheduler looks for work other replicas queued.
const CLAIM_POLL: Duration = Duration::from_millis(250);
/// How often expired leases are looked for.
const REAP_EVERY: Duration = Duration::from_secs(2);

/// Who this replica is and how long its claims hold without a renewal.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReplicaSettings {
    /// Unique among the replicas on one store.
    pub id: String,
    /// A run whose replica has not renewed its lease for this long is
    /// queued again by another (many heartbeats: one slow write is no death).
    pub lease: Duration,
}

impl ReplicaSettings {
    /// An id of this host and process, and a random part (a restarted
    /// process never takes its predecessor's id).
    pub fn generated_id() -> String {
        let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .ok()
            .map(|h| h.trim().to_string())
            .filter(|h| !h.is_empty())
            .unwrap_or_else(|| "replica".to_string());
        format!(
            "{host}-{}-{:08x}",
            std::process::id(),
            rand::random::<u32>()
        )
    }
}

/// What the watch channel of a live job carries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiveState {
    pub status: JobStatus,
    pub progress: Option<JobProgress>,
}

/// A run on this replica: its claim, its stop flag, and until when its
/// lease holds.
struct LocalRun {
    /// The lease it was claimed under (its claim token).
    claim: Lease,
    stop: AtomicBool,
    /// Unix ms: the lease as last renewed.
    lease_until: AtomicU64,
}

impl LocalRun {
    fn new(lease: &Lease) -> LocalRun {
        LocalRun {
            claim: lease.clone(),
            stop: AtomicBool::new(false),
            lease_until: AtomicU64::new(lease.expires_at_ms),
        }
    }

    fn lease_expired(&self) -> bool {
        self.lease_until.load(Ordering::Acquire) < unix_ms()
    }
}

struct LiveJob {
    run: LocalRun,
    updates: watch::Sender<LiveState>,
}

/// Which kind of run, for the log.
#[derive(Clone, Copy)]
enum Kind {
    Job,
    /// One run of a study (a job the API does not show).
    StudyRun,
    Study,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Job => "job",
            Kind::StudyRun => "study run",
            Kind::Study => "study",
        }
    }
}

/// How many runs [`Runner::reap`] queued again, and failed or cancelled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Reaped {
    pub requeued: usize,
    pub ended: usize,
}

/// What [`Runner::reap`] does with one run: queue it again, or end it.
type OrphanOutcome = Result<(), (JobStatus, Option<String>)>;

impl Reaped {
    /// Counts one run's outcome; `announce` its end if it ended.
    fn count(&mut self, outcome: Option<&OrphanOutcome>, announce: impl FnOnce()) {
        match outcome {
            Some(Ok(())) => self.requeued += 1,
            Some(Err(_)) => {
                self.ended += 1;
                announce();
            }
            None => {}
        }
    }
}

pub struct Runner {
    store: Arc<dyn Store>,
    pool: SolverPool,
    /// Decoded grids of uploaded terrains, within `--terrain-cache-mb`.
    terrain_cache: TerrainCache,
    limits: Limits,
    replica: ReplicaSettings,
    jobs: Mutex<HashMap<JobId, Arc<LiveJob>>>,
    /// Told when a job or study reaches its final state (webhooks, metrics).
    events: OnceLock<Arc<dyn JobEvents>>,
    /// Objective evaluations of every run this replica has run, added as
    /// each iteration ends (the `/metrics` counter).
    evaluations: AtomicU64,
    /// Set on shutdown: no queued run starts.
    draining: AtomicBool,
    /// Set once the runs are given back: the scheduler ends.
    stopped: AtomicBool,
    /// Whether lifecycle writes reach the store (readiness).
    health: StoreHealth,
    /// Set when there may be work to claim; the scheduler waits on it.
    wake: (Mutex<bool>, Condvar),
    /// Runs claimed here and not yet done (lowered before the scheduler
    /// is woken, so a finished run's thread counts as free at once).
    active: AtomicUsize,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl Runner {
    pub fn new(
        store: Arc<dyn Store>,
        pool: SolverPool,
        limits: Limits,
        replica: ReplicaSettings,
    ) -> Runner {
        Runner {
            store,
            pool,
            terrain_cache: TerrainCache::new(limits.terrain_cache_bytes),
            limits,
            replica,
            jobs: Mutex::new(HashMap::new()),
            events: OnceLock::new(),
            evaluations: AtomicU64::new(0),
            draining: AtomicBool::new(false),
            stopped: AtomicBool::new(false),
            health: StoreHealth::default(),
            wake: (Mutex::new(false), Condvar::new()),
            active: AtomicUsize::new(0),
        }
    }

    pub fn replica(&self) -> &ReplicaSettings {
        &self.replica
    }

    /// Sets the listener told about finished jobs and studies (once).
    pub fn set_events(&self, events: Arc<dyn JobEvents>) -> bool {
        self.events.set(events).is_ok()
    }

    /// Tells the listeners a job ended; for a study's run, settles the
    /// study instead, which reports its own end.
    pub fn job_ended(&self, job: Option<Job>) {
        let Some(job) = job else {
            return;
        };
        if let Some(run) = job.study_run {
            if let Err(e) = self.settle_study(run.study) {
                // The reaper settles it at its next look.
                tracing::warn!(study = %run.study, error = %e, "cannot settle a study");
            }
            return;
        }
        if let Some(events) = self.events.get() {
            events.job_finished(&job);
        }
    }

    pub fn study_ended(&self, study: Option<Study>) {
        if let (Some(events), Some(study)) = (self.events.get(), study) {
            events.study_finished(&study);
        }
    }

    fn lease_end(&self) -> u64 {
        unix_ms().saturating_add(self.replica.lease.as_millis() as u64)
    }

    /// A lease for a new claim.
    fn new_claim(&self) -> Lease {
        Lease {
            replica: self.replica.id.clone(),
            claim: format!("{:016x}", rand::random::<u64>()),
            expires_at_ms: self.lease_end(),
        }
    }

    /// `run`'s lease, renewed from now.
    fn renewal(&self, run: &LocalRun) -> Lease {
        Lease {
            expires_at_ms: self.lease_end(),
            ..run.claim.clone()
        }
    }

    // ---- the scheduler --------------------------------------------------

    /// Starts the scheduler thread (claims, and requeues the runs of dead
    /// replicas) and the heartbeat thread (renews leases), each on its own
    /// so a slow store call in one never delays the other. Call it once
    /// the listeners are set: runs it claims may end at once.
    pub fn start(self: &Arc<Self>) -> std::io::Result<()> {
        let weak = Arc::downgrade(self);
        self.store
            .watch_queue(Arc::new(move || match weak.upgrade() {
                Some(runner) if !runner.stopped.load(Ordering::Acquire) => {
                    runner.wake();
                    true
                }
                _ => false,
            }));
        let runner = Arc::clone(self);
        std::thread::Builder::new()
            .name("ridgeline-heartbeat".into())
            .spawn(move || {
                while !runner.stopped.load(Ordering::Acquire) {
                    let started = Instant::now();
                    runner.heartbeat();
                    std::thread::sleep(HEARTBEAT.saturating_sub(started.elapsed()));
                }
            })?;
        let runner = Arc::clone(self);
        std::thread::Builder::new()
            .name("ridgeline-scheduler".into())
            .spawn(move || runner.schedule())
            .map(|_| ())
    }

    /// Tells the scheduler there may be work to claim (a submission).
    pub fn wake(&self) {
        *lock(&self.wake.0) = true;
        self.wake.1.notify_one();
    }

    fn schedule(self: Arc<Self>) {
        let mut last_reap = Instant::now();
        while !self.stopped.load(Ordering::Acquire) {
            if last_reap.elapsed() >= REAP_EVERY {
                last_reap = Instant::now();
                if let Err(e) = self.reap(false) {
                    tracing::warn!(error = %e, "cannot look for runs whose replica died");
                }
            }
            while self.claim_next() {}
            let woken = lock(&self.wake.0);
            let (mut woken, _) = self
                .wake
                .1
                .wait_timeout_while(woken, CLAIM_POLL, |w| !*w)
                .unwrap_or_else(PoisonError::into_inner);
            *woken = false;
        }
    }

    fn has_free_thread(&self) -> bool {
        self.active.load(Ordering::Acquire) < self.pool.stats().solver_threads
    }

    /// Claims one run and puts it on the pool; false when there was none
    /// to claim (or no thread to run it, or the store failed).
    fn claim_next(self: &Arc<Self>) -> bool {
        if self.is_shutting_down() || !self.has_free_thread() {
            return false;
        }
        let lease = self.new_claim();
        let claimed = match self.store.claim(&lease) {
            Ok(Some(claimed)) => claimed,
            Ok(None) => return false,
            Err(e) => {
                tracing::warn!(error = %e, "cannot claim queued work");
                return false;
            }
        };
        self.start_job(claimed.job, claimed.recipe, &lease);
        true
    }

    fn start_job(self: &Arc<Self>, job: Job, recipe: JobRecipe, lease: &Lease) {
        let (updates, _) = watch::channel(LiveState {
            status: JobStatus::Running,
            progress: None,
        });
        let live = Arc::new(LiveJob {
            run: LocalRun::new(lease),
            updates,
        });
        self.active.fetch_add(1, Ordering::AcqRel);
        // A run claimed again here (its earlier claim lapsed while the store
        // stalled) stops its earlier thread, whose end no longer counts.
        if let Some(earlier) = lock(&self.jobs).insert(job.id, Arc::clone(&live)) {
            earlier.run.stop.store(true, Ordering::Release);
        }
        let settings = job.plan_settings(self.run_budget(job.run.population, job.run.iterations));
        let runner = Arc::clone(self);
        self.pool.submit_unbounded(move || {
            // However the run ends (a panic outside the optimizer included).
            let _done = Done(|| {
                let mut jobs = lock(&runner.jobs);
                if jobs.get(&job.id).is_some_and(|l| Arc::ptr_eq(l, &live)) {
                    jobs.remove(&job.id);
                }
                drop(jobs);
                runner.after_run();
            });
            if let Some(run) = &job.study_run {
                // A run of a study that ended or is being cancelled (its
                // cancellation missed this run) ends without running.
                match runner.persist("a study's state", &live.run, || runner.is_wanted(run)) {
                    Some(true) => {}
                    Some(false) => {
                        runner.finish_job(job.id, &live, JobStatus::Cancelled, None, None);
                        return;
                    }
                    None => return,
                }
            }
            // A study's run plans in its frame: the image of the scenario.
            runner.run_job(job.id, &live, &recipe.scenario, job.frame(), settings);
        });
    }

    /// A solver thread is free again: claim, and forget old runs.
    fn after_run(&self) {
        self.active.fetch_sub(1, Ordering::AcqRel);
        self.wake();
        self.prune();
    }

    /// The work a run may do is bounded up front by the budget check and
    /// at run time by the deadline. No evaluation cap is set here: an
    /// evaluation cap is a budget the algorithms' schedules follow
    /// (`Context::progress_fraction`), so a safety cap would change results.
    fn run_budget(&self, population: usize, iterations: usize) -> Budget {
        let budget = Budget::new(population, iterations);
        // A deadline past what an Instant can hold is no deadline.
        match Instant::now().checked_add(self.limits.job_deadline) {
            Some(deadline) => budget.with_deadline(deadline),
            None => budget,
        }
    }

    // ---- leases ---------------------------------------------------------

    /// Renews the lease of every run this replica holds, writes the jobs'
    /// progress, and stops the runs whose cancellation was asked (of any
    /// replica) or whose lease another replica has taken.
    fn heartbeat(&self) {
        let jobs: Vec<_> = lock(&self.jobs)
            .iter()
            .map(|(id, live)| (*id, Arc::clone(live)))
            .collect();
        for (id, live) in jobs {
            let progress = live.updates.borrow().progress;
            let lease = self.renewal(&live.run);
            let mut held = false;
            let written = self.store.update_job(id, &mut |j| {
                held = j.run.is_held_under(&lease);
                if held {
                    j.run.lease = Some(lease.clone());
                    if progress.is_some() {
                        j.progress = progress;
                    }
                }
            });
            self.beat(
                Kind::Job,
                &id.to_string(),
                &live.run,
                &lease,
                held,
                written.map(|j| j.map(|j| j.cancel_requested)),
            );
        }
    }

    /// What one renewal says about a local run.
    fn beat(
        &self,
        kind: Kind,
        id: &str,
        run: &LocalRun,
        lease: &Lease,
        held: bool,
        written: StoreResult<Option<bool>>,
    ) {
        match written {
            Ok(Some(cancel_requested)) if held => {
                run.lease_until
                    .store(lease.expires_at_ms, Ordering::Release);
                if cancel_requested {
                    run.stop.store(true, Ordering::Release);
                }
            }
            // Already ended (a cancellation of a run that had not
            // started), or taken over after this replica was thought dead:
            // its end is not this replica's to write.
            Ok(_) => {
                if !run.stop.swap(true, Ordering::AcqRel) {
                    tracing::warn!(
                        kind = kind.name(),
                        id,
                        "no longer held by this replica; stopped"
                    );
                }
            }
            Err(e) => {
                tracing::warn!(kind = kind.name(), id, error = %e, "cannot renew a lease");
            }
        }
    }

    /// Queues again (or fails, past `max_attempts`, or cancels, if asked)
    /// every running run no replica runs any more: its lease expired, or
    /// it is claimed under this replica's id but not run here (a process
    /// before this one under the same id, or a write this one gave up);
    /// with `all`, every running run not run here (at the start of the
    /// only process on a store). Runs on the scheduler thread, the only
    /// one that adds local runs, so a run claimed here is never taken.
    pub fn reap(&self, all: bool) -> StoreResult<Reaped> {
        let now = unix_ms();
        let local_jobs: HashMap<JobId, Lease> = lock(&self.jobs)
            .iter()
            .map(|(id, live)| (*id, live.run.claim.clone()))
            .collect();
        let orphaned = |run: &RunInfo, local: Option<&Lease>| {
            run.status == JobStatus::Running
                && !local.is_some_and(|l| run.is_held_under(l))
                && (all || run.lease_expired(now) || run.is_claimed_by(&self.replica.id))
        };
        let mut reaped = Reaped::default();
        for job in self.store.running_jobs()? {
            let local = local_jobs.get(&job.id);
            if !orphaned(&job.run, local) {
                continue;
            }
            let kind = match job.study_run {
                Some(_) => Kind::StudyRun,
                None => Kind::Job,
            };
            let mut outcome = None;
            let updated = self.store.update_job(job.id, &mut |j| {
                outcome = orphaned(&j.run, local)
                    .then(|| self.orphan_outcome(kind, &j.run, j.cancel_requested));
                if let Some(outcome) = &outcome {
                    match settle(&mut j.run, outcome) {
                        Ok(()) => j.progress = None,
                        Err(error) => j.error = error,
                    }
                }
            })?;
            reaped.count(outcome.as_ref(), || self.job_ended(updated));
        }
        for study in every_page(|cursor| {
            self.store
                .list_studies(Some(JobStatus::Running), None, cursor, 100)
        })? {
            // A study's runs are reaped as jobs; the study is settled from
            // them (in case the replica that ended its last run could not).
            match self.settle_study(study.id) {
                Ok(true) => continue,
                // Started by a build that ran studies whole, on one replica.
                Ok(false) => {}
                Err(e) => {
                    tracing::warn!(study = %study.id, error = %e, "cannot settle a study");
                    continue;
                }
            }
            if !orphaned(&study.run, None) {
                continue;
            }
            let mut outcome = None;
            let updated = self.store.update_study(study.id, &mut |s| {
                outcome = orphaned(&s.run, None)
                    .then(|| self.orphan_outcome(Kind::Study, &s.run, s.cancel_requested));
                if let Some(outcome) = &outcome {
                    match settle(&mut s.run, outcome) {
                        Ok(()) => s.progress.completed_runs = 0,
                        Err(error) => s.error = error,
                    }
                }
            })?;
            reaped.count(outcome.as_ref(), || self.study_ended(updated));
        }
        if reaped.requeued > 0 {
            self.wake();
        }
        Ok(reaped)
    }

    /// What becomes of a run whose replica died: `Ok` to queue it again,
    /// or the final status (and error) it ends with.
    fn orphan_outcome(&self, kind: Kind, run: &RunInfo, cancel_requested: bool) -> OrphanOutcome {
        let max = self.limits.max_attempts;
        if cancel_requested {
            Err((JobStatus::Cancelled, None))
        } else if run.attempts >= max {
            Err((
                JobStatus::Failed,
                Some(format!(
                    "the service stopped {} while running this {}; it is not run again \
                     (max_attempts = {max})",
                    times(run.attempts),
                    kind.name()
                )),
            ))
        } else {
            Ok(())
        }
    }

    /// At the end of a deliberate stop: every run this replica still holds
    /// is queued again, its attempt given back (a stop is not a crash), for
    /// another replica or the next start to run from scratch. The
    /// scheduler ends.
    pub fn release_running(&self) {
        self.stopped.store(true, Ordering::Release);
        self.wake();
        // Queued again with its attempt given back, or, if its
        // cancellation was asked for, ended cancelled (true).
        let release = |run: &mut RunInfo, claim: &Lease, cancel_requested: bool| {
            if !run.is_held_under(claim) {
                return false;
            }
            if cancel_requested {
                run.finish(JobStatus::Cancelled);
                return true;
            }
            run.requeue();
            run.attempts = run.attempts.saturating_sub(1);
            false
        };
        let jobs: Vec<(JobId, Lease)> = lock(&self.jobs)
            .iter()
            .map(|(id, live)| (*id, live.run.claim.clone()))
            .collect();
        for (id, claim) in jobs {
            let mut cancelled = false;
            let released = self.store.update_job(id, &mut |j| {
                cancelled = release(&mut j.run, &claim, j.cancel_requested);
                if !cancelled && j.run.status == JobStatus::Queued {
                    j.progress = None;
                }
            });
            match released {
                Ok(job) if cancelled => self.job_ended(job),
                Ok(_) => {}
                Err(e) => tracing::warn!(job = %id, error = %e, "cannot give back a running job"),
            }
        }
    }

    // ---- running --------------------------------------------------------

    /// [`StoreHealth::persist`] for a run: given up at shutdown, or once
    /// the run's lease has expired (another replica may have it now).
    fn persist<T>(
        &self,
        what: &str,
        run: &LocalRun,
        write: impl FnMut() -> StoreResult<T>,
    ) -> Option<T> {
        self.health.persist(
            what,
            &|| self.is_shutting_down() || run.lease_expired(),
            write,
        )
    }

    /// Runs a claimed job on a solver thread.
    fn run_job(
        &self,
        id: JobId,
        live: &LiveJob,
        scenario: &ScenarioSpec,
        frame: Symmetry,
        settings: PlanSettings,
    ) {
        let Some(problem) = self.persist("a job's scenario", &live.run, || self.rebuild(scenario))
        else {
            return;
        };
        let problem = problem.and_then(|s| frame.image(s));
        let problem = match problem {
            Ok(problem) => problem,
            Err(reason) => {
                let error = format!("cannot run: {reason}");
                self.finish_job(id, live, JobStatus::Failed, None, Some(error));
                return;
            }
        };
        let mut counted = 0;
        let mut observer = |p: &Progress| {
            self.evaluations
                .fetch_add(p.evaluations.saturating_sub(counted), Ordering::Relaxed);
            counted = p.evaluations;
            let progress = JobProgress {
                iteration: p.iteration,
                max_iterations: p.max_iterations,
                evaluations: p.evaluations,
                best_cost: p.best_cost,
            };
            // In memory; the heartbeat writes it to the store.
            live.updates.send_modify(|s| s.progress = Some(progress));
            if live.run.stop.load(Ordering::Acquire) {
                Control::Stop
            } else {
                Control::Continue
            }
        };
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            let planner = Planner::new(Arc::clone(&problem))?;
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

    /// Writes a job's end, if this replica still holds it.
    fn finish_job(
        &self,
        id: JobId,
        live: &LiveJob,
        status: JobStatus,
        result: Option<PlanResult>,
        error: Option<String>,
    ) {
        let mut held = false;
        // Applied again on every attempt, so it clones rather than takes.
        let written = self.persist("a finished job", &live.run, || {
            self.store.update_job(id, &mut |j| {
                held = j.run.is_held_under(&live.run.claim);
                if !held {
                    return;
                }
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
        // Not written (shutdown, lease expired): the record stays running
        // and the job runs again elsewhere, with the same result.
        let final_status = match written {
            Some(Some(job)) if held => {
                let status = job.run.status;
                self.job_ended(Some(job));
                status
            }
            Some(Some(job)) => job.run.status,
            _ => status,
        };
        live.updates.send_modify(|s| s.status = final_status);
    }

    // ---- what the service asks ------------------------------------------

    /// Stops a job running here after its current iteration (its
    /// cancellation is in the store; another replica's heartbeat reads it).
    pub fn stop_job(&self, id: JobId) {
        if let Some(live) = lock(&self.jobs).get(&id) {
            live.run.stop.store(true, Ordering::Release);
        }
    }

    // ---- studies --------------------------------------------------------

    /// Settles a running study from the jobs of its runs: its progress,
    /// and its end once a run has failed or every run has ended (the
    /// table made from their results). Any replica may settle any study,
    /// as often as it likes: the first to write the end writes it, and
    /// each would write the same. A cancellation asked of the study is
    /// passed on to runs that have not heard of it (a DELETE whose own
    /// pass failed half-way). False when the study has no runs (a build
    /// that ran studies whole started it).
    pub fn settle_study(&self, id: StudyId) -> StoreResult<bool> {
        let runs = self.store.study_runs(id, false);
        if runs.as_ref().is_ok_and(Vec::is_empty) {
            return Ok(false);
        }
        let Some(study) = self.store.study(id)? else {
            return Ok(true);
        };
        if study.run.status != JobStatus::Running {
            return Ok(true);
        }
        let failed = |what: &str, e: StoreError| {
            let error = format!("cannot {what}: {}", e.message);
            Some((JobStatus::Failed, None, Some(error)))
        };
        let mut completed = 0;
        let end = match runs {
            Err(e) if e.transient => return Err(e),
            // A record no build can read: the study can never end otherwise.
            Err(e) => failed("read its runs", e),
            Ok(runs) => {
                let unheard = |j: &Job| !j.run.status.is_finished() && !j.cancel_requested;
                if study.cancel_requested && runs.iter().any(unheard) {
                    self.cancel_study_runs(id)?;
                }
                completed = runs
                    .iter()
                    .filter(|j| j.run.status == JobStatus::Succeeded)
                    .count();
                match study_outcome(&study, &runs) {
                    StudyOutcome::Running => None,
                    StudyOutcome::Ended { status, error } => Some((status, None, error)),
                    StudyOutcome::Succeeded => match self.study_table(&study) {
                        Ok(Ok(report)) => Some((JobStatus::Succeeded, Some(report), None)),
                        Ok(Err(e)) => Some((
                            JobStatus::Failed,
                            None,
                            Some(format!("cannot make the study's table: {e}")),
                        )),
                        Err(e) if e.transient => return Err(e),
                        Err(e) => failed("read its runs' results", e),
                    },
                }
            }
        };
        if end.is_none() && completed <= study.progress.completed_runs {
            return Ok(true);
        }
        let mut ended = false;
        let written = self.store.update_study(id, &mut |s| {
            if s.run.status != JobStatus::Running {
                return;
            }
            s.progress.completed_runs = s.progress.completed_runs.max(completed);
            let Some((status, report, error)) = &end else {
                return;
            };
            ended = true;
            if *status == JobStatus::Succeeded && s.cancel_requested {
                // Cancelled since its runs were read: no table.
                s.run.finish(JobStatus::Cancelled);
                return;
            }
            s.run.finish(*status);
            s.result = report.clone();
            s.error = error.clone();
        })?;
        if ended {
            let unfinished = written
                .as_ref()
                .is_some_and(|s| s.run.status != JobStatus::Succeeded);
            self.study_ended(written);
            // The table needs every run: the others need not run (a run
            // this misses ends when it is claimed, see `run_job`).
            if unfinished {
                if let Err(e) = self.cancel_study_runs(id) {
                    tracing::warn!(study = %id, error = %e, "cannot cancel an ended study's runs");
                }
            }
        }
        Ok(true)
    }

    /// The table of a study whose runs all succeeded: `Err` when the store
    /// fails, `Ok(Err(reason))` when the table cannot be made.
    fn study_table(&self, study: &Study) -> StoreResult<Result<StudyReport, String>> {
        let runs = self.store.study_runs(study.id, true)?;
        Ok(self
            .store
            .study_recipe(study.id)?
            .ok_or_else(|| "its recipe is gone".to_string())
            .and_then(|recipe| study_report(study, &recipe, &runs)))
    }

    /// Whether the run `run` of a study is still wanted: its study is
    /// running and no cancellation was asked of it.
    fn is_wanted(&self, run: &StudyRun) -> StoreResult<bool> {
        Ok(self
            .store
            .study(run.study)?
            .is_some_and(|s| s.run.status == JobStatus::Running && !s.cancel_requested))
    }

    /// Cancels the runs of a study that have not ended: queued ones at
    /// once, running ones (here or on any replica) after their current
    /// iteration. Settling the study is the caller's.
    pub fn cancel_study_runs(&self, id: StudyId) -> StoreResult<()> {
        for run in self.store.cancel_study_runs(id)? {
            self.stop_job(run);
        }
        Ok(())
    }

    /// `job` with the progress it has made here since its last write to
    /// the store, if it runs here.
    pub fn with_live_progress(&self, job: &mut Job) {
        if job.run.status.is_finished() {
            return;
        }
        let live = lock(&self.jobs)
            .get(&job.id)
            .and_then(|live| live.updates.borrow().progress);
        if let Some(progress) = live {
            job.progress = Some(progress);
        }
    }

    /// Objective evaluations of the jobs and study runs run here so far,
    /// running ones included.
    pub fn evaluations(&self) -> u64 {
        self.evaluations.load(Ordering::Relaxed)
    }

    /// Updates of a job running here; `None` otherwise (read the store).
    pub fn subscribe(&self, id: JobId) -> Option<watch::Receiver<LiveState>> {
        lock(&self.jobs).get(&id).map(|l| l.updates.subscribe())
    }

    /// A stored scenario, validated again over its stored terrain
    /// (decoded through the cache); the solver thread plans it.
    /// `Err` is a store failure (it may work later); `Ok(Err(reason))` is
    /// for good: the terrain is gone, or the scenario no longer validates.
    pub fn rebuild(&self, spec: &ScenarioSpec) -> StoreResult<Result<Arc<Scenario>, String>> {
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

    /// A terrain's grid: built-ins from the store, which holds them; the
    /// others through the cache of decoded grids.
    pub fn terrain_grid(&self, id: &TerrainId) -> StoreResult<Option<Arc<Terrain>>> {
        match id {
            TerrainId::Builtin(_) => self.store.terrain_grid(id),
            TerrainId::User(_) => self.terrain_cache.get(id, || self.store.terrain_grid(id)),
        }
    }

    pub fn forget_terrain(&self, id: &TerrainId) {
        self.terrain_cache.forget(id);
    }

    /// What the cache of decoded grids holds (metrics).
    pub fn terrain_cache_stats(&self) -> CacheStats {
        self.terrain_cache.stats()
    }

    /// Starts no queued run from now on.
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

    pub fn pool_stats(&self) -> PoolStats {
        self.pool.stats()
    }

    pub fn is_writable(&self) -> bool {
        self.health.is_writable()
    }

    /// Forgets what the retention settings say (logged, never fatal).
    pub fn prune(&self) {
        let retention = Retention {
            keep: self.limits.retained_jobs,
            finished_before: self.limits.retention.map(Timestamp::ago),
            keys_before: Some(Timestamp::ago(self.limits.idempotency_window)),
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
}

/// Applies what [`Runner::reap`] decided to a run: queued again (`Ok`),
/// or ended with its status; gives back the error the record gets.
fn settle(run: &mut RunInfo, outcome: &OrphanOutcome) -> Result<(), Option<String>> {
    match outcome {
        Ok(()) => {
            run.requeue();
            Ok(())
        }
        Err((status, error)) => {
            run.finish(*status);
            Err(error.clone())
        }
    }
}

/// Every item of a listing, page by page (running runs only: few, and
/// read without their results or recipes).
fn every_page<T>(
    mut page: impl FnMut(Option<u64>) -> StoreResult<crate::jobs::Page<T>>,
) -> StoreResult<Vec<T>> {
    let mut items = Vec::new();
    let mut cursor = None;
    loop {
        let next = page(cursor)?;
        items.extend(next.items);
        match next.next_cursor.and_then(|c| c.parse().ok()) {
            Some(c) => cursor = Some(c),
            None => return Ok(items),
        }
    }
}

/// Runs its closure when dropped.
struct Done<F: FnMut()>(F);

impl<F: FnMut()> Drop for Done<F> {
    fn drop(&mut self) {
        (self.0)()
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
