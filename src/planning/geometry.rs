//! Small geometric helpers shared by the cost terms and the metrics.

/// A point in the scenario's local metric frame: x east, y north, z up (m).
pub type Point = nalgebra::Point3<f64>;
/// A displacement in the same frame (m).
pub type Vector = nalgebra::Vector3<f64>;

/// Segments shorter than this are treated as zero-length (no direction).
pub const DEGENERATE_LENGTH: f64 = 1e-9;

/// Angle between two directions in radians, in [0, π].
///
/// `atan2(|a × b|, a · b)` stays accurate near 0 and π, where `acos` of the
/// normalised dot product loses digits. Zero-length vectors give 0.
pub fn angle_between(a: &Vector, b: &Vector) -> f64 {
    let cross = a.cross(b).norm();
    let dot = a.dot(b);
    if cross == 0.0 && dot == 0.0 {
        return 0.0;
    }
    cross.atan2(dot)
}

/// Distance from `p` to the segment `a`–`b` in the horizontal plane.
pub fn horizontal_distance_to_segment(p: (f64, f64), a: &Point, b: &Point) -> f64 {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p.0 - a.x) * dx + (p.1 - a.y) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (cx, cy) = (a.x + t * dx, a.y + t * dy);
    ((p.0 - cx).powi(2) + (p.1 - cy).powi(2)).sqrt()
}

/// Distance from `p` to the segment `a`–`b` in 3-D.
pub fn distance_to_segment(p: &Point, a: &Point, b: &Point) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}

/// Evenly spaced samples along a segment, both ends included, with
/// trapezoid weights (metres of path each sample stands for).
///
/// The spacing never exceeds `step`, so sampling once per DEM cell (or finer)
/// is a matter of choosing `step`.
pub fn segment_samples(a: Point, b: Point, step: f64) -> impl Iterator<Item = (Point, f64)> {
    let length = (b - a).norm();
    let intervals = if length > 0.0 && step > 0.0 {
        ((length / step).ceil() as usize).max(1)
    } else {
        1
    };
    let ds = length / intervals as f64;
    (0..=intervals).map(move |i| {
        let t = i as f64 / intervals as f64;
        let weight = if i == 0 || i == intervals {
            ds / 2.0
        } else {
            ds
        };
        (a + (b - a) * t, weight)
    })
}

/// Calls `segment(d)` for every non-degenerate segment of `points`, and
/// `corner(d_in, d_out)` for every corner between consecutive ones, so that
/// repeated points neither add a segment nor hide a turn.
pub fn for_each_segment_and_corner(
    points: &[Point],
    mut segment: impl FnMut(&Vector),
    mut corner: impl FnMut(&Vector, &Vector),
) {
    let mut previous: Option<Vector> = None;
    let mut last = match points.first() {
        Some(p) => *p,
        None => return,
    };
    for p in &points[1..] {
        let d = p - last;
        if d.norm() <= DEGENERATE_LENGTH {
            continue;
        }
        segment(&d);
        if let Some(prev) = previous {
            corner(&prev, &d);
        }
        previous = Some(d);
        last = *p;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn right_angle_and_straight_line() {
        let x = Vector::new(1.0, 0.0, 0.0);
        let y = Vector::new(0.0, 2.0, 0.0);
        assert!((angle_between(&x, &y) - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert_eq!(angle_between(&x, &(x * 3.0)), 0.0);
        assert!((angle_between(&x, &-x) - std::f64::consts::PI).abs() < 1e-15);
        assert_eq!(angle_between(&x, &Vector::zeros()), 0.0);
    }

    #[test]
    fn distances_to_segments() {
        let a = Point::new(0.0, 0.0, 0.0);
        let b = Point::new(10.0, 0.0, 0.0);
        assert!((horizontal_distance_to_segment((5.0, 3.0), &a, &b) - 3.0).abs() < 1e-12);
        // Beyond the end the distance is to the end point.
        assert!((horizontal_distance_to_segment((13.0, 4.0), &a, &b) - 5.0).abs() < 1e-12);
        assert!((distance_to_segment(&Point::new(5.0, 3.0, 4.0), &a, &b) - 5.0).abs() < 1e-12);
        assert!((distance_to_segment(&Point::new(-3.0, 0.0, 4.0), &a, &b) - 5.0).abs() < 1e-12);
    }

    #[test]
    fn samples_cover_the_segment_with_weights_summing_to_its_length() {
        let a = Point::new(0.0, 0.0, 0.0);
        let b = Point::new(30.0, 40.0, 0.0);
        let samples: Vec<_> = segment_samples(a, b, 10.0).collect();
        assert_eq!(samples.len(), 6);
        assert_eq!(samples[0].0, a);
        assert!((samples[5].0 - b).norm() < 1e-12);
        let total: f64 = samples.iter().map(|s| s.1).sum();
        assert!((total - 50.0).abs() < 1e-12);
        for pair in samples.windows(2) {
            assert!((pair[1].0 - pair[0].0).norm() <= 10.0 + 1e-12);
        }
    }
}
