//! What a path is like: cost breakdown, metrics and feasibility.

use super::diagnosis::{worst, Worst};
use super::dynamics::{climb_angle_deg, speed_profile};
use super::geometry::{angle_between, for_each_segment_and_corner, Point};
use super::objective::{CostBreakdown, EvalContext, Objective};
use super::sampling::ground_extremes;
use super::scenario::Scenario;
use super::terms::{path_length, rms_altitude_change, total_turning};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;

/// Geometric and dynamic measurements of a path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Metrics {
    /// 3-D length (m).
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub length_m: f64,
    /// RMS of the altitude changes between consecutive points (m).
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub rms_altitude_change_m: f64,
    /// Sum of turning angles (degrees).
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub total_turning_deg: f64,
    /// Sharpest single turn (degrees).
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub max_turn_deg: f64,
    /// Least height above the ground along the path (m).
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub min_terrain_clearance_m: f64,
    /// Closest approach to any obstacle surface (m; negative = inside); absent without obstacles.
    pub closest_obstacle_m: Option<f64>,
    /// Steepest segment (degrees from horizontal).
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub max_climb_deg: f64,
    /// Lowest and highest absolute altitude of the path (m).
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub min_altitude_m: f64,
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub max_altitude_m: f64,
    /// Highest point above ground (m).
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub max_height_above_ground_m: f64,
    /// Start-to-goal time under the dynamic model (s).
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub flight_time_s: f64,
    /// Slowest corner speed the profile flies (m/s).
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub min_corner_speed_mps: f64,
}

/// A violated constraint, by how much, and where it binds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Violation {
    #[schema(value_type = String)]
    pub constraint: Cow<'static, str>,
    /// The constraint's violation measure (see its unit).
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub measure: f64,
    #[schema(value_type = String)]
    pub unit: Cow<'static, str>,
    pub detail: String,
    /// Where the constraint is broken worst, and by how much.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub worst: Option<Worst>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Feasibility {
    /// True when every constraint holds.
    pub feasible: bool,
    pub violations: Vec<Violation>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct PathReport {
    /// The value the optimizer minimised, term by term.
    pub breakdown: CostBreakdown,
    pub metrics: Metrics,
    /// Feasible exactly when every constraint term of the breakdown is 0.
    pub feasibility: Feasibility,
}

/// Evaluates `points` (start, waypoints, goal) in full.
pub fn evaluate_path(scenario: &Scenario, objective: &Objective, points: &[Point]) -> PathReport {
    let ctx = EvalContext::new(scenario, points);
    let breakdown = objective.breakdown(&ctx);
    let metrics = measure(scenario, points);
    let violations = objective
        .violated(&ctx)
        .into_iter()
        .map(|(constraint, measure, unit)| {
            let worst = worst(scenario, points, constraint);
            let mut detail = describe(constraint, scenario, &metrics);
            if let Some(w) = &worst {
                let zone = w
                    .obstacle
                    .map_or(String::new(), |i| format!(" (obstacle {i})"));
                detail.push_str(&format!(
                    "; worst {:.2} {} at ({:.1}, {:.1}, {:.1}){zone}",
                    w.amount, w.unit, w.at[0], w.at[1], w.at[2]
                ));
            }
            Violation {
                constraint: Cow::Borrowed(constraint),
                measure,
                unit: Cow::Borrowed(unit),
                detail,
                worst,
            }
        })
        .collect::<Vec<_>>();
    PathReport {
        breakdown,
        metrics,
        feasibility: Feasibility {
            feasible: violations.is_empty(),
            violations,
        },
    }
}

fn describe(constraint: &str, scenario: &Scenario, m: &Metrics) -> String {
    let alt = scenario.altitude();
    match constraint {
        "terrain_clearance" => format!(
            "lowest clearance {:.2} m above ground, required {} m",
            m.min_terrain_clearance_m,
            scenario.min_clearance()
        ),
        "obstacles" => format!(
            "enters an obstacle by {:.2} m",
            -m.closest_obstacle_m.unwrap_or(0.0)
        ),
        "altitude_limits" => format!(
            "altitude leaves the {} band {}..{} m (path spans {:.1}..{:.1} m absolute, {:.1}..{:.1} m above ground)",
            alt.reference.as_str(),
            alt.min,
            alt.max,
            m.min_altitude_m,
            m.max_altitude_m,
            m.min_terrain_clearance_m,
            m.max_height_above_ground_m
        ),
        "turn_speed" => format!(
            "sharpest turn {:.1}° allows {:.2} m/s, below speed_min {} m/s",
            m.max_turn_deg,
            m.min_corner_speed_mps,
            scenario.vehicle().speed_min
        ),
        "climb_angle" => format!(
            "steepest segment {:.1}°, limit {}°",
            m.max_climb_deg,
            scenario.vehicle().max_climb_deg.unwrap_or(90.0)
        ),
        other => format!("{other} violated"),
    }
}

/// The metrics of `points` (ground and obstacle distances exact, see [`super::sampling`]).
pub fn measure(scenario: &Scenario, points: &[Point]) -> Metrics {
    let ground = ground_extremes(scenario.terrain(), points);
    let step = scenario.sample_step();
    let closest = points
        .windows(2)
        .flat_map(|pair| {
            scenario
                .obstacles()
                .iter()
                .map(move |o| o.closest_approach(&pair[0], &pair[1], step))
        })
        .fold(f64::INFINITY, f64::min);
    let mut max_turn: f64 = 0.0;
    let mut max_climb: f64 = 0.0;
    for_each_segment_and_corner(
        points,
        |d| max_climb = max_climb.max(climb_angle_deg(d)),
        |a, b| max_turn = max_turn.max(angle_between(a, b)),
    );
    let profile = speed_profile(points, scenario.vehicle());
    let zs = points.iter().map(|p| p.z);
    Metrics {
        length_m: path_length(points),
        rms_altitude_change_m: rms_altitude_change(points),
        total_turning_deg: total_turning(points).to_degrees(),
        max_turn_deg: max_turn.to_degrees(),
        min_terrain_clearance_m: ground.min_height,
        closest_obstacle_m: (!scenario.obstacles().is_empty()).then_some(closest),
        max_climb_deg: max_climb,
        min_altitude_m: zs.clone().fold(f64::INFINITY, f64::min),
        max_altitude_m: zs.fold(f64::NEG_INFINITY, f64::max),
        max_height_above_ground_m: ground.max_height,
        flight_time_s: profile.flight_time,
        min_corner_speed_mps: profile
            .corner_limits
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min),
    }
}
