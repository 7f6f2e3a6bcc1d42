use crate::planning::geometry::Point;
use crate::planning::objective::{CostTerm, EvalContext, TermKind};
use crate::planning::reading::AltitudeReading;

/// H (m), as the reading says: the root mean square of the altitude
/// changes between consecutive points (`rms`), or the standard deviation
/// of the points' altitudes (`std`); see [`AltitudeReading`].
pub struct AltitudeChange(pub AltitudeReading);

/// √( Σ_{j=1}^{n−1} (z_j − z_{j−1})² / (n − 1) ); 0 for fewer than two points.
pub fn rms_altitude_change(points: &[Point]) -> f64 {
    let segments = points.len().saturating_sub(1);
    if segments == 0 {
        return 0.0;
    }
    let sum: f64 = points.windows(2).map(|p| (p[1].z - p[0].z).powi(2)).sum();
    (sum / segments as f64).sqrt()
}

/// √( Σ_j (z_j − z̄)² / n ) over the n points, z̄ their mean; 0 for none.
pub fn altitude_std(points: &[Point]) -> f64 {
    if points.is_empty() {
        return 0.0;
    }
    let n = points.len() as f64;
    let mean = points.iter().map(|p| p.z).sum::<f64>() / n;
    (points.iter().map(|p| (p.z - mean).powi(2)).sum::<f64>() / n).sqrt()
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
        match self.0 {
            AltitudeReading::Rms => rms_altitude_change(ctx.points),
            AltitudeReading::Std => altitude_std(ctx.points),
        }
    }
}
