//! Holm–Bonferroni adjustment of p-values for testing several
//! algorithms against one reference.

/// Holm's step-down adjusted p-values, in the order of `p`: the i-th
/// smallest of the m is multiplied by m − i + 1, each is raised to at
/// least the one before it (so the order of the p-values is kept), and
/// none exceeds 1. Rejecting where the adjusted value is below α holds the
/// family-wise error rate at α, whatever the tests' dependence.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&i, &j| p[i].total_cmp(&p[j]));
    let mut adjusted = vec![0.0; m];
    let mut running = 0.0_f64;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * p[i]).min(1.0));
        adjusted[i] = running;
    }
    adjusted
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_close(got: &[f64], expected: &[f64]) {
        assert_eq!(got.len(), expected.len());
        for (g, e) in got.iter().zip(expected) {
            assert!((g - e).abs() < 1e-15, "{got:?} vs {expected:?}");
        }
    }

    #[test]
    fn known_adjustments() {
        // 0.01·3, then 0.03·2, then 0.04·1 raised to 0.06; input order kept.
        assert_close(&holm(&[0.01, 0.04, 0.03]), &[0.03, 0.06, 0.06]);
        // As R's p.adjust(c(.01, .02, .03, .04, .05), "holm").
        assert_close(
            &holm(&[0.01, 0.02, 0.03, 0.04, 0.05]),
            &[0.05, 0.08, 0.09, 0.09, 0.09],
        );
    }

    #[test]
    fn capped_at_one_and_trivial_cases() {
        assert_close(&holm(&[0.6, 0.5]), &[1.0, 1.0]);
        assert_close(&holm(&[0.2]), &[0.2]);
        assert!(holm(&[]).is_empty());
    }
}
