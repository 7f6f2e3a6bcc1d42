use crate::planning::geometry::{angle_between, for_each_segment_and_corner, Point};
use crate::planning::objective::{CostTerm, EvalContext, TermKind};

/// S: the sum of the 3-D turning angles at the waypoints (radians); 0 for a
/// straight line, the paper's "smoothness".
pub struct Turning;

pub fn total_turning(points: &[Point]) -> f64 {
    let mut total = 0.0;
    for_each_segment_and_corner(points, |_| {}, |a, b| total += angle_between(a, b));
    total
}

impl CostTerm for Turning {
    fn name(&self) -> &'static str {
        "turning"
    }
    fn kind(&self) -> TermKind {
        TermKind::Cost
    }
    fn unit(&self) -> &'static str {
        "rad"
    }
    fn value(&self, ctx: &EvalContext<'_>) -> f64 {
        // The same angles, in the same order, as `total_turning`.
        ctx.corners().turning
    }
}
