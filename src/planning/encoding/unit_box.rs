//! The affine map between a waypoint's three coordinates and [−1, 1]³.

/// Per coordinate: value = centre + half · u, for u ∈ [−1, 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnitBox {
    pub centre: [f64; 3],
    pub half: [f64; 3],
}

impl UnitBox {
    pub fn new(lower: [f64; 3], upper: [f64; 3]) -> Self {
        Self {
            centre: std::array::from_fn(|i| 0.5 * (lower[i] + upper[i])),
            half: std::array::from_fn(|i| 0.5 * (upper[i] - lower[i])),
        }
    }

    /// Coordinate i of the point u.
    pub fn value(&self, i: usize, u: f64) -> f64 {
        self.centre[i] + self.half[i] * u
    }

    /// The u of coordinate i's value v, clipped to [−1, 1]; 0 on a flat side.
    pub fn unit(&self, i: usize, v: f64) -> f64 {
        if self.half[i] > 0.0 {
            ((v - self.centre[i]) / self.half[i]).clamp(-1.0, 1.0)
        } else {
            0.0
        }
    }
}
