//! From a dense route to waypoints: keep as few points as the exact
//! constraint checks allow, then add or drop points to reach a count.

use super::farthest::farthest_good;
use crate::planning::dynamics::climb_angle_deg;
use crate::planning::geometry::Point;
use crate::planning::sampling::sampled_violations;
use crate::planning::scenario::Scenario;

/// The exact violation of the straight segment a → b: terrain clearance,
/// altitude band, obstacles and climb limit, with the objective's own
/// measures (0 exactly when the segment is clear).
pub fn segment_violation(scenario: &Scenario, a: &Point, b: &Point) -> f64 {
    let v = sampled_violations(scenario, &[*a, *b]);
    let climb = scenario
        .vehicle()
        .max_climb_deg
        .map_or(0.0, |max| (climb_angle_deg(&(b - a)) - max).max(0.0));
    v.terrain + v.obstacles + v.altitude + climb
}

/// The fewest points of `dense` (ends kept) such that every straight
/// segment between kept points is clear, found greedily: from each kept
/// point, the farthest later one whose segment is clear (searched by
/// doubling, then bisection). Where even the next dense point is not clear
/// it is kept anyway; the second value says whether every segment is clear.
pub fn fewest_points(scenario: &Scenario, dense: &[Point]) -> (Vec<Point>, bool) {
    let clear = |i: usize, j: usize| segment_violation(scenario, &dense[i], &dense[j]) == 0.0;
    let last = dense.len() - 1;
    let mut kept = vec![dense[0]];
    let mut all_clear = true;
    let mut i = 0;
    while i < last {
        if !clear(i, i + 1) {
            all_clear = false;
            i += 1;
            kept.push(dense[i]);
            continue;
        }
        let good = farthest_good(i, last, clear);
        kept.push(dense[good]);
        i = good;
    }
    (kept, all_clear)
}

/// How many times the asked-for count a route may hold before greedy
/// removal (quadratic in the count) is handed an evenly thinned copy. Only
/// routes that failed the exact checks are that long.
const THIN_FACTOR: usize = 8;

/// Every k-th point of `points` and both ends, so that at most about `most`
/// remain (unchanged when there are not more).
fn thinned(points: &[Point], most: usize) -> Vec<Point> {
    if points.len() <= most || points.len() < 3 {
        return points.to_vec();
    }
    let stride = points.len().div_ceil(most.max(2));
    let last = points.len() - 1;
    let mut kept: Vec<Point> = points[..last].iter().step_by(stride).copied().collect();
    kept.push(points[last]);
    kept
}

/// `points` (ends included) with exactly `interior` points between the
/// ends. More points: the longest segment is halved until there are
/// enough (halves of a clear segment are clear, and halving the longest
/// keeps every corner's adjacent legs as long as possible). Fewer points:
/// the point whose removal adds the least violation goes first.
pub fn fit_count(scenario: &Scenario, points: &[Point], interior: usize) -> Vec<Point> {
    let mut path = thinned(points, THIN_FACTOR * (interior + 2));
    while path.len() < interior + 2 {
        let longest = (0..path.len() - 1)
            .max_by(|&a, &b| {
                let (la, lb) = (
                    (path[a + 1] - path[a]).norm(),
                    (path[b + 1] - path[b]).norm(),
                );
                // Ties: the earlier segment.
                la.total_cmp(&lb).then(b.cmp(&a))
            })
            .unwrap_or(0);
        let mid = path[longest] + (path[longest + 1] - path[longest]) * 0.5;
        path.insert(longest + 1, mid);
    }
    if path.len() > interior + 2 {
        let seg = |a: &Point, b: &Point| segment_violation(scenario, a, b);
        let removal_cost = |path: &[Point], k: usize| {
            seg(&path[k - 1], &path[k + 1])
                - seg(&path[k - 1], &path[k])
                - seg(&path[k], &path[k + 1])
        };
        // cost[k]: what removing path[k] adds; only its neighbours change.
        let mut cost: Vec<f64> = (0..path.len())
            .map(|k| {
                if k == 0 || k + 1 == path.len() {
                    f64::INFINITY
                } else {
                    removal_cost(&path, k)
                }
            })
            .collect();
        while path.len() > interior + 2 {
            let k = (1..path.len() - 1)
                .min_by(|&a, &b| cost[a].total_cmp(&cost[b]).then(a.cmp(&b)))
                .unwrap_or(1);
            path.remove(k);
            cost.remove(k);
            for j in [k - 1, k] {
                if j > 0 && j + 1 < path.len() {
                    cost[j] = removal_cost(&path, j);
                }
            }
        }
    }
    path
}
