//! A run's collapse diagnostic: how far apart the coordinates of its best
//! decision vector lie, each as a fraction of its search interval.
//!
//! An optimizer that moves every coordinate of an individual by one scalar
//! (WOA's A, C and l; DBO's in part) can pull the whole vector onto the
//! box's diagonal, where every unit coordinate is the same number. On the
//! Cartesian encoding all waypoints then sit at one point. A spread of
//! (almost) zero makes such a run visible in a study's table.

use crate::optim::Bounds;

/// Spreads below this count as collapsed: the coordinates are equal up to
/// rounding (an undisturbed run's spread is of order 0.1).
pub const COLLAPSED_SPREAD: f64 = 1e-9;

/// max − min over the coordinates of `x`, each as a fraction of its
/// interval in `bounds` (0 when they are all the same fraction, NaN for a
/// vector without coordinates of positive width).
pub fn coordinate_spread(bounds: &Bounds, x: &[f64]) -> f64 {
    let units = x
        .iter()
        .zip(bounds.lower().iter().zip(bounds.upper()))
        .filter(|(_, (lo, hi))| hi > lo)
        .map(|(v, (lo, hi))| (v - lo) / (hi - lo));
    let (min, max) = units.fold((f64::INFINITY, f64::NEG_INFINITY), |(min, max), u| {
        (min.min(u), max.max(u))
    });
    if min > max {
        f64::NAN
    } else {
        max - min
    }
}

/// Whether a run whose best vector has `spread` collapsed.
pub fn is_collapsed(spread: f64) -> bool {
    spread < COLLAPSED_SPREAD
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bounds() -> Bounds {
        Bounds::new(vec![0.0, 100.0, -1.0], vec![10.0, 300.0, 1.0]).expect("bounds")
    }

    #[test]
    fn the_same_fraction_everywhere_has_no_spread() {
        // 30 % of every interval: the diagonal of the box.
        let on_diagonal = [3.0, 160.0, -0.4];
        assert!(coordinate_spread(&bounds(), &on_diagonal).abs() < 1e-15);
        assert!(is_collapsed(coordinate_spread(&bounds(), &on_diagonal)));
    }

    #[test]
    fn the_spread_is_the_widest_gap_between_fractions() {
        // 10 %, 50 % and 100 % of their intervals.
        let x = [1.0, 200.0, 1.0];
        assert!((coordinate_spread(&bounds(), &x) - 0.9).abs() < 1e-12);
        assert!(!is_collapsed(0.9));
        // A zero-width interval says nothing about the others.
        let pinned = Bounds::new(vec![0.0, 5.0], vec![10.0, 5.0]).expect("bounds");
        assert_eq!(coordinate_spread(&pinned, &[4.0, 5.0]), 0.0);
        assert!(coordinate_spread(&pinned, &[]).is_nan());
    }
}
