//! Path polishing after the optimizer, in the spirit of OMPL's
//! `PathSimplifier`: shortcuts, removal of waypoints that do nothing, and
//! corner smoothing, all judged by the scenario's own objective.
//!
//! A change is kept only if it does not raise the cost and does not make a
//! feasible path infeasible, so polishing can never make a path worse; the
//! turn-speed limit is one of the constraints, so smoothing stays within
//! the vehicle's turn limit. The passes run in a fixed order with no
//! random draws: the same path gives the same polished path. The number of
//! waypoints never grows beyond the path's own.

use super::geometry::Point;
use super::objective::{EvalContext, Objective};
use super::scenario::Scenario;

/// Full objective evaluations one polish may use, as a share of the
/// optimizer's own (and within fixed bounds), so that it stays a small
/// part of a job's time.
pub fn evaluation_allowance(optimizer_evaluations: u64) -> u64 {
    (optimizer_evaluations / 20).clamp(100, 5_000)
}

/// A path's standing: feasible or not, and its total cost.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Standing {
    feasible: bool,
    total: f64,
}

struct Judge<'a> {
    scenario: &'a Scenario,
    objective: &'a Objective,
    evaluations: u64,
    allowance: u64,
}

impl Judge<'_> {
    fn stand(&mut self, points: &[Point]) -> Standing {
        self.evaluations += 1;
        let ctx = EvalContext::new(self.scenario, points);
        Standing {
            total: self.objective.cost(&ctx),
            feasible: self.objective.violated(&ctx).is_empty(),
        }
    }

    fn exhausted(&self) -> bool {
        self.evaluations >= self.allowance
    }

    /// Whether `candidate` may replace a path standing at `current`.
    fn accepts(&mut self, candidate: &[Point], current: Standing) -> Option<Standing> {
        if self.exhausted() {
            return None;
        }
        let s = self.stand(candidate);
        let keeps_feasibility = s.feasible || !current.feasible;
        (keeps_feasibility && s.total < current.total).then_some(s)
    }
}

/// What polishing did.
#[derive(Clone, Debug, PartialEq)]
pub struct Polished {
    /// Start, waypoints, goal.
    pub points: Vec<Point>,
    /// Objective evaluations used.
    pub evaluations: u64,
}

/// Polishes `points` (start, waypoints, goal) within `allowance` objective
/// evaluations. Passes repeat while one of them improves the path.
pub fn polish(
    scenario: &Scenario,
    objective: &Objective,
    points: &[Point],
    allowance: u64,
) -> Polished {
    let mut judge = Judge {
        scenario,
        objective,
        evaluations: 0,
        allowance,
    };
    let mut path = points.to_vec();
    let most_points = path.len();
    let mut standing = judge.stand(&path);
    loop {
        let before = standing.total;
        shortcut(&mut judge, &mut path, &mut standing);
        drop_waypoints(&mut judge, &mut path, &mut standing);
        smooth_corners(&mut judge, &mut path, &mut standing, most_points);
        if judge.exhausted() || standing.total >= before {
            break;
        }
    }
    Polished {
        points: path,
        evaluations: judge.evaluations,
    }
}

/// Replaces the waypoints between i and a later j by as many points evenly
/// spaced on the straight line i → j, trying the farthest j first, then
/// halving the span (log₂ n tries per waypoint, not n).
fn shortcut(judge: &mut Judge<'_>, path: &mut Vec<Point>, standing: &mut Standing) {
    let mut i = 0;
    while i + 2 < path.len() {
        let mut moved = false;
        let mut spans = Vec::new();
        let mut span = path.len() - 1 - i;
        while span >= 2 {
            spans.push(i + span);
            span /= 2;
        }
        for j in spans {
            let mut candidate = path.clone();
            let (a, b) = (path[i], path[j]);
            for (k, p) in candidate[i + 1..j].iter_mut().enumerate() {
                let t = (k + 1) as f64 / (j - i) as f64;
                *p = a + (b - a) * t;
            }
            if candidate == *path {
                continue;
            }
            if let Some(s) = judge.accepts(&candidate, *standing) {
                (*path, *standing) = (candidate, s);
                i = j;
                moved = true;
                break;
            }
            if judge.exhausted() {
                return;
            }
        }
        if !moved {
            i += 1;
        }
    }
}

/// Removes waypoints whose absence does not cost more.
fn drop_waypoints(judge: &mut Judge<'_>, path: &mut Vec<Point>, standing: &mut Standing) {
    let mut k = 1;
    while k + 1 < path.len() {
        let mut candidate = path.clone();
        candidate.remove(k);
        match judge.accepts(&candidate, *standing) {
            Some(s) => (*path, *standing) = (candidate, s),
            None if judge.exhausted() => return,
            None => k += 1,
        }
    }
}

/// Eases each corner: moves the waypoint towards the midpoint of its
/// neighbours (in 3-D, else in altitude only), or cuts the corner into two
/// points a quarter along each leg (Chaikin) while the path has room for
/// another waypoint.
fn smooth_corners(
    judge: &mut Judge<'_>,
    path: &mut Vec<Point>,
    standing: &mut Standing,
    most_points: usize,
) {
    let mut k = 1;
    while k + 1 < path.len() {
        let (prev, here, next) = (path[k - 1], path[k], path[k + 1]);
        let mid = prev + (next - prev) * 0.5;
        let mut options: Vec<Vec<Point>> = Vec::new();
        for t in [0.5, 0.25] {
            let mut full = path.clone();
            full[k] = here + (mid - here) * t;
            options.push(full);
            let mut vertical = path.clone();
            vertical[k].z = here.z + (mid.z - here.z) * t;
            options.push(vertical);
        }
        if path.len() < most_points {
            let mut cut = path.clone();
            cut[k] = here + (prev - here) * 0.25;
            cut.insert(k + 1, here + (next - here) * 0.25);
            options.push(cut);
        }
        for candidate in options {
            if let Some(s) = judge.accepts(&candidate, *standing) {
                (*path, *standing) = (candidate, s);
                break;
            }
            if judge.exhausted() {
                return;
            }
        }
        k += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::guided::GuidedRoute;
    use crate::planning::presets::preset;
    use crate::planning::report::evaluate_path;
    use rand::{Rng, SeedableRng};
    use std::sync::Arc;

    fn scenario(name: &str) -> Scenario {
        let p = preset(name).unwrap();
        Scenario::new(p.scenario, Arc::new(crate::terrain::paper())).unwrap()
    }

    fn standing(s: &Scenario, o: &Objective, points: &[Point]) -> (f64, bool) {
        let r = evaluate_path(s, o, points);
        (r.breakdown.total, r.feasibility.feasible)
    }

    #[test]
    fn never_raises_the_cost_nor_loses_feasibility() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut feasible_inputs = 0;
        for name in ["paper-s1", "paper-s2"] {
            let s = scenario(name);
            let o = Objective::paper(&s);
            let guided = GuidedRoute::plan(&s).fit(&s, &o, 10).unwrap().points;
            for trial in 0..60 {
                // Random paths, and the guided path pushed about.
                let mut points = guided.clone();
                let spread = if trial < 30 { 40.0 } else { 400.0 };
                for p in &mut points[1..11] {
                    p.x = (p.x + rng.random_range(-spread..spread)).clamp(0.0, 1000.0);
                    p.y = (p.y + rng.random_range(-spread..spread)).clamp(0.0, 1000.0);
                    p.z = (p.z + rng.random_range(-spread..spread)).clamp(50.0, 450.0);
                }
                let (before, was_feasible) = standing(&s, &o, &points);
                feasible_inputs += usize::from(was_feasible);
                let polished = polish(&s, &o, &points, 300);
                let (after, is_feasible) = standing(&s, &o, &polished.points);
                assert!(after <= before, "{name} #{trial}: {before} → {after}");
                assert!(
                    is_feasible || !was_feasible,
                    "{name} #{trial} lost feasibility"
                );
                assert!(polished.points.len() <= points.len());
                assert!(polished.evaluations <= 300);
                assert_eq!(polished.points.first(), points.first());
                assert_eq!(polished.points.last(), points.last());
            }
        }
        // Both kinds of input occur.
        assert!((10..110).contains(&feasible_inputs), "{feasible_inputs}");
    }

    #[test]
    fn takes_a_knot_out_of_a_straight_path() {
        let s = Scenario::new(
            {
                let mut spec = preset("paper-s1").unwrap().scenario;
                spec.obstacles.clear();
                spec.start = [100.0, 500.0, 320.0];
                spec.goal = [900.0, 500.0, 320.0];
                spec
            },
            Arc::new(crate::terrain::paper()),
        )
        .unwrap();
        let o = Objective::paper(&s);
        // Straight at 320 m, with waypoints 4–7 looping around (500, 540).
        let mut points: Vec<Point> = (0..12)
            .map(|k| Point::new(100.0 + 800.0 * k as f64 / 11.0, 500.0, 320.0))
            .collect();
        for (k, (dx, dy)) in [
            (4, (30.0, 60.0)),
            (5, (0.0, 90.0)),
            (6, (-30.0, 60.0)),
            (7, (0.0, 20.0)),
        ] {
            points[k].x += dx;
            points[k].y += dy;
        }
        let (before, feasible) = standing(&s, &o, &points);
        assert!(feasible, "{:?}", evaluate_path(&s, &o, &points).feasibility);
        let polished = polish(&s, &o, &points, 500);
        let (after, still) = standing(&s, &o, &polished.points);
        assert!(still && after < before);
        let report = evaluate_path(&s, &o, &polished.points);
        // The loop is gone: next to no turning and the straight length.
        assert!(
            report.metrics.total_turning_deg < 1.0,
            "{}",
            report.metrics.total_turning_deg
        );
        assert!(
            (report.metrics.length_m - 800.0).abs() < 1.0,
            "{}",
            report.metrics.length_m
        );
        // The same input polishes to the same path.
        assert_eq!(polish(&s, &o, &points, 500), polished);
    }
}
