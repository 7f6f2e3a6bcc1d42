//! What to change when a plan comes back infeasible: hints drawn from the
//! guided planner's view of the scenario and from how the run was set up.

use super::constraint_handling::ConstraintHandling;
use super::initialization::Initialization;
use super::plan::PlanSettings;
use super::planner::Planner;
use super::report::PathReport;

/// Hints for an infeasible `report` (none for a feasible one), most
/// specific first.
pub fn hints(planner: &Planner, settings: &PlanSettings, report: &PathReport) -> Vec<String> {
    if report.feasibility.feasible {
        return Vec::new();
    }
    let scenario = planner.scenario();
    let route = planner.route();
    let n = scenario.waypoints();
    let mut hints = Vec::new();
    if !route.found_route() {
        hints.push(
            "no route around the no-fly zones inside the altitude band was found: widen the \
             band, lower min_clearance, or move the start or goal away from the zones"
                .to_string(),
        );
    } else {
        match route.needed_waypoints() {
            Some(needed) if needed > n => hints.push(format!(
                "the guided route needs at least {needed} waypoints to keep every leg in the \
                 band; this plan has {n}: raise waypoints, or use \"auto\""
            )),
            None => hints.push(
                "no guided route keeps every leg inside the band: widen the altitude band or \
                 lower min_clearance"
                    .to_string(),
            ),
            Some(_) => {}
        }
    }
    let guided_feasible = planner
        .guided()
        .is_some_and(|g| g.report.feasibility.feasible);
    if settings.initialization == Initialization::Random {
        hints.push(
            "use initialization \"guided\" (the default): it seeds the population with a \
             feasible path where one is easy to find"
                .to_string(),
        );
    } else if guided_feasible && scenario.constraint_handling() == ConstraintHandling::StaticPenalty
    {
        hints.push(
            "the guided path was feasible but the static penalty ranked an infeasible path \
             first: use constraint_handling \"feasibility_rules\""
                .to_string(),
        );
    }
    for v in &report.feasibility.violations {
        if let Some(w) = &v.worst {
            if let Some(i) = w.obstacle {
                hints.push(format!(
                    "keep a margin from obstacle {i}: the path enters it by {:.1} m at ({:.0}, {:.0})",
                    w.amount, w.at[0], w.at[1]
                ));
            }
        }
    }
    hints.push(
        "a larger budget (population × iterations) gives the optimizer more evaluations to \
         reach feasibility"
            .to_string(),
    );
    hints
}
