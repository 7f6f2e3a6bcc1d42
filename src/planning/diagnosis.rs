//! Where an infeasible path breaks its constraints, for answers that help:
//! the point where each violated constraint is worst, and by how much.
//!
//! Not on the hot path: the path is walked at half the sampling step,
//! every segment end included.

use super::dynamics::{climb_angle_deg, corner_speed_limit};
use super::geometry::{Point, DEGENERATE_LENGTH};
use super::limits::AltitudeReference;
use super::scenario::Scenario;
use serde::{Deserialize, Serialize};

/// The worst place of one violated constraint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Worst {
    /// [x, y, z] (local metres, z absolute).
    #[schema(min_items = 3, max_items = 3)]
    pub at: [f64; 3],
    /// How far the constraint is broken there, in `unit`.
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub amount: f64,
    /// `m` (clearance shortfall, depth inside a zone, distance outside the
    /// band), `m/s` (corner speed below `speed_min`) or `deg` (climb
    /// above the limit).
    #[schema(value_type = String)]
    pub unit: std::borrow::Cow<'static, str>,
    /// The no-fly zone (index into `obstacles`) for `obstacles`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub obstacle: Option<usize>,
}

/// Points along `points`, at most `step` apart, ends of every segment included.
fn samples(points: &[Point], step: f64) -> impl Iterator<Item = Point> + '_ {
    points.windows(2).flat_map(move |w| {
        let (a, b) = (w[0], w[1]);
        let parts = (((b - a).norm() / step).ceil() as usize).max(1);
        (0..=parts).map(move |k| a + (b - a) * (k as f64 / parts as f64))
    })
}

/// The worst point of `constraint` along `points`, if it is violated there.
pub fn worst(scenario: &Scenario, points: &[Point], constraint: &str) -> Option<Worst> {
    let step = 0.5 * scenario.sample_step();
    let terrain = scenario.terrain();
    let limits = scenario.altitude();
    let found = |at: Point, amount: f64, unit: &'static str, obstacle: Option<usize>| Worst {
        at: [at.x, at.y, at.z],
        amount,
        unit: unit.into(),
        obstacle,
    };
    let worst_by = |f: &dyn Fn(&Point) -> f64| {
        samples(points, step)
            .map(|p| (f(&p), p))
            .filter(|(v, _)| *v > 0.0)
            .max_by(|a, b| a.0.total_cmp(&b.0))
    };
    match constraint {
        "terrain_clearance" => {
            worst_by(&|p| terrain.height_at(p.x, p.y) + scenario.min_clearance() - p.z)
                .map(|(v, p)| found(p, v, "m", None))
        }
        "altitude_limits" => worst_by(&|p| {
            let h = match limits.reference {
                AltitudeReference::Absolute => p.z,
                AltitudeReference::AboveGround => p.z - terrain.height_at(p.x, p.y),
            };
            (limits.min - h).max(h - limits.max)
        })
        .map(|(v, p)| found(p, v, "m", None)),
        "obstacles" => scenario
            .obstacles()
            .iter()
            .enumerate()
            .filter_map(|(i, o)| worst_by(&|p| o.intrusion(p)).map(|(v, p)| (v, p, i)))
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(v, p, i)| found(p, v, "m", Some(i))),
        "turn_speed" => {
            let vehicle = scenario.vehicle();
            // The corners the objective sees: repeated points are skipped,
            // as in `for_each_segment_and_corner`.
            let mut kept: Vec<Point> = Vec::with_capacity(points.len());
            for p in points {
                if kept
                    .last()
                    .is_none_or(|last| (p - last).norm() > DEGENERATE_LENGTH)
                {
                    kept.push(*p);
                }
            }
            kept.windows(3)
                .filter_map(|w| {
                    let (a, b) = (w[1] - w[0], w[2] - w[1]);
                    let theta = super::geometry::angle_between(&a, &b);
                    let limit = corner_speed_limit(a.norm(), b.norm(), theta, vehicle);
                    let short = vehicle.speed_min - limit;
                    (short > 0.0).then_some((short, w[1]))
                })
                .max_by(|a, b| a.0.total_cmp(&b.0))
                .map(|(v, p)| found(p, v, "m/s", None))
        }
        "climb_angle" => {
            let max = scenario.vehicle().max_climb_deg?;
            points
                .windows(2)
                .map(|w| {
                    (
                        climb_angle_deg(&(w[1] - w[0])) - max,
                        w[0] + (w[1] - w[0]) * 0.5,
                    )
                })
                .filter(|(v, _)| *v > 0.0)
                .max_by(|a, b| a.0.total_cmp(&b.0))
                .map(|(v, p)| found(p, v, "deg", None))
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::presets::preset;
    use std::sync::Arc;

    #[test]
    fn finds_the_deepest_point_inside_a_column() {
        let s = Scenario::new(
            preset("paper-s1").unwrap().scenario,
            Arc::new(crate::terrain::paper()),
        )
        .unwrap();
        // Straight through column 1, (300, 300) r 55, along y = 300.
        let points = [
            Point::new(100.0, 300.0, 350.0),
            Point::new(500.0, 300.0, 350.0),
        ];
        let w = worst(&s, &points, "obstacles").unwrap();
        assert_eq!(w.obstacle, Some(1));
        assert!(
            (w.at[0] - 300.0).abs() <= 0.5 * s.sample_step() + 1e-9,
            "{:?}",
            w.at
        );
        assert!((w.amount - 55.0).abs() < 0.5, "{}", w.amount);
        assert!(worst(&s, &points, "terrain_clearance").is_none());
    }
}
