//! The UAV planning problem definition, validated on construction.

use super::bounds::{MAX_ALTITUDE, MAX_CLEARANCE, MAX_PENALTY_WEIGHT};
use super::constraint_handling::ConstraintHandling;
use super::error::ValidationErrors;
use super::geometry::Point;
use super::limits::{AltitudeLimits, AltitudeReference, VehicleLimits, Weights};
use super::obstacle::Obstacle;
use super::path::MAX_WAYPOINTS;
use super::profile::{GroundModel, ObjectiveSpec};
use super::waypoint_count::WaypointCount;
use crate::terrain::Terrain;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Most obstacles a scenario may carry (each costs a test per segment).
pub const MAX_OBSTACLES: usize = 256;
/// Finest sampling step along segments (m): bounds the work per evaluation
/// when obstacles are tiny.
pub const MIN_SAMPLE_STEP: f64 = 0.25;

/// A scenario as clients write it (JSON, the CLI's `--scenario-file`, and
/// later the HTTP API). Turn it into a [`Scenario`] to use it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// Terrain id, e.g. `builtin:paper`.
    pub terrain: String,
    /// [x, y, z]: local metres, z absolute.
    #[schema(min_items = 3, max_items = 3, example = json!([100.0, 500.0, 100.0]))]
    pub start: [f64; 3],
    /// [x, y, z]: local metres, z absolute.
    #[schema(min_items = 3, max_items = 3, example = json!([500.0, 100.0, 300.0]))]
    pub goal: [f64; 3],
    /// Free waypoints between start and goal: 1–64 (paper: 10), or
    /// `"auto"` (chosen by the guided planner from the terrain and band).
    #[serde(default = "default_waypoints")]
    pub waypoints: WaypointCount,
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    pub altitude: AltitudeLimits,
    /// Least height above ground anywhere along the path (m).
    #[serde(default = "default_min_clearance")]
    #[schema(minimum = 0.0, maximum = 10000.0)]
    pub min_clearance: f64,
    #[serde(default)]
    pub vehicle: VehicleLimits,
    #[serde(default)]
    pub weights: Weights,
    /// λ of the static penalty: a violated constraint with measure v adds
    /// λ·(1 + v) (only with `constraint_handling: static_penalty`).
    #[serde(default = "default_penalty_weight")]
    #[schema(exclusive_minimum = 0.0, maximum = 1e12)]
    pub penalty_weight: f64,
    /// How violated constraints are ranked: `feasibility_rules` (default:
    /// every feasible path beats every infeasible one) or `static_penalty`
    /// (the paper's λ·(1 + v), used by the paper presets).
    #[serde(default)]
    pub constraint_handling: ConstraintHandling,
    /// Cost profile: `{"profile": "paper"}` (default) or `{"profile": "spso"}`.
    /// The paper profile takes optional readings of the paper's ambiguous
    /// terms: `altitude` (`rms` default, or `std`), `smoothness_unit`
    /// (`radians` default, or `degrees`) and `penalty` (`integrated`
    /// default, `linear` or `point_wise`).
    #[serde(default)]
    pub objective: ObjectiveSpec,
    /// Decision-vector encoding: `cartesian` (default, the paper's) or
    /// `spherical` (SPSO's).
    #[serde(default)]
    pub encoding: EncodingKind,
}

/// How waypoints are encoded for the optimizers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum EncodingKind {
    /// Waypoint coordinates in the area × altitude box (the paper).
    #[default]
    Cartesian,
    /// Each waypoint as (r, ψ, φ) from the previous one (SPSO).
    Spherical,
}

fn default_waypoints() -> WaypointCount {
    WaypointCount::Fixed(10)
}
fn default_min_clearance() -> f64 {
    10.0
}
fn default_penalty_weight() -> f64 {
    1000.0
}

/// A validated scenario with everything the objective needs precomputed.
#[derive(Clone, Debug)]
pub struct Scenario {
    spec: ScenarioSpec,
    terrain: Arc<Terrain>,
    start: Point,
    goal: Point,
    sample_step: f64,
    z_range: (f64, f64),
    /// The free waypoint count: the spec's, or for `"auto"` the one the
    /// planner chose (0 until then).
    waypoints: usize,
}

impl Scenario {
    /// Validates `spec` against `terrain`, collecting every problem found.
    pub fn new(spec: ScenarioSpec, terrain: Arc<Terrain>) -> Result<Scenario, ValidationErrors> {
        let mut errors = ValidationErrors::default();
        if let WaypointCount::Fixed(n) = spec.waypoints {
            if n == 0 || n > MAX_WAYPOINTS {
                errors.push(
                    "/waypoints",
                    format!("must be between 1 and {MAX_WAYPOINTS} or \"auto\", got {n}"),
                );
            }
        }
        if spec.obstacles.len() > MAX_OBSTACLES {
            errors.push(
                "/obstacles",
                format!(
                    "at most {MAX_OBSTACLES} obstacles are allowed, got {}",
                    spec.obstacles.len()
                ),
            );
        }
        for (i, o) in spec.obstacles.iter().enumerate() {
            o.validate(&format!("/obstacles/{i}"), &mut errors);
        }
        spec.altitude.validate(&mut errors);
        spec.vehicle.validate(&mut errors);
        spec.weights.validate(&mut errors);
        spec.objective.validate(&mut errors);
        if errors.check_within(
            "/min_clearance",
            spec.min_clearance,
            f64::MIN,
            MAX_CLEARANCE,
            " m",
        ) && spec.min_clearance < 0.0
        {
            errors.push(
                "/min_clearance",
                format!("must be ≥ 0 m, got {}", spec.min_clearance),
            );
        }
        if errors.check_within(
            "/penalty_weight",
            spec.penalty_weight,
            f64::MIN,
            MAX_PENALTY_WEIGHT,
            "",
        ) && spec.penalty_weight <= 0.0
        {
            errors.push(
                "/penalty_weight",
                format!("must be greater than 0, got {}", spec.penalty_weight),
            );
        }
        if spec.altitude.reference == AltitudeReference::AboveGround
            && spec.min_clearance >= spec.altitude.max
        {
            errors.push(
                "/min_clearance",
                format!(
                    "must be below the above-ground ceiling altitude.max ({} m), got {} m",
                    spec.altitude.max, spec.min_clearance
                ),
            );
        }
        let limits_ok = errors.is_empty();
        for (name, p) in [("start", spec.start), ("goal", spec.goal)] {
            check_endpoint(name, p, &spec, &terrain, limits_ok, &mut errors);
        }
        if spec.start == spec.goal {
            errors.push("/goal", "must differ from start");
        }
        if !errors.is_empty() {
            return Err(errors);
        }

        let min_radius = spec
            .obstacles
            .iter()
            .map(Obstacle::radius)
            .fold(f64::INFINITY, f64::min);
        let sample_step = terrain
            .cell_size()
            .min(min_radius / 2.0)
            .max(MIN_SAMPLE_STEP);
        let z_range = match spec.altitude.reference {
            AltitudeReference::Absolute => (spec.altitude.min, spec.altitude.max),
            AltitudeReference::AboveGround => {
                (spec.altitude.min.max(spec.min_clearance), spec.altitude.max)
            }
        };
        let waypoints = match spec.waypoints {
            WaypointCount::Fixed(n) => n,
            WaypointCount::Auto => 0,
        };
        Ok(Scenario {
            start: Point::from(spec.start),
            goal: Point::from(spec.goal),
            waypoints,
            spec,
            terrain,
            sample_step,
            z_range,
        })
    }

    pub fn spec(&self) -> &ScenarioSpec {
        &self.spec
    }
    pub fn terrain(&self) -> &Terrain {
        &self.terrain
    }
    pub fn terrain_arc(&self) -> &Arc<Terrain> {
        &self.terrain
    }
    pub fn start(&self) -> Point {
        self.start
    }
    pub fn goal(&self) -> Point {
        self.goal
    }
    /// The free waypoint count (0 while `"auto"` is unresolved).
    pub fn waypoints(&self) -> usize {
        self.waypoints
    }

    /// The optimizers' decision-vector length: 3 per free waypoint, with
    /// the most an `"auto"` count may choose while it is unresolved (for
    /// memory estimates made before the count is known).
    pub fn largest_dimension(&self) -> usize {
        3 * if self.needs_waypoint_count() {
            MAX_WAYPOINTS
        } else {
            self.waypoints
        }
    }

    /// Whether the count is `"auto"` and not chosen yet.
    pub fn needs_waypoint_count(&self) -> bool {
        self.waypoints == 0
    }

    /// The same scenario with `n` free waypoints (for `"auto"`; the spec
    /// keeps saying `"auto"`, so a rebuilt scenario chooses again, the same way).
    pub fn with_waypoints(&self, n: usize) -> Scenario {
        Scenario {
            waypoints: n.clamp(1, MAX_WAYPOINTS),
            ..self.clone()
        }
    }
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.spec.obstacles
    }
    pub fn altitude(&self) -> &AltitudeLimits {
        &self.spec.altitude
    }
    pub fn min_clearance(&self) -> f64 {
        self.spec.min_clearance
    }
    pub fn vehicle(&self) -> &VehicleLimits {
        &self.spec.vehicle
    }
    pub fn weights(&self) -> &Weights {
        &self.spec.weights
    }
    pub fn penalty_weight(&self) -> f64 {
        self.spec.penalty_weight
    }
    pub fn constraint_handling(&self) -> ConstraintHandling {
        self.spec.constraint_handling
    }
    /// How the scenario's profile reads the ground.
    pub fn ground_model(&self) -> GroundModel {
        self.spec.objective.ground_model()
    }

    /// The ground under (x, y) as the scenario's profile reads it.
    pub fn ground(&self, x: f64, y: f64) -> f64 {
        self.ground_model().height(&self.terrain, x, y)
    }

    /// Spacing of the constraint samples along segments: at most one DEM
    /// cell, and at most half the smallest obstacle radius.
    pub fn sample_step(&self) -> f64 {
        self.sample_step
    }
    /// The encoding's vertical range: absolute altitudes, or heights above
    /// ground when the altitude limits are above ground.
    pub fn z_range(&self) -> (f64, f64) {
        self.z_range
    }
}

/// Start and goal must be usable as they are: inside the area, clear of the
/// ground, within the altitude limits and outside every obstacle.
fn check_endpoint(
    name: &str,
    p: [f64; 3],
    spec: &ScenarioSpec,
    terrain: &Terrain,
    limits_ok: bool,
    errors: &mut ValidationErrors,
) {
    // Check every coordinate (no short circuit) so that each bad one is named.
    let finite = (0..3)
        .filter(|&i| {
            let max = if i == 2 { MAX_ALTITUDE } else { f64::MAX };
            !errors.check_within(&format!("/{name}/{i}"), p[i], -max, max, " m")
        })
        .count()
        == 0;
    if !finite {
        return;
    }
    let extent = terrain.extent();
    if !extent.contains(p[0], p[1]) {
        errors.push(
            format!("/{name}"),
            format!(
                "({}, {}) lies outside the terrain, which spans x {}..{} and y {}..{}",
                p[0], p[1], extent.x_min, extent.x_max, extent.y_min, extent.y_max
            ),
        );
        return;
    }
    if !limits_ok {
        return;
    }
    let ground = terrain.height_at(p[0], p[1]);
    if p[2] - ground < spec.min_clearance {
        errors.push(
            format!("/{name}/2"),
            format!(
                "altitude {} m leaves {:.1} m to the ground below ({:.1} m); min_clearance is {} m",
                p[2],
                p[2] - ground,
                ground,
                spec.min_clearance
            ),
        );
    }
    let v = spec.altitude.violation(p[2], ground);
    if v > 0.0 {
        errors.push(
            format!("/{name}/2"),
            format!(
                "altitude {} m (ground {:.1} m) is outside the {} altitude limits {}..{} m",
                p[2],
                ground,
                spec.altitude.reference.as_str(),
                spec.altitude.min,
                spec.altitude.max
            ),
        );
    }
    let point = Point::from(p);
    for (i, o) in spec.obstacles.iter().enumerate() {
        if o.signed_clearance(&point) < 0.0 {
            errors.push(format!("/{name}"), format!("lies inside obstacle {i}"));
        }
    }
}
