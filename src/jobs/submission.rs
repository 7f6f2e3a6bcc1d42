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
use crate::planning::{
    generate_instances, Initialization, InstancesSpec, Scenario, Symmetry, ValidationErrors,
    MAX_BUDGETS,
};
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
    /// Seeded runs per algorithm (per instance and budget).
    pub runs: usize,
    /// How the runs' effort is bounded.
    pub budget: StudyBudget,
    /// Generated instances to run on instead of the scenario.
    pub instances: Option<InstancesSpec>,
    /// The algorithm the others are rank-sum tested against (default: the first).
    pub reference: Option<String>,
    /// The runs' frames (`StudySpec::symmetries`).
    pub symmetries: Vec<Symmetry>,
}

/// How a study bounds its runs' effort.
#[derive(Clone, Debug, PartialEq)]
pub enum StudyBudget {
    /// The paper's: every run makes `iterations` iterations, whatever
    /// they cost (algorithms spend different evaluations per iteration).
    Iterations,
    /// Equal evaluations: every run goes to each of `budgets` evaluations
    /// (a table per budget), its schedules ending there; none given means
    /// population × (iterations + 1), what the iterations nominally buy.
    /// `field` is the request's pointer to them.
    Evaluations {
        budgets: Vec<u64>,
        field: &'static str,
    },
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
            tables: 1,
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
        let (budgets, given) = self.evaluation_budgets(limits.max_evaluations)?;
        let budget_iterations = match budgets.last() {
            // Checked as the iterations the evaluations would buy.
            Some(&e) if given => (e / self.run.population.max(1) as u64)
                .saturating_sub(1)
                .max(1) as usize,
            // What the iterations nominally buy: checked as those.
            _ => self.run.iterations,
        };
        if let Some(&e) = budgets.last() {
            // Every iteration spends at least one evaluation.
            self.run.iterations = usize::try_from(e).unwrap_or(usize::MAX);
        }
        if let Some(spec) = &self.instances {
            spec.check("/instances").map_err(|(pointer, message)| {
                ServiceError::Invalid(ValidationErrors::single(pointer, message))
            })?;
        }
        let instance_count = self.instances.map_or(0, |spec| spec.count);
        Symmetry::check_study(self.run.scenario.spec(), &self.symmetries, self.runs)
            .map_err(ServiceError::Invalid)?;
        let tables = instance_count.max(1) * budgets.len().max(1);
        let total = self
            .algorithms
            .len()
            .saturating_mul(self.runs)
            .saturating_mul(tables);
        if total > limits.max_study_runs {
            let cells = if tables > 1 {
                format!(" × {tables} tables (instances × budgets)")
            } else {
                String::new()
            };
            return Err(ServiceError::Limit {
                limit: "max_study_runs",
                value: limits.max_study_runs as u64,
                errors: ValidationErrors::single(
                    "/runs",
                    format!(
                        "{} algorithms × {} runs{cells} = {total} runs exceeds the limit \
                         max_study_runs = {}",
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
            tables,
        })?;
        // Generated only once the limits allow the study.
        let instances = match &self.instances {
            None => Vec::new(),
            Some(spec) => generate_instances(&self.run.scenario, spec).map_err(|message| {
                ServiceError::Invalid(ValidationErrors::single("/instances", message))
            })?,
        };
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
            // One budget is stored as before several existed.
            evaluations: (budgets.len() == 1).then(|| budgets[0]),
            budgets: if budgets.len() > 1 {
                budgets
            } else {
                Vec::new()
            },
            reference,
            symmetries: self.symmetries.clone(),
            instances,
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

impl NewStudy {
    /// The equal-evaluation budgets, ascending (empty: the iteration
    /// budget), and whether the request gave them; each given one is
    /// checked against the evaluation limit (the nominal one is checked
    /// as the population and iterations it comes from).
    fn evaluation_budgets(&self, limit: u64) -> ServiceResult<(Vec<u64>, bool)> {
        let StudyBudget::Evaluations { budgets, field } = &self.budget else {
            return Ok((Vec::new(), false));
        };
        if budgets.is_empty() {
            let nominal =
                (self.run.population as u64).saturating_mul(self.run.iterations as u64 + 1);
            return Ok((vec![nominal], false));
        }
        let invalid = |pointer: String, message: String| {
            ServiceError::Invalid(ValidationErrors::single(pointer, message))
        };
        if budgets.len() > MAX_BUDGETS {
            return Err(invalid(
                field.to_string(),
                format!("at most {MAX_BUDGETS} budgets, got {}", budgets.len()),
            ));
        }
        for (i, &e) in budgets.iter().enumerate() {
            let pointer = if *field == "/budgets" {
                format!("/budgets/{i}")
            } else {
                field.to_string()
            };
            if e == 0 || e > limit {
                return Err(ServiceError::Limit {
                    limit: "max_evaluations",
                    value: limit,
                    errors: ValidationErrors::single(
                        pointer,
                        format!(
                            "must be between 1 and the limit max_evaluations = {limit}, got {e}"
                        ),
                    ),
                });
            }
            if budgets[..i].contains(&e) {
                return Err(invalid(pointer, format!("{e} is listed twice")));
            }
        }
        let mut sorted = budgets.clone();
        sorted.sort_unstable();
        Ok((sorted, true))
    }
}
