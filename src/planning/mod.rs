//! The UAV problem: scenario, encoding, objective, metrics, presets.
//!
//! Depends on `terrain` (the ground) and `optim` (the `Problem` trait) only.

mod bounds;
pub mod budget;
mod collapse;
mod constraint_handling;
mod diagnosis;
mod dynamics;
mod encoding;
#[cfg(test)]
mod equivariance_tests;
mod error;
mod geometry;
mod given_path;
mod guided;
mod hints;
mod initialization;
mod instances;
mod limits;
mod objective;
mod obstacle;
mod path;
mod plan;
mod planner;
mod point_sampling;
mod polish;
mod presets;
mod problem;
mod profile;
mod ranking;
mod reading;
pub mod real_terrain;
mod report;
mod sampling;
mod scenario;
#[cfg(test)]
mod shortcut_tests;
mod statistics;
mod study;
mod symmetry;
mod terms;
mod waypoint_count;

pub use collapse::{coordinate_spread, is_collapsed, COLLAPSED_SPREAD};
pub use constraint_handling::ConstraintHandling;
pub use encoding::{CartesianEncoding, Encoding};
pub use error::{FieldError, ValidationErrors};
pub use geometry::Point;
pub use given_path::evaluate_given_path;
pub use guided::{reachable, GuidedRoute, UNREACHABLE};
pub use initialization::{Initialization, GUIDED_SHARE};
pub use instances::{generate_instances, InstancesSpec, MAX_INSTANCES};
pub use limits::{AltitudeLimits, AltitudeReference, VehicleLimits, Weights};
pub use objective::{CostBreakdown, EvalContext, Objective};
pub use obstacle::Obstacle;
pub use path::MAX_WAYPOINTS;
pub use plan::{plan, PlanResult, PlanSettings, StageResult};
pub use planner::Planner;
pub use polish::{evaluation_allowance, polish};
pub use presets::{
    preset, presets, ScenarioPreset, DEFAULT_ITERATIONS, DEFAULT_POPULATION, PRESET_NAMES,
};
pub use problem::UavProblem;
pub use profile::{GroundModel, ObjectiveSpec, SpsoCostParams};
pub use ranking::{Ranking, Standing};
pub use reading::{AltitudeReading, PaperReading, PenaltyReading, SmoothnessUnit};
pub use report::{evaluate_path, Feasibility, Metrics, PathReport, Violation};
pub use scenario::{EncodingKind, Scenario, ScenarioSpec};
pub use statistics::{RankSum, RankSumMethod};
pub use study::{
    run_seed, run_study, run_study_with, task_budget, AlgorithmSummary, StudyReport, StudySpec,
    StudyTable, StudyTask, MAX_BUDGETS,
};
pub use symmetry::Symmetry;
pub use waypoint_count::WaypointCount;
