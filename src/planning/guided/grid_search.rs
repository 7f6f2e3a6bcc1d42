//! A 2-D route from start to goal over a grid laid on the terrain: A* with
//! a 3-D step cost, then post-smoothing (greedy line-of-sight shortcuts that
//! are no longer than the steps they replace).
//!
//! The grid is the DEM's own where that is small enough, else coarser, so
//! that a search never holds more than [`MAX_NODES`] nodes. A node is
//! passable when the tube has altitudes over the whole square around it
//! (obstacles widened by half a diagonal; for an absolute band, the
//! highest ground of the square).

use super::farthest::farthest_good;
use super::tube::Tube;
use crate::planning::limits::AltitudeReference;
use crate::planning::scenario::Scenario;
use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;

/// Most nodes one search grid may have (≈ 10 MB of search state).
pub const MAX_NODES: usize = 250_000;

/// A rectangle of the terrain to search, in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    pub x_min: f64,
    pub y_min: f64,
    pub x_max: f64,
    pub y_max: f64,
}

impl Window {
    /// The bounding box of start and goal grown by `pad` on every side,
    /// clipped to the terrain.
    pub fn around_ends(scenario: &Scenario, pad: f64) -> Window {
        let e = scenario.terrain().extent();
        let (a, b) = (scenario.start(), scenario.goal());
        Window {
            x_min: (a.x.min(b.x) - pad).max(e.x_min),
            y_min: (a.y.min(b.y) - pad).max(e.y_min),
            x_max: (a.x.max(b.x) + pad).min(e.x_max),
            y_max: (a.y.max(b.y) + pad).min(e.y_max),
        }
    }

    /// The whole terrain.
    pub fn terrain(scenario: &Scenario) -> Window {
        let e = scenario.terrain().extent();
        Window {
            x_min: e.x_min,
            y_min: e.y_min,
            x_max: e.x_max,
            y_max: e.y_max,
        }
    }
}

/// Node state: not looked at yet, blocked, or passable at this altitude.
const UNKNOWN: f32 = f32::INFINITY;

struct Grid<'a> {
    tube: &'a Tube<'a>,
    scenario: &'a Scenario,
    x0: f64,
    y0: f64,
    step: f64,
    cols: usize,
    rows: usize,
    /// Lowest free altitude per node (NaN: blocked), filled lazily.
    floor: Vec<f32>,
}

impl<'a> Grid<'a> {
    fn new(scenario: &'a Scenario, tube: &'a Tube<'a>, w: Window) -> Grid<'a> {
        let cell = scenario.terrain().cell_size();
        let (width, height) = ((w.x_max - w.x_min).max(0.0), (w.y_max - w.y_min).max(0.0));
        // The DEM's own cells where the window allows, coarser until the
        // grid holds at most MAX_NODES (a long thin window included).
        let mut step = cell.max((width * height / MAX_NODES as f64).sqrt());
        let dims = |step: f64| {
            (
                ((width / step).ceil() as usize + 1).max(2),
                ((height / step).ceil() as usize + 1).max(2),
            )
        };
        while dims(step).0 * dims(step).1 > MAX_NODES {
            step *= 1.05;
        }
        let (cols, rows) = dims(step);
        Grid {
            tube,
            scenario,
            x0: w.x_min,
            y0: w.y_min,
            step,
            cols,
            rows,
            floor: vec![UNKNOWN; cols * rows],
        }
    }

    fn xy(&self, node: usize) -> (f64, f64) {
        let e = self.scenario.terrain().extent();
        let (c, r) = (node % self.cols, node / self.cols);
        (
            (self.x0 + c as f64 * self.step).min(e.x_max),
            (self.y0 + r as f64 * self.step).min(e.y_max),
        )
    }

    fn nearest(&self, x: f64, y: f64) -> usize {
        let c = ((x - self.x0) / self.step)
            .round()
            .clamp(0.0, (self.cols - 1) as f64) as usize;
        let r = ((y - self.y0) / self.step)
            .round()
            .clamp(0.0, (self.rows - 1) as f64) as usize;
        r * self.cols + c
    }

    /// Lowest free altitude anywhere in the square of side `side` around
    /// (x, y), or `None` when some point of it has none.
    fn floor_at(&self, x: f64, y: f64, side: f64) -> Option<f64> {
        let half = 0.5 * side;
        let terrain = self.scenario.terrain();
        let ground = match self.scenario.altitude().reference {
            AltitudeReference::Absolute => {
                terrain.max_height_in_rect(x - half, y - half, x + half, y + half)
            }
            AltitudeReference::AboveGround => terrain.height_at(x, y),
        };
        self.tube
            .interval_over(x, y, ground, half * std::f64::consts::SQRT_2)
            .map(|(lo, _)| lo)
    }

    fn node_floor(&mut self, node: usize) -> Option<f64> {
        let v = self.floor[node];
        if v == UNKNOWN {
            let (x, y) = self.xy(node);
            let floor = self.floor_at(x, y, self.step);
            self.floor[node] = floor.map_or(f32::NAN, |z| z as f32);
            floor
        } else {
            (!v.is_nan()).then_some(f64::from(v))
        }
    }
}

/// Whether the goal may be reached: false only when no 8-connected chain
/// of grid squares that [`Tube::could_be_free`] joins start and goal, which
/// proves that no path does (every path crosses such a chain of squares).
pub fn connected(scenario: &Scenario, tube: &Tube<'_>) -> bool {
    let grid = Grid::new(scenario, tube, Window::terrain(scenario));
    let (start, goal) = (scenario.start(), scenario.goal());
    let (s, t) = (grid.nearest(start.x, start.y), grid.nearest(goal.x, goal.y));
    let half = 0.5 * grid.step;
    let mut seen = vec![false; grid.cols * grid.rows];
    let mut stack = vec![s];
    seen[s] = true;
    while let Some(u) = stack.pop() {
        if u == t {
            return true;
        }
        let (c, r) = ((u % grid.cols) as i64, (u / grid.cols) as i64);
        for (dc, dr) in NEIGHBOURS {
            let (nc, nr) = (c + dc, r + dr);
            if nc < 0 || nr < 0 || nc >= grid.cols as i64 || nr >= grid.rows as i64 {
                continue;
            }
            let v = nr as usize * grid.cols + nc as usize;
            if seen[v] {
                continue;
            }
            let (x, y) = grid.xy(v);
            if v == t || tube.could_be_free(x, y, half) {
                seen[v] = true;
                stack.push(v);
            }
        }
    }
    false
}

/// The 8 neighbours of a grid node.
const NEIGHBOURS: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

/// Priority-queue entry ordered by f, then by node index (deterministic).
#[derive(Clone, Copy, PartialEq)]
struct Open(f64, usize);

impl Eq for Open {}

impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Open {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0).then(self.1.cmp(&other.1))
    }
}

/// The route's corners from start to goal (x, y), or `None` when the goal
/// cannot be reached inside `window`.
pub fn route(scenario: &Scenario, tube: &Tube<'_>, window: Window) -> Option<Vec<(f64, f64)>> {
    let mut grid = Grid::new(scenario, tube, window);
    let (start, goal) = (scenario.start(), scenario.goal());
    let (s, t) = (grid.nearest(start.x, start.y), grid.nearest(goal.x, goal.y));
    let nodes = astar(&mut grid, s, t)?;
    let mut points: Vec<(f64, f64)> = nodes.iter().map(|&n| grid.xy(n)).collect();
    // The ends are the scenario's own, not the nearest nodes.
    if let Some(first) = points.first_mut() {
        *first = (start.x, start.y);
    }
    if points.len() == 1 {
        points.push((goal.x, goal.y));
    } else if let Some(last) = points.last_mut() {
        *last = (goal.x, goal.y);
    }
    Some(smooth(&grid, &points))
}

/// A* over the 8-connected grid; the step cost is the 3-D length of the
/// move at each node's lowest free altitude, so that climbing costs.
/// Diagonal moves need both orthogonal neighbours passable.
fn astar(grid: &mut Grid<'_>, s: usize, t: usize) -> Option<Vec<usize>> {
    let n = grid.cols * grid.rows;
    let mut g = vec![f64::INFINITY; n];
    let mut parent = vec![usize::MAX; n];
    let mut closed = vec![false; n];
    let mut open = BinaryHeap::new();
    // The ends are passable by construction (the scenario checked them).
    let z_s = grid.node_floor(s).unwrap_or(grid.scenario.start().z);
    grid.floor[s] = z_s as f32;
    let z_t = grid.node_floor(t).unwrap_or(grid.scenario.goal().z);
    grid.floor[t] = z_t as f32;
    let (tc, tr) = ((t % grid.cols) as f64, (t / grid.cols) as f64);
    let step = grid.step;
    let heuristic = |node: usize, cols: usize| {
        let dx = ((node % cols) as f64 - tc).abs();
        let dy = ((node / cols) as f64 - tr).abs();
        step * (dx.max(dy) + (std::f64::consts::SQRT_2 - 1.0) * dx.min(dy))
    };
    g[s] = 0.0;
    open.push(Reverse(Open(heuristic(s, grid.cols), s)));
    while let Some(Reverse(Open(_, u))) = open.pop() {
        if closed[u] {
            continue;
        }
        closed[u] = true;
        if u == t {
            break;
        }
        let z_u = grid.node_floor(u).unwrap_or(0.0);
        let (c, r) = ((u % grid.cols) as i64, (u / grid.cols) as i64);
        for (dc, dr) in NEIGHBOURS {
            let (nc, nr) = (c + dc, r + dr);
            if nc < 0 || nr < 0 || nc >= grid.cols as i64 || nr >= grid.rows as i64 {
                continue;
            }
            let v = nr as usize * grid.cols + nc as usize;
            if closed[v] {
                continue;
            }
            let Some(z_v) = grid.node_floor(v) else {
                continue;
            };
            if dc != 0 && dr != 0 {
                let side_a = r as usize * grid.cols + nc as usize;
                let side_b = nr as usize * grid.cols + c as usize;
                if grid.node_floor(side_a).is_none() || grid.node_floor(side_b).is_none() {
                    continue;
                }
            }
            let horizontal = if dc != 0 && dr != 0 {
                step * std::f64::consts::SQRT_2
            } else {
                step
            };
            let cost = g[u] + horizontal.hypot(z_v - z_u);
            if cost < g[v] {
                g[v] = cost;
                parent[v] = u;
                open.push(Reverse(Open(cost + heuristic(v, grid.cols), v)));
            }
        }
    }
    if !closed[t] {
        return None;
    }
    let mut nodes = vec![t];
    let mut at = t;
    while at != s {
        at = parent[at];
        nodes.push(at);
    }
    nodes.reverse();
    Some(nodes)
}

/// Samples of the straight line a → b, at most half a grid step apart:
/// the lowest free altitude at each, or `None` if one has none.
fn line_floors(grid: &Grid<'_>, a: (f64, f64), b: (f64, f64)) -> Option<Vec<(f64, f64)>> {
    let length = (b.0 - a.0).hypot(b.1 - a.1);
    let parts = ((length / (0.5 * grid.step)).ceil() as usize).max(1);
    (0..=parts)
        .map(|k| {
            let t = k as f64 / parts as f64;
            let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            grid.floor_at(x, y, 0.5 * grid.step)
                .map(|z| (length * t, z))
        })
        .collect()
}

/// 3-D length of a profile of (distance along, altitude) samples.
fn profile_length(samples: &[(f64, f64)]) -> f64 {
    samples
        .windows(2)
        .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
        .sum()
}

/// Greedy line-of-sight shortcuts: from each kept corner, jump to the
/// farthest later point in sight whose straight line is no longer (at the
/// lowest free altitudes) than the route it replaces.
fn smooth(grid: &Grid<'_>, points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    // Route length at the lowest free altitudes, cumulated per point.
    let mut along = vec![0.0; points.len()];
    for k in 1..points.len() {
        let piece = line_floors(grid, points[k - 1], points[k])
            .map(|s| profile_length(&s))
            .unwrap_or_else(|| {
                (points[k].0 - points[k - 1].0).hypot(points[k].1 - points[k - 1].1)
            });
        along[k] = along[k - 1] + piece;
    }
    // A shortcut to j is good when the line is in sight and no longer than
    // the route it replaces. From each kept point the farthest good j is
    // searched by doubling, then bisection: O(log n) lines per kept point,
    // not n (a long open route would otherwise cost n² line samples).
    let good = |i: usize, j: usize| {
        line_floors(grid, points[i], points[j])
            .is_some_and(|s| profile_length(&s) <= (along[j] - along[i]) * (1.0 + 1e-9))
    };
    let last = points.len() - 1;
    let mut kept = vec![points[0]];
    let mut i = 0;
    while i < last {
        let ok = farthest_good(i, last, good);
        kept.push(points[ok]);
        i = ok;
    }
    kept
}
