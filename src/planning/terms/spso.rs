//! The SPSO benchmark's cost terms (`reference/SPSO.md`, `MyCost.m`), in
//! the benchmark's conventions: 2-D threat distances, heights above the
//! nearest ground sample, angles in degrees, +∞ on collision.

use crate::planning::geometry::horizontal_distance_to_segment;
use crate::planning::objective::{CostTerm, EvalContext, TermKind};
use crate::planning::obstacle::Obstacle;

/// J2: for each threat and segment, with d the 2-D distance from the
/// threat's axis to the segment: 0 beyond R + D + S, +∞ inside R + D,
/// (R + D + S) − d in between.
pub struct SpsoThreats {
    pub drone_size: f64,
    pub danger_distance: f64,
}

impl CostTerm for SpsoThreats {
    fn name(&self) -> &'static str {
        "threats"
    }
    fn kind(&self) -> TermKind {
        TermKind::Cost
    }
    fn unit(&self) -> &'static str {
        "grid"
    }
    fn value(&self, ctx: &EvalContext<'_>) -> f64 {
        let mut total = 0.0;
        for o in ctx.scenario.obstacles() {
            let (centre, radius) = match *o {
                Obstacle::Cylinder { center, radius, .. } => (center, radius),
                Obstacle::Sphere { center, radius } => ([center[0], center[1]], radius),
            };
            for pair in ctx.points.windows(2) {
                let d = horizontal_distance_to_segment((centre[0], centre[1]), &pair[0], &pair[1]);
                let outer = radius + self.drone_size + self.danger_distance;
                if d > outer {
                    continue;
                }
                if d < radius + self.drone_size {
                    return f64::INFINITY;
                }
                total += outer - d;
            }
        }
        total
    }
}

/// J3: Σ over the free waypoints of |h − (h_max + h_min)/2|, with h the
/// height above the ground as the scenario reads it (the nearest sample
/// under the SPSO profile) and the band the scenario's
/// altitude limits; +∞ when a waypoint is below the ground.
pub struct SpsoAltitude;

impl CostTerm for SpsoAltitude {
    fn name(&self) -> &'static str {
        "altitude"
    }
    fn kind(&self) -> TermKind {
        TermKind::Cost
    }
    fn unit(&self) -> &'static str {
        "m"
    }
    fn value(&self, ctx: &EvalContext<'_>) -> f64 {
        let limits = ctx.scenario.altitude();
        let middle = 0.5 * (limits.min + limits.max);
        let n = ctx.points.len();
        let mut total = 0.0;
        for p in &ctx.points[1..n.saturating_sub(1).max(1)] {
            let h = p.z - ctx.scenario.ground(p.x, p.y);
            if h < 0.0 {
                return f64::INFINITY;
            }
            total += (h - middle).abs();
        }
        total
    }
}

/// J4: at every interior point, the turning angle between the neighbouring
/// xy-projected segments (zero-length projections skipped by searching
/// backwards and forwards, as `MyCost.m` does) counts in full when above
/// `max_turn_deg`, and the change of climb angle when above
/// `max_climb_change_deg`; degrees.
pub struct SpsoSmoothness {
    pub max_turn_deg: f64,
    pub max_climb_change_deg: f64,
}

impl CostTerm for SpsoSmoothness {
    fn name(&self) -> &'static str {
        "smoothness"
    }
    fn kind(&self) -> TermKind {
        TermKind::Cost
    }
    fn unit(&self) -> &'static str {
        "deg"
    }
    fn value(&self, ctx: &EvalContext<'_>) -> f64 {
        let p = ctx.points;
        let n = p.len();
        let proj = |j: usize| (p[j + 1].x - p[j].x, p[j + 1].y - p[j].y);
        let nonzero = |s: (f64, f64)| s.0 != 0.0 || s.1 != 0.0;
        let mut total = 0.0;
        for i in 0..n.saturating_sub(2) {
            // Search back from segment i and forward from segment i + 1 for
            // a segment with a non-zero projection (keeping the last tried).
            let mut s1 = proj(i);
            for j in (0..=i).rev() {
                s1 = proj(j);
                if nonzero(s1) {
                    break;
                }
            }
            let mut s2 = proj(i + 1);
            for j in i + 1..n - 1 {
                s2 = proj(j);
                if nonzero(s2) {
                    break;
                }
            }
            let norm1 = s1.0.hypot(s1.1);
            let norm2 = s2.0.hypot(s2.1);
            let climb1 = (p[i + 1].z - p[i].z).atan2(norm1).to_degrees();
            let climb2 = (p[i + 2].z - p[i + 1].z).atan2(norm2).to_degrees();
            let cross = s1.0 * s2.1 - s1.1 * s2.0;
            let dot = s1.0 * s2.0 + s1.1 * s2.1;
            let turn = cross.abs().atan2(dot).to_degrees();
            if turn.abs() > self.max_turn_deg {
                total += turn.abs();
            }
            let change = (climb2 - climb1).abs();
            if change > self.max_climb_change_deg {
                total += change;
            }
        }
        total
    }
}
