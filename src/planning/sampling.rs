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

/// Violation measures of the sampled constraints (0 = satisfied).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SampledViolations {
    /// Σ max(0, ground + min_clearance − z) · ds over pieces.
    pub terrain: f64,
    /// ∫ Σ_obstacles max(0, r − d) ds (the paper's sign corrected).
    pub obstacles: f64,
    /// Σ distance outside the altitude limits · ds over pieces.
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
    /// Absolute altitude at the piece's ends.
    z0: f64,
    z1: f64,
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

/// Calls `f` for every piece of a → b between grid-line crossings.
fn for_each_piece(terrain: &Terrain, a: &Point, b: &Point, mut f: impl FnMut(Piece)) {
    let length = (b - a).norm();
    let (ox, oy) = terrain.origin();
    let cell = terrain.cell_size();
    let mut cx = Crossings::new(a.x, b.x, ox, cell);
    let mut cy = Crossings::new(a.y, b.y, oy, cell);
    let at = |t: f64| a + (b - a) * t;
    let ground_minus_z = |t: f64| {
        let p = at(t);
        terrain.height_at(p.x, p.y) - p.z
    };
    let mut t0 = 0.0;
    let mut q0 = ground_minus_z(0.0);
    while t0 < 1.0 {
        let t1 = cx.peek().min(cy.peek()).min(1.0);
        if cx.peek() <= t1 {
            cx.advance();
        }
        if cy.peek() <= t1 {
            cy.advance();
        }
        // Crossings closer than rounding noise add nothing but work.
        if t1 - t0 < 1e-12 && t1 < 1.0 {
            continue;
        }
        let qm = ground_minus_z(0.5 * (t0 + t1));
        let q1 = ground_minus_z(t1);
        let (lowest, highest) = quadratic_range(q0, qm, q1);
        f(Piece {
            length: length * (t1 - t0),
            z0: a.z + (b.z - a.z) * t0,
            z1: a.z + (b.z - a.z) * t1,
            lowest,
            highest,
        });
        t0 = t1;
        q0 = q1;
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

/// ∫ intrusion ds of segment a → b through `obstacle`.
fn obstacle_intrusion(obstacle: &Obstacle, a: &Point, b: &Point, step: f64) -> f64 {
    let Some((t0, t1)) = inside_interval(obstacle, a, b) else {
        return 0.0;
    };
    let chord = (b - a).norm() * (t1 - t0);
    let n = ((chord / step).ceil() as usize).max(MIN_CHORD_SAMPLES);
    let dt = (t1 - t0) / n as f64;
    let ds = chord / n as f64;
    (0..n)
        .map(|k| obstacle.intrusion(&(a + (b - a) * (t0 + (k as f64 + 0.5) * dt))) * ds)
        .sum()
}

/// The violation measures of `points` in `scenario` (the hot path).
pub fn sampled_violations(scenario: &Scenario, points: &[Point]) -> SampledViolations {
    let terrain = scenario.terrain();
    let clearance = scenario.min_clearance();
    let limits = scenario.altitude();
    let step = scenario.sample_step();
    let mut v = SampledViolations::default();
    for pair in points.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        for_each_piece(terrain, a, b, |p| {
            // Worst shortfall below ground + clearance: max(ground − z) + clearance.
            v.terrain += (p.highest + clearance).max(0.0) * p.length;
            let outside = match limits.reference {
                AltitudeReference::Absolute => {
                    (limits.min - p.z0.min(p.z1)).max(0.0) + (p.z0.max(p.z1) - limits.max).max(0.0)
                }
                // Height above ground = −(ground − z).
                AltitudeReference::AboveGround => {
                    (limits.min + p.highest).max(0.0) + (-p.lowest - limits.max).max(0.0)
                }
            };
            v.altitude += outside * p.length;
        });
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
        for_each_piece(terrain, &pair[0], &pair[1], |p| {
            e.min_height = e.min_height.min(-p.highest);
            e.max_height = e.max_height.max(-p.lowest);
        });
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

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
