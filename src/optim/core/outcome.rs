//! The result of a run.

use serde::{Deserialize, Serialize};

/// Why a run ended.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// All T iterations ran.
    IterationsCompleted,
    /// `max_evaluations` was reached (possibly overshot by one iteration).
    EvaluationBudget,
    /// The deadline passed.
    Deadline,
    /// The observer asked to stop.
    Cancelled,
}

/// One point of the convergence curve.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, utoipa::ToSchema)]
pub struct ConvergencePoint {
    /// Completed iterations (0 = after initialisation).
    pub iteration: usize,
    /// Evaluations used so far.
    pub evaluations: u64,
    /// Best cost found so far.
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub best_cost: f64,
}

/// Best solution found, bookkeeping and the convergence curve.
///
/// Note: `serde_json` writes non-finite floats as `null`; a run whose best
/// cost is `+inf` (nothing feasible found) serialises `best_cost` as `null`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Outcome {
    /// Best-ever position.
    pub best_position: Vec<f64>,
    /// Its cost.
    pub best_cost: f64,
    /// Objective evaluations used, including initialisation.
    pub evaluations: u64,
    /// Iterations completed.
    pub iterations: usize,
    /// One point after initialisation and one after every completed iteration.
    pub convergence: Vec<ConvergencePoint>,
    /// Why the run ended.
    pub stop_reason: StopReason,
    /// Wall-clock time of the run.
    pub elapsed_seconds: f64,
}
