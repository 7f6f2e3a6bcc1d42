//! The UAV problem: scenario, encoding, objective, metrics, presets.
//!
//! Depends on `terrain` (the ground) and `optim` (the `Problem` trait) only.

pub mod bounds;
pub mod budget;
pub mod constraint_handling;
pub mod diagnosis;
pub mod dynamics;
pub mod encoding;
pub mod error;
pub mod geometry;
pub mod given_path;
pub mod guided;
pub mod hints;
pub mod initialization;
pub mod limits;
pub mod objective;
pub mod obstacle;
pub mod path;
pub mod problem;
pub mod profile;
pub mod report;
pub mod sampling;
pub mod scenario;
#[cfg(test)]
mod shortcut_tests;
pub mod statistics;
pub mod terms;
pub mod waypoint_count;

pub use constraint_handling::ConstraintHandling;
pub use encoding::{CartesianEncoding, Encoding};
pub use error::{FieldError, ValidationErrors};
pub use geometry::Point;
pub use initialization::Initialization;
pub use limits::{AltitudeLimits, AltitudeReference, VehicleLimits, Weights};
pub use objective::{CostBreakdown, Objective};
pub use obstacle::Obstacle;
pub use planner::Planner;
pub use problem::UavProblem;
pub use profile::{GroundModel, ObjectiveSpec, SpsoCostParams};
pub use report::{evaluate_path, Feasibility, Metrics, PathReport, Violation};
pub use scenario::{EncodingKind, Scenario, ScenarioSpec};
pub use waypoint_count::WaypointCount;
pub mod plan;
pub mod planner;
pub mod polish;
pub mod presets;
pub mod real_terrain;
pub mod study;
