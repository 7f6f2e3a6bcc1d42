//! The guided start: a fast constructive planner that finds a feasible
//! path whenever an easy one exists, to seed the optimizers (in the spirit
//! of OMPL, where a feasible planner feeds an optimizer).
//!
//! 1. A 2-D route over a grid on the DEM (A* with post-smoothing,
//!    [`grid_search`]) around the no-fly zones, grown by a margin.
//! 2. Altitudes along it: the taut string through the tube the band, the
//!    clearance and the obstacles leave ([`tube`], [`taut_string`]): it
//!    follows the ground in an above-ground band and keeps level in an
//!    absolute one, never steeper than it must be.
//! 3. The fewest waypoints whose straight segments pass the objective's own
//!    exact checks, then as many as asked ([`simplify`]).
//!
//! Obstacles with a height to pass (towers, spheres) are tried both ways:
//! flown over where the band allows, and flown around. Everything here is
//! sequential and deterministic.

mod farthest;
mod grid_search;
mod simplify;
mod taut_string;
mod tube;

#[cfg(test)]
mod tests;

pub use tube::ObstacleMode;

use super::geometry::Point;
use super::limits::AltitudeReference;
use super::objective::Objective;
use super::obstacle::Obstacle;
use super::report::{evaluate_path, PathReport};
use super::scenario::Scenario;
use grid_search::{route, Window};
use tube::Tube;

/// Most samples of the dense route the altitudes are computed on.
const MAX_DENSE_SAMPLES: usize = 20_000;

/// One way of flying the scenario, before it is fitted to a waypoint count.
#[derive(Clone, Debug)]
struct Candidate {
    mode: ObstacleMode,
    /// Start, the fewest clear waypoints, goal.
    points: Vec<Point>,
    /// Whether every segment of `points` passed the exact checks.
    clear: bool,
    /// Where the dense route turns: its 2-D corners and the taut string's
    /// bends (ends excluded).
    turning_points: usize,
}

/// The guided planner's routes for one scenario (independent of the
/// waypoint count and of any seed).
#[derive(Clone, Debug)]
pub struct GuidedRoute {
    candidates: Vec<Candidate>,
}

/// A guided path fitted to a waypoint count, with its full report.
#[derive(Clone, Debug)]
pub struct GuidedPath {
    /// Start, waypoints, goal.
    pub points: Vec<Point>,
    pub report: PathReport,
    pub mode: ObstacleMode,
}

impl GuidedRoute {
    /// Plans the routes (the expensive part: grid searches and exact checks).
    pub fn plan(scenario: &Scenario) -> GuidedRoute {
        let cell = scenario.terrain().cell_size();
        let (a, b) = (scenario.start(), scenario.goal());
        let leg = (b.x - a.x).hypot(b.y - a.y);
        let buffer = (0.1 * band_thickness(scenario)).clamp(2.0, 15.0);
        let margin = (2.0 * cell).max(10.0);
        let pad = (0.5 * leg).max(20.0 * cell);
        let mut candidates = Vec::new();
        for mode in modes(scenario) {
            for buffer in [buffer, 2.0 * buffer] {
                let tube = Tube::new(scenario, mode, margin, buffer);
                let corners = route(scenario, &tube, Window::around_ends(scenario, pad))
                    .or_else(|| route(scenario, &tube, Window::terrain(scenario)));
                let Some(corners) = corners else {
                    break;
                };
                let (dense, turning_points) = along(scenario, &tube, &corners);
                let (points, clear) = simplify::fewest_points(scenario, &dense);
                candidates.push(Candidate {
                    mode,
                    points,
                    clear,
                    turning_points,
                });
                if clear {
                    break;
                }
            }
        }
        GuidedRoute { candidates }
    }

    /// Whether some 2-D route reaches the goal at all.
    pub fn found_route(&self) -> bool {
        !self.candidates.is_empty()
    }

    /// The fewest waypoints a clear guided route needs, if one is clear.
    pub fn needed_waypoints(&self) -> Option<usize> {
        self.candidates
            .iter()
            .filter(|c| c.clear)
            .map(|c| c.points.len().saturating_sub(2))
            .min()
    }

    /// The waypoint count for `"waypoints": "auto"`: as many as the best
    /// clear route has turning points (its 2-D corners and the bends of its
    /// altitude profile, so more over rugged ground and in a thin band),
    /// never fewer than it needs, at least 2 and at most `cap`.
    pub fn auto_waypoints(&self, cap: usize) -> usize {
        let best = self
            .candidates
            .iter()
            .filter(|c| c.clear)
            .min_by_key(|c| c.points.len())
            .or_else(|| self.candidates.first());
        best.map_or(cap.min(10), |c| {
            c.turning_points
                .max(c.points.len().saturating_sub(2))
                .clamp(2, cap)
        })
    }

    /// The best route with exactly `waypoints` free waypoints: feasible
    /// first, then cheapest (ties: the earlier candidate).
    pub fn fit(
        &self,
        scenario: &Scenario,
        objective: &Objective,
        waypoints: usize,
    ) -> Option<GuidedPath> {
        let mut best: Option<GuidedPath> = None;
        for c in &self.candidates {
            let points = simplify::fit_count(scenario, &c.points, waypoints);
            let report = evaluate_path(scenario, objective, &points);
            let better = match &best {
                None => true,
                Some(b) => {
                    let (f, bf) = (report.feasibility.feasible, b.report.feasibility.feasible);
                    (f && !bf) || (f == bf && report.breakdown.total < b.report.breakdown.total)
                }
            };
            if better {
                best = Some(GuidedPath {
                    points,
                    report,
                    mode: c.mode,
                });
            }
        }
        best
    }
}

/// Whether the goal may be reached at all: false is a proof that no path
/// does (see [`grid_search::connected`]: no chain of grid squares that
/// could hold a free point joins start and goal).
pub fn reachable(scenario: &Scenario) -> bool {
    let tube = Tube::new(scenario, ObstacleMode::Overfly, 0.0, 0.0);
    grid_search::connected(scenario, &tube)
}

/// What a 422 says when [`reachable`] is false.
pub const UNREACHABLE: &str = "cannot be reached from the start: no route stays inside the \
     altitude band (and min_clearance above the ground) and outside the no-fly zones";

/// The band's usable thickness (m): above ground, from the higher of its
/// floor and the clearance to its ceiling; absolute, its full range.
fn band_thickness(scenario: &Scenario) -> f64 {
    let limits = scenario.altitude();
    match limits.reference {
        AltitudeReference::AboveGround => limits.max - limits.min.max(scenario.min_clearance()),
        AltitudeReference::Absolute => limits.max - limits.min,
    }
}

/// Both ways when some obstacle can be flown over, else around only.
fn modes(scenario: &Scenario) -> Vec<ObstacleMode> {
    let passable = scenario.obstacles().iter().any(|o| {
        matches!(
            o,
            Obstacle::Cylinder { top: Some(_), .. } | Obstacle::Sphere { .. }
        )
    });
    if passable {
        vec![ObstacleMode::Overfly, ObstacleMode::Around]
    } else {
        vec![ObstacleMode::Around]
    }
}

/// The route sampled densely (half a DEM cell apart, at most
/// [`MAX_DENSE_SAMPLES`]), each sample at the taut string's altitude, and
/// how many samples are turning points (2-D corners or profile bends).
fn along(scenario: &Scenario, tube: &Tube<'_>, corners: &[(f64, f64)]) -> (Vec<Point>, usize) {
    let length: f64 = corners
        .windows(2)
        .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
        .sum();
    let spacing = (0.5 * scenario.terrain().cell_size()).max(length / MAX_DENSE_SAMPLES as f64);
    let mut xy = vec![corners[0]];
    let mut s = vec![0.0];
    let mut corner_at = Vec::new();
    for w in corners.windows(2) {
        let (p, q) = (w[0], w[1]);
        let piece = (q.0 - p.0).hypot(q.1 - p.1);
        if piece < 1e-6 {
            continue;
        }
        let parts = ((piece / spacing).ceil() as usize).max(1);
        let base = s[s.len() - 1];
        for k in 1..=parts {
            let t = k as f64 / parts as f64;
            xy.push((p.0 + (q.0 - p.0) * t, p.1 + (q.1 - p.1) * t));
            s.push(base + piece * t);
        }
        corner_at.push(xy.len() - 1);
    }
    corner_at.pop();
    if xy.len() < 2 {
        // Start and goal over the same spot: a vertical leg, nothing to follow.
        return (vec![scenario.start(), scenario.goal()], 0);
    }
    let (mut floor, mut ceiling): (Vec<f64>, Vec<f64>) = xy
        .iter()
        .map(|&(x, y)| match tube.interval(x, y, 0.0) {
            Some(interval) => interval,
            // No free altitude here (a corner of the grid route clipped a
            // zone): the band's middle, which the exact checks will refuse.
            None => {
                let (lo, hi) = tube.band_at(x, y);
                let mid = 0.5 * (lo + hi);
                (mid, mid)
            }
        })
        .unzip();
    let last = xy.len() - 1;
    (floor[0], ceiling[0]) = (scenario.start().z, scenario.start().z);
    (floor[last], ceiling[last]) = (scenario.goal().z, scenario.goal().z);
    let (z, bends) = taut_string::taut_string(&s, &floor, &ceiling);
    let mut turning: Vec<usize> = corner_at.into_iter().chain(bends).collect();
    turning.sort_unstable();
    turning.dedup();
    let points = xy
        .iter()
        .zip(z)
        .map(|(&(x, y), z)| Point::new(x, y, z))
        .collect();
    (points, turning.len())
}
