//! The step-function interface every algorithm implements.

use super::context::Context;
use super::error::OptimError;

/// An optimizer as a step function (argmin style): it owns its population
/// and advances it by one iteration per call. Budgets, cancellation and
/// bookkeeping are the executor's business, never the solver's.
pub trait Solver: Send {
    /// Builds and evaluates the initial population.
    fn init(&mut self, ctx: &mut Context<'_>) -> Result<(), OptimError>;
    /// Computes iteration `ctx.iteration()` (0-based) of `ctx.max_iterations()`.
    fn next_iter(&mut self, ctx: &mut Context<'_>);
    /// Best-ever position and cost.
    fn best(&self) -> (&[f64], f64);
}
