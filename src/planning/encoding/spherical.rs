//! SPSO's spherical-vector encoding (Phung & Ha 2021, `SphericalToCart.m`).

use super::unit_box::UnitBox;
use super::Encoding;
use crate::optim::{Bounds, OptimError};
use crate::planning::geometry::Point;
use crate::planning::limits::AltitudeReference;
use crate::planning::path::PathBuf;
use crate::planning::profile::GroundModel;
use crate::planning::scenario::Scenario;
use crate::terrain::Terrain;
use std::f64::consts::FRAC_PI_4;
use std::sync::Arc;

/// Each waypoint k is (r, ψ, φ) relative to the previous point:
/// x_k = x_{k−1} + r cos ψ sin φ, y_k = y_{k−1} + r cos ψ cos φ,
/// z_k = z_{k−1} + r sin ψ, each coordinate clamped to the area and the
/// altitude band before the next waypoint is built. (x uses sin φ while
/// φ0 comes from atan2(dy, dx), as in the benchmark; kept for parity.)
///
/// Bounds: r ∈ [0, 2‖start − goal‖/n], ψ ∈ [−π/4, π/4],
/// φ ∈ [φ0 − π/4, φ0 + π/4], φ0 = atan2(goal_y − start_y, goal_x − start_x).
/// z is the height above ground (nearest or bilinear, as the profile reads
/// it) when the altitude limits are above ground, else absolute; the norm
/// of start − goal is taken in that same z.
///
/// As with [`super::CartesianEncoding`], the optimizers see the box
/// through an affine map onto [−1, 1]^{3n}.
#[derive(Clone, Debug)]
pub struct SphericalEncoding {
    start: Point,
    goal: Point,
    /// The start in encoding space (z above ground or absolute).
    origin: [f64; 3],
    x_range: (f64, f64),
    y_range: (f64, f64),
    z_range: (f64, f64),
    /// The (r, ψ, φ) box.
    frame: UnitBox,
    ground: Option<(Arc<Terrain>, GroundModel)>,
    bounds: Bounds,
}

impl SphericalEncoding {
    pub fn new(scenario: &Scenario) -> Result<Self, OptimError> {
        let e = scenario.terrain().extent();
        let n = scenario.waypoints();
        let ground = (scenario.altitude().reference == AltitudeReference::AboveGround)
            .then(|| (scenario.terrain_arc().clone(), scenario.ground_model()));
        let (start, goal) = (scenario.start(), scenario.goal());
        let lift = |p: &Point| match &ground {
            Some((t, model)) => p.z - model.height(t, p.x, p.y),
            None => p.z,
        };
        let origin = [start.x, start.y, lift(&start)];
        let span = ((goal.x - start.x).powi(2)
            + (goal.y - start.y).powi(2)
            + (lift(&goal) - origin[2]).powi(2))
        .sqrt();
        let r_max = 2.0 * span / n as f64;
        let phi0 = (goal.y - start.y).atan2(goal.x - start.x);
        let lower = [0.0, -FRAC_PI_4, phi0 - FRAC_PI_4];
        let upper = [r_max, FRAC_PI_4, phi0 + FRAC_PI_4];
        Ok(Self {
            start,
            goal,
            origin,
            x_range: (e.x_min, e.x_max),
            y_range: (e.y_min, e.y_max),
            z_range: scenario.z_range(),
            frame: UnitBox::new(lower, upper),
            ground,
            bounds: Bounds::cube(3 * n, -1.0, 1.0)?,
        })
    }

    fn ground_at(&self, x: f64, y: f64) -> f64 {
        self.ground
            .as_ref()
            .map_or(0.0, |(t, model)| model.height(t, x, y))
    }
}

impl Encoding for SphericalEncoding {
    fn dimension(&self) -> usize {
        self.bounds.dimension()
    }

    fn bounds(&self) -> &Bounds {
        &self.bounds
    }

    fn decode(&self, x: &[f64], out: &mut PathBuf) {
        let f = &self.frame;
        out.clear();
        out.push(self.start);
        let [mut px, mut py, mut pz] = self.origin;
        for w in x.chunks_exact(3) {
            let (r, psi, phi) = (f.value(0, w[0]), f.value(1, w[1]), f.value(2, w[2]));
            px = (px + r * psi.cos() * phi.sin()).clamp(self.x_range.0, self.x_range.1);
            py = (py + r * psi.cos() * phi.cos()).clamp(self.y_range.0, self.y_range.1);
            pz = (pz + r * psi.sin()).clamp(self.z_range.0, self.z_range.1);
            out.push(Point::new(px, py, pz + self.ground_at(px, py)));
        }
        out.push(self.goal);
    }

    fn encode(&self, waypoints: &[Point]) -> Vec<f64> {
        let mut previous = self.origin;
        let mut x = Vec::with_capacity(3 * waypoints.len());
        for p in waypoints {
            let here = [p.x, p.y, p.z - self.ground_at(p.x, p.y)];
            let d = [
                here[0] - previous[0],
                here[1] - previous[1],
                here[2] - previous[2],
            ];
            let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let psi = if r > 0.0 { (d[2] / r).asin() } else { 0.0 };
            // x uses sin φ and y cos φ, so φ = atan2(dx, dy).
            let phi = if r > 0.0 {
                d[0].atan2(d[1])
            } else {
                self.frame.centre[2]
            };
            for (i, v) in [r, psi, phi].into_iter().enumerate() {
                x.push(self.frame.unit(i, v));
            }
            previous = here;
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::limits::AltitudeLimits;
    use crate::planning::presets::preset;
    use crate::planning::EncodingKind;

    fn scenario() -> Scenario {
        let mut spec = preset("paper-s1").unwrap().scenario;
        spec.encoding = EncodingKind::Spherical;
        spec.altitude = AltitudeLimits {
            reference: AltitudeReference::AboveGround,
            min: 20.0,
            max: 300.0,
        };
        Scenario::new(spec, Arc::new(crate::terrain::paper())).unwrap()
    }

    #[test]
    fn bounds_follow_the_benchmark() {
        let s = scenario();
        let e = SphericalEncoding::new(&s).unwrap();
        let phi0 = (100.0f64 - 500.0).atan2(500.0 - 100.0);
        assert!((e.frame.centre[2] - phi0).abs() < 1e-12);
        assert!((e.frame.half[1] - FRAC_PI_4).abs() < 1e-12);
        // r_max = 2‖start − goal‖/n with heights above ground.
        let g = |x: f64, y: f64| s.terrain().height_at(x, y);
        let span = (400f64.powi(2)
            + 400f64.powi(2)
            + ((300.0 - g(500.0, 100.0)) - (100.0 - g(100.0, 500.0))).powi(2))
        .sqrt();
        assert!((2.0 * e.frame.half[0] - 2.0 * span / 10.0).abs() < 1e-9);
    }

    #[test]
    fn decoding_is_sequential_and_clamped_and_encode_inverts_it() {
        let s = scenario();
        let e = SphericalEncoding::new(&s).unwrap();
        let mut path = PathBuf::default();
        // r at its maximum, ψ = 0, φ = φ0 every time: straight towards the goal
        // heading φ0 measured with x ← sin φ, so the steps run along (sin φ0, cos φ0).
        let x: Vec<f64> = (0..10).flat_map(|_| [1.0, 0.0, 0.0]).collect();
        e.decode(&x, &mut path);
        let pts = path.as_slice();
        let phi0 = e.frame.centre[2];
        let step = 2.0 * e.frame.half[0];
        let expected_x = (100.0 + step * phi0.sin()).clamp(0.0, 1000.0);
        assert!((pts[1].x - expected_x).abs() < 1e-9);
        assert!((pts[1].y - (500.0 + step * phi0.cos())).abs() < 1e-9);
        // Every waypoint stays in the area and in the height band.
        for p in &pts[1..11] {
            assert!((0.0..=1000.0).contains(&p.x) && (0.0..=1000.0).contains(&p.y));
            let h = p.z - s.terrain().height_at(p.x, p.y);
            assert!((20.0 - 1e-9..=300.0 + 1e-9).contains(&h), "{h}");
        }
        // Inside the box (no clamping hit), encode inverts decode.
        let x: Vec<f64> = (0..10)
            .flat_map(|k| [-0.8, 0.1 * (k % 3) as f64 - 0.1, 0.3])
            .collect();
        e.decode(&x, &mut path);
        let back = e.encode(&path.as_slice()[1..11]);
        for (a, b) in x.iter().zip(&back) {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
    }
}
