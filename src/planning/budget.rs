//! The budget a plan request asks for, checked once against the limits
//! before it is accepted, the same way for the HTTP API and the command
//! line: each algorithm's minimum population, at least one iteration, the
//! population cap, population × (iterations + 1) within the evaluation
//! limit, and the estimated peak memory within the memory limit.

use super::error::ValidationErrors;
use crate::optim::{convergence_bytes, result_bytes, run_bytes, AlgorithmSpec, Budget};

/// The limits one request must keep: a service's, or none (the CLI).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BudgetLimits {
    /// Most evaluations of one run, counted as population × (iterations + 1).
    pub max_evaluations: u64,
    /// Most estimated peak memory of one job or study (bytes).
    pub max_memory_bytes: u64,
    /// Runs a study has going at once (the solver threads).
    pub runs_at_once: usize,
}

impl BudgetLimits {
    /// No limit but the population cap and the algorithms' minimums.
    pub const NONE: BudgetLimits = BudgetLimits {
        max_evaluations: u64::MAX,
        max_memory_bytes: u64::MAX,
        runs_at_once: 1,
    };
}

/// Why a budget was refused: the first limit exceeded (none for a plain
/// invalid value) and every problem, with pointers from the request root.
#[derive(Clone, Debug, PartialEq)]
pub struct BudgetRefusal {
    pub limit: Option<(&'static str, u64)>,
    pub errors: ValidationErrors,
}

impl std::fmt::Display for BudgetRefusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.errors)
    }
}

impl std::error::Error for BudgetRefusal {}

/// What a job or study asks for.
#[derive(Clone, Copy, Debug)]
pub struct RunShape<'a> {
    pub algorithms: &'a [AlgorithmSpec],
    pub population: usize,
    /// Iterations of each run (for an equal-evaluation study, the most its
    /// evaluations can buy).
    pub iterations: usize,
    /// Decision variables (3 per waypoint).
    pub dimension: usize,
    /// Runs in all: 1 for a job, algorithms × runs × tables for a study.
    pub runs: usize,
    /// Tables the result holds (a study's instances × budgets; 1 for a job).
    pub tables: usize,
}

const MIB: u64 = 1024 * 1024;

/// Per point of a study's mean convergence curve, per algorithm: the f64
/// and its JSON text when the table is stored.
const STUDY_CURVE_BYTES_PER_POINT: u64 = 8 + 2 * 24;

impl RunShape<'_> {
    /// Estimated peak memory: a job is one run ([`run_bytes`]); a
    /// study runs up to `solver_threads` runs at once, keeps every finished
    /// run's result until the last ends, then its table's mean curves.
    pub fn peak_bytes(&self, solver_threads: usize) -> u64 {
        let per_run = self
            .algorithms
            .iter()
            .map(|a| run_bytes(a, self.population, self.dimension, self.iterations))
            .max()
            .unwrap_or(0);
        if self.runs <= 1 {
            return per_run;
        }
        let at_once = self.runs.min(solver_threads.max(1)) as u64;
        let points = self.iterations as u64 + 1;
        at_once
            .saturating_mul(per_run)
            .saturating_add((self.runs as u64).saturating_mul(result_bytes(self.iterations)))
            .saturating_add(
                (self.algorithms.len() as u64)
                    .saturating_mul(points)
                    .saturating_mul(STUDY_CURVE_BYTES_PER_POINT)
                    // Several tables, and the first instance's largest again.
                    .saturating_mul(match self.tables {
                        0 | 1 => 1,
                        n => n as u64 + 1,
                    }),
            )
    }

    /// Whether the convergence records, not the populations, make most of
    /// the estimate (the error then points at `/iterations`).
    fn driven_by_iterations(&self) -> bool {
        let records = convergence_bytes(self.iterations);
        self.algorithms.first().is_some_and(|a| {
            records.saturating_mul(2)
                > run_bytes(a, self.population, self.dimension, self.iterations)
        })
    }
}

/// Checks `shape` against `limits`: each algorithm's minimum population and
/// at least one iteration (422 naming the field), then every limit it
/// exceeds, all named in one 422 (`limit` is the first): the population
/// cap, population × (iterations + 1) within `max_evaluations`, and the
/// estimated peak memory within `max_job_memory_mb`. Pointers are
/// relative to the request root.
pub fn check(shape: &RunShape<'_>, limits: &BudgetLimits) -> Result<(), BudgetRefusal> {
    let solver_threads = limits.runs_at_once;
    let RunShape {
        population,
        iterations,
        ..
    } = *shape;
    let mut errors = ValidationErrors::default();
    for algorithm in shape.algorithms {
        let min = algorithm.min_population();
        if population < min {
            errors.push(
                "/population",
                format!(
                    "must be at least {min} for {}, got {population}",
                    algorithm.name()
                ),
            );
            break;
        }
    }
    if iterations < 1 {
        errors.push("/iterations", "must be at least 1, got 0");
    }
    if !errors.is_empty() {
        return Err(BudgetRefusal {
            limit: None,
            errors,
        });
    }

    let mut exceeded: Vec<(&'static str, u64)> = Vec::new();
    let max_population = Budget::MAX_POPULATION;
    if population > max_population {
        exceeded.push(("max_population", max_population as u64));
        errors.push(
            "/population",
            format!(
                "must be at most {max_population} (the limit max_population), got {population}"
            ),
        );
    }
    let evaluations = (population as u128) * (iterations as u128 + 1);
    let max_evaluations = limits.max_evaluations;
    if evaluations > u128::from(max_evaluations) {
        exceeded.push(("max_evaluations", max_evaluations));
        errors.push(
            "/population",
            format!(
                "population × (iterations + 1) = {population} × {} = {evaluations} \
                 evaluations exceeds the limit max_evaluations = {max_evaluations}",
                iterations as u128 + 1
            ),
        );
    }
    let estimate = shape.peak_bytes(solver_threads);
    let max_memory = limits.max_memory_bytes;
    if estimate > max_memory {
        let max_mb = max_memory / MIB;
        exceeded.push(("max_job_memory_mb", max_mb));
        let plural = if iterations == 1 { "" } else { "s" };
        let what = if shape.runs > 1 {
            format!(
                "{} runs of population {population} × {} variables, {iterations} iteration{plural} \
                 each",
                shape.runs, shape.dimension
            )
        } else {
            format!(
                "population {population} × {} variables, {iterations} iteration{plural}",
                shape.dimension
            )
        };
        let pointer = if shape.driven_by_iterations() {
            "/iterations"
        } else {
            "/population"
        };
        errors.push(
            pointer,
            format!(
                "{what} would need about {} MiB at its peak (estimated), more than the limit \
                 max_job_memory_mb = {max_mb}",
                estimate.div_ceil(MIB)
            ),
        );
    }
    match exceeded.first() {
        None => Ok(()),
        Some(&limit) => Err(BudgetRefusal {
            limit: Some(limit),
            errors,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape(algorithms: &[AlgorithmSpec], population: usize, iterations: usize) -> RunShape<'_> {
        RunShape {
            algorithms,
            population,
            iterations,
            dimension: 30,
            runs: 1,
            tables: 1,
        }
    }

    /// The shipped service's limits: 2 M evaluations, 256 MiB, two threads.
    const SERVICE: BudgetLimits = BudgetLimits {
        max_evaluations: 2_000_000,
        max_memory_bytes: 256 * MIB,
        runs_at_once: 2,
    };

    #[test]
    fn a_huge_population_breaks_the_population_and_memory_limits() {
        let nqsma = [AlgorithmSpec::default()];
        let Err(BudgetRefusal {
            limit: Some((limit, value)),
            errors,
        }) = check(&shape(&nqsma, 999_999, 1), &SERVICE)
        else {
            panic!("accepted")
        };
        assert_eq!((limit, value), ("max_population", 10_000));
        let text = errors.to_string();
        assert!(text.contains("max_job_memory_mb = 256"), "{text}");
        assert!(!text.contains("max_evaluations"), "{text}");
        assert!(check(&shape(&nqsma, 10_000, 199), &SERVICE).is_ok());
        // Without limits only the cap and the minimums hold.
        assert!(check(&shape(&nqsma, 10_000, 100_000), &BudgetLimits::NONE).is_ok());
        let small = check(&shape(&nqsma, 1, 10), &BudgetLimits::NONE).unwrap_err();
        assert_eq!(small.limit, None);
        assert_eq!(small.errors.errors[0].pointer, "/population");
    }

    #[test]
    fn a_study_counts_its_concurrent_runs_and_kept_results() {
        let algorithms = [AlgorithmSpec::default(), AlgorithmSpec::default()];
        let one = shape(&algorithms, 2, 999_999);
        let study = RunShape { runs: 200, ..one };
        assert!(study.peak_bytes(2) > 2 * one.peak_bytes(2) + 199 * 48_000_000);
        assert!(check(&one, &SERVICE).is_ok());
        let Err(BudgetRefusal {
            limit: Some((limit, _)),
            errors,
        }) = check(&study, &SERVICE)
        else {
            panic!("accepted")
        };
        assert_eq!(limit, "max_job_memory_mb");
        assert_eq!(errors.errors[0].pointer, "/iterations");
    }
}
