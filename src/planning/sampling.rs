//! Exact measurement of the ground- and obstacle-related constraints along
//! a path.
//!
//! *Ground.* Each segment is cut where it crosses the DEM's grid lines.
//! Within one piece the bilinear ground is exactly a quadratic in the
//! segment parameter, so three heights (ends and middle) give its exact
//! maximum and minimum. A constraint's measure is the upper sum
//! Σ_pieces max(0, worst shortfall on the piece) · piece length (m · m): it
//! is positive exactly when the constraint is violated somewhere, grows with
//! how deep and how long, and is fixed by the DEM rather than by a sampling
//! step. Nothing between samples can be missed.
//!
//! *Obstacles.* The interval of each segment inside each obstacle is solved
//! in closed form (circle, sphere, and a capped cylinder's top plane); the
//! intrusion depth max(0, r − d) is integrated over that interval with at
//! least [`MIN_CHORD_SAMPLES`] midpoint samples, so even a grazing chord
//! shorter than a cell counts.

use super::geometry::Point;
use super::limits::AltitudeReference;
use super::obstacle::Obstacle;
use super::scenario::Scenario;
use crate::terrain::Terrain;

/// Fewest samples across an obstacle chord.
pub const MIN_CHORD_SAMPLES: usize = 8;

/// Most samples across one obstacle chord: bounds the work of a path given
/// to `evaluate`, whose points are checked only to be finite (a segment
/// rising 1e300 m inside a column would otherwise never end). At the
/// finest step (0.25 m) a 16 km chord still gets the full sampling.
pub const MAX_CHORD_SAMPLES: usize = 1 << 16;

/// Violation measures of the sampled constraints (0 = satisfied).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SampledViolations {
    /// Σ max(0, ground + min_clearance − z) · ds over DEM pieces.
    pub terrain: f64,
    /// ∫ Σ_obstacles max(0, r − d) ds (the paper's sign corrected).
    pub obstacles: f64,
    /// Absolute limits: ∫ distance outside ds, exact (z is linear along a
    /// segment). Above-ground limits: the upper sum over DEM pieces.
    pub altitude: f64,
}

/// Extremes of the height above ground along a path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundExtremes {
    /// Least z − ground (m).
    pub min_height: f64,
    /// Greatest z − ground (m).
    pub max_height: f64,
}

/// z − ground over one piece of a segment, as a quadratic in s ∈ [0, 1].
#[derive(Clone, Copy, Debug)]
struct Piece {
    /// Length of the piece (m).
    length: f64,
    /// min and max over the piece of (ground − z).
    lowest: f64,
    highest: f64,
}

/// Min and max over s ∈ [0, 1] of the quadratic through (0, q0), (½, qm), (1, q1).
fn quadratic_range(q0: f64, qm: f64, q1: f64) -> (f64, f64) {
    let a = 2.0 * q0 - 4.0 * qm + 2.0 * q1;
    let b = -3.0 * q0 + 4.0 * qm - q1;
    let (mut lo, mut hi) = (q0.min(q1), q0.max(q1));
    if a != 0.0 {
        let s = -b / (2.0 * a);
        if s > 0.0 && s < 1.0 {
            let v = q0 + s * (b + s * a);
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (lo, hi)
}

/// Parameters in (0, 1) where a → b crosses the grid lines of one axis, in order.
struct Crossings {
    next: f64,
    step: f64,
}

impl Crossings {
    fn new(a: f64, b: f64, origin: f64, cell: f64) -> Self {
        let d = b - a;
        if d.abs() < 1e-12 {
            return Self {
                next: f64::INFINITY,
                step: f64::INFINITY,
            };
        }
        let u = (a - origin) / cell;
        // First grid line strictly ahead of a in the direction of travel.
        let first = if d > 0.0 {
            u.floor() + 1.0
        } else {
            u.ceil() - 1.0
        };
        Self {
            next: (origin + first * cell - a) / d,
            step: cell / d.abs(),
        }
    }

    fn peek(&self) -> f64 {
        self.next
    }

    fn advance(&mut self) {
        self.next += self.step;
    }
}

/// Calls `f(t0, t1)` for the stretches of a → b, within [from, to], that
/// lie between crossings of the lines `origin + k·spacing` on both axes.
fn for_each_stretch(
    a: &Point,
    b: &Point,
    (from, to): (f64, f64),
    origin: (f64, f64),
    spacing: f64,
    mut f: impl FnMut(f64, f64),
) {
    let start = a + (b - a) * from;
    let mut cx = Crossings::new(start.x, b.x, origin.0, spacing);
    let mut cy = Crossings::new(start.y, b.y, origin.1, spacing);
    // Crossings count in the parameter of start → b; map them back.
    let scale = 1.0 - from;
    let mut t0 = from;
    while t0 < to {
        let next = cx.peek().min(cy.peek());
        let t1 = (from + next * scale).min(to);
        if from + cx.peek() * scale <= t1 {
            cx.advance();
        }
        if from + cy.peek() * scale <= t1 {
            cy.advance();
        }
        // Crossings closer than rounding noise add nothing but work.
        if t1 - t0 < 1e-12 && t1 < to {
            continue;
        }
        f(t0, t1);
        t0 = t1;
    }
}

/// Calls `f` for every piece of a → b, within [from, to], between the DEM's
/// grid lines.
fn for_each_piece(
    terrain: &Terrain,
    a: &Point,
    b: &Point,
    range: (f64, f64),
    mut f: impl FnMut(Piece),
) {
    let length = (b - a).norm();
    let ground_minus_z = |t: f64| {
        let p = a + (b - a) * t;
        terrain.height_at(p.x, p.y) - p.z
    };
    let mut q0 = ground_minus_z(range.0);
    for_each_stretch(
        a,
        b,
        range,
        terrain.origin(),
        terrain.cell_size(),
        |t0, t1| {
            let qm = ground_minus_z(0.5 * (t0 + t1));
            let q1 = ground_minus_z(t1);
            let (lowest, highest) = quadratic_range(q0, qm, q1);
            f(Piece {
                length: length * (t1 - t0),
                lowest,
                highest,
            });
            q0 = q1;
        },
    );
}

/// ∫ max(0, z − limit) ds along a straight stretch of `length` whose
/// altitude goes linearly from z0 to z1.
fn linear_excess(z0: f64, z1: f64, limit: f64, length: f64) -> f64 {
    let (lo, hi) = (z0.min(z1), z0.max(z1));
    if hi <= limit {
        0.0
    } else if lo >= limit {
        length * (0.5 * (z0 + z1) - limit)
    } else {
        length * (hi - limit).powi(2) / (2.0 * (hi - lo))
    }
}

/// The segment parameters [t0, t1] ⊂ [0, 1] inside `obstacle`, if any.
fn inside_interval(obstacle: &Obstacle, a: &Point, b: &Point) -> Option<(f64, f64)> {
    // Roots of |p + t·d|² = r² with p = a − centre.
    fn chord(p: &[f64], d: &[f64], r: f64) -> Option<(f64, f64)> {
        let aa: f64 = d.iter().map(|v| v * v).sum();
        let bb: f64 = 2.0 * p.iter().zip(d).map(|(p, d)| p * d).sum::<f64>();
        let cc: f64 = p.iter().map(|v| v * v).sum::<f64>() - r * r;
        if aa < 1e-18 {
            return (cc < 0.0).then_some((0.0, 1.0));
        }
        let disc = bb * bb - 4.0 * aa * cc;
        if disc <= 0.0 {
            return None;
        }
        let sq = disc.sqrt();
        Some(((-bb - sq) / (2.0 * aa), (-bb + sq) / (2.0 * aa)))
    }
    let (mut t0, mut t1) = match *obstacle {
        Obstacle::Cylinder { center, radius, .. } => chord(
            &[a.x - center[0], a.y - center[1]],
            &[b.x - a.x, b.y - a.y],
            radius,
        )?,
        Obstacle::Sphere { center, radius } => chord(
            &[a.x - center[0], a.y - center[1], a.z - center[2]],
            &[b.x - a.x, b.y - a.y, b.z - a.z],
            radius,
        )?,
    };
    if let Obstacle::Cylinder { top: Some(top), .. } = *obstacle {
        let dz = b.z - a.z;
        if dz.abs() < 1e-12 {
            if a.z >= top {
                return None;
            }
        } else {
            let t_top = (top - a.z) / dz;
            if dz > 0.0 {
                t1 = t1.min(t_top);
            } else {
                t0 = t0.max(t_top);
            }
        }
    }
    let (t0, t1) = (t0.max(0.0), t1.min(1.0));
    (t1 > t0).then_some((t0, t1))
}

/// Whether the horizontal box around a → b clears `obstacle`'s footprint:
/// then the segment cannot enter it (a cheap test before the exact chord).
fn footprint_clear(obstacle: &Obstacle, a: &Point, b: &Point) -> bool {
    let (center, radius) = match obstacle {
        Obstacle::Cylinder { center, radius, .. } => ((center[0], center[1]), *radius),
        Obstacle::Sphere { center, radius } => ((center[0], center[1]), *radius),
    };
    center.0 + radius < a.x.min(b.x)
        || center.0 - radius > a.x.max(b.x)
        || center.1 + radius < a.y.min(b.y)
        || center.1 - radius > a.y.max(b.y)
}

/// ∫ intrusion ds of segment a → b through `obstacle`.
fn obstacle_intrusion(obstacle: &Obstacle, a: &Point, b: &Point, step: f64) -> f64 {
    if footprint_clear(obstacle, a, b) {
        return 0.0;
    }
    let Some((t0, t1)) = inside_interval(obstacle, a, b) else {
        return 0.0;
    };
    let chord = (b - a).norm() * (t1 - t0);
    let n = ((chord / step).ceil() as usize).clamp(MIN_CHORD_SAMPLES, MAX_CHORD_SAMPLES);
    let dt = (t1 - t0) / n as f64;
    let ds = chord / n as f64;
    (0..n)
        .map(|k| obstacle.intrusion(&(a + (b - a) * (t0 + (k as f64 + 0.5) * dt))) * ds)
        .sum()
}

/// The violation measures of `points` in `scenario` (the hot path).
///
/// Each segment is first walked block by block ([`Terrain::block_range_at`]):
/// where the block's height range proves every ground-relative constraint
/// holds, the DEM pieces are skipped, since they would all measure 0.
pub fn sampled_violations(scenario: &Scenario, points: &[Point]) -> SampledViolations {
    walk::<true>(scenario, points)
}

/// [`sampled_violations`], with the whole-segment shortcut on or off (off
/// only in the test that checks the shortcut changes no bit).
pub(crate) fn walk<const WHOLE_SEGMENTS: bool>(
    scenario: &Scenario,
    points: &[Point],
) -> SampledViolations {
    let terrain = scenario.terrain();
    let clearance = scenario.min_clearance();
    let limits = scenario.altitude();
    let above_ground = limits.reference == AltitudeReference::AboveGround;
    // Least height above ground every point must keep.
    let floor = if above_ground {
        clearance.max(limits.min)
    } else {
        clearance
    };
    let step = scenario.sample_step();
    let mut v = SampledViolations::default();
    for pair in points.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        let length = (b - a).norm();
        if !above_ground {
            v.altitude += linear_excess(a.z, b.z, limits.max, length)
                + linear_excess(-a.z, -b.z, -limits.min, length);
        }
        let z_at = |t: f64| a.z + (b.z - a.z) * t;
        // The whole segment at once first: where the pyramid proves every
        // ground-relative constraint holds over its bounding box, every
        // piece would measure 0 (adding nothing), so none is walked.
        let (g_lo, g_hi) = terrain.range_in_rect(a.x, a.y, b.x, b.y);
        let clear_above = WHOLE_SEGMENTS && a.z.min(b.z) - g_hi >= floor;
        let clear_below = !above_ground || a.z.max(b.z) - g_lo <= limits.max;
        if !(clear_above && clear_below) {
            for_each_stretch(
                a,
                b,
                (0.0, 1.0),
                terrain.origin(),
                terrain.block_size(),
                |t0, t1| {
                    let mid = a + (b - a) * (0.5 * (t0 + t1));
                    let (g_lo, g_hi) = terrain.block_range_at(mid.x, mid.y);
                    let (z_lo, z_hi) = (z_at(t0).min(z_at(t1)), z_at(t0).max(z_at(t1)));
                    let high_enough = z_lo - g_hi >= floor;
                    let low_enough = !above_ground || z_hi - g_lo <= limits.max;
                    if high_enough && low_enough {
                        return;
                    }
                    for_each_piece(terrain, a, b, (t0, t1), |p| {
                        // Worst shortfall below ground + clearance: max(ground − z) + clearance.
                        v.terrain += (p.highest + clearance).max(0.0) * p.length;
                        if above_ground {
                            // Height above ground = −(ground − z).
                            let outside = (limits.min + p.highest).max(0.0)
                                + (-p.lowest - limits.max).max(0.0);
                            v.altitude += outside * p.length;
                        }
                    });
                },
            );
        }
        for o in scenario.obstacles() {
            v.obstacles += obstacle_intrusion(o, a, b, step);
        }
    }
    v
}

/// Exact least and greatest height above ground along `points`.
pub fn ground_extremes(terrain: &Terrain, points: &[Point]) -> GroundExtremes {
    let mut e = GroundExtremes {
        min_height: f64::INFINITY,
        max_height: f64::NEG_INFINITY,
    };
    for pair in points.windows(2) {
        for_each_piece(terrain, &pair[0], &pair[1], (0.0, 1.0), |p| {
            e.min_height = e.min_height.min(-p.highest);
            e.max_height = e.max_height.max(-p.lowest);
        });
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The block-level skip must never change a measure: compare with a
    /// walk over every DEM piece on random paths near and far from the ground.
    #[test]
    fn block_skipping_is_exact() {
        use crate::planning::presets::preset;
        use rand::{Rng, SeedableRng};
        use std::sync::Arc;
        let terrain = Arc::new(crate::terrain::paper());
        for reference in [AltitudeReference::Absolute, AltitudeReference::AboveGround] {
            let mut spec = preset("paper-s1").unwrap().scenario;
            if reference == AltitudeReference::AboveGround {
                spec.altitude = crate::planning::AltitudeLimits {
                    reference,
                    min: 20.0,
                    max: 300.0,
                };
            }
            let s = Scenario::new(spec, terrain.clone()).unwrap();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
            let mut violating = 0;
            for _ in 0..200 {
                let pts: Vec<Point> = (0..6)
                    .map(|_| {
                        Point::new(
                            rng.random_range(0.0..1000.0),
                            rng.random_range(0.0..1000.0),
                            rng.random_range(0.0..400.0),
                        )
                    })
                    .collect();
                let mut full = SampledViolations::default();
                for pair in pts.windows(2) {
                    for_each_piece(&terrain, &pair[0], &pair[1], (0.0, 1.0), |p| {
                        full.terrain += (p.highest + s.min_clearance()).max(0.0) * p.length;
                        if reference == AltitudeReference::AboveGround {
                            full.altitude += ((20.0 + p.highest).max(0.0)
                                + (-p.lowest - 300.0).max(0.0))
                                * p.length;
                        }
                    });
                }
                let fast = sampled_violations(&s, &pts);
                violating += usize::from(full.terrain > 0.0);
                assert!((fast.terrain - full.terrain).abs() <= 1e-9 * full.terrain.max(1.0));
                if reference == AltitudeReference::AboveGround {
                    assert!((fast.altitude - full.altitude).abs() <= 1e-9 * full.altitude.max(1.0));
                }
            }
            // Both cases occur: paths that touch the ground and paths that do not.
            assert!((10..=190).contains(&violating), "{violating}");
        }
    }

    #[test]
    fn quadratic_range_finds_an_interior_peak() {
        // q = −(2s − 1)² + 1: 0 at both ends, 1 at s = ½.
        assert_eq!(quadratic_range(0.0, 1.0, 0.0), (0.0, 1.0));
        // The asymmetric case where all three samples are ≤ 0 but the peak is not.
        let (_, hi) = quadratic_range(-5.0, -0.01, -0.01);
        assert!(hi > 0.6, "{hi}");
        assert_eq!(quadratic_range(1.0, 2.0, 3.0), (1.0, 3.0));
    }

    #[test]
    fn crossings_are_the_grid_lines_in_travel_order() {
        let mut c = Crossings::new(5.0, 35.0, 0.0, 10.0);
        let ts: Vec<f64> = (0..3)
            .map(|_| {
                let t = c.peek();
                c.advance();
                t
            })
            .collect();
        for (t, expected) in ts.iter().zip([5.0 / 30.0, 15.0 / 30.0, 25.0 / 30.0]) {
            assert!((t - expected).abs() < 1e-15, "{ts:?}");
        }
        let back = Crossings::new(35.0, 5.0, 0.0, 10.0);
        assert_eq!(back.peek(), 5.0 / 30.0);
        // Starting on a line: the next line ahead, not the one underfoot.
        assert_eq!(Crossings::new(10.0, 30.0, 0.0, 10.0).peek(), 0.5);
    }

    #[test]
    fn ground_extremes_are_exact_over_a_bilinear_saddle() {
        // A 3 × 3 grid with one raised centre sample: along the diagonal the
        // bilinear ground peaks exactly at the centre node.
        let mut h = vec![0.0f32; 9];
        h[4] = 100.0;
        let t = crate::terrain::Terrain::new("peak", 3, 3, 10.0, (0.0, 0.0), h).unwrap();
        let line = [Point::new(0.0, 0.0, 150.0), Point::new(20.0, 20.0, 150.0)];
        let e = ground_extremes(&t, &line);
        assert!((e.min_height - 50.0).abs() < 1e-9, "{e:?}");
        assert!((e.max_height - 150.0).abs() < 1e-9);
        // Off the nodes: along y = 5 the ground is 100·(x/10)·0.5 up to x = 10.
        let line = [Point::new(0.0, 5.0, 60.0), Point::new(20.0, 5.0, 60.0)];
        assert!((ground_extremes(&t, &line).min_height - 10.0).abs() < 1e-9);
    }

    #[test]
    fn a_chord_of_any_length_is_sampled_a_bounded_number_of_times() {
        let column = Obstacle::Cylinder {
            center: [0.0, 0.0],
            radius: 45.0,
            top: None,
        };
        // Straight up the axis: depth 45 m all along a 1e12 m chord, which
        // uncapped would take 4e12 samples.
        let a = Point::new(0.0, 0.0, 0.0);
        let b = Point::new(0.0, 0.0, 1e12);
        let v = obstacle_intrusion(&column, &a, &b, crate::planning::scenario::MIN_SAMPLE_STEP);
        assert!((v / (45.0 * 1e12) - 1.0).abs() < 1e-9, "{v}");
    }

    #[test]
    fn grazing_chords_shorter_than_a_cell_are_caught() {
        let column = Obstacle::Cylinder {
            center: [0.0, 0.0],
            radius: 45.0,
            top: None,
        };
        // 0.25 m deep: a chord of 9.5 m.
        let a = Point::new(-100.0, 44.75, 50.0);
        let b = Point::new(100.0, 44.75, 50.0);
        let (t0, t1) = inside_interval(&column, &a, &b).unwrap();
        assert!(((t1 - t0) * 200.0 - 2.0 * (45f64.powi(2) - 44.75f64.powi(2)).sqrt()).abs() < 1e-9);
        assert!(obstacle_intrusion(&column, &a, &b, 10.0) > 0.0);
        assert!(inside_interval(
            &column,
            &Point::new(-100.0, 45.0, 50.0),
            &Point::new(100.0, 45.0, 50.0)
        )
        .is_none());
    }

    #[test]
    fn capped_cylinder_interval_stops_at_the_top() {
        let tower = Obstacle::Cylinder {
            center: [0.0, 0.0],
            radius: 10.0,
            top: Some(100.0),
        };
        // Climbing through the tower from 90 m to 110 m: inside until z = 100.
        let a = Point::new(-10.0, 0.0, 90.0);
        let b = Point::new(10.0, 0.0, 110.0);
        assert_eq!(inside_interval(&tower, &a, &b), Some((0.0, 0.5)));
        let over = [Point::new(-10.0, 0.0, 101.0), Point::new(10.0, 0.0, 101.0)];
        assert_eq!(inside_interval(&tower, &over[0], &over[1]), None);
        let sphere = Obstacle::Sphere {
            center: [0.0, 0.0, 0.0],
            radius: 5.0,
        };
        let (t0, t1) = inside_interval(
            &sphere,
            &Point::new(-10.0, 0.0, 3.0),
            &Point::new(10.0, 0.0, 3.0),
        )
        .unwrap();
        assert!(((t1 - t0) * 20.0 - 8.0).abs() < 1e-9);
    }
}
