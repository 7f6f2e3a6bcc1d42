//! What every run of one scenario shares: the optimizer's problem and the
//! guided planner's path, computed once (a study's runs share it too).

use super::guided::{GuidedPath, GuidedRoute};
use super::path::MAX_WAYPOINTS;
use super::problem::UavProblem;
use super::scenario::Scenario;
use crate::optim::OptimError;
use std::sync::{Arc, OnceLock};

/// A scenario ready to plan: its problem, and its guided path on demand.
pub struct Planner {
    problem: UavProblem,
    route: OnceLock<GuidedRoute>,
    guided: OnceLock<Option<GuidedPath>>,
}

impl Planner {
    /// The planner of a validated scenario. For `"waypoints": "auto"` the
    /// guided route is planned here, to choose the count.
    pub fn new(scenario: Arc<Scenario>) -> Result<Planner, OptimError> {
        if !scenario.needs_waypoint_count() {
            return Ok(Planner::from_problem(UavProblem::new(scenario)?));
        }
        let route = GuidedRoute::plan(&scenario);
        let n = route.auto_waypoints(MAX_WAYPOINTS);
        let planner = Planner::from_problem(UavProblem::new(Arc::new(scenario.with_waypoints(n)))?);
        let _ = planner.route.set(route);
        Ok(planner)
    }

    /// The planner of a problem built elsewhere.
    pub fn from_problem(problem: UavProblem) -> Planner {
        Planner {
            problem,
            route: OnceLock::new(),
            guided: OnceLock::new(),
        }
    }

    pub fn problem(&self) -> &UavProblem {
        &self.problem
    }

    pub fn scenario(&self) -> &Scenario {
        self.problem.scenario()
    }

    /// The guided planner's routes (planned on first use).
    pub fn route(&self) -> &GuidedRoute {
        self.route
            .get_or_init(|| GuidedRoute::plan(self.problem.scenario()))
    }

    /// The guided path at the problem's waypoint count, if a route exists
    /// (planned on first use; it may be infeasible, see its report).
    pub fn guided(&self) -> Option<&GuidedPath> {
        self.guided
            .get_or_init(|| {
                let scenario = self.problem.scenario();
                self.route()
                    .fit(scenario, self.problem.objective(), scenario.waypoints())
            })
            .as_ref()
    }
}
