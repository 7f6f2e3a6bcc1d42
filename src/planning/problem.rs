//! The UAV scenario as an optimizer's black-box problem.

use super::encoding::{self, Encoding};
use super::geometry::Point;
use super::objective::{EvalContext, Objective};
use super::path::PathBuf;
use super::report::{evaluate_path, PathReport};
use super::scenario::Scenario;
use crate::optim::{Bounds, OptimError, Problem};
use std::sync::Arc;

/// Encoding + objective over one scenario. `evaluate` decodes into a stack
/// buffer and allocates nothing.
pub struct UavProblem {
    scenario: Arc<Scenario>,
    encoding: Box<dyn Encoding>,
    objective: Objective,
}

impl UavProblem {
    /// The encoding and cost profile the scenario asks for.
    pub fn new(scenario: Arc<Scenario>) -> Result<Self, OptimError> {
        if scenario.needs_waypoint_count() {
            return Err(OptimError::InvalidBounds(
                "waypoints is \"auto\": let the planner choose the count (Planner::new)".into(),
            ));
        }
        let encoding = encoding::for_scenario(&scenario)?;
        let objective = Objective::for_scenario(&scenario);
        Ok(Self {
            scenario,
            encoding,
            objective,
        })
    }

    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The scenario, shared (kept by jobs for their pictures).
    pub fn scenario_arc(&self) -> &Arc<Scenario> {
        &self.scenario
    }

    pub fn objective(&self) -> &Objective {
        &self.objective
    }

    /// The full path (start, waypoints, goal) a decision vector stands for.
    pub fn decode(&self, x: &[f64]) -> Vec<Point> {
        let mut path = PathBuf::default();
        self.encoding.decode(x, &mut path);
        path.as_slice().to_vec()
    }

    /// The decision vector of the free waypoints `waypoints`.
    pub fn encode(&self, waypoints: &[Point]) -> Vec<f64> {
        self.encoding.encode(waypoints)
    }

    /// Breakdown, metrics and feasibility of a decision vector.
    pub fn report(&self, x: &[f64]) -> PathReport {
        evaluate_path(&self.scenario, &self.objective, &self.decode(x))
    }
}

impl Problem for UavProblem {
    fn dimension(&self) -> usize {
        self.encoding.dimension()
    }

    fn bounds(&self) -> &Bounds {
        self.encoding.bounds()
    }

    fn evaluate(&self, x: &[f64]) -> f64 {
        let mut path = PathBuf::default();
        self.encoding.decode(x, &mut path);
        self.objective
            .cost(&EvalContext::new(&self.scenario, path.as_slice()))
    }

    fn evaluate_below(&self, x: &[f64], bound: f64) -> f64 {
        let mut path = PathBuf::default();
        self.encoding.decode(x, &mut path);
        self.objective
            .cost_below(&EvalContext::new(&self.scenario, path.as_slice()), bound)
    }
}
