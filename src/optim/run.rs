//! A run of a chosen algorithm: its [`AlgorithmSpec`] builds the solver and
//! the executor drives it; and its peak memory, estimated beforehand.

use super::core::{run_solver, Budget, BufferShape, Observer, OptimError, Outcome, Problem};
use super::spec::AlgorithmSpec;

/// Runs `algorithm` on `problem` within `budget`, seeded with `seed`.
///
/// The result is a pure function of (problem, algorithm, budget's
/// population and iterations, seed), whatever the rayon thread count; the
/// deadline, evaluation limit and observer only decide *when* it stops.
///
/// Stopping rules, checked after initialisation (evaluation limit and
/// deadline) and after every iteration (observer, then deadline, then
/// evaluation limit):
/// - the observer answers [`Control::Stop`](super::Control::Stop) ⇒
///   [`StopReason::Cancelled`](super::StopReason::Cancelled);
/// - the deadline has passed ⇒ [`StopReason::Deadline`](super::StopReason::Deadline);
/// - `evaluations >= max_evaluations` ⇒
///   [`StopReason::EvaluationBudget`](super::StopReason::EvaluationBudget).
///   Evaluations are counted, not pre-empted, so a run overshoots the limit
///   by at most one iteration's evaluations (or the initialisation's, which
///   always runs in full);
/// - otherwise after T iterations ⇒
///   [`StopReason::IterationsCompleted`](super::StopReason::IterationsCompleted).
///   Once all T iterations have run this is the reason, even if a limit was
///   also reached by the last one.
pub fn run(
    problem: &dyn Problem,
    algorithm: &AlgorithmSpec,
    budget: &Budget,
    seed: u64,
    observer: &mut dyn Observer,
) -> Result<Outcome, OptimError> {
    run_seeded(problem, algorithm, budget, seed, Vec::new(), observer)
}

/// As [`run`], with `seeds` in the initial population: the first members
/// the algorithm's own initialiser draws are replaced by them (see
/// [`Context::seed_population`](super::Context::seed_population)), so the
/// result is a pure function of the seeds too.
pub fn run_seeded(
    problem: &dyn Problem,
    algorithm: &AlgorithmSpec,
    budget: &Budget,
    seed: u64,
    seeds: Vec<Vec<f64>>,
    observer: &mut dyn Observer,
) -> Result<Outcome, OptimError> {
    algorithm.validate()?;
    // Building checks the algorithm's minimum population; `run_solver` the
    // rest of the budget's shape.
    let mut solver = algorithm.build_solver(budget.population)?;
    run_solver(problem, solver.as_mut(), budget, seed, seeds, observer)
}

/// Estimated peak heap bytes of one run of `algorithm` with `population`
/// members of `dimension` variables for `iterations` iterations.
pub fn run_bytes(
    algorithm: &AlgorithmSpec,
    population: usize,
    dimension: usize,
    iterations: usize,
) -> u64 {
    let shape = BufferShape::new(population, dimension);
    shape.run_bytes(algorithm.state_bytes(&shape), iterations)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::core::FIXED_BYTES;

    #[test]
    fn population_buffers_dominate_and_scale_with_the_shape() {
        let lshade = AlgorithmSpec::from_name("lshade").expect("lshade");
        let small = run_bytes(&lshade, 100, 30, 1);
        let big = run_bytes(&lshade, 10_000, 192, 1);
        // 100 × as many members of 6.1 × the size: ~600 × the bytes.
        assert!(
            big > 500 * (small - 2 * FIXED_BYTES as u64),
            "{small} {big}"
        );
        // NQSMA with refraction opposition holds twice MTBO's population.
        let nqsma = run_bytes(&AlgorithmSpec::default(), 10_000, 192, 1);
        let mtbo = run_bytes(
            &AlgorithmSpec::from_name("mtbo").expect("mtbo"),
            10_000,
            192,
            1,
        );
        assert!(nqsma > 19 * mtbo / 10, "{nqsma} {mtbo}");
        // The convergence record counts for a run of many iterations.
        let woa = AlgorithmSpec::from_name("woa").expect("woa");
        assert!(run_bytes(&woa, 2, 30, 999_999) > 100_000_000);
    }

    #[test]
    fn absurd_shapes_saturate_instead_of_overflowing() {
        for name in AlgorithmSpec::NAMES {
            let spec = AlgorithmSpec::from_name(name).expect("algorithm");
            assert!(run_bytes(&spec, usize::MAX / 2, 192, usize::MAX) > 0);
        }
    }
}
