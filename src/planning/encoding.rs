//! How an optimizer's real vector becomes a path (pluggable; the paper's
//! Cartesian encoding now, SPSO's spherical one later).

use super::geometry::Point;
use super::path::PathBuf;
use super::scenario::Scenario;
use crate::optim::{Bounds, OptimError};

/// Maps decision vectors to polylines start → waypoints → goal.
pub trait Encoding: Send + Sync {
    fn dimension(&self) -> usize;
    fn bounds(&self) -> &Bounds;
    /// Writes the full path for `x` into `out` (no allocation).
    fn decode(&self, x: &[f64], out: &mut PathBuf);
    /// The decision vector of the free waypoints `waypoints` (the inverse of
    /// `decode`, up to clipping to the box).
    fn encode(&self, waypoints: &[Point]) -> Vec<f64>;
}

/// The paper's encoding: 3n numbers, the waypoints' (x, y, z) in turn, over
/// the box terrain extent × the scenario's altitude range.
///
/// The optimizers see that box through a per-coordinate affine map onto
/// [−1, 1]^{3n}, centred on the middle of the area. Several update rules
/// (GWO's and WOA's |C·X* − X|, the sine-cosine step, NQSMA's multiplicative
/// Gaussian mutation, refraction opposition) depend on where the coordinate
/// origin is. In raw coordinates that origin is the DEM's georeferencing
/// artefact: the paper's terrain corner, or a point hundreds of kilometres
/// away on a UTM grid. Centring makes the origin the middle of the search box
/// on every terrain, and makes refraction opposition symmetric.
#[derive(Clone, Debug)]
pub struct CartesianEncoding {
    start: Point,
    goal: Point,
    centre: [f64; 3],
    half: [f64; 3],
    bounds: Bounds,
}

impl CartesianEncoding {
    pub fn new(scenario: &Scenario) -> Result<Self, OptimError> {
        let e = scenario.terrain().extent();
        let (z_lo, z_hi) = scenario.z_range();
        let n = scenario.waypoints();
        let lower = [e.x_min, e.y_min, z_lo];
        let upper = [e.x_max, e.y_max, z_hi.max(z_lo)];
        let centre = std::array::from_fn(|i| 0.5 * (lower[i] + upper[i]));
        let half = std::array::from_fn(|i| 0.5 * (upper[i] - lower[i]));
        Ok(Self {
            start: scenario.start(),
            goal: scenario.goal(),
            centre,
            half,
            bounds: Bounds::cube(3 * n, -1.0, 1.0)?,
        })
    }
}

impl Encoding for CartesianEncoding {
    fn encode(&self, points: &[Point]) -> Vec<f64> {
        points
            .iter()
            .flat_map(|p| {
                let c = [p.x, p.y, p.z];
                std::array::from_fn::<f64, 3, _>(|i| {
                    if self.half[i] > 0.0 {
                        (c[i] - self.centre[i]) / self.half[i]
                    } else {
                        0.0
                    }
                })
            })
            .collect()
    }

    fn dimension(&self) -> usize {
        self.bounds.dimension()
    }

    fn bounds(&self) -> &Bounds {
        &self.bounds
    }

    fn decode(&self, x: &[f64], out: &mut PathBuf) {
        let (c, h) = (&self.centre, &self.half);
        out.clear();
        out.push(self.start);
        for w in x.chunks_exact(3) {
            out.push(Point::new(
                c[0] + h[0] * w[0],
                c[1] + h[1] * w[1],
                c[2] + h[2] * w[2],
            ));
        }
        out.push(self.goal);
    }
}
