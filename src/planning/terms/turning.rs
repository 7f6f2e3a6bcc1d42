use crate::planning::geometry::{angle_between, for_each_segment_and_corner, Point};
use crate::planning::objective::{CostTerm, EvalContext, TermKind};
use crate::planning::reading::SmoothnessUnit;

/// S: the sum of the 3-D turning angles at the waypoints, in radians or
/// degrees as the reading says; 0 for a straight line, the paper's
/// "smoothness".
pub struct Turning(pub SmoothnessUnit);

/// Σ of the turning angles (radians).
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
        match self.0 {
            SmoothnessUnit::Radians => "rad",
            SmoothnessUnit::Degrees => "deg",
        }
    }
    fn value(&self, ctx: &EvalContext<'_>) -> f64 {
        // The same angles, in the same order, as `total_turning`.
        let radians = ctx.corners().turning;
        match self.0 {
            SmoothnessUnit::Radians => radians,
            SmoothnessUnit::Degrees => radians.to_degrees(),
        }
    }
}
