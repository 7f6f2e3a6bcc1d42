//! The problem abstraction: a box-bounded objective to minimise.

use super::error::OptimError;

/// A box-constrained minimisation problem.
///
/// `Sync` so that a population can be evaluated in parallel. `evaluate` may
/// return `+inf` (e.g. for infeasible candidates); `NaN` is mapped to `+inf`
/// by the [`Context`](super::Context) that counts evaluations.
pub trait Problem: Sync {
    /// Number of decision variables.
    fn dimension(&self) -> usize;
    /// The search box. Its dimension must equal [`Problem::dimension`].
    fn bounds(&self) -> &Bounds;
    /// The cost of `x` (lower is better). `x.len() == self.dimension()`.
    fn evaluate(&self, x: &[f64]) -> f64;

    /// The cost of `x` when it is below `bound`; otherwise any value ≥
    /// `bound`. A solver that only asks whether `x` beats a cost it holds
    /// (greedy replacement) passes that cost, and a problem whose cost is a
    /// sum of non-negative parts may stop adding once it is reached: the
    /// solver's decision, and so the run, is the same bit for bit. The
    /// default evaluates in full.
    fn evaluate_below(&self, x: &[f64], bound: f64) -> f64 {
        let _ = bound;
        self.evaluate(x)
    }
}

/// An axis-aligned box `[lower, upper]` (non-empty, finite, `lower <= upper`).
#[derive(Clone, Debug, PartialEq)]
pub struct Bounds {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl Bounds {
    /// A box from its corners. Errors unless both have the same non-zero
    /// length, every entry is finite and `lower[j] <= upper[j]`.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Result<Bounds, OptimError> {
        if lower.is_empty() {
            return Err(OptimError::InvalidBounds(
                "the box must have at least one dimension".into(),
            ));
        }
        if lower.len() != upper.len() {
            return Err(OptimError::InvalidBounds(format!(
                "lower has {} entries but upper has {}",
                lower.len(),
                upper.len()
            )));
        }
        for (j, (&lo, &hi)) in lower.iter().zip(&upper).enumerate() {
            if !lo.is_finite() || !hi.is_finite() {
                return Err(OptimError::InvalidBounds(format!(
                    "dimension {j}: bounds must be finite, got [{lo}, {hi}]"
                )));
            }
            if lo > hi {
                return Err(OptimError::InvalidBounds(format!(
                    "dimension {j}: lower bound {lo} exceeds upper bound {hi}"
                )));
            }
        }
        Ok(Bounds { lower, upper })
    }

    /// The cube `[lo, hi]^dim`.
    pub fn cube(dim: usize, lo: f64, hi: f64) -> Result<Bounds, OptimError> {
        Bounds::new(vec![lo; dim], vec![hi; dim])
    }

    /// Lower corner.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// Upper corner.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }

    /// Number of dimensions.
    pub fn dimension(&self) -> usize {
        self.lower.len()
    }

    /// Clips `x` into the box in place. `NaN` entries are set to the lower
    /// bound so that no `NaN` position ever reaches the objective.
    pub fn clip(&self, x: &mut [f64]) {
        clip_between(x, &self.lower, &self.upper);
    }

    /// A point drawn uniformly from the box: `lo + U(0,1)·(hi − lo)` per
    /// dimension, in dimension order (clipped against rounding).
    pub fn uniform(&self, rng: &mut impl rand::Rng) -> Vec<f64> {
        let mut x: Vec<f64> = self
            .lower
            .iter()
            .zip(&self.upper)
            .map(|(&lo, &hi)| lo + rng.random::<f64>() * (hi - lo))
            .collect();
        self.clip(&mut x);
        x
    }

    /// Whether `x` lies inside the box (inclusive).
    pub fn contains(&self, x: &[f64]) -> bool {
        x.len() == self.dimension()
            && x.iter()
                .zip(&self.lower)
                .zip(&self.upper)
                .all(|((&v, &lo), &hi)| v >= lo && v <= hi)
    }
}

/// Clips `x` into `[lower, upper]` component-wise; `NaN` becomes `lower`.
pub fn clip_between(x: &mut [f64], lower: &[f64], upper: &[f64]) {
    for ((v, &lo), &hi) in x.iter_mut().zip(lower).zip(upper) {
        if v.is_nan() || *v < lo {
            *v = lo;
        } else if *v > hi {
            *v = hi;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_malformed_boxes() {
        assert!(Bounds::new(vec![], vec![]).is_err());
        assert!(Bounds::new(vec![0.0], vec![1.0, 2.0]).is_err());
        assert!(Bounds::new(vec![f64::NAN], vec![1.0]).is_err());
        assert!(Bounds::new(vec![0.0], vec![f64::INFINITY]).is_err());
        assert!(Bounds::new(vec![2.0], vec![1.0]).is_err());
        assert!(Bounds::cube(0, 0.0, 1.0).is_err());
        assert!(Bounds::new(vec![1.0], vec![1.0]).is_ok());
    }

    #[test]
    fn clip_handles_nan_and_out_of_range() {
        let b = Bounds::cube(3, -1.0, 1.0).unwrap();
        let mut x = [f64::NAN, 5.0, -0.5];
        b.clip(&mut x);
        assert_eq!(x, [-1.0, 1.0, -0.5]);
        assert!(b.contains(&x));
    }
}
