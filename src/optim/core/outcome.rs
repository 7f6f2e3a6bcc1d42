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

impl ConvergencePoint {
    /// At most `points` of `curve`, evenly spaced by index, always with its
    /// first and last point (the start and the final best cost); the whole
    /// curve when it is no longer.
    pub fn evenly_spaced(curve: &[ConvergencePoint], points: usize) -> Vec<ConvergencePoint> {
        let points = points.max(2);
        if curve.len() <= points {
            return curve.to_vec();
        }
        let last = curve.len() - 1;
        (0..points)
            // Exact in integers: index k of points−1 steps over 0..=last.
            .map(|k| curve[k * last / (points - 1)].clone())
            .collect()
    }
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

#[cfg(test)]
mod tests {
    use super::ConvergencePoint;

    fn curve(n: usize) -> Vec<ConvergencePoint> {
        (0..n)
            .map(|i| ConvergencePoint {
                iteration: i,
                evaluations: 10 * i as u64,
                best_cost: 100.0 - i as f64,
            })
            .collect()
    }

    fn iterations(points: &[ConvergencePoint]) -> Vec<usize> {
        points.iter().map(|p| p.iteration).collect()
    }

    #[test]
    fn evenly_spaced_keeps_the_ends_and_spaces_the_rest() {
        assert_eq!(
            iterations(&ConvergencePoint::evenly_spaced(&curve(10), 4)),
            [0, 3, 6, 9]
        );
        assert_eq!(
            iterations(&ConvergencePoint::evenly_spaced(&curve(9001), 3)),
            [0, 4500, 9000]
        );
        // Never more than asked, never fewer than the ends.
        assert_eq!(
            iterations(&ConvergencePoint::evenly_spaced(&curve(7), 1)),
            [0, 6]
        );
        assert_eq!(ConvergencePoint::evenly_spaced(&curve(5), 50), curve(5));
        assert!(ConvergencePoint::evenly_spaced(&[], 2).is_empty());
        let thinned = ConvergencePoint::evenly_spaced(&curve(101), 7);
        assert_eq!(thinned.len(), 7);
        assert!(thinned.windows(2).all(|w| w[0].iteration < w[1].iteration));
    }
}
