use crate::planning::geometry::Point;
use crate::planning::objective::{CostTerm, EvalContext, TermKind};

/// H: root mean square of the altitude changes between consecutive points (m).
pub struct AltitudeChange;

pub fn rms_altitude_change(points: &[Point]) -> f64 {
    let segments = points.len().saturating_sub(1);
    if segments == 0 {
        return 0.0;
    }
    let sum: f64 = points.windows(2).map(|p| (p[1].z - p[0].z).powi(2)).sum();
    (sum / segments as f64).sqrt()
}

impl CostTerm for AltitudeChange {
    fn name(&self) -> &'static str {
        "altitude_change"
    }
    fn kind(&self) -> TermKind {
        TermKind::Cost
    }
    fn unit(&self) -> &'static str {
        "m"
    }
    fn value(&self, ctx: &EvalContext<'_>) -> f64 {
        rms_altitude_change(ctx.points)
    }
}
