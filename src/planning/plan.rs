//! One planning run, as a pipeline: guided start → optimizer → polishing.

use super::collapse::coordinate_spread;
use super::hints::hints;
use super::initialization::{guided_seeds, seeded_members, Initialization, GUIDED_SHARE};
use super::planner::Planner;
use super::polish::{evaluation_allowance, polish};
use super::report::{evaluate_path, PathReport};
use crate::optim::{
    run_seeded, AlgorithmSpec, Budget, ConvergencePoint, Observer, OptimError, Problem, StopReason,
};
use serde::{Deserialize, Serialize};

/// How to optimise: algorithm, budget, seed, where the initial population
/// comes from, and whether to polish the optimizer's path.
#[derive(Clone, Debug)]
pub struct PlanSettings {
    pub algorithm: AlgorithmSpec,
    pub budget: Budget,
    pub seed: u64,
    pub initialization: Initialization,
    /// Share of the population the guided path seeds ([`GUIDED_SHARE`];
    /// the command line's `--guided-share` changes it for experiments).
    pub guided_share: f64,
    pub polish: bool,
}

impl PlanSettings {
    /// A job's defaults: guided start, polished result.
    pub fn job(algorithm: AlgorithmSpec, budget: Budget, seed: u64) -> PlanSettings {
        PlanSettings {
            algorithm,
            budget,
            seed,
            initialization: Initialization::Guided,
            guided_share: GUIDED_SHARE,
            polish: true,
        }
    }
}

/// The cost and feasibility of the path at one stage of the pipeline.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct StageResult {
    /// The objective's total (what the optimizer minimises).
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub cost: f64,
    pub feasible: bool,
    /// Free waypoints of the path at this stage.
    pub waypoints: usize,
    /// The optimizer's stage only: max − min of its best vector's
    /// coordinates, each as a fraction of its search interval; (almost) 0
    /// when the run collapsed onto the box's diagonal (absent in results
    /// made before it was reported).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coordinate_spread: Option<f64>,
}

impl StageResult {
    fn of(report: &PathReport, points: usize) -> StageResult {
        StageResult {
            cost: report.breakdown.total,
            feasible: report.feasibility.feasible,
            waypoints: points.saturating_sub(2),
            coordinate_spread: None,
        }
    }
}

/// The outcome of a run: the path with its full report, and how the
/// pipeline got there.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct PlanResult {
    pub algorithm: AlgorithmSpec,
    pub seed: u64,
    /// Start, waypoints and goal as [x, y, z] (local metres, z absolute):
    /// the polished path when polishing ran, else the optimizer's.
    pub path: Vec<[f64; 3]>,
    #[serde(flatten)]
    pub report: PathReport,
    /// Where the initial population came from.
    pub initialization: Initialization,
    /// The guided planner's path, seeded into the population (guided
    /// initialisation with a route found).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guided: Option<StageResult>,
    /// The optimizer's best path, before polishing.
    pub optimized: StageResult,
    /// The polished path (when polishing ran); `path` and the report are its.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polished: Option<StageResult>,
    /// Free waypoints the optimizer worked with: the scenario's count, or
    /// the one `"waypoints": "auto"` chose.
    pub waypoints: usize,
    /// When the path is infeasible: what to change (more waypoints, a
    /// wider band, a margin from a zone, a larger budget, …).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub hints: Vec<String>,
    /// Objective evaluations of the optimizer (polishing's are in `polish_evaluations`).
    pub evaluations: u64,
    #[serde(default)]
    pub polish_evaluations: u64,
    pub iterations: usize,
    pub stop_reason: StopReason,
    pub elapsed_seconds: f64,
    /// Best cost after initialisation and after every iteration. Job
    /// documents (`GET /v1/jobs/{id}`, webhooks, event streams) leave it
    /// out unless asked (`?include=convergence`); `GET
    /// /v1/jobs/{id}/convergence` always has it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub convergence: Vec<ConvergencePoint>,
}

impl PlanResult {
    /// The result without its convergence curve (a curve of 9,000
    /// iterations is 600 KB, most of a job document).
    pub fn without_convergence(self) -> PlanResult {
        PlanResult {
            convergence: Vec::new(),
            ..self
        }
    }

    /// At most `points` of the convergence curve, evenly spaced, with its
    /// first and last ([`ConvergencePoint::evenly_spaced`]).
    pub fn convergence_evenly_spaced(&self, points: usize) -> Vec<ConvergencePoint> {
        ConvergencePoint::evenly_spaced(&self.convergence, points)
    }
}

/// Runs `settings` on `planner`'s scenario, asking `observer` after every
/// optimizer iteration.
pub fn plan(
    planner: &Planner,
    settings: &PlanSettings,
    observer: &mut dyn Observer,
) -> Result<PlanResult, OptimError> {
    let started = std::time::Instant::now();
    let problem = planner.problem();
    let scenario = problem.scenario();
    let guided = match settings.initialization {
        Initialization::Guided => planner.guided(),
        Initialization::Random => None,
    };
    let seeds = guided.map_or_else(Vec::new, |g| {
        guided_seeds(
            problem,
            g,
            seeded_members(settings.budget.population, settings.guided_share),
            settings.seed,
        )
    });
    let outcome = run_seeded(
        problem,
        &settings.algorithm,
        &settings.budget,
        settings.seed,
        seeds,
        observer,
    )?;
    let raw = problem.decode(&outcome.best_position);
    let raw_report = problem.report(&outcome.best_position);
    let optimized = StageResult {
        coordinate_spread: Some(coordinate_spread(problem.bounds(), &outcome.best_position)),
        ..StageResult::of(&raw_report, raw.len())
    };
    let (points, report, polished, polish_evaluations) = if settings.polish {
        let allowance = evaluation_allowance(outcome.evaluations);
        let p = polish(scenario, problem.objective(), &raw, allowance);
        let report = evaluate_path(scenario, problem.objective(), &p.points);
        let stage = StageResult::of(&report, p.points.len());
        (p.points, report, Some(stage), p.evaluations)
    } else {
        (raw, raw_report, None, 0)
    };
    let hints = hints(planner, settings, &report);
    Ok(PlanResult {
        algorithm: settings.algorithm.clone(),
        seed: settings.seed,
        path: points.iter().map(|p| [p.x, p.y, p.z]).collect(),
        report,
        initialization: settings.initialization,
        guided: guided.map(|g| StageResult::of(&g.report, g.points.len())),
        optimized,
        polished,
        waypoints: scenario.waypoints(),
        hints,
        evaluations: outcome.evaluations,
        polish_evaluations,
        iterations: outcome.iterations,
        stop_reason: outcome.stop_reason,
        elapsed_seconds: started.elapsed().as_secs_f64(),
        convergence: outcome.convergence,
    })
}
