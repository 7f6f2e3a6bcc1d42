//! How an optimizer's real vector becomes a path: the paper's Cartesian
//! encoding and SPSO's spherical vectors, behind one trait.

mod cartesian;
mod spherical;
mod unit_box;

pub use cartesian::CartesianEncoding;
pub use spherical::SphericalEncoding;

use super::geometry::Point;
use super::path::PathBuf;
use super::scenario::{EncodingKind, Scenario};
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

/// The encoding a scenario asks for.
pub fn for_scenario(scenario: &Scenario) -> Result<Box<dyn Encoding>, OptimError> {
    Ok(match scenario.spec().encoding {
        EncodingKind::Cartesian => Box::new(CartesianEncoding::new(scenario)?),
        EncodingKind::Spherical => Box::new(SphericalEncoding::new(scenario)?),
    })
}
