//! The UAV problem: scenario, encoding, objective, metrics, presets.
//!
//! Depends on `terrain` (the ground) and `optim` (the `Problem` trait) only.

pub mod dynamics;
pub mod encoding;
pub mod error;
pub mod geometry;
pub mod given_path;
pub mod limits;
pub mod objective;
pub mod obstacle;
pub mod path;
pub mod problem;
pub mod profile;
pub mod report;
pub mod sampling;
pub mod scenario;
pub mod statistics;
pub mod terms;

pub use encoding::{CartesianEncoding, Encoding};
pub use error::{FieldError, ValidationErrors};
pub use geometry::Point;
pub use limits::{AltitudeLimits, AltitudeReference, VehicleLimits, Weights};
pub use objective::{CostBreakdown, Objective};
pub use obstacle::Obstacle;
pub use problem::UavProblem;
pub use profile::{GroundModel, ObjectiveSpec, SpsoCostParams};
pub use report::{evaluate_path, Feasibility, Metrics, PathReport, Violation};
pub use scenario::{EncodingKind, Scenario, ScenarioSpec};
pub mod plan;
pub mod presets;
pub mod study;
