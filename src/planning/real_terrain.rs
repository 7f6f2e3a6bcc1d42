//! The real-terrain suite: requests as fleets send them, over the real
//! DEMs of the data directory. Low-altitude bands (30–120 m above ground,
//! the usual regulatory ceiling, and one absolute band), legs of 3–8 km
//! (0.5 km on the small hugo site), no-fly zones across the direct line:
//! open columns, towers with a top, and spheres.
//!
//! Start and goal are 75 m above the ground (the absolute case: 640 m).
//! The vehicle is a small fixed-wing one: 5–20 m/s, ±3 m/s².

use super::constraint_handling::ConstraintHandling;
use super::limits::{AltitudeLimits, AltitudeReference, VehicleLimits, Weights};
use super::obstacle::Obstacle;
use super::presets::{ScenarioPreset, DEFAULT_ITERATIONS, DEFAULT_POPULATION};
use super::scenario::ScenarioSpec;
use super::waypoint_count::WaypointCount;
use crate::terrain::{real_dem, Terrain};

/// The suite's presets, in table order.
pub const SUITE: &[&str] = &[
    "real-jacksboro-agl",
    "real-jacksboro-absolute",
    "real-christmas-agl",
    "real-olinda-tower",
    "real-hugo-sphere",
];

/// One case: which DEM, the ends (x, y), the band, the zones.
struct Case {
    name: &'static str,
    description: &'static str,
    dem: &'static str,
    start: (f64, f64),
    goal: (f64, f64),
    waypoints: usize,
    altitude: AltitudeLimits,
    /// Start and goal altitude: above ground, or absolute for an absolute band.
    end_altitude: f64,
    obstacles: Vec<Obstacle>,
}

fn above_ground(min: f64, max: f64) -> AltitudeLimits {
    AltitudeLimits {
        reference: AltitudeReference::AboveGround,
        min,
        max,
    }
}

fn column(x: f64, y: f64, radius: f64) -> Obstacle {
    Obstacle::Cylinder {
        center: [x, y],
        radius,
        top: None,
    }
}

fn case(name: &str) -> Option<Case> {
    Some(match name {
        // Issue 10's example: two 360 m no-fly columns on a 6 km leg across
        // the Cumberland ridges.
        "real-jacksboro-agl" => Case {
            name: "real-jacksboro-agl",
            description: "Jacksboro (90 m UTM): 6 km over ridges, 30–120 m above ground, two no-fly columns on the line",
            dem: "jacksboro",
            start: (744_027.0, 4_051_022.0),
            goal: (748_721.0, 4_054_760.0),
            waypoints: 24,
            altitude: above_ground(30.0, 120.0),
            end_altitude: 75.0,
            obstacles: vec![
                column(745_905.0, 4_052_517.0, 360.0),
                column(747_078.0, 4_053_452.0, 360.0),
            ],
        },
        // Down the fault valley at a fixed altitude: a 650 m tower that can
        // be flown over in the 600–850 m band, and an open column.
        "real-jacksboro-absolute" => Case {
            name: "real-jacksboro-absolute",
            description: "Jacksboro valley: 6.7 km in an absolute 600–850 m band, a tower (top 650 m) and a column on the line",
            dem: "jacksboro",
            start: (750_500.0, 4_047_000.0),
            goal: (755_500.0, 4_051_500.0),
            waypoints: 16,
            altitude: AltitudeLimits::absolute(600.0, 850.0),
            end_altitude: 640.0,
            obstacles: vec![
                Obstacle::Cylinder {
                    center: [752_167.0, 4_048_500.0],
                    radius: 300.0,
                    top: Some(650.0),
                },
                column(753_833.0, 4_050_000.0, 250.0),
            ],
        },
        "real-christmas-agl" => Case {
            name: "real-christmas-agl",
            description: "Christmas Island (5 m MGA): 3.8 km over the plateau, 30–120 m above ground, two no-fly columns on the line",
            dem: "christmas",
            start: (567_500.0, 8_839_200.0),
            goal: (570_500.0, 8_841_500.0),
            waypoints: 16,
            altitude: above_ground(30.0, 120.0),
            end_altitude: 75.0,
            obstacles: vec![
                column(568_500.0, 8_839_967.0, 250.0),
                column(569_500.0, 8_840_733.0, 250.0),
            ],
        },
        // Along the coast: a mast with its top at 120 m (the band reaches
        // over it), a column and a sphere (a restricted dome over a site)
        // that fills the band.
        "real-olinda-tower" => Case {
            name: "real-olinda-tower",
            description: "Olinda coast (90 m UTM): 6.4 km, 30–120 m above ground, a tower with a top, a column and a sphere on the line",
            dem: "olinda",
            start: (290_000.0, 9_113_000.0),
            goal: (295_000.0, 9_117_000.0),
            waypoints: 16,
            altitude: above_ground(30.0, 120.0),
            end_altitude: 75.0,
            obstacles: vec![
                Obstacle::Cylinder {
                    center: [291_250.0, 9_114_000.0],
                    radius: 200.0,
                    top: Some(120.0),
                },
                column(292_500.0, 9_115_000.0, 300.0),
                Obstacle::Sphere {
                    center: [293_750.0, 9_116_000.0, 60.0],
                    radius: 350.0,
                },
            ],
        },
        // The small landlab site (10 m, irregular NODATA mask filled): a
        // sphere from the ground to the ceiling across the line.
        "real-hugo-sphere" => Case {
            name: "real-hugo-sphere",
            description: "hugo site (10 m local grid): 0.46 km, 30–120 m above ground, a no-fly sphere on the line",
            dem: "hugo",
            start: (250.0, 150.0),
            goal: (650.0, 380.0),
            waypoints: 10,
            altitude: above_ground(30.0, 120.0),
            end_altitude: 75.0,
            obstacles: vec![Obstacle::Sphere {
                center: [450.0, 265.0, 1_740.0],
                radius: 80.0,
            }],
        },
        _ => return None,
    })
}

/// The suite preset called `name`; `None` when unknown or when its DEM is
/// not in the data directory.
pub fn preset(name: &str) -> Option<ScenarioPreset> {
    let c = case(name)?;
    let terrain: &Terrain = real_dem(c.dem).ok()?;
    let end = |(x, y): (f64, f64)| match c.altitude.reference {
        AltitudeReference::AboveGround => [x, y, terrain.height_at(x, y) + c.end_altitude],
        AltitudeReference::Absolute => [x, y, c.end_altitude],
    };
    Some(ScenarioPreset {
        name: c.name,
        description: c.description,
        scenario: ScenarioSpec {
            terrain: format!("builtin:{}", c.dem),
            start: end(c.start),
            goal: end(c.goal),
            waypoints: WaypointCount::Fixed(c.waypoints),
            obstacles: c.obstacles,
            altitude: c.altitude,
            min_clearance: 20.0,
            vehicle: VehicleLimits {
                speed_min: 5.0,
                speed_max: 20.0,
                accel_min: -3.0,
                accel_max: 3.0,
                max_climb_deg: None,
            },
            weights: Weights::paper(),
            penalty_weight: 1000.0,
            constraint_handling: ConstraintHandling::default(),
            objective: Default::default(),
            encoding: Default::default(),
        },
        population: DEFAULT_POPULATION,
        iterations: DEFAULT_ITERATIONS,
    })
}
