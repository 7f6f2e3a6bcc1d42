//! The paper's encoding: waypoint coordinates in a box.

use super::unit_box::UnitBox;
use super::Encoding;
use crate::optim::{Bounds, OptimError};
use crate::planning::geometry::Point;
use crate::planning::limits::AltitudeReference;
use crate::planning::path::PathBuf;
use crate::planning::scenario::Scenario;
use crate::terrain::Terrain;
use std::sync::Arc;

/// The paper's encoding: 3n numbers, the waypoints' (x, y, z) in turn, over
/// the box terrain extent × the scenario's altitude range.
///
/// The optimizers see that box through a per-coordinate affine map onto
/// [−1, 1]^{3n}, centred on the middle of the area. Several update rules
/// (GWO's and WOA's |C·X* − X|, the sine-cosine step, NQSMA's multiplicative
/// Gaussian mutation) depend on where the coordinate origin is. In raw
/// coordinates that origin is the DEM's georeferencing artefact: the paper's
/// terrain corner, or a point hundreds of kilometres away on a UTM grid.
/// Centring makes the origin the middle of the search box on every terrain.
/// Refraction opposition is not among them: it maps x to m − (x − m)/k
/// about the interval's midpoint m, so it moves with the box, and only its
/// clipping sees the bounds.
///
/// With above-ground altitude limits the third coordinate is the height
/// above the ground under the waypoint, so the box is the allowed band
/// itself rather than [lowest ground + min, highest ground + max], which on
/// rugged terrain is mostly underground or out of the band.
#[derive(Clone, Debug)]
pub struct CartesianEncoding {
    start: Point,
    goal: Point,
    /// Present when z is encoded as height above this ground.
    ground: Option<Arc<Terrain>>,
    frame: UnitBox,
    bounds: Bounds,
}

impl CartesianEncoding {
    pub fn new(scenario: &Scenario) -> Result<Self, OptimError> {
        let e = scenario.terrain().extent();
        let (z_lo, z_hi) = scenario.z_range();
        let n = scenario.waypoints();
        let lower = [e.x_min, e.y_min, z_lo];
        let upper = [e.x_max, e.y_max, z_hi.max(z_lo)];
        let ground = (scenario.altitude().reference == AltitudeReference::AboveGround)
            .then(|| scenario.terrain_arc().clone());
        Ok(Self {
            start: scenario.start(),
            goal: scenario.goal(),
            ground,
            frame: UnitBox::new(lower, upper),
            bounds: Bounds::cube(3 * n, -1.0, 1.0)?,
        })
    }
}

impl CartesianEncoding {
    /// What the encoded z is measured from at (x, y).
    fn ground_at(&self, x: f64, y: f64) -> f64 {
        self.ground.as_ref().map_or(0.0, |t| t.height_at(x, y))
    }
}

impl Encoding for CartesianEncoding {
    fn encode(&self, points: &[Point]) -> Vec<f64> {
        points
            .iter()
            .flat_map(|p| {
                let c = [p.x, p.y, p.z - self.ground_at(p.x, p.y)];
                std::array::from_fn::<f64, 3, _>(|i| self.frame.unit(i, c[i]))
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
        let f = &self.frame;
        out.clear();
        out.push(self.start);
        for w in x.chunks_exact(3) {
            let (px, py) = (f.value(0, w[0]), f.value(1, w[1]));
            out.push(Point::new(
                px,
                py,
                f.value(2, w[2]) + self.ground_at(px, py),
            ));
        }
        out.push(self.goal);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::limits::AltitudeLimits;
    use crate::planning::presets::preset;

    fn scenario(reference: AltitudeReference) -> Scenario {
        let mut spec = preset("paper-s1").unwrap().scenario;
        spec.altitude = AltitudeLimits {
            reference,
            min: 20.0,
            max: 300.0,
        };
        Scenario::new(spec, Arc::new(crate::terrain::paper())).unwrap()
    }

    #[test]
    fn unit_box_maps_onto_the_area_and_round_trips() {
        for reference in [AltitudeReference::Absolute, AltitudeReference::AboveGround] {
            let s = scenario(reference);
            let e = CartesianEncoding::new(&s).unwrap();
            assert_eq!(e.dimension(), 30);
            assert!(e.bounds().lower().iter().all(|&l| l == -1.0));
            let mut path = PathBuf::default();
            // The box's corners are the area's corners.
            e.decode(&[-1.0; 30], &mut path);
            let p = path.as_slice()[1];
            assert_eq!((p.x, p.y), (0.0, 0.0));
            let ground = s.terrain().height_at(0.0, 0.0);
            let expected_z = match reference {
                AltitudeReference::Absolute => 20.0,
                AltitudeReference::AboveGround => ground + 20.0,
            };
            assert!((p.z - expected_z).abs() < 1e-9, "{reference:?}: {}", p.z);
            let x: Vec<f64> = (0..30).map(|i| (i as f64 / 15.0) - 1.0).collect();
            e.decode(&x, &mut path);
            let back = e.encode(&path.as_slice()[1..11]);
            for (a, b) in x.iter().zip(&back) {
                assert!((a - b).abs() < 1e-12);
            }
            assert_eq!(path.as_slice()[0], s.start());
            assert_eq!(path.as_slice()[11], s.goal());
        }
    }
}
