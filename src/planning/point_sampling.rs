//! The ground- and obstacle-related constraints measured at points, for the
//! `linear` and `point_wise` penalty readings ([`PenaltyReading`]): the
//! paper's P = Σ max(0, ·) summed over points instead of integrated along
//! the segments as [`super::sampling`] does.
//!
//! [`PenaltyReading`]: super::reading::PenaltyReading

use super::geometry::Point;
use super::sampling::SampledViolations;
use super::scenario::Scenario;

/// Adds the violations g(p) at one point: the shortfall below ground +
/// clearance, the obstacles' intrusion depths and the distance outside the
/// altitude band.
fn add_point(scenario: &Scenario, p: &Point, v: &mut SampledViolations) {
    let ground = scenario.ground(p.x, p.y);
    v.terrain += (ground + scenario.min_clearance() - p.z).max(0.0);
    v.altitude += scenario.altitude().violation(p.z, ground);
    for o in scenario.obstacles() {
        v.obstacles += o.intrusion(p);
    }
}

/// `point_wise`: Σ_j g(p_j) over the path's points (start, waypoints, goal).
pub fn point_violations(scenario: &Scenario, points: &[Point]) -> SampledViolations {
    let mut v = SampledViolations::default();
    for p in points {
        add_point(scenario, p, &mut v);
    }
    v
}

/// Most samples on one segment of the `linear` reading (a 16 km segment at
/// the finest 0.25 m step): bounds the work on an absurd given path.
pub const MAX_SEGMENT_SAMPLES: usize = 1 << 16;

/// `linear`: Σ of g at p_j + (k/K)·(p_{j+1} − p_j), k = 0 … K − 1, over every
/// segment, K = max(1, ⌈length / sample step⌉) (at most
/// [`MAX_SEGMENT_SAMPLES`]), and at the goal. Every path point is among the
/// samples, so this is at least [`point_violations`].
pub fn interpolated_violations(scenario: &Scenario, points: &[Point]) -> SampledViolations {
    let step = scenario.sample_step();
    let mut v = SampledViolations::default();
    for pair in points.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        let pieces = ((b - a).norm() / step)
            .ceil()
            .clamp(1.0, MAX_SEGMENT_SAMPLES as f64) as usize;
        for k in 0..pieces {
            add_point(
                scenario,
                &(a + (b - a) * (k as f64 / pieces as f64)),
                &mut v,
            );
        }
    }
    if let Some(last) = points.last() {
        add_point(scenario, last, &mut v);
    }
    v
}
