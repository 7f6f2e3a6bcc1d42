use crate::planning::geometry::Point;
use crate::planning::objective::{CostTerm, EvalContext, TermKind};

/// L: the 3-D length of start → waypoints → goal (m).
pub struct Length;

pub fn path_length(points: &[Point]) -> f64 {
    points.windows(2).map(|p| (p[1] - p[0]).norm()).sum()
}

impl CostTerm for Length {
    fn name(&self) -> &'static str {
        "length"
    }
    fn kind(&self) -> TermKind {
        TermKind::Cost
    }
    fn unit(&self) -> &'static str {
        "m"
    }
    fn value(&self, ctx: &EvalContext<'_>) -> f64 {
        path_length(ctx.points)
    }
}
