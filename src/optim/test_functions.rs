//! Classic benchmark functions as [`Problem`]s, optionally shifted.
//!
//! GWO, WOA, SCA-style and multiplicative updates are biased towards the
//! origin; a shifted variant `f(x − s)` (optimum moved to `s`, or `s + 1`
//! for Rosenbrock) checks that an algorithm finds optima that are not at 0.

use super::core::{Bounds, OptimError, Problem};

macro_rules! benchmark {
    ($(#[$doc:meta])* $name:ident, $lo:expr, $hi:expr, $min_dim:expr, $opt:expr) => {
        $(#[$doc])*
        #[derive(Clone, Debug, PartialEq)]
        pub struct $name {
            bounds: Bounds,
            shift: Vec<f64>,
        }

        impl $name {
            /// Default search range per dimension.
            pub const DEFAULT_RANGE: (f64, f64) = ($lo, $hi);

            /// Unshifted, on the default cube.
            pub fn new(dimension: usize) -> Result<Self, OptimError> {
                Self::with_bounds(Bounds::cube(dimension, $lo, $hi)?)
            }

            /// Unshifted, on a custom box.
            pub fn with_bounds(bounds: Bounds) -> Result<Self, OptimError> {
                if bounds.dimension() < $min_dim {
                    return Err(OptimError::DimensionMismatch {
                        what: concat!(stringify!($name), " dimension").into(),
                        expected: $min_dim,
                        found: bounds.dimension(),
                    });
                }
                let shift = vec![0.0; bounds.dimension()];
                Ok($name { bounds, shift })
            }

            /// The same function with its optimum moved by `shift`; the new
            /// optimum must lie inside the box.
            pub fn shifted(mut self, shift: Vec<f64>) -> Result<Self, OptimError> {
                if shift.len() != self.bounds.dimension() {
                    return Err(OptimError::DimensionMismatch {
                        what: "shift vector".into(),
                        expected: self.bounds.dimension(),
                        found: shift.len(),
                    });
                }
                let optimum: Vec<f64> = shift.iter().map(|s| s + $opt).collect();
                if !self.bounds.contains(&optimum) {
                    return Err(OptimError::InvalidBounds(
                        "the shifted optimum lies outside the box".into(),
                    ));
                }
                self.shift = shift;
                Ok(self)
            }

            /// The shift vector (zeros if unshifted).
            pub fn shift(&self) -> &[f64] {
                &self.shift
            }

            /// The global minimiser; the minimum value is 0.
            pub fn optimum(&self) -> Vec<f64> {
                self.shift.iter().map(|s| s + $opt).collect()
            }
        }
    };
}

benchmark!(
    /// Sphere `Σ z²`, `z = x − s`, on `[-100, 100]^D`; minimum 0 at `s`.
    Sphere, -100.0, 100.0, 1, 0.0
);
benchmark!(
    /// Rastrigin `10D + Σ (z² − 10 cos 2πz)` on `[-5.12, 5.12]^D`; minimum 0 at `s`.
    Rastrigin, -5.12, 5.12, 1, 0.0
);
benchmark!(
    /// Rosenbrock `Σ 100(z_{i+1} − z_i²)² + (z_i − 1)²` on `[-30, 30]^D`
    /// (D >= 2); minimum 0 at `s + 1`.
    Rosenbrock, -30.0, 30.0, 2, 1.0
);

impl Problem for Sphere {
    fn dimension(&self) -> usize {
        self.bounds.dimension()
    }
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    fn evaluate(&self, x: &[f64]) -> f64 {
        x.iter()
            .zip(&self.shift)
            .map(|(v, s)| (v - s) * (v - s))
            .sum()
    }
}

impl Problem for Rastrigin {
    fn dimension(&self) -> usize {
        self.bounds.dimension()
    }
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    fn evaluate(&self, x: &[f64]) -> f64 {
        x.iter()
            .zip(&self.shift)
            .map(|(v, s)| {
                let z = v - s;
                z * z - 10.0 * (std::f64::consts::TAU * z).cos() + 10.0
            })
            .sum()
    }
}

impl Problem for Rosenbrock {
    fn dimension(&self) -> usize {
        self.bounds.dimension()
    }
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    fn evaluate(&self, x: &[f64]) -> f64 {
        let n = x.len().min(self.shift.len());
        (1..n)
            .map(|i| {
                let (a, b) = (x[i - 1] - self.shift[i - 1], x[i] - self.shift[i]);
                100.0 * (b - a * a).powi(2) + (a - 1.0).powi(2)
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn optima_are_zero() {
        let shift = vec![1.5, -2.0, 0.5];
        let s = Sphere::new(3).unwrap().shifted(shift.clone()).unwrap();
        assert_eq!(s.evaluate(&s.optimum()), 0.0);
        assert!(s.evaluate(&[0.0; 3]) > 0.0);
        let r = Rastrigin::new(3).unwrap().shifted(shift.clone()).unwrap();
        assert!(r.evaluate(&r.optimum()).abs() < 1e-12);
        assert!(r.evaluate(&[0.0; 3]) > 1.0);
        let b = Rosenbrock::new(3).unwrap().shifted(shift).unwrap();
        assert_eq!(b.evaluate(&b.optimum()), 0.0);
        assert_eq!(Rosenbrock::new(2).unwrap().evaluate(&[0.0, 0.0]), 1.0);
    }

    #[test]
    fn rejects_bad_shapes() {
        assert!(Rosenbrock::new(1).is_err());
        assert!(Sphere::new(0).is_err());
        assert!(Sphere::new(2).unwrap().shifted(vec![1.0]).is_err());
        assert!(Rastrigin::new(2).unwrap().shifted(vec![6.0, 0.0]).is_err());
    }
}
