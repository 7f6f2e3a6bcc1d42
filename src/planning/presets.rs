//! Built-in scenario presets: the paper's two scenarios on the `paper` terrain.
//!
//! The paper gives the area, start, goal, limits and budget but not its
//! terrain or obstacles, so both are ours (documented here and in the
//! docs/science.md). Obstacles are vertical columns without a top unless stated, so
//! they must be flown around, not over.
//!
//! `paper-s1` (5 obstacles): three columns sit on the straight start→goal
//! line, at (210, 390), (300, 300) and (395, 205), with two more flanking it
//! at (170, 280) and (420, 330), so the straight line is blocked and the
//! cheapest paths thread the gaps or skirt the chain.
//!
//! `paper-s2` (10 obstacles): the same five plus a sphere at (250, 200, 160),
//! a capped tower at (330, 440) (top 260 m), a column at (470, 260), a sphere
//! near the start at (160, 430, 120) and a capped tower near the goal at
//! (460, 160) (top 340 m, so the goal at 300 m must be approached beside it).

use super::constraint_handling::ConstraintHandling;
use super::limits::{AltitudeLimits, AltitudeReference, VehicleLimits, Weights};
use super::obstacle::Obstacle;
use super::profile::{ObjectiveSpec, SpsoCostParams};
use super::scenario::EncodingKind;
use super::scenario::ScenarioSpec;
use super::waypoint_count::WaypointCount;
use serde::Serialize;

/// A named scenario with its default budget.
#[derive(Clone, Debug, PartialEq, Serialize, utoipa::ToSchema)]
pub struct ScenarioPreset {
    pub name: &'static str,
    pub description: &'static str,
    pub scenario: ScenarioSpec,
    pub population: usize,
    pub iterations: usize,
}

/// The paper's budget (population 50, 200 iterations): its presets', and
/// the default of every scenario that names none (inline scenarios,
/// scenario files, the real-terrain suite).
pub const DEFAULT_POPULATION: usize = 50;
pub const DEFAULT_ITERATIONS: usize = 200;

pub const PRESET_NAMES: &[&str] = &[
    "paper-s1",
    "paper-s2",
    "spso-christmas",
    "real-jacksboro-agl",
    "real-jacksboro-absolute",
    "real-christmas-agl",
    "real-olinda-tower",
    "real-hugo-sphere",
];

fn column(x: f64, y: f64, radius: f64) -> Obstacle {
    Obstacle::Cylinder {
        center: [x, y],
        radius,
        top: None,
    }
}

fn tower(x: f64, y: f64, radius: f64, top: f64) -> Obstacle {
    Obstacle::Cylinder {
        center: [x, y],
        radius,
        top: Some(top),
    }
}

fn sphere(x: f64, y: f64, z: f64, radius: f64) -> Obstacle {
    Obstacle::Sphere {
        center: [x, y, z],
        radius,
    }
}

fn scenario1_obstacles() -> Vec<Obstacle> {
    vec![
        column(210.0, 390.0, 45.0),
        column(300.0, 300.0, 55.0),
        column(395.0, 205.0, 45.0),
        column(170.0, 280.0, 40.0),
        column(420.0, 330.0, 45.0),
    ]
}

fn paper_scenario(obstacles: Vec<Obstacle>) -> ScenarioSpec {
    ScenarioSpec {
        terrain: "builtin:paper".into(),
        start: [100.0, 500.0, 100.0],
        goal: [500.0, 100.0, 300.0],
        waypoints: WaypointCount::Fixed(10),
        obstacles,
        altitude: AltitudeLimits::absolute(50.0, 450.0),
        min_clearance: 10.0,
        vehicle: VehicleLimits::paper(),
        weights: Weights::paper(),
        penalty_weight: 1000.0,
        // The paper folds constraints into the cost with penalty terms.
        constraint_handling: ConstraintHandling::StaticPenalty,
        objective: Default::default(),
        encoding: Default::default(),
    }
}

/// The preset called `name`.
pub fn preset(name: &str) -> Option<ScenarioPreset> {
    match name {
        "paper-s1" => Some(ScenarioPreset {
            name: "paper-s1",
            description: "The paper's scenario 1: 1000 × 1000 × 500 m, 5 obstacles",
            scenario: paper_scenario(scenario1_obstacles()),
            population: DEFAULT_POPULATION,
            iterations: DEFAULT_ITERATIONS,
        }),
        "paper-s2" => {
            let mut obstacles = scenario1_obstacles();
            obstacles.extend([
                sphere(250.0, 200.0, 160.0, 50.0),
                tower(330.0, 440.0, 40.0, 260.0),
                column(470.0, 260.0, 35.0),
                sphere(160.0, 430.0, 120.0, 30.0),
                tower(460.0, 160.0, 25.0, 340.0),
            ]);
            Some(ScenarioPreset {
                name: "paper-s2",
                description: "The paper's scenario 2: 1000 × 1000 × 500 m, 10 obstacles",
                scenario: paper_scenario(obstacles),
                population: DEFAULT_POPULATION,
                iterations: DEFAULT_ITERATIONS,
            })
        }
        "spso-christmas" => spso_christmas(),
        other => super::real_terrain::preset(other),
    }
}

/// The SPSO benchmark (`reference/SPSO.md`) on its own DEM and in its own
/// frame (grid indices, y counted from the north edge): start (200, 100)
/// and goal (800, 800) at 150 m above ground, a 100–200 m above-ground band,
/// six threat columns, 10 waypoints, spherical encoding, the SPSO cost
/// profile, population 500 × 200 iterations. Absent when
/// `ChrismasTerrain.tif` is not in the data directory.
fn spso_christmas() -> Option<ScenarioPreset> {
    let terrain = crate::terrain::spso_christmas().ok()?;
    let above = |x: f64, y: f64, h: f64| [x, y, h + terrain.height_nearest(x, y)];
    let threats = [
        (400.0, 500.0, 80.0),
        (600.0, 200.0, 70.0),
        (500.0, 350.0, 80.0),
        (350.0, 200.0, 70.0),
        (700.0, 550.0, 70.0),
        (650.0, 750.0, 80.0),
    ];
    Some(ScenarioPreset {
        name: "spso-christmas",
        description: "The SPSO benchmark (Phung & Ha 2021) on the Christmas Island DEM",
        scenario: ScenarioSpec {
            terrain: "builtin:spso-christmas".into(),
            start: above(200.0, 100.0, 150.0),
            goal: above(800.0, 800.0, 150.0),
            waypoints: WaypointCount::Fixed(10),
            obstacles: threats.iter().map(|&(x, y, r)| column(x, y, r)).collect(),
            altitude: AltitudeLimits {
                reference: AltitudeReference::AboveGround,
                min: 100.0,
                max: 200.0,
            },
            min_clearance: 0.0,
            vehicle: VehicleLimits::paper(),
            weights: Weights::paper(),
            penalty_weight: 1000.0,
            constraint_handling: ConstraintHandling::default(),
            objective: ObjectiveSpec::Spso(SpsoCostParams::default()),
            encoding: EncodingKind::Spherical,
        },
        population: 500,
        iterations: 200,
    })
}

impl ScenarioPreset {
    /// The preset's scenario over its built-in terrain, validated; `None`
    /// when the terrain is not there (a DEM missing from the data directory).
    pub fn build(self) -> Option<super::scenario::Scenario> {
        let id = self.scenario.terrain.strip_prefix("builtin:")?;
        let terrain = std::sync::Arc::new(crate::terrain::builtin(id)?);
        super::scenario::Scenario::new(self.scenario, terrain).ok()
    }
}

/// Every preset, in [`PRESET_NAMES`] order.
pub fn presets() -> Vec<ScenarioPreset> {
    PRESET_NAMES.iter().filter_map(|n| preset(n)).collect()
}
