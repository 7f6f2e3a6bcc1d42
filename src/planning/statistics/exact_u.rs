//! The exact null distribution of the Mann–Whitney U statistic (no ties).
//!
//! With samples of sizes m and n and every order of the m + n values
//! equally likely, U counts the pairs (x, y) with x > y. Its distribution
//! follows from where the largest value comes from: from the first sample
//! (probability m/(m+n)) it beats all n values of the second, so
//! P(m, n, u) = m/(m+n) · P(m−1, n, u−n) + n/(m+n) · P(m, n−1, u),
//! with P(m, 0, u) = P(0, n, u) = [u = 0]. Probabilities rather than counts,
//! so that large sizes do not overflow: each step is a convex combination.

/// P(U ≤ u) for samples of sizes `m` and `n`, in
/// O(min(m, n) · max(m, n) · u) steps (the rank-sum test asks for it only
/// when one sample has at most 8 values, and u ≤ m·n/2).
pub(super) fn cdf(m: usize, n: usize, u: usize) -> f64 {
    // U has the same distribution for (m, n) and (n, m): carry the smaller.
    let (small, large) = (m.min(n), m.max(n));
    // p[k][v] = P(k, j, v) for the columns j = 0, 1, … in turn, v ≤ u only.
    let mut p = vec![vec![0.0; u + 1]; small + 1];
    for row in &mut p {
        row[0] = 1.0;
    }
    for j in 1..=large {
        // Rising k, so that p[k − 1] already holds column j.
        for k in 1..=small {
            let (done, rest) = p.split_at_mut(k);
            let (below, row) = (&done[k - 1], &mut rest[0]);
            let total = (k + j) as f64;
            for v in 0..=u {
                let from_first = if v >= j { below[v - j] } else { 0.0 };
                row[v] = (k as f64 * from_first + j as f64 * row[v]) / total;
            }
        }
    }
    p[small].iter().sum::<f64>().min(1.0)
}

/// Two-sided exact p-value of `u` (either sample's U), as SciPy's:
/// twice the smaller tail, at most 1.
pub(super) fn two_sided_p(m: usize, n: usize, u: usize) -> f64 {
    // The distribution is symmetric about m·n/2, so the smaller tail is
    // the lower tail of the smaller of u and m·n − u.
    let lower = u.min((m * n).saturating_sub(u));
    (2.0 * cdf(m, n, lower)).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_counted_arrangements() {
        // m = n = 2: U = 0, 1, 2, 3, 4 in 1, 1, 2, 1, 1 of the 6 orders.
        let expected = [1.0, 2.0, 4.0, 5.0, 6.0];
        for (u, count) in expected.iter().enumerate() {
            assert!((cdf(2, 2, u) - count / 6.0).abs() < 1e-15, "u = {u}");
        }
        // m = 1: U is uniform on 0 ..= n.
        assert!((cdf(1, 9, 3) - 0.4).abs() < 1e-15);
        assert!((cdf(9, 1, 3) - 0.4).abs() < 1e-15);
        // The whole distribution sums to one, for unequal sizes too.
        assert!((cdf(3, 7, 21) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn two_sided_p_values() {
        // Fully separated: 2 / C(6, 3) and 2 / C(8, 4), from either tail.
        assert!((two_sided_p(3, 3, 0) - 0.1).abs() < 1e-15);
        assert!((two_sided_p(3, 3, 9) - 0.1).abs() < 1e-15);
        assert!((two_sided_p(4, 4, 16) - 2.0 / 70.0).abs() < 1e-15);
        // The middle of the distribution caps at 1.
        assert_eq!(two_sided_p(3, 3, 4), 1.0);
        assert_eq!(two_sided_p(2, 2, 2), 1.0);
    }
}
