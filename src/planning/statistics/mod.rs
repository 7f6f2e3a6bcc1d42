//! Statistics for comparing algorithms' runs: the two-sided rank-sum
//! (Mann–Whitney U) test, exact for small samples as SciPy's
//! `mannwhitneyu(method="auto")`, Holm's adjustment over the algorithms
//! of a study, and Vargha–Delaney's A12 as the effect size.

mod effect_size;
mod exact_u;
mod holm;
mod rank_sum;

pub use effect_size::a12;
pub use holm::holm;
pub use rank_sum::{rank_sum_test, RankSum, RankSumMethod};
