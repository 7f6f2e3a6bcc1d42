//! The one driver loop: validation, evaluation counting, convergence
//! recording, budget enforcement and cancellation, for every algorithm.
//! The stopping rules are [`run`](crate::optim::run)'s documentation.

use std::time::Instant;

use super::budget::Budget;
use super::context::Context;
use super::error::OptimError;
use super::observer::{Control, Observer, Progress};
use super::outcome::{ConvergencePoint, Outcome, StopReason};
use super::problem::Problem;
use super::solver::Solver;

/// The driver loop for any [`Solver`] (used by [`run`](crate::optim::run);
/// also lets a custom solver be run with the same bookkeeping). Checks the
/// budget's shape ([`Budget::check_shape`]); the algorithm's minimum
/// population is [`run`](crate::optim::run)'s to check ([`Budget::check`]),
/// or a custom solver's own.
pub fn run_solver(
    problem: &dyn Problem,
    solver: &mut dyn Solver,
    budget: &Budget,
    seed: u64,
    seeds: Vec<Vec<f64>>,
    observer: &mut dyn Observer,
) -> Result<Outcome, OptimError> {
    let start = Instant::now();
    validate(problem, budget)?;
    if let Some(bad) = seeds.iter().find(|x| x.len() != problem.dimension()) {
        return Err(OptimError::DimensionMismatch {
            what: "seed".into(),
            expected: problem.dimension(),
            found: bad.len(),
        });
    }
    let max_iterations = budget.iterations;
    let mut ctx = Context::new(problem, seed, max_iterations)
        .with_max_evaluations(budget.max_evaluations)
        .with_seeds(seeds);
    solver.init(&mut ctx)?;

    // Reserve modestly: `iterations` comes from user input.
    let mut convergence = Vec::with_capacity(max_iterations.min(10_000) + 1);
    let point = |iteration: usize, ctx: &Context<'_>, solver: &dyn Solver| ConvergencePoint {
        iteration,
        evaluations: ctx.evaluations(),
        best_cost: solver.best().1,
    };
    convergence.push(point(0, &ctx, solver));

    let mut completed = 0;
    let mut stop = limit_reached(budget, ctx.evaluations());
    while stop.is_none() && completed < max_iterations {
        ctx.set_iteration(completed);
        solver.next_iter(&mut ctx);
        completed += 1;
        convergence.push(point(completed, &ctx, solver));
        let progress = Progress {
            iteration: completed,
            max_iterations,
            evaluations: ctx.evaluations(),
            best_cost: solver.best().1,
        };
        let control = observer.observe(&progress);
        if completed == max_iterations {
            break;
        }
        stop = if control == Control::Stop {
            Some(StopReason::Cancelled)
        } else {
            limit_reached(budget, ctx.evaluations())
        };
    }

    let (best_position, best_cost) = solver.best();
    Ok(Outcome {
        best_position: best_position.to_vec(),
        best_cost,
        evaluations: ctx.evaluations(),
        iterations: completed,
        convergence,
        stop_reason: stop.unwrap_or(StopReason::IterationsCompleted),
        elapsed_seconds: start.elapsed().as_secs_f64(),
    })
}

fn validate(problem: &dyn Problem, budget: &Budget) -> Result<(), OptimError> {
    let bounds_dim = problem.bounds().dimension();
    if problem.dimension() != bounds_dim {
        return Err(OptimError::DimensionMismatch {
            what: "problem bounds".into(),
            expected: problem.dimension(),
            found: bounds_dim,
        });
    }
    budget.check_shape()
}

fn limit_reached(budget: &Budget, evaluations: u64) -> Option<StopReason> {
    if budget.deadline.is_some_and(|d| Instant::now() >= d) {
        Some(StopReason::Deadline)
    } else if budget.max_evaluations.is_some_and(|m| evaluations >= m) {
        Some(StopReason::EvaluationBudget)
    } else {
        None
    }
}
