//! Vargha–Delaney A12, the effect size reported beside the rank-sum test.

use std::cmp::Ordering;

/// Vargha–Delaney A12 of `x` against `y`: P(X < Y) + ½·P(X = Y) for X
/// drawn from `x` and Y from `y`, counted over all pairs. With costs,
/// above 0.5 means `x` tends to end LOWER (better) than `y`; 0.5 is no
/// tendency either way. Values compare with `total_cmp`, so +∞ ties with
/// +∞. `None` when a sample is empty.
pub fn a12(x: &[f64], y: &[f64]) -> Option<f64> {
    if x.is_empty() || y.is_empty() {
        return None;
    }
    let mut lower = 0.0;
    for a in x {
        for b in y {
            lower += match a.total_cmp(b) {
                Ordering::Less => 1.0,
                Ordering::Equal => 0.5,
                Ordering::Greater => 0.0,
            };
        }
    }
    Some(lower / (x.len() * y.len()) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        assert_eq!(a12(&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0]), Some(1.0));
        assert_eq!(a12(&[4.0, 5.0, 6.0], &[1.0, 2.0, 3.0]), Some(0.0));
        assert_eq!(a12(&[1.0, 2.0], &[1.0, 2.0]), Some(0.5));
        // 1 and 2 are below all of {3, 5, 6}, 4 below two of them: 8 of 9.
        assert_eq!(a12(&[1.0, 2.0, 4.0], &[3.0, 5.0, 6.0]), Some(8.0 / 9.0));
        // 1 < 2, 1 < 3, 2 = 2 (half), 2 < 3: 3.5 of 4.
        assert_eq!(a12(&[1.0, 2.0], &[2.0, 3.0]), Some(0.875));
        assert_eq!(a12(&[], &[1.0]), None);
    }

    #[test]
    fn collisions_tie_with_each_other() {
        let inf = f64::INFINITY;
        assert_eq!(a12(&[inf], &[inf]), Some(0.5));
        // 1 is below both +∞; +∞ ties both: (2 + 1) of 4.
        assert_eq!(a12(&[1.0, inf], &[inf, inf]), Some(0.75));
    }

    #[test]
    fn complements_when_swapped_and_agrees_with_the_rank_sum() {
        let x = [3.0, 1.0, 4.0, 1.0, 5.0, 9.0];
        let y = [2.0, 6.0, 5.0, 3.0, 5.0];
        let (xy, yx) = (a12(&x, &y).unwrap(), a12(&y, &x).unwrap());
        assert!((xy + yx - 1.0).abs() < 1e-15);
        // A12 = 1 − U/(m·n), U = R − m(m + 1)/2 counting ties as halves.
        let r = super::super::rank_sum_test(&x, &y).unwrap();
        let u = r.rank_sum - 21.0;
        assert!((xy - (1.0 - u / 30.0)).abs() < 1e-15);
    }
}
