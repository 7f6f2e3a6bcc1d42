//! Standings over many instances: each algorithm's mean rank and win rate,
//! the summary a comparison over N generated instances reports alongside
//! the per-instance tables (ranks, unlike costs, are comparable across
//! problems of different scale).

use super::study::AlgorithmSummary;
use serde::{Deserialize, Serialize};

/// One algorithm's standing over a study's instances at one budget.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Standing {
    pub algorithm: String,
    /// Mean over instances of the algorithm's rank by mean final cost on
    /// the instance (1 = lowest; tied algorithms share the mean of their
    /// ranks).
    pub mean_rank: f64,
    /// Instances on which its mean final cost was the lowest (ties count
    /// for every algorithm tied).
    pub wins: usize,
    /// `wins` / instances.
    pub win_rate: f64,
    /// Feasible runs / runs, over all instances.
    pub feasible_share: f64,
}

/// The standings at one budget.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Ranking {
    /// The equal-evaluation budget of the runs ranked (none: the
    /// iteration budget).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_evaluations: Option<u64>,
    pub instances: usize,
    /// In the study's algorithm order.
    pub standings: Vec<Standing>,
}

/// The standings of the algorithms over `instances`, each the rows of one
/// instance's table in the same algorithm order.
pub fn rank(max_evaluations: Option<u64>, instances: &[&[AlgorithmSummary]]) -> Ranking {
    let algorithms = instances.first().map_or(0, |rows| rows.len());
    let mut rank_sums = vec![0.0; algorithms];
    let mut wins = vec![0; algorithms];
    let mut feasible = vec![(0, 0); algorithms];
    for rows in instances {
        let ranks = fractional_ranks(&rows.iter().map(|r| r.mean).collect::<Vec<_>>());
        let best = ranks.iter().copied().fold(f64::INFINITY, f64::min);
        for (a, (row, r)) in rows.iter().zip(&ranks).enumerate() {
            rank_sums[a] += r;
            wins[a] += usize::from(*r == best);
            feasible[a].0 += row.feasible_runs;
            feasible[a].1 += row.runs;
        }
    }
    let n = instances.len().max(1) as f64;
    let standings = instances
        .first()
        .map(|rows| {
            rows.iter()
                .enumerate()
                .map(|(a, row)| Standing {
                    algorithm: row.algorithm.clone(),
                    mean_rank: rank_sums[a] / n,
                    wins: wins[a],
                    win_rate: wins[a] as f64 / n,
                    feasible_share: feasible[a].0 as f64 / feasible[a].1.max(1) as f64,
                })
                .collect()
        })
        .unwrap_or_default();
    Ranking {
        max_evaluations,
        instances: instances.len(),
        standings,
    }
}

/// 1-based ranks of `values` (lowest first; ties get the mean of the
/// ranks they span; NaN ranks after everything).
fn fractional_ranks(values: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut ranks = vec![0.0; values.len()];
    let mut i = 0;
    while i < order.len() {
        let tied = order[i..]
            .iter()
            .take_while(|&&k| values[k].total_cmp(&values[order[i]]).is_eq())
            .count();
        // Ranks i + 1 ..= i + tied, averaged.
        let mean = i as f64 + (tied as f64 + 1.0) / 2.0;
        for &k in &order[i..i + tied] {
            ranks[k] = mean;
        }
        i += tied;
    }
    ranks
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::study::summarise;

    fn row(name: &str, mean: f64, feasible_runs: usize) -> AlgorithmSummary {
        AlgorithmSummary {
            mean,
            runs: 4,
            feasible_runs,
            ..summarise(name, &[])
        }
    }

    #[test]
    fn ties_share_the_mean_of_their_ranks() {
        assert_eq!(fractional_ranks(&[3.0, 1.0, 2.0]), [3.0, 1.0, 2.0]);
        assert_eq!(
            fractional_ranks(&[5.0, 1.0, 5.0, 5.0]),
            [3.0, 1.0, 3.0, 3.0]
        );
        assert_eq!(
            fractional_ranks(&[f64::NAN, 2.0, f64::INFINITY]),
            [3.0, 1.0, 2.0]
        );
        assert!(fractional_ranks(&[]).is_empty());
    }

    #[test]
    fn standings_count_ranks_wins_and_feasibility_over_instances() {
        let one = [row("a", 1.0, 4), row("b", 2.0, 4), row("c", 3.0, 0)];
        let two = [row("a", 5.0, 4), row("b", 4.0, 2), row("c", 6.0, 0)];
        let three = [row("a", 7.0, 4), row("b", 7.0, 4), row("c", 9.0, 2)];
        let r = rank(Some(500), &[&one, &two, &three]);
        assert_eq!((r.max_evaluations, r.instances), (Some(500), 3));
        let got: Vec<(&str, f64, usize, f64, f64)> = r
            .standings
            .iter()
            .map(|s| {
                (
                    s.algorithm.as_str(),
                    s.mean_rank,
                    s.wins,
                    s.win_rate,
                    s.feasible_share,
                )
            })
            .collect();
        // a: ranks 1, 2, 1.5; b: 2, 1, 1.5; c: 3, 3, 3. The tie on the
        // third instance is a win for both a and b.
        assert_eq!(
            got,
            [
                ("a", 1.5, 2, 2.0 / 3.0, 1.0),
                ("b", 1.5, 2, 2.0 / 3.0, 10.0 / 12.0),
                ("c", 3.0, 0, 0.0, 2.0 / 12.0),
            ]
        );
    }
}
