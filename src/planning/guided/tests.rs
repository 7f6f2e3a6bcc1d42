//! The guided planner on terrains and zones with known answers.

use super::*;
use crate::planning::limits::{AltitudeLimits, VehicleLimits, Weights};
use crate::planning::{ConstraintHandling, ScenarioSpec};
use crate::terrain::{self, Terrain};
use std::sync::Arc;

/// 1000 × 1000 m at 20 m, 10 m cells.
fn flat() -> Arc<Terrain> {
    Arc::new(terrain::flat(101, 101, 10.0, 20.0).unwrap())
}

/// Flat at 20 m with a Gaussian ridge of `peak` m (σ 120 m) along x = 500,
/// from edge to edge, so that no path goes around it.
fn ridge(peak: f64) -> Arc<Terrain> {
    let heights = (0..101)
        .flat_map(|r| (0..101).map(move |c| (c, r)))
        .map(|(c, _)| {
            let x = c as f64 * 10.0 - 500.0;
            (20.0 + peak * (-(x * x) / (2.0 * 120.0 * 120.0)).exp()) as f32
        })
        .collect();
    Arc::new(Terrain::new("ridge", 101, 101, 10.0, (0.0, 0.0), heights).unwrap())
}

fn spec(altitude: AltitudeLimits, z: f64, obstacles: Vec<Obstacle>) -> ScenarioSpec {
    ScenarioSpec {
        terrain: "test".into(),
        start: [100.0, 500.0, z],
        goal: [900.0, 500.0, z],
        waypoints: 12.into(),
        obstacles,
        altitude,
        min_clearance: 20.0,
        vehicle: VehicleLimits::paper(),
        weights: Weights::paper(),
        penalty_weight: 1000.0,
        constraint_handling: ConstraintHandling::FeasibilityRules,
        objective: Default::default(),
        encoding: Default::default(),
    }
}

fn above_ground(min: f64, max: f64) -> AltitudeLimits {
    AltitudeLimits {
        reference: AltitudeReference::AboveGround,
        min,
        max,
    }
}

fn guided(spec: ScenarioSpec, terrain: Arc<Terrain>) -> (Scenario, GuidedPath) {
    let scenario = Scenario::new(spec, terrain).expect("valid scenario");
    let objective = Objective::paper(&scenario);
    let route = GuidedRoute::plan(&scenario);
    let path = route
        .fit(&scenario, &objective, scenario.waypoints())
        .expect("a route");
    (scenario, path)
}

fn horizontal_length(points: &[Point]) -> f64 {
    points.windows(2).map(|w| (w[1] - w[0]).xy().norm()).sum()
}

#[test]
fn goes_around_a_column_close_to_the_shortest_way() {
    let column = Obstacle::Cylinder {
        center: [500.0, 500.0],
        radius: 100.0,
        top: None,
    };
    let (_, path) = guided(spec(above_ground(30.0, 120.0), 95.0, vec![column]), flat());
    assert!(
        path.report.feasibility.feasible,
        "{:?}",
        path.report.feasibility
    );
    assert_eq!(path.points.len(), 14, "12 waypoints and the ends");
    // The shortest way around a 100 m disc between points 400 m either
    // side of its centre: two tangents of √(400² − 100²) and the arc
    // between them, 100 · (π − 2 acos(1/4)).
    let shortest = 2.0 * (400f64.powi(2) - 100f64.powi(2)).sqrt()
        + 100.0 * (std::f64::consts::PI - 2.0 * 0.25f64.acos());
    let length = horizontal_length(&path.points);
    assert!(
        length >= shortest - 1e-6 && length < 1.05 * shortest,
        "{length} vs {shortest}"
    );
    // Level flight: the band is flat, so is the path.
    assert!(path.points.iter().all(|p| (p.z - 95.0).abs() < 1e-9));
}

#[test]
fn follows_the_ground_over_a_ridge_inside_an_above_ground_band() {
    // A 300 m ridge under a 30–120 m band: a straight line cannot stay in
    // the band, the guided path must climb and descend with the ground.
    let (scenario, path) = guided(spec(above_ground(30.0, 120.0), 95.0, vec![]), ridge(300.0));
    assert!(
        path.report.feasibility.feasible,
        "{:?}",
        path.report.feasibility
    );
    let m = &path.report.metrics;
    assert!(m.min_terrain_clearance_m >= 30.0 && m.max_height_above_ground_m <= 120.0);
    // It crosses the ridge, high above the start.
    assert!(
        m.max_altitude_m > 20.0 + 300.0 + 30.0 - 1e-6,
        "{}",
        m.max_altitude_m
    );
    assert!(horizontal_length(&path.points) < 830.0);
    assert!(route_is_deterministic(&scenario));
}

fn route_is_deterministic(scenario: &Scenario) -> bool {
    let objective = Objective::paper(scenario);
    let a = GuidedRoute::plan(scenario).fit(scenario, &objective, 12);
    let b = GuidedRoute::plan(scenario).fit(scenario, &objective, 12);
    a.map(|p| p.points) == b.map(|p| p.points)
}

#[test]
fn keeps_level_in_an_absolute_band_and_clears_the_ridge() {
    // Band 200–450 m absolute, ridge top at 170 m + clearance 20: the taut
    // string stays level at the start's 250 m the whole way.
    let (_, path) = guided(
        spec(AltitudeLimits::absolute(200.0, 450.0), 250.0, vec![]),
        ridge(150.0),
    );
    assert!(
        path.report.feasibility.feasible,
        "{:?}",
        path.report.feasibility
    );
    assert!(path.points.iter().all(|p| (p.z - 250.0).abs() < 1e-9));
    assert!((horizontal_length(&path.points) - 800.0).abs() < 1e-6);
}

#[test]
fn flies_over_a_low_tower_and_around_a_high_one() {
    let tower = |top| Obstacle::Cylinder {
        center: [500.0, 500.0],
        radius: 100.0,
        top: Some(top),
    };
    let band = AltitudeLimits::absolute(50.0, 300.0);
    // Top at 60 m under a path at 100 m: straight over it.
    let (_, low) = guided(spec(band, 100.0, vec![tower(60.0)]), flat());
    assert!(low.report.feasibility.feasible);
    assert_eq!(low.mode, ObstacleMode::Overfly);
    assert!((horizontal_length(&low.points) - 800.0).abs() < 1e-6);
    // Top at 400 m, above the band: around it.
    let (_, high) = guided(spec(band, 100.0, vec![tower(400.0)]), flat());
    assert!(
        high.report.feasibility.feasible,
        "{:?}",
        high.report.feasibility
    );
    assert!(horizontal_length(&high.points) > 820.0);
    let closest = high.report.metrics.closest_obstacle_m.unwrap();
    assert!(closest > 0.0, "{closest}");
}

#[test]
fn passes_a_sphere_over_or_around() {
    // A sphere filling the band from the ground up: around it.
    let sphere = Obstacle::Sphere {
        center: [500.0, 500.0, 60.0],
        radius: 90.0,
    };
    let (_, path) = guided(spec(above_ground(30.0, 120.0), 95.0, vec![sphere]), flat());
    assert!(
        path.report.feasibility.feasible,
        "{:?}",
        path.report.feasibility
    );
    assert!(path.report.metrics.closest_obstacle_m.unwrap() > 0.0);
    // A small sphere with room above it in a tall band: either way works,
    // and the path is feasible.
    let small = Obstacle::Sphere {
        center: [500.0, 500.0, 100.0],
        radius: 40.0,
    };
    let (_, path) = guided(spec(above_ground(30.0, 400.0), 95.0, vec![small]), flat());
    assert!(
        path.report.feasibility.feasible,
        "{:?}",
        path.report.feasibility
    );
}

#[test]
fn finds_no_route_into_a_ring_of_columns() {
    // Twelve touching columns around the goal.
    let ring: Vec<Obstacle> = (0..12)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 12.0;
            Obstacle::Cylinder {
                center: [900.0 + 60.0 * a.cos(), 500.0 + 60.0 * a.sin()],
                radius: 20.0,
                top: None,
            }
        })
        .collect();
    let scenario = Scenario::new(spec(above_ground(30.0, 120.0), 95.0, ring), flat()).unwrap();
    assert!(!GuidedRoute::plan(&scenario).found_route());
}

#[test]
fn fits_any_waypoint_count_and_reports_the_fewest_needed() {
    let column = Obstacle::Cylinder {
        center: [500.0, 500.0],
        radius: 100.0,
        top: None,
    };
    let scenario =
        Scenario::new(spec(above_ground(30.0, 120.0), 95.0, vec![column]), flat()).unwrap();
    let objective = Objective::paper(&scenario);
    let route = GuidedRoute::plan(&scenario);
    let needed = route.needed_waypoints().expect("a clear route");
    assert!((1..=6).contains(&needed), "{needed}");
    for n in [needed, needed + 1, 10, 64] {
        let path = route.fit(&scenario, &objective, n).unwrap();
        assert_eq!(path.points.len(), n + 2);
        assert!(
            path.report.feasibility.feasible,
            "{n}: {:?}",
            path.report.feasibility
        );
    }
    // Fewer than the greedy count: the count is still met.
    let path = route.fit(&scenario, &objective, 1).unwrap();
    assert_eq!(path.points.len(), 3);
}

#[test]
fn a_vertical_leg_is_flown_straight_up() {
    // Start and goal over the same spot: no 2-D route to follow.
    let mut s = spec(above_ground(30.0, 120.0), 60.0, vec![]);
    s.goal = [100.0, 500.0, 120.0];
    let (scenario, path) = guided(s, flat());
    assert!(path.report.feasibility.feasible, "{:?}", path.report);
    assert_eq!(path.points.len(), scenario.waypoints() + 2);
    for p in &path.points {
        assert_eq!((p.x, p.y), (100.0, 500.0));
        assert!((60.0..=120.0).contains(&p.z), "{p:?}");
    }
}
