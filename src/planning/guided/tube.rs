//! The altitudes a path may take above one ground point: the altitude band
//! and the terrain clearance, less the no-fly zones, shrunk by margins.

use crate::planning::limits::AltitudeReference;
use crate::planning::obstacle::Obstacle;
use crate::planning::scenario::Scenario;

/// How the guided planner treats obstacles that have an altitude to pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObstacleMode {
    /// Fly over a tower's top, and over (else under) a sphere, where the
    /// band allows it.
    Overfly,
    /// Fly around every obstacle, whatever its height.
    Around,
}

/// Free altitudes above the ground, with the planner's safety margins.
pub struct Tube<'a> {
    scenario: &'a Scenario,
    mode: ObstacleMode,
    /// Horizontal and vertical inflation of each obstacle (m), by index.
    inflation: Vec<f64>,
    /// Vertical margin kept inside the band (m).
    buffer: f64,
}

impl<'a> Tube<'a> {
    /// Obstacles grow by `margin`, but never so far that they swallow the
    /// start or the goal: an obstacle grows by at most half the start's (or
    /// goal's) distance to it.
    pub fn new(scenario: &'a Scenario, mode: ObstacleMode, margin: f64, buffer: f64) -> Self {
        let ends = [scenario.start(), scenario.goal()];
        let inflation = scenario
            .obstacles()
            .iter()
            .map(|o| {
                let room = ends
                    .iter()
                    .map(|p| o.signed_clearance(p))
                    .fold(f64::INFINITY, f64::min);
                margin.min(0.5 * room.max(0.0))
            })
            .collect();
        Self {
            scenario,
            mode,
            inflation,
            buffer,
        }
    }

    /// The band at (x, y) over ground `g`, with clearance and buffer.
    fn band(&self, g: f64) -> (f64, f64) {
        let s = self.scenario;
        let limits = s.altitude();
        let (lo, hi) = match limits.reference {
            AltitudeReference::AboveGround => {
                (g + limits.min.max(s.min_clearance()), g + limits.max)
            }
            AltitudeReference::Absolute => (limits.min.max(g + s.min_clearance()), limits.max),
        };
        // Keep the buffer from eating the whole band: at most a third of it.
        let buffer = self.buffer.min((hi - lo) / 3.0).max(0.0);
        (lo + buffer, hi - buffer)
    }

    /// The band at (x, y), obstacles left out.
    pub fn band_at(&self, x: f64, y: f64) -> (f64, f64) {
        self.band(self.scenario.terrain().height_at(x, y))
    }

    /// The free altitudes at (x, y), or `None` where there are none.
    /// `widen` grows every obstacle's footprint further (m), so that a
    /// search node stands for the square around it.
    pub fn interval(&self, x: f64, y: f64, widen: f64) -> Option<(f64, f64)> {
        let g = self.scenario.terrain().height_at(x, y);
        self.interval_over(x, y, g, widen)
    }

    /// As [`Tube::interval`], over a given ground height (the highest in a
    /// search cell, for the absolute band).
    pub fn interval_over(&self, x: f64, y: f64, g: f64, widen: f64) -> Option<(f64, f64)> {
        let (mut lo, mut hi) = self.band(g);
        for (o, &grow) in self.scenario.obstacles().iter().zip(&self.inflation) {
            match *o {
                Obstacle::Cylinder {
                    center,
                    radius,
                    top,
                } => {
                    let d = (x - center[0]).hypot(y - center[1]);
                    if d >= radius + grow + widen {
                        continue;
                    }
                    match (top, self.mode) {
                        (Some(top), ObstacleMode::Overfly) => lo = lo.max(top + grow.max(1.0)),
                        _ => return None,
                    }
                }
                Obstacle::Sphere { center, radius } => {
                    let reach = radius + grow;
                    // The nearest point within `widen` of (x, y).
                    let d = ((x - center[0]).hypot(y - center[1]) - widen).max(0.0);
                    if d >= reach {
                        continue;
                    }
                    if self.mode == ObstacleMode::Around {
                        return None;
                    }
                    let h = (reach * reach - d * d).sqrt();
                    let (below, above) = (center[2] - h, center[2] + h);
                    if above <= hi - 1.0 {
                        lo = lo.max(above);
                    } else if below >= lo + 1.0 {
                        hi = hi.min(below);
                    } else {
                        return None;
                    }
                }
            }
        }
        (lo <= hi).then_some((lo, hi))
    }
}
