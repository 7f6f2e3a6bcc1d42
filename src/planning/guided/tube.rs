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

    /// Whether some point of the square of half side `half` around (x, y)
    /// could have a free altitude. Every test errs towards yes: the floor
    /// over the square's lowest ground and the ceiling (above ground) over
    /// its highest, a zone only where it covers the whole square, no
    /// margins or buffers. So `false` is a proof that no path crosses the
    /// square.
    pub fn could_be_free(&self, x: f64, y: f64, half: f64) -> bool {
        self.could_be_free_within(x, y, half, 2)
    }

    /// [`Tube::could_be_free`], splitting a square that no single zone
    /// covers into quarters up to `depth` times, so that a wall of
    /// overlapping zones is seen as one.
    fn could_be_free_within(&self, x: f64, y: f64, half: f64, depth: u32) -> bool {
        if !self.square_could_be_free(x, y, half) {
            return false;
        }
        if depth == 0 {
            return true;
        }
        let q = 0.5 * half;
        [(-q, -q), (q, -q), (-q, q), (q, q)]
            .iter()
            .any(|&(dx, dy)| self.could_be_free_within(x + dx, y + dy, q, depth - 1))
    }

    fn square_could_be_free(&self, x: f64, y: f64, half: f64) -> bool {
        let s = self.scenario;
        let (g_lo, g_hi) = s
            .terrain()
            .range_in_rect(x - half, y - half, x + half, y + half);
        let limits = s.altitude();
        let (mut lo, hi) = match limits.reference {
            AltitudeReference::AboveGround => {
                (g_lo + limits.min.max(s.min_clearance()), g_hi + limits.max)
            }
            AltitudeReference::Absolute => (limits.min.max(g_lo + s.min_clearance()), limits.max),
        };
        let reach = half * std::f64::consts::SQRT_2;
        for o in s.obstacles() {
            let (center, radius) = match o {
                Obstacle::Cylinder { center, radius, .. } => ([center[0], center[1]], *radius),
                Obstacle::Sphere { center, radius } => ([center[0], center[1]], *radius),
            };
            // A zone counts only where it covers the whole square: its
            // farthest point from the axis or centre is at most this far.
            let far = (x - center[0]).hypot(y - center[1]) + reach;
            if far >= radius {
                continue;
            }
            match *o {
                Obstacle::Cylinder { top: None, .. } => return false,
                Obstacle::Cylinder { top: Some(top), .. } => lo = lo.max(top),
                Obstacle::Sphere { center, radius } => {
                    // Thinnest over the square's farthest point.
                    let h = (radius * radius - far * far).sqrt();
                    if center[2] + h > hi && center[2] - h < lo {
                        return false;
                    }
                }
            }
        }
        lo <= hi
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
                    let reach = radius + grow + widen;
                    let (dx, dy) = (x - center[0], y - center[1]);
                    // Most zones are far from most cells: a box test first.
                    if dx.abs() >= reach || dy.abs() >= reach || dx.hypot(dy) >= reach {
                        continue;
                    }
                    match (top, self.mode) {
                        (Some(top), ObstacleMode::Overfly) => lo = lo.max(top + grow.max(1.0)),
                        _ => return None,
                    }
                }
                Obstacle::Sphere { center, radius } => {
                    let reach = radius + grow;
                    let (dx, dy) = (x - center[0], y - center[1]);
                    if dx.abs() >= reach + widen || dy.abs() >= reach + widen {
                        continue;
                    }
                    // The nearest point within `widen` of (x, y).
                    let d = (dx.hypot(dy) - widen).max(0.0);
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
