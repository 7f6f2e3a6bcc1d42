//! The two-sided Wilcoxon rank-sum (Mann–Whitney U) test.

use super::exact_u;
use serde::{Deserialize, Serialize};

/// Largest sample for which the exact distribution is used: SciPy's
/// `mannwhitneyu(method="auto")` is exact unless both samples are larger.
const EXACT_UP_TO: usize = 8;

/// How a rank-sum p-value was computed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum RankSumMethod {
    /// From the exact distribution of U: no tied values and at most 8 runs
    /// in one of the samples.
    Exact,
    /// Normal approximation with tie and continuity correction (otherwise;
    /// also how records from before the exact test read).
    #[default]
    Normal,
}

/// Result of a two-sided Wilcoxon rank-sum (Mann–Whitney U) test.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct RankSum {
    /// Rank sum of the first sample.
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub rank_sum: f64,
    /// z statistic of the normal approximation (tie- and
    /// continuity-corrected), given whichever `method` gave the p-value.
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub z: f64,
    /// Two-sided p-value.
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub p_value: f64,
    /// Where `p_value` came from.
    #[serde(default)]
    pub method: RankSumMethod,
}

/// Two-sided rank-sum test of `a` against `b`, chosen as SciPy's
/// `mannwhitneyu(method="auto")` chooses: the exact distribution of U when
/// no value is tied (within or across samples) and one sample has at most
/// 8 values, else the normal approximation with tie and continuity
/// correction. Values compare with `total_cmp`, so +∞ costs (collisions)
/// rank last and tie with each other. `None` when a sample is empty.
pub fn rank_sum_test(a: &[f64], b: &[f64]) -> Option<RankSum> {
    let (n1, n2) = (a.len(), b.len());
    if n1 == 0 || n2 == 0 {
        return None;
    }
    let mut all: Vec<(f64, bool)> = a
        .iter()
        .map(|&v| (v, true))
        .chain(b.iter().map(|&v| (v, false)))
        .collect();
    all.sort_by(|x, y| x.0.total_cmp(&y.0));
    let n = all.len();
    let mut rank_sum = 0.0;
    let mut tie_term = 0.0;
    let mut tied = false;
    let mut i = 0;
    while i < n {
        let mut j = i + 1;
        while j < n && all[j].0.total_cmp(&all[i].0).is_eq() {
            j += 1;
        }
        // Tied values share the mean of ranks i+1 ..= j.
        let rank = (i + 1 + j) as f64 / 2.0;
        let t = (j - i) as f64;
        tie_term += t * t * t - t;
        tied |= j - i > 1;
        rank_sum += rank * all[i..j].iter().filter(|v| v.1).count() as f64;
        i = j;
    }
    let (n1f, n2f, nf) = (n1 as f64, n2 as f64, n as f64);
    let mean = n1f * (nf + 1.0) / 2.0;
    let variance = n1f * n2f / 12.0 * ((nf + 1.0) - tie_term / (nf * (nf - 1.0)));
    if variance <= 0.0 {
        // Every value tied: no evidence of a difference.
        return Some(RankSum {
            rank_sum,
            z: 0.0,
            p_value: 1.0,
            method: RankSumMethod::Normal,
        });
    }
    let diff = rank_sum - mean;
    let corrected = (diff.abs() - 0.5).max(0.0) * diff.signum();
    let z = corrected / variance.sqrt();
    let (p_value, method) = if !tied && n1.min(n2) <= EXACT_UP_TO {
        // Without ties the rank sum is an integer, and so is U.
        let u = rank_sum - n1f * (n1f + 1.0) / 2.0;
        let p = exact_u::two_sided_p(n1, n2, u.round() as usize);
        (p, RankSumMethod::Exact)
    } else {
        (normal_p(z), RankSumMethod::Normal)
    };
    Some(RankSum {
        rank_sum,
        z,
        p_value,
        method,
    })
}

/// Two-sided p-value of a standard normal z.
fn normal_p(z: f64) -> f64 {
    libm::erfc(z.abs() / std::f64::consts::SQRT_2).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn test(a: &[f64], b: &[f64]) -> RankSum {
        rank_sum_test(a, b).unwrap()
    }

    #[test]
    fn normal_p_values() {
        assert!((normal_p(1.96) - 0.049_995_790_296_4).abs() < 1e-12);
        assert!((normal_p(-1.96) - normal_p(1.96)).abs() < 1e-16);
        assert_eq!(normal_p(0.0), 1.0);
        assert!((normal_p(3.0) - 0.002_699_796_063_260_19).abs() < 1e-16);
    }

    #[test]
    fn separated_samples_are_significant_and_identical_ones_are_not() {
        let a: Vec<f64> = (0..20).map(f64::from).collect();
        let b: Vec<f64> = (100..120).map(f64::from).collect();
        let r = test(&a, &b);
        // W = 210, mean 410, variance 20·20·41/12 → z = −(200 − 0.5)/√1366.67.
        assert_eq!(r.rank_sum, 210.0);
        assert!((r.z + 199.5 / (400.0 * 41.0 / 12.0f64).sqrt()).abs() < 1e-12);
        assert!(r.p_value < 1e-7);
        assert_eq!(r.method, RankSumMethod::Normal);
        let same = test(&a, &a);
        assert!(same.p_value > 0.95, "{same:?}");
        let tied = test(&[1.0; 5], &[1.0; 5]);
        assert_eq!(tied.p_value, 1.0);
    }

    #[test]
    fn small_untied_samples_get_exact_p_values() {
        // 3 vs 3 fully separated: 2 of the C(6, 3) = 20 orders are as
        // extreme, so p = 0.1 (the normal approximation says 0.081).
        let r = test(&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0]);
        assert_eq!(r.method, RankSumMethod::Exact);
        assert!((r.p_value - 0.1).abs() < 1e-15);
        assert!((normal_p(r.z) - 0.080_855_598_370_052).abs() < 1e-14);
        // 4 vs 4 fully separated: 2 / C(8, 4).
        let r = test(&[1.0, 2.0, 3.0, 4.0], &[5.0, 6.0, 7.0, 8.0]);
        assert!((r.p_value - 2.0 / 70.0).abs() < 1e-15);
        // Overlapping: a = {1, 2, 4} beats b = {3, 5, 6} once (U = 1), and
        // 2 of the 20 orders have U ≤ 1, so p = 2 · 2/20.
        let r = test(&[1.0, 2.0, 4.0], &[3.0, 5.0, 6.0]);
        assert_eq!(r.rank_sum, 7.0);
        assert!((r.p_value - 0.2).abs() < 1e-15);
        // mean 10.5, variance 9·7/12 = 5.25 → z = −3/√5.25.
        assert!((r.z + 3.0 / 5.25f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn matches_scipy_documentation_example() {
        // SciPy's mannwhitneyu docs (after Shier 2004): U1 = 17, exact
        // p = 0.1111111111111111, asymptotic p = 0.11134688653314041.
        let males = [19.0, 22.0, 16.0, 29.0, 24.0];
        let females = [20.0, 11.0, 17.0, 12.0];
        let r = test(&males, &females);
        assert_eq!(r.rank_sum - 15.0, 17.0);
        assert_eq!(r.method, RankSumMethod::Exact);
        assert!((r.p_value - 0.111_111_111_111_111_1).abs() < 1e-15);
        assert!((normal_p(r.z) - 0.111_346_886_533_140_41).abs() < 1e-14);
    }

    #[test]
    fn swapping_the_samples_keeps_the_p_value() {
        let a = [19.0, 22.0, 16.0, 29.0, 24.0];
        let b = [20.0, 11.0, 17.0, 12.0];
        assert_eq!(test(&a, &b).p_value, test(&b, &a).p_value);
        let a: Vec<f64> = (0..12).map(|i| f64::from(i * 3 % 17)).collect();
        let b: Vec<f64> = (0..10).map(|i| f64::from(i * 5 % 13) + 0.5).collect();
        let (ab, ba) = (test(&a, &b), test(&b, &a));
        assert_eq!(ab.method, RankSumMethod::Normal);
        assert!((ab.p_value - ba.p_value).abs() < 1e-15);
        assert_eq!(ab.z, -ba.z);
    }

    #[test]
    fn ties_or_large_samples_fall_back_to_the_normal_approximation() {
        // A tie, even within one sample, rules the exact distribution out.
        let r = test(&[1.0, 2.0, 2.0], &[3.0, 4.0, 5.0]);
        assert_eq!(r.method, RankSumMethod::Normal);
        assert!((r.p_value - normal_p(r.z)).abs() < 1e-16);
        // Collisions tie at +∞.
        let r = test(&[f64::INFINITY, 1.0], &[f64::INFINITY, 3.0]);
        assert_eq!(r.method, RankSumMethod::Normal);
        // Both samples above 8: normal; one at 8: still exact, 2 / C(20, 8).
        let nine: Vec<f64> = (0..9).map(f64::from).collect();
        let above: Vec<f64> = (10..19).map(f64::from).collect();
        assert_eq!(test(&nine, &above).method, RankSumMethod::Normal);
        let eight: Vec<f64> = (0..8).map(f64::from).collect();
        let twelve: Vec<f64> = (10..22).map(f64::from).collect();
        let r = test(&twelve, &eight);
        assert_eq!(r.method, RankSumMethod::Exact);
        assert!((r.p_value * 125_970.0 / 2.0 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn infinities_and_empty_samples() {
        let inf = test(&[f64::INFINITY, 1.0], &[2.0, 3.0]);
        assert_eq!(inf.rank_sum, 1.0 + 4.0);
        // U = 2 = m·n/2, the middle of the distribution.
        assert_eq!(inf.p_value, 1.0);
        assert!(rank_sum_test(&[], &[1.0]).is_none());
    }

    #[test]
    fn old_records_read_as_normal() {
        let old = r#"{"rank_sum": 10.5, "z": 0.0, "p_value": 1.0}"#;
        let r: RankSum = serde_json::from_str(old).unwrap();
        assert_eq!(r.method, RankSumMethod::Normal);
        let json = serde_json::to_value(test(&[1.0], &[2.0])).unwrap();
        assert_eq!(json["method"], "exact");
    }
}
