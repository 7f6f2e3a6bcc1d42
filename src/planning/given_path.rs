//! Scoring a path that was not planned here (hand-drawn, or flown before).

use super::error::ValidationErrors;
use super::geometry::Point;
use super::objective::Objective;
use super::path::MAX_POINTS;
use super::report::{evaluate_path, PathReport};
use super::scenario::Scenario;

/// How far the given path's ends may lie from the scenario's start and goal (m).
pub const ENDPOINT_TOLERANCE: f64 = 1e-6;

/// Validates `path` (start, waypoints, goal as [x, y, z]) against
/// `scenario` and evaluates it with the scenario's objective. The waypoint
/// count may differ from the scenario's; the ends must be its start and goal.
pub fn evaluate_given_path(
    scenario: &Scenario,
    path: &[[f64; 3]],
) -> Result<PathReport, ValidationErrors> {
    let mut errors = ValidationErrors::default();
    if path.len() < 2 || path.len() > MAX_POINTS {
        errors.push(
            "/path",
            format!(
                "must hold start, 0 to {} waypoints and goal ({} to {MAX_POINTS} points), got {}",
                MAX_POINTS - 2,
                2,
                path.len()
            ),
        );
        return Err(errors);
    }
    let extent = scenario.terrain().extent();
    for (i, p) in path.iter().enumerate() {
        let finite = (0..3)
            .filter(|&k| !errors.check_finite(&format!("/path/{i}/{k}"), p[k]))
            .count()
            == 0;
        if finite && !extent.contains(p[0], p[1]) {
            errors.push(
                format!("/path/{i}"),
                format!(
                    "({}, {}) lies outside the terrain, which spans x {}..{} and y {}..{}",
                    p[0], p[1], extent.x_min, extent.x_max, extent.y_min, extent.y_max
                ),
            );
        }
    }
    let ends = [
        (0, scenario.start(), "start"),
        (path.len() - 1, scenario.goal(), "goal"),
    ];
    for (i, expected, name) in ends {
        if (Point::from(path[i]) - expected).norm() > ENDPOINT_TOLERANCE {
            errors.push(
                format!("/path/{i}"),
                format!(
                    "must be the scenario's {name} ({}, {}, {})",
                    expected.x, expected.y, expected.z
                ),
            );
        }
    }
    let points: Vec<Point> = path.iter().map(|p| Point::from(*p)).collect();
    errors.into_result(())?;
    Ok(evaluate_path(
        scenario,
        &Objective::for_scenario(scenario),
        &points,
    ))
}
