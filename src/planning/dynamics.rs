//! The dynamic model: how speed and acceleration limits constrain a polyline.
//!
//! The vehicle flies the polyline start → waypoints → goal, passing start and
//! goal at its minimum speed `v_min`. At an interior waypoint whose
//! direction changes by the deflection angle θ it flies a circular fillet
//! tangent to both segments; the fillet may use at most half of the shorter
//! adjacent segment, so its largest radius is
//! `R = min(L_in, L_out) / 2 / tan(θ/2)`, and the centripetal acceleration
//! `v²/R` may not exceed `a_lat = min(a_max, −a_min)`. The corner speed limit
//! is therefore `v_corner = min(v_max, √(a_lat · R))`.
//!
//! *Constraint*: a corner with `v_corner < v_min` cannot be flown (the
//! vehicle may not slow below `v_min`); its violation is `v_min − v_corner`
//! (m/s). With a `max_climb_deg`, a segment steeper than that is a violation
//! by the excess angle (degrees).
//!
//! *Speed profile and flight time*: speeds at the points are the corner
//! limits, lowered by a forward pass (accelerate at most `a_max` along each
//! segment) and a backward pass (decelerate at most `|a_min|`). Along a
//! segment the vehicle accelerates from its entry speed, cruises at the peak
//! the segment allows (at most `v_max`) and decelerates to its exit speed;
//! flight time is the sum of those exact times. When every corner is feasible
//! the profile stays within [v_min, v_max] and within [a_min, a_max].
//! Zero-length segments (repeated points) are skipped.

use super::geometry::{angle_between, for_each_segment_and_corner, Point, Vector};
use super::limits::VehicleLimits;
use serde::Serialize;

/// Constraint measures of the dynamic model (0 when feasible).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DynamicsViolations {
    /// Σ over corners of `max(0, v_min − v_corner)` (m/s).
    pub turn_speed: f64,
    /// Σ over segments of the climb angle above `max_climb_deg` (degrees).
    pub climb: f64,
}

/// Speed limit at a corner between segments of lengths `l_in` and `l_out`
/// with deflection angle `theta` (radians).
pub fn corner_speed_limit(l_in: f64, l_out: f64, theta: f64, limits: &VehicleLimits) -> f64 {
    let half_tan = (theta / 2.0).tan();
    if half_tan <= 1e-12 {
        return limits.speed_max;
    }
    let radius = 0.5 * l_in.min(l_out) / half_tan;
    (limits.lateral_accel() * radius)
        .sqrt()
        .min(limits.speed_max)
}

/// Climb (or descent) angle of a segment in degrees, in [0, 90].
pub fn climb_angle_deg(d: &Vector) -> f64 {
    d.z.abs().atan2((d.x * d.x + d.y * d.y).sqrt()).to_degrees()
}

/// One pass over a path's segments and corners (the hot path: no
/// allocation): the dynamic constraints' measures, and the total turning,
/// which needs the same corner angles (each `atan2` once).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CornerPass {
    pub violations: DynamicsViolations,
    /// Σ of the turning angles (radians), as [`crate::planning::terms::total_turning`].
    pub turning: f64,
}

/// The [`CornerPass`] of `points`.
///
/// A corner's speed limit needs tan(θ/2); where the vehicle clearly makes
/// the corner at `v_min`, it is not computed (the corner adds exactly 0 to
/// the violation either way). tan(θ/2) = |a × b| / (|a||b| + a · b) decides
/// that without trigonometry, with a margin far above rounding, except near
/// a reversal, where the exact formula is used.
pub fn corner_pass(points: &[Point], limits: &VehicleLimits) -> CornerPass {
    corner_pass_with::<true>(points, limits)
}

/// [`corner_pass`], with the trigonometry-free shortcut on or off (off only
/// in the test that checks the shortcut changes no bit).
pub(crate) fn corner_pass_with<const SHORTCUT: bool>(
    points: &[Point],
    limits: &VehicleLimits,
) -> CornerPass {
    let mut pass = CornerPass::default();
    let max_climb = limits.max_climb_deg;
    // Corners sharper than this tangent of the half-angle, per metre of the
    // shorter leg, may be too tight at v_min.
    let tan_per_metre = limits.lateral_accel() / (2.0 * limits.speed_min * limits.speed_min);
    for_each_segment_and_corner(
        points,
        |d| {
            if let Some(max) = max_climb {
                pass.violations.climb += (climb_angle_deg(d) - max).max(0.0);
            }
        },
        |a, b| {
            let theta = angle_between(a, b);
            pass.turning += theta;
            let (la, lb) = (a.norm(), b.norm());
            // |a||b|(1 + cos θ): near a reversal (θ → π) it cancels to
            // rounding, so the shortcut is taken only well away from one.
            let denominator = la * lb + a.dot(b);
            if SHORTCUT && denominator > 1e-6 * la * lb {
                let half_tan = a.cross(b).norm() / denominator;
                if half_tan <= tan_per_metre * la.min(lb) * (1.0 - 1e-9) {
                    return;
                }
            }
            let limit = corner_speed_limit(la, lb, theta, limits);
            pass.violations.turn_speed += (limits.speed_min - limit).max(0.0);
        },
    );
    pass
}

/// The speed profile along a path and its flight time.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SpeedProfile {
    /// Speed at each distinct point, start to goal (m/s).
    pub point_speeds: Vec<f64>,
    /// Corner limits before the acceleration passes (m/s), one per distinct point.
    pub corner_limits: Vec<f64>,
    /// Total time from start to goal (s).
    pub flight_time: f64,
}

/// Computes the speed profile of `points` (not on the hot path).
pub fn speed_profile(points: &[Point], limits: &VehicleLimits) -> SpeedProfile {
    let mut segments: Vec<Vector> = Vec::new();
    for_each_segment_and_corner(points, |d| segments.push(*d), |_, _| {});
    let m = segments.len();
    let (vmin, vmax) = (limits.speed_min, limits.speed_max);
    let (acc, dec) = (limits.accel_max, -limits.accel_min);
    let mut corner_limits = vec![vmin; m + 1];
    for k in 1..m {
        let (a, b) = (&segments[k - 1], &segments[k]);
        corner_limits[k] = corner_speed_limit(a.norm(), b.norm(), angle_between(a, b), limits);
    }
    // An infeasible corner is still flown at v_min (reported as a violation).
    let mut speeds: Vec<f64> = corner_limits.iter().map(|c| c.max(vmin)).collect();
    for k in 1..=m {
        let reach = (speeds[k - 1].powi(2) + 2.0 * acc * segments[k - 1].norm()).sqrt();
        speeds[k] = speeds[k].min(reach);
    }
    for k in (0..m).rev() {
        let reach = (speeds[k + 1].powi(2) + 2.0 * dec * segments[k].norm()).sqrt();
        speeds[k] = speeds[k].min(reach);
    }
    let flight_time = segments
        .iter()
        .enumerate()
        .map(|(k, d)| segment_time(d.norm(), speeds[k], speeds[k + 1], vmax, acc, dec))
        .sum();
    SpeedProfile {
        point_speeds: speeds,
        corner_limits,
        flight_time,
    }
}

/// Fastest time along a straight segment of `length` from speed `v0` to `v1`
/// with acceleration `acc`, deceleration `dec` and top speed `vmax`.
fn segment_time(length: f64, v0: f64, v1: f64, vmax: f64, acc: f64, dec: f64) -> f64 {
    let peak2 = (2.0 * acc * dec * length + dec * v0 * v0 + acc * v1 * v1) / (acc + dec);
    let peak = peak2.sqrt().min(vmax).max(v0.max(v1));
    let d_acc = (peak * peak - v0 * v0) / (2.0 * acc);
    let d_dec = (peak * peak - v1 * v1) / (2.0 * dec);
    let cruise = (length - d_acc - d_dec).max(0.0);
    (peak - v0) / acc + (peak - v1) / dec + cruise / peak
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> VehicleLimits {
        VehicleLimits::paper()
    }

    #[test]
    fn straight_line_flight_time_matches_kinematics() {
        // 1000 m from 5 m/s to 5 m/s, a = ±5, vmax 30: accelerate 5→30 over
        // (900-25)/10 = 87.5 m in 5 s, same to decelerate, cruise 825 m at 30.
        let pts = [Point::new(0.0, 0.0, 0.0), Point::new(1000.0, 0.0, 0.0)];
        let p = speed_profile(&pts, &limits());
        let expected = 5.0 + 5.0 + 825.0 / 30.0;
        assert!((p.flight_time - expected).abs() < 1e-9, "{}", p.flight_time);
        assert_eq!(p.point_speeds, vec![5.0, 5.0]);
    }

    #[test]
    fn short_segment_never_reaches_top_speed() {
        // 35 m: peak² = (2·5·5·35 + 5·25 + 5·25)/10 = 200 → peak = √200.
        let t = segment_time(35.0, 5.0, 5.0, 30.0, 5.0, 5.0);
        let peak = 200f64.sqrt();
        assert!((t - 2.0 * (peak - 5.0) / 5.0).abs() < 1e-12);
    }

    #[test]
    fn corner_limit_follows_fillet_radius() {
        // Right angle, 100 m legs: R = 50 / tan(45°) = 50 m, v = √(5·50).
        let v = corner_speed_limit(100.0, 100.0, std::f64::consts::FRAC_PI_2, &limits());
        assert!((v - 250f64.sqrt()).abs() < 1e-12);
        assert_eq!(corner_speed_limit(100.0, 100.0, 0.0, &limits()), 30.0);
    }

    #[test]
    fn hairpin_is_a_violation_and_gentle_turn_is_not() {
        let gentle = [
            Point::new(0.0, 0.0, 0.0),
            Point::new(100.0, 0.0, 0.0),
            Point::new(200.0, 50.0, 0.0),
        ];
        assert_eq!(
            corner_pass(&gentle, &limits()).violations,
            DynamicsViolations::default()
        );
        let hairpin = [
            Point::new(0.0, 0.0, 0.0),
            Point::new(100.0, 0.0, 0.0),
            Point::new(0.0, 1.0, 0.0),
        ];
        let v = corner_pass(&hairpin, &limits()).violations;
        // θ = π − atan(1/100): R = 50·tan(atan(0.01)/2) ≈ 0.25 m, v ≈ 1.118 m/s.
        let expected = 5.0 - (5.0 * 50.0 * (0.01f64.atan() / 2.0).tan()).sqrt();
        assert!((v.turn_speed - expected).abs() < 1e-9, "{v:?}");
        // The profile still flies it at v_min, and reports a finite time.
        let p = speed_profile(&hairpin, &limits());
        assert!(p.flight_time.is_finite());
        assert!(p.corner_limits[1] < 5.0);
    }

    #[test]
    fn climb_limit_counts_excess_degrees_and_repeats_are_skipped() {
        let mut l = limits();
        l.max_climb_deg = Some(30.0);
        let pts = [
            Point::new(0.0, 0.0, 0.0),
            Point::new(0.0, 0.0, 0.0),
            Point::new(100.0, 0.0, 100.0),
        ];
        let v = corner_pass(&pts, &l).violations;
        assert!((v.climb - 15.0).abs() < 1e-9);
        assert_eq!(v.turn_speed, 0.0);
    }

    #[test]
    fn profile_respects_speed_and_acceleration_limits() {
        let pts = [
            Point::new(0.0, 0.0, 0.0),
            Point::new(300.0, 0.0, 0.0),
            Point::new(300.0, 40.0, 0.0),
            Point::new(600.0, 40.0, 50.0),
        ];
        let l = limits();
        let p = speed_profile(&pts, &l);
        let seg = [300.0, 40.0, (300f64.powi(2) + 50f64.powi(2)).sqrt()];
        for (k, len) in seg.iter().enumerate() {
            let (v0, v1) = (p.point_speeds[k], p.point_speeds[k + 1]);
            assert!(v0 >= l.speed_min - 1e-12 && v0 <= l.speed_max + 1e-12);
            // |v1² − v0²| ≤ 2·a·L
            assert!((v1 * v1 - v0 * v0).abs() <= 2.0 * 5.0 * len + 1e-9);
        }
    }
}
