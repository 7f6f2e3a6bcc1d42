//! What a client submits, one kind each: a plan job or a study. Each kind
//! checks itself against the limits and stores itself queued; the job
//! service takes every kind down one path (idempotency, admission, queue,
//! wake the runner).

use super::error::{ServiceError, ServiceResult};
use super::ids::{JobId, StudyId, TerrainId};
use super::limits::Limits;
use super::model::{Job, RunInfo, Study, StudyProgress};
use super::owner::Owner;
use super::runner::Runner;
use super::store::{JobRecipe, KeyRecord, KeyScope, Store, StudyRecipe, TypedRuns};
use crate::optim::AlgorithmSpec;
use crate::planning::budget::{self, BudgetLimits, RunShape};
use crate::planning::{Initialization, Scenario, Symmetry, ValidationErrors};
use std::str::FromStr;
use std::sync::Arc;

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
    /// The API key submitting it (the job service sets it from the caller).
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
    /// The runs' frames (`StudySpec::symmetries`).
    pub symmetries: Vec<Symmetry>,
}

/// What queuing checks a submission against and stores it in (public
/// in name only: only the job service makes one).
pub struct Queue<'a> {
    pub(super) store: &'a dyn Store,
    pub(super) runner: &'a Runner,
    pub(super) limits: &'a Limits,
}

impl Queue<'_> {
    /// What the service's limits allow one request.
    pub(super) fn budget_limits(&self) -> BudgetLimits {
        BudgetLimits {
            max_evaluations: self.limits.max_evaluations,
            max_memory_bytes: self.limits.max_job_memory_bytes,
            runs_at_once: self.runner.pool_stats().solver_threads,
        }
    }

    /// Checks what a job or study asks for against the limits
    /// ([`crate::planning::budget::check`]: population, evaluations, memory).
    pub(super) fn check_budget(&self, shape: &RunShape<'_>) -> ServiceResult<()> {
        budget::check(shape, &self.budget_limits()).map_err(ServiceError::from)
    }
}

/// One kind of submission.
pub trait Submission {
    /// The record queuing it makes.
    type Made;
    /// The id of what it makes.
    type Id: FromStr;
    /// Where its idempotency keys are kept: keys are per endpoint.
    const SCOPE: KeyScope;
    /// What it shares with every kind.
    fn run_mut(&mut self) -> &mut NewRun;
    /// Checks it against the limits and stores it queued (durably, for a
    /// persistent store), with `key` in the same transaction.
    fn queue(self, queue: &Queue<'_>, key: Option<&KeyRecord>) -> ServiceResult<Self::Made>;
    /// The record of this kind `id` names, as the API shows it now.
    fn find(queue: &Queue<'_>, id: Self::Id) -> ServiceResult<Option<Self::Made>>;
}

impl Submission for NewJob {
    type Made = Job;
    type Id = JobId;
    const SCOPE: KeyScope = KeyScope::Jobs;

    fn run_mut(&mut self) -> &mut NewRun {
        &mut self.run
    }

    fn queue(self, queue: &Queue<'_>, key: Option<&KeyRecord>) -> ServiceResult<Job> {
        queue.check_budget(&RunShape {
            algorithms: std::slice::from_ref(&self.algorithm),
            population: self.run.population,
            iterations: self.run.iterations,
            dimension: self.run.scenario.largest_dimension(),
            runs: 1,
        })?;
        let recipe = JobRecipe {
            scenario: self.run.scenario.spec().clone(),
        };
        Ok(queue.store.insert_job(
            &mut |id| Job::new(id, self.run.queued(), self.algorithm.clone()),
            &recipe,
            key,
        )?)
    }

    fn find(queue: &Queue<'_>, id: JobId) -> ServiceResult<Option<Job>> {
        let mut job = queue.store.job(id)?;
        if let Some(job) = &mut job {
            queue.runner.with_live_progress(job);
        }
        Ok(job)
    }
}

impl Submission for NewStudy {
    type Made = Study;
    type Id = StudyId;
    const SCOPE: KeyScope = KeyScope::Studies;

    fn run_mut(&mut self) -> &mut NewRun {
        &mut self.run
    }

    fn queue(mut self, queue: &Queue<'_>, key: Option<&KeyRecord>) -> ServiceResult<Study> {
        let limits = queue.limits;
        if let Some(e) = self.evaluations {
            let limit = limits.max_evaluations;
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
            self.run.iterations = usize::try_from(e).unwrap_or(usize::MAX);
        }
        let budget_iterations = match self.evaluations {
            // Checked as the iterations the evaluations would buy.
            Some(e) => (e / self.run.population.max(1) as u64)
                .saturating_sub(1)
                .max(1) as usize,
            None => self.run.iterations,
        };
        Symmetry::check_study(self.run.scenario.spec(), &self.symmetries, self.runs)
            .map_err(ServiceError::Invalid)?;
        let total = self.algorithms.len().saturating_mul(self.runs);
        if total > limits.max_study_runs {
            return Err(ServiceError::Limit {
                limit: "max_study_runs",
                value: limits.max_study_runs as u64,
                errors: ValidationErrors::single(
                    "/runs",
                    format!(
                        "{} algorithms × {} runs = {total} runs exceeds the limit max_study_runs = {}",
                        self.algorithms.len(),
                        self.runs,
                        limits.max_study_runs
                    ),
                ),
            });
        }
        queue.check_budget(&RunShape {
            algorithms: &self.algorithms,
            population: self.run.population,
            iterations: budget_iterations,
            dimension: self.run.scenario.largest_dimension(),
            runs: total,
        })?;
        let reference = match self.reference.take() {
            Some(r) if self.algorithms.iter().any(|a| a.name() == r) => r,
            Some(r) => {
                return Err(ServiceError::Invalid(ValidationErrors::single(
                    "/reference",
                    format!("{r:?} is not among the study's algorithms"),
                )))
            }
            None => self
                .algorithms
                .first()
                .map(|a| a.name().to_string())
                .unwrap_or_default(),
        };
        let recipe = StudyRecipe {
            scenario: self.run.scenario.spec().clone(),
            algorithms: self.algorithms.clone(),
            evaluations: self.evaluations,
            reference,
            symmetries: self.symmetries.clone(),
        };
        Ok(queue.store.insert_study(
            &mut |id| Study {
                id,
                run: self.run.queued(),
                algorithms: self
                    .algorithms
                    .iter()
                    .map(|a| a.name().to_string())
                    .collect(),
                runs: self.runs,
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
        )?)
    }

    fn find(queue: &Queue<'_>, id: StudyId) -> ServiceResult<Option<Study>> {
        Ok(queue.store.study(id)?)
    }
}
