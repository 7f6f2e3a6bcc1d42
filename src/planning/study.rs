//! Studies: several algorithms × seeded runs on one scenario, summarised as
//! the paper's Table 2 (best, mean, std, worst) plus feasibility, effort and
//! mean convergence; optionally at several equal-evaluation budgets and on
//! several generated instances, one table per (instance, budget) with the
//! algorithms' standings over the instances.

use super::collapse::is_collapsed;
use super::initialization::Initialization;
use super::plan::{plan, PlanResult, PlanSettings, StageResult};
use super::planner::Planner;
use super::ranking::{rank, Ranking};
use super::scenario::{Scenario, ScenarioSpec};
use super::statistics::{a12, holm, rank_sum_test, RankSum};
use super::symmetry::Symmetry;
use crate::optim::{AlgorithmSpec, Budget, Control, OptimError, Progress, StopReason};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::Arc;

/// Most equal-evaluation budgets one study compares at.
pub const MAX_BUDGETS: usize = 4;

/// What to compare.
#[derive(Clone, Debug)]
pub struct StudySpec {
    pub algorithms: Vec<AlgorithmSpec>,
    pub runs: usize,
    pub seed: u64,
    pub budget: Budget,
    /// Where every run's initial population comes from (default: guided).
    pub initialization: Initialization,
    /// Share of each population the guided path seeds.
    pub guided_share: f64,
    /// Polish every run's path (default: off, so that a study compares the
    /// algorithms and nothing else).
    pub polish: bool,
    /// The frames the runs plan in: run r of every algorithm plans the
    /// image of the scenario under `symmetries[r % len]` (so `runs` stays
    /// the count per algorithm, and with `runs` a multiple of the length
    /// every frame gets as many runs). Default `[identity]`: the scenario
    /// as given, as before frames existed. An empty list is `[identity]`.
    ///
    /// The table holds costs only, which a symmetry leaves unchanged, so
    /// nothing is mapped back: a run's path (`PlanResult::path`) is in its
    /// own frame.
    pub symmetries: Vec<Symmetry>,
    /// Equal-evaluation budgets, ascending, when there are several: every
    /// run is made at each, a table per budget. Empty: the one budget
    /// `budget` describes (with or without `max_evaluations`).
    pub budgets: Vec<u64>,
    /// Generated instances (`generate_instances`) the runs plan on instead
    /// of the given scenario, a table per instance. Empty: the given one.
    pub instances: Vec<ScenarioSpec>,
}

/// One (instance, budget) table of a study that has several.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct StudyTable {
    /// The generated instance's index (absent: the given scenario).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub instance: Option<usize>,
    /// The equal-evaluation budget of its runs (absent: the iteration budget).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_evaluations: Option<u64>,
    /// The generated instance's start, goal and obstacles (absent: the given scenario).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario: Option<Box<ScenarioSpec>>,
    pub algorithms: Vec<AlgorithmSummary>,
    /// The guided path that seeded the runs (see `StudyReport::guided`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guided: Option<StageResult>,
}

/// One algorithm's row of the table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct AlgorithmSummary {
    pub algorithm: String,
    pub runs: usize,
    pub feasible_runs: usize,
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub best: f64,
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub mean: f64,
    /// Sample standard deviation (n − 1) of the final costs.
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub std: f64,
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub median: f64,
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub worst: f64,
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub mean_evaluations: f64,
    /// Mean evaluations until a run's best came within 1 % of its final cost.
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub mean_evaluations_to_1pct: f64,
    /// Mean wall time of a run (s); runs share the machine's cores, so this
    /// is not a benchmark (see `cargo bench`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_seconds: Option<f64>,
    /// Mean over runs of the best cost after each iteration (index 0 = after initialisation).
    #[serde(deserialize_with = "crate::optim::nonfinite::vec_f64")]
    pub mean_convergence: Vec<f64>,
    /// Each run's final cost, in run order (run r used seed `run_seed(seed, r)`).
    #[serde(deserialize_with = "crate::optim::nonfinite::vec_f64")]
    pub final_costs: Vec<f64>,
    /// Each run's collapse diagnostic, in run order: the spread of its best
    /// vector's coordinates as fractions of their intervals
    /// (`optimized.coordinate_spread` of its result; null for a run made
    /// before it was reported).
    #[serde(default)]
    pub coordinate_spreads: Vec<Option<f64>>,
    /// Runs that collapsed: every coordinate of the best vector at the same
    /// fraction of its interval (spread below 1e-9), which puts all
    /// waypoints at one point on the Cartesian encoding.
    #[serde(default)]
    pub collapsed_runs: usize,
    /// Each term's mean contribution to the final cost over the runs (term
    /// name → mean of `contribution`: weight · value for a cost, a violated
    /// constraint's share as `constraint_handling` says), under the
    /// scenario's reading of its profile. Empty in rows stored before it.
    #[serde(
        default,
        skip_serializing_if = "BTreeMap::is_empty",
        deserialize_with = "crate::optim::nonfinite::map_f64"
    )]
    pub mean_contributions: BTreeMap<String, f64>,
    /// Two-sided rank-sum test of these runs against the reference
    /// algorithm's (absent for the reference itself, or without one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rank_sum: Option<RankSum>,
    /// `rank_sum.p_value` after Holm's step-down adjustment over the study's
    /// m non-reference algorithms (family-wise error rate; at most 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_value_holm: Option<f64>,
    /// Vargha–Delaney A12 of these final costs against the reference's:
    /// P(X < Y) + ½·P(X = Y), X a run's cost here and Y the reference's.
    /// Above 0.5 this algorithm tends to end at a LOWER (better) cost than
    /// the reference, below 0.5 at a higher one; 0.5 is no tendency.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a12: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct StudyReport {
    pub scenario: String,
    pub runs: usize,
    pub seed: u64,
    pub population: usize,
    pub iterations: usize,
    pub algorithms: Vec<AlgorithmSummary>,
    /// The equal-evaluation budget every run went to, if the study had one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_evaluations: Option<u64>,
    /// The algorithm the others were tested against (see `rank_sum`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<String>,
    /// Where the runs' initial populations came from.
    #[serde(default)]
    pub initialization: Initialization,
    /// Whether each run's path was polished.
    #[serde(default)]
    pub polish: bool,
    /// The frames the runs planned in: run r of every algorithm in the
    /// image of the scenario under `symmetries[r % len]` (see
    /// `StudySpec::symmetries`).
    #[serde(default = "Symmetry::identity_only")]
    pub symmetries: Vec<Symmetry>,
    /// The guided planner's path that seeded every run (guided
    /// initialisation with a route found): its cost is an upper bound on
    /// every run's final cost. With several `symmetries`, the first
    /// frame's (each frame plans its own).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guided: Option<StageResult>,
    /// Every (instance, budget) table, instance by instance and budget by
    /// budget, when the study has more than one; `algorithms` is then the
    /// first instance's at the largest budget. Empty otherwise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tables: Vec<StudyTable>,
    /// The algorithms' mean ranks and win rates over the instances, one
    /// ranking per budget (generated instances only).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rankings: Vec<Ranking>,
}

impl StudyReport {
    /// Tests every algorithm's final costs against those of `reference`
    /// (a name in the table) with the two-sided rank-sum test, adjusts the
    /// p-values by Holm's method and gives each its A12 against the
    /// reference.
    pub fn compare_with(&mut self, reference: &str) -> Result<(), String> {
        for rows in self.tables_mut() {
            compare_rows(rows, reference)?;
        }
        self.reference = Some(reference.to_string());
        Ok(())
    }

    /// Names the algorithms `labels` (in study order) in every table and
    /// ranking: the command line reports variants under the label asked for.
    pub fn relabel(&mut self, labels: &[String]) {
        for rows in self.tables_mut() {
            for (row, label) in rows.iter_mut().zip(labels) {
                row.algorithm = label.clone();
            }
        }
        for ranking in &mut self.rankings {
            for (standing, label) in ranking.standings.iter_mut().zip(labels) {
                standing.algorithm = label.clone();
            }
        }
    }

    /// Drops the wall times (`mean_seconds`) from every table, so that two
    /// runs of a study give identical bytes.
    pub fn drop_timings(&mut self) {
        for row in self.tables_mut().flatten() {
            row.mean_seconds = None;
        }
    }

    /// The rows of the main table, then of every (instance, budget) table,
    /// each in study order.
    fn tables_mut(&mut self) -> impl Iterator<Item = &mut Vec<AlgorithmSummary>> {
        std::iter::once(&mut self.algorithms)
            .chain(self.tables.iter_mut().map(|t| &mut t.algorithms))
    }
}

/// Tests every row's final costs against those of `reference` (a name
/// among the rows) with the two-sided rank-sum test, adjusts the p-values
/// by Holm's method and gives each its A12 against the reference.
fn compare_rows(rows: &mut [AlgorithmSummary], reference: &str) -> Result<(), String> {
    let base = rows
        .iter()
        .find(|a| a.algorithm == reference)
        .map(|a| a.final_costs.clone())
        .ok_or_else(|| format!("reference {reference:?} is not among the study's algorithms"))?;
    for a in rows.iter_mut() {
        (a.rank_sum, a.a12) = if a.algorithm == reference {
            (None, None)
        } else {
            (
                rank_sum_test(&a.final_costs, &base),
                a12(&a.final_costs, &base),
            )
        };
    }
    // The family is every algorithm tested against the reference.
    let p: Vec<f64> = rows
        .iter()
        .filter_map(|a| a.rank_sum.map(|r| r.p_value))
        .collect();
    let mut adjusted = holm(&p).into_iter();
    for a in rows.iter_mut() {
        a.p_value_holm = a.rank_sum.and_then(|_| adjusted.next());
    }
    Ok(())
}

/// The seed of run `run` of a study seeded `seed` (SplitMix64), shared by
/// all algorithms so that run r of each starts from the same seed.
pub fn run_seed(seed: u64, run: usize) -> u64 {
    let mut z = seed.wrapping_add((run as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Runs every algorithm × run as parallel tasks on the current rayon pool.
/// The table is a pure function of the inputs (timings aside).
pub fn run_study(
    problem: &Planner,
    scenario_name: &str,
    spec: &StudySpec,
) -> Result<StudyReport, OptimError> {
    let report = run_study_with(problem, scenario_name, spec, &|_| {}, &|| false)?;
    // Never stopped, so every run completed.
    report.ok_or_else(|| OptimError::InvalidBudget {
        field: "study".into(),
        message: "stopped without being asked to".into(),
    })
}

/// [`run_study`], calling `on_run` (from the pool's threads) as each run
/// finishes, so a service can report progress, and checking `stop` before
/// each run and after each iteration: once it says true, the runs end
/// early and the study gives `Ok(None)` (no table of incomplete runs).
pub fn run_study_with(
    problem: &Planner,
    scenario_name: &str,
    spec: &StudySpec,
    on_run: &(dyn Fn(&PlanResult) + Sync),
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<Option<StudyReport>, OptimError> {
    for a in &spec.algorithms {
        a.validate()?;
    }
    let instances = Instances::new(problem, &spec.instances)?;
    let frames = instances
        .planners()
        .map(|p| Frames::new(p, &spec.symmetries))
        .collect::<Result<Vec<_>, _>>()?;
    // Plan each frame's guided path once, before the runs that share it start.
    if spec.initialization == Initialization::Guided {
        let used: Vec<&Planner> = frames.iter().flat_map(Frames::used).collect();
        used.par_iter().for_each(|p| {
            p.guided();
        });
    }
    let tasks = spec.tasks();
    let results: Vec<Option<PlanResult>> = tasks
        .par_iter()
        .map(|task| {
            if stop() {
                return Ok(None);
            }
            let settings = spec.run_settings(task);
            let problem = frames[task.instance].planner(spec.run_symmetry(task.run));
            let mut observer = |_: &Progress| {
                if stop() {
                    Control::Stop
                } else {
                    Control::Continue
                }
            };
            let result = plan(problem, &settings, &mut observer)?;
            if result.stop_reason == StopReason::Cancelled {
                return Ok(None);
            }
            on_run(&result);
            Ok(Some(result))
        })
        .collect::<Result<_, _>>()?;
    let Some(results) = results.into_iter().collect::<Option<Vec<PlanResult>>>() else {
        return Ok(None);
    };
    Ok(Some(spec.report(scenario_name, &results)))
}

/// One run of a study: which instance, budget, algorithm and run number.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct StudyTask {
    /// Index into `StudySpec::instances` (0 without generated instances).
    pub instance: usize,
    /// The equal-evaluation budget (see `StudySpec::cell_budgets`).
    pub max_evaluations: Option<u64>,
    /// Index into `StudySpec::algorithms`.
    pub algorithm: usize,
    pub run: usize,
}

impl StudySpec {
    /// The budgets of the tables: `budgets`, or the one `budget` has.
    pub fn cell_budgets(&self) -> Vec<Option<u64>> {
        if self.budgets.is_empty() {
            vec![self.budget.max_evaluations]
        } else {
            self.budgets.iter().copied().map(Some).collect()
        }
    }

    /// Every run of the study, in (instance, budget, algorithm, run)
    /// order: the order of `report`'s results.
    pub fn tasks(&self) -> Vec<StudyTask> {
        let budgets = self.cell_budgets();
        let mut tasks = Vec::new();
        for instance in 0..self.instances.len().max(1) {
            for &max_evaluations in &budgets {
                for algorithm in 0..self.algorithms.len() {
                    tasks.extend((0..self.runs).map(|run| StudyTask {
                        instance,
                        max_evaluations,
                        algorithm,
                        run,
                    }));
                }
            }
        }
        tasks
    }

    /// The table of a study's finished runs, `results` in [`Self::tasks`]
    /// order: a pure function of them, wherever they ran.
    pub fn report(&self, scenario_name: &str, results: &[PlanResult]) -> StudyReport {
        let budgets = self.cell_budgets();
        let per_table = (self.algorithms.len() * self.runs).max(1);
        let mut tables: Vec<StudyTable> = results
            .chunks(per_table)
            .enumerate()
            .map(|(cell, runs)| {
                let instance = cell / budgets.len();
                StudyTable {
                    instance: (!self.instances.is_empty()).then_some(instance),
                    max_evaluations: budgets[cell % budgets.len()],
                    scenario: self.instances.get(instance).cloned().map(Box::new),
                    algorithms: runs
                        .chunks(self.runs.max(1))
                        .zip(&self.algorithms)
                        .map(|(runs, a)| summarise(a.name(), runs))
                        .collect(),
                    guided: runs.first().and_then(|r| r.guided),
                }
            })
            .collect();
        let rankings = if self.instances.is_empty() {
            Vec::new()
        } else {
            (0..budgets.len())
                .map(|b| {
                    let rows: Vec<&[AlgorithmSummary]> = tables
                        .iter()
                        .skip(b)
                        .step_by(budgets.len())
                        .map(|t| t.algorithms.as_slice())
                        .collect();
                    rank(budgets[b], &rows)
                })
                .collect()
        };
        // The first instance at the largest (last) budget.
        let main = tables
            .get(budgets.len() - 1)
            .cloned()
            .unwrap_or_else(|| StudyTable {
                instance: None,
                max_evaluations: budgets[budgets.len() - 1],
                scenario: None,
                algorithms: Vec::new(),
                guided: None,
            });
        if tables.len() == 1 {
            tables.clear();
        }
        StudyReport {
            scenario: scenario_name.to_string(),
            runs: self.runs,
            seed: self.seed,
            population: self.budget.population,
            iterations: self.budget.iterations,
            algorithms: main.algorithms,
            max_evaluations: main.max_evaluations,
            reference: None,
            initialization: self.initialization,
            polish: self.polish,
            guided: main.guided,
            symmetries: if self.symmetries.is_empty() {
                Symmetry::identity_only()
            } else {
                self.symmetries.clone()
            },
            tables,
            rankings,
        }
    }

    /// The frame run `run` of every algorithm plans in.
    pub fn run_symmetry(&self, run: usize) -> Symmetry {
        Symmetry::of_run(&self.symmetries, run)
    }

    /// The settings `task` plans with.
    pub fn run_settings(&self, task: &StudyTask) -> PlanSettings {
        PlanSettings {
            algorithm: self.algorithms[task.algorithm].clone(),
            budget: task_budget(&self.budget, task.max_evaluations),
            seed: run_seed(self.seed, task.run),
            initialization: self.initialization,
            guided_share: self.guided_share,
            polish: self.polish,
        }
    }
}

/// The budget of a run at `max_evaluations` in a study of `budget`: the
/// evaluation cap, with the iterations it can buy at most (every
/// iteration spends at least one evaluation), so the run is the same
/// whichever of the study's budgets is the largest.
pub fn task_budget(budget: &Budget, max_evaluations: Option<u64>) -> Budget {
    let mut budget = budget.clone();
    if let Some(e) = max_evaluations {
        budget.iterations = budget
            .iterations
            .min(usize::try_from(e).unwrap_or(usize::MAX))
            .max(1);
        budget.max_evaluations = Some(e);
    }
    budget
}

/// The planners of a study's instances: the given one, or one per
/// generated instance (on the given one's terrain).
enum Instances<'a> {
    Given(&'a Planner),
    Generated(Vec<Planner>),
}

impl<'a> Instances<'a> {
    fn new(given: &'a Planner, instances: &[ScenarioSpec]) -> Result<Instances<'a>, OptimError> {
        if instances.is_empty() {
            return Ok(Instances::Given(given));
        }
        let terrain = given.scenario().terrain_arc();
        let planners = instances
            .iter()
            .enumerate()
            .map(|(i, spec)| {
                let scenario = Scenario::new(spec.clone(), terrain.clone()).map_err(|e| {
                    OptimError::parameter(format!("study.instances[{i}]"), e.to_string())
                })?;
                Planner::new(Arc::new(scenario))
            })
            .collect::<Result<_, _>>()?;
        Ok(Instances::Generated(planners))
    }

    fn planners(&self) -> impl Iterator<Item = &Planner> {
        let (given, generated) = match self {
            Instances::Given(p) => (Some(*p), &[][..]),
            Instances::Generated(v) => (None, v.as_slice()),
        };
        given.into_iter().chain(generated)
    }
}

/// The planners of a study's frames: the given one for `identity`, one
/// of its image for each other symmetry used.
struct Frames<'a> {
    identity: &'a Planner,
    identity_used: bool,
    images: Vec<(Symmetry, Planner)>,
}

impl<'a> Frames<'a> {
    fn new(identity: &'a Planner, symmetries: &[Symmetry]) -> Result<Frames<'a>, OptimError> {
        let mut images: Vec<(Symmetry, Planner)> = Vec::new();
        for &s in symmetries {
            if s == Symmetry::Identity || images.iter().any(|(t, _)| *t == s) {
                continue;
            }
            let image = s
                .scenario(identity.scenario())
                .map_err(|e| OptimError::parameter("study.symmetries", e))?;
            images.push((s, Planner::new(Arc::new(image))?));
        }
        Ok(Frames {
            identity,
            identity_used: symmetries.is_empty() || symmetries.contains(&Symmetry::Identity),
            images,
        })
    }

    fn planner(&self, s: Symmetry) -> &Planner {
        self.images
            .iter()
            .find(|(t, _)| *t == s)
            .map_or(self.identity, |(_, p)| p)
    }

    /// The planners some run plans with.
    fn used(&self) -> Vec<&Planner> {
        let identity = self.identity_used.then_some(self.identity);
        identity
            .into_iter()
            .chain(self.images.iter().map(|(_, p)| p))
            .collect()
    }
}

/// Summarises the runs of one algorithm.
pub fn summarise(name: &str, runs: &[PlanResult]) -> AlgorithmSummary {
    let n = runs.len();
    let mut costs: Vec<f64> = runs.iter().map(|r| r.report.breakdown.total).collect();
    costs.sort_by(f64::total_cmp);
    let mean = costs.iter().sum::<f64>() / n.max(1) as f64;
    // With a collision (+∞ cost, SPSO profile) the spread is infinite too,
    // rather than the NaN that ∞ − ∞ would give.
    let std = if !mean.is_finite() {
        f64::INFINITY
    } else if n > 1 {
        (costs.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    let median = match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => costs[n / 2],
        _ => (costs[n / 2 - 1] + costs[n / 2]) / 2.0,
    };
    let points = runs.iter().map(|r| r.convergence.len()).max().unwrap_or(0);
    let mean_convergence = (0..points)
        .map(|i| {
            runs.iter()
                .map(|r| {
                    let c = &r.convergence;
                    c.get(i).or(c.last()).map_or(f64::NAN, |p| p.best_cost)
                })
                .sum::<f64>()
                / n as f64
        })
        .collect();
    let to_1pct = runs
        .iter()
        .map(|r| {
            let last = r.convergence.last().map_or(f64::NAN, |p| p.best_cost);
            let target = last + 0.01 * last.abs();
            r.convergence
                .iter()
                .find(|p| p.best_cost <= target)
                .map_or(r.evaluations, |p| p.evaluations) as f64
        })
        .sum::<f64>()
        / n.max(1) as f64;
    let spreads: Vec<Option<f64>> = runs.iter().map(|r| r.optimized.coordinate_spread).collect();
    let mut mean_contributions: BTreeMap<String, f64> = BTreeMap::new();
    for t in runs.iter().flat_map(|r| &r.report.breakdown.terms) {
        *mean_contributions.entry(t.name.to_string()).or_default() += t.contribution;
    }
    for sum in mean_contributions.values_mut() {
        *sum /= n as f64;
    }
    AlgorithmSummary {
        algorithm: name.to_string(),
        runs: n,
        feasible_runs: runs
            .iter()
            .filter(|r| r.report.feasibility.feasible)
            .count(),
        best: costs.first().copied().unwrap_or(f64::NAN),
        mean,
        std,
        median,
        worst: costs.last().copied().unwrap_or(f64::NAN),
        mean_evaluations: runs.iter().map(|r| r.evaluations as f64).sum::<f64>() / n.max(1) as f64,
        mean_evaluations_to_1pct: to_1pct,
        mean_seconds: Some(runs.iter().map(|r| r.elapsed_seconds).sum::<f64>() / n.max(1) as f64),
        mean_convergence,
        final_costs: runs.iter().map(|r| r.report.breakdown.total).collect(),
        collapsed_runs: spreads
            .iter()
            .flatten()
            .filter(|s| is_collapsed(**s))
            .count(),
        coordinate_spreads: spreads,
        mean_contributions,
        rank_sum: None,
        p_value_holm: None,
        a12: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::statistics::RankSumMethod;

    #[test]
    fn every_run_reports_its_spread_and_collapsed_runs_are_counted() {
        let preset = crate::planning::preset("paper-s1").expect("preset");
        let terrain = std::sync::Arc::new(crate::terrain::builtin("paper").expect("paper"));
        let scenario = crate::planning::Scenario::new(preset.scenario, terrain).expect("scenario");
        let planner = Planner::new(std::sync::Arc::new(scenario)).expect("planner");
        let settings = PlanSettings {
            polish: false,
            ..PlanSettings::job(AlgorithmSpec::default(), Budget::new(10, 3), 1)
        };
        let run = plan(&planner, &settings, &mut crate::optim::NoObserver).expect("plan");
        let spread = run
            .optimized
            .coordinate_spread
            .expect("the optimizer's spread");
        assert!(spread > 1e-3 && spread <= 1.0, "{spread}");
        let mut collapsed = run.clone();
        collapsed.optimized.coordinate_spread = Some(1e-12);
        let mut earlier = run.clone();
        earlier.optimized.coordinate_spread = None;
        let row = summarise("nqsma", &[run, collapsed, earlier]);
        assert_eq!(row.collapsed_runs, 1);
        assert_eq!(row.coordinate_spreads, [Some(spread), Some(1e-12), None]);
    }

    fn paper_planner() -> Planner {
        let preset = crate::planning::preset("paper-s1").expect("preset");
        let terrain = std::sync::Arc::new(crate::terrain::builtin("paper").expect("paper"));
        let scenario = crate::planning::Scenario::new(preset.scenario, terrain).expect("scenario");
        Planner::new(std::sync::Arc::new(scenario)).expect("planner")
    }

    fn small_study(budgets: Vec<u64>, instances: Vec<ScenarioSpec>) -> StudySpec {
        StudySpec {
            algorithms: vec![
                AlgorithmSpec::default(),
                AlgorithmSpec::from_name("gwo").expect("gwo"),
            ],
            runs: 2,
            seed: 3,
            budget: Budget::new(10, 1000).with_max_evaluations(1000),
            initialization: Initialization::Random,
            guided_share: crate::planning::GUIDED_SHARE,
            polish: false,
            symmetries: Vec::new(),
            budgets,
            instances,
        }
    }

    fn without_timings(mut r: StudyReport) -> StudyReport {
        r.drop_timings();
        r
    }

    #[test]
    fn each_budget_gets_the_table_a_study_at_that_budget_alone_makes() {
        let planner = paper_planner();
        let both = without_timings(
            run_study(
                &planner,
                "paper-s1",
                &small_study(vec![200, 500], Vec::new()),
            )
            .unwrap(),
        );
        assert_eq!(both.tables.len(), 2);
        assert!(
            both.rankings.is_empty(),
            "one instance: nothing to rank over"
        );
        for (table, e) in both.tables.iter().zip([200, 500]) {
            assert_eq!((table.instance, table.max_evaluations), (None, Some(e)));
            // The same runs as a study with that budget alone (its
            // iterations capped at the budget, as `task_budget` does).
            let alone = StudySpec {
                budget: Budget::new(10, e as usize).with_max_evaluations(e),
                ..small_study(Vec::new(), Vec::new())
            };
            let alone = without_timings(run_study(&planner, "paper-s1", &alone).unwrap());
            assert!(alone.tables.is_empty());
            assert_eq!(table.algorithms, alone.algorithms, "budget {e}");
            for row in &table.algorithms {
                assert!(row.mean_evaluations <= e as f64, "{} at {e}", row.algorithm);
            }
        }
        // The main table is the largest budget's.
        assert_eq!(both.algorithms, both.tables[1].algorithms);
        assert_eq!(both.max_evaluations, Some(500));
        let json = serde_json::to_value(&both).unwrap();
        let back: StudyReport = serde_json::from_value(json).unwrap();
        assert_eq!(back, both);
    }

    #[test]
    fn generated_instances_get_a_table_each_and_the_algorithms_a_ranking_per_budget() {
        let planner = paper_planner();
        let instances = crate::planning::generate_instances(
            planner.scenario(),
            &crate::planning::InstancesSpec { count: 3, seed: 5 },
        )
        .unwrap();
        let spec = small_study(vec![200, 400], instances.clone());
        assert_eq!(spec.tasks().len(), 3 * 2 * 2 * 2);
        let mut r = without_timings(run_study(&planner, "paper-s1", &spec).unwrap());
        let cells: Vec<(Option<usize>, Option<u64>)> = r
            .tables
            .iter()
            .map(|t| (t.instance, t.max_evaluations))
            .collect();
        assert_eq!(
            cells,
            [
                (Some(0), Some(200)),
                (Some(0), Some(400)),
                (Some(1), Some(200)),
                (Some(1), Some(400)),
                (Some(2), Some(200)),
                (Some(2), Some(400)),
            ]
        );
        for (t, instance) in r.tables.iter().zip([0, 0, 1, 1, 2, 2]) {
            assert_eq!(t.scenario.as_deref(), Some(&instances[instance]));
        }
        // Instance 1 at 400 is what a study of that instance alone makes.
        let terrain = planner.scenario().terrain_arc().clone();
        let one = Planner::new(std::sync::Arc::new(
            Scenario::new(instances[1].clone(), terrain).unwrap(),
        ))
        .unwrap();
        let alone = StudySpec {
            budget: Budget::new(10, 400).with_max_evaluations(400),
            ..small_study(Vec::new(), Vec::new())
        };
        let alone = without_timings(run_study(&one, "one", &alone).unwrap());
        assert_eq!(r.tables[3].algorithms, alone.algorithms);
        // One ranking per budget, over the three instances.
        assert_eq!(r.rankings.len(), 2);
        for (k, e) in r.rankings.iter().zip([200, 400]) {
            assert_eq!((k.max_evaluations, k.instances), (Some(e), 3));
            let ranks: f64 = k.standings.iter().map(|s| s.mean_rank).sum();
            assert!(
                (ranks - 3.0).abs() < 1e-12,
                "ranks 1 and 2 on each instance"
            );
        }
        assert_eq!(
            r.algorithms, r.tables[1].algorithms,
            "instance 0, largest budget"
        );
        r.compare_with("gwo").unwrap();
        assert!(r.tables.iter().all(|t| t.algorithms[0].rank_sum.is_some()));
        r.relabel(&["a".into(), "b".into()]);
        let names: Vec<&str> = r.rankings[1]
            .standings
            .iter()
            .map(|s| s.algorithm.as_str())
            .collect();
        assert_eq!(names, ["a", "b"]);
        assert_eq!(r.tables[5].algorithms[1].algorithm, "b");
    }

    fn row(name: &str, final_costs: &[f64]) -> AlgorithmSummary {
        AlgorithmSummary {
            final_costs: final_costs.to_vec(),
            ..summarise(name, &[])
        }
    }

    fn report(algorithms: Vec<AlgorithmSummary>) -> StudyReport {
        StudyReport {
            scenario: "test".into(),
            runs: 3,
            seed: 1,
            population: 10,
            iterations: 10,
            algorithms,
            max_evaluations: None,
            reference: None,
            initialization: Initialization::Guided,
            polish: false,
            guided: None,
            symmetries: Symmetry::identity_only(),
            tables: Vec::new(),
            rankings: Vec::new(),
        }
    }

    #[test]
    fn compare_with_tests_adjusts_and_measures_the_effect() {
        let mut r = report(vec![
            row("a", &[1.0, 2.0, 3.0]),
            row("ref", &[4.0, 5.0, 6.0]),
            row("b", &[3.5, 4.5, 7.0]),
            row("c", &[7.0, 8.0, 9.0]),
        ]);
        r.compare_with("ref").unwrap();
        let reference = &r.algorithms[1];
        assert_eq!(
            (reference.rank_sum, reference.p_value_holm, reference.a12),
            (None, None, None)
        );
        // a and c are fully separated from ref (exact p = 0.1); b beats
        // it in 4 of 9 pairs (U = 4, the middle: p = 1).
        let p: Vec<f64> = [0, 2, 3]
            .map(|i| r.algorithms[i].rank_sum.unwrap().p_value)
            .to_vec();
        assert!((p[0] - 0.1).abs() < 1e-15 && (p[2] - 0.1).abs() < 1e-15);
        assert_eq!(p[1], 1.0);
        // Holm over [0.1, 1, 0.1]: 3·0.1, then 2·0.1 raised to 0.3, then 1.
        let holm: Vec<f64> = [0, 2, 3]
            .map(|i| r.algorithms[i].p_value_holm.unwrap())
            .to_vec();
        assert!((holm[0] - 0.3).abs() < 1e-15 && (holm[2] - 0.3).abs() < 1e-15);
        assert_eq!(holm[1], 1.0);
        // a always lower than ref, c always higher, b lower in 5 of 9 pairs.
        let a12: Vec<f64> = [0, 2, 3].map(|i| r.algorithms[i].a12.unwrap()).to_vec();
        assert_eq!(a12, vec![1.0, 5.0 / 9.0, 0.0]);
        assert!(r.compare_with("nope").is_err());
    }

    #[test]
    fn stored_rows_from_before_holm_and_a12_still_read() {
        let mut r = report(vec![row("a", &[1.0, 2.0]), row("ref", &[3.0, 4.0])]);
        r.compare_with("ref").unwrap();
        let mut json = serde_json::to_value(&r).unwrap();
        let a = &mut json["algorithms"][0];
        assert_eq!(a["rank_sum"]["method"], "exact");
        for key in ["p_value_holm", "a12"] {
            a.as_object_mut().unwrap().remove(key);
        }
        a["rank_sum"].as_object_mut().unwrap().remove("method");
        let old: StudyReport = serde_json::from_value(json).unwrap();
        let a = &old.algorithms[0];
        assert_eq!((a.p_value_holm, a.a12), (None, None));
        assert_eq!(a.rank_sum.unwrap().method, RankSumMethod::Normal);
    }
}
