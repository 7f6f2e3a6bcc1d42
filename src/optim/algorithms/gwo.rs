//! Grey Wolf Optimizer (Mirjalili, Mirjalili & Lewis 2014), canonical form.
//!
//! α, β, δ are the leaders, updated as [`LeaderUpdate`] says: by default
//! the three best positions ever seen (distinct entries of a best-three
//! list; a newcomer must be strictly better to enter and demotes the
//! leaders below it), or, as in Mirjalili's `GWO.m`, one slot overwritten
//! without demotion. Both start from the three best initial wolves. With
//! `a = 2 − 2t/T`, every wolf moves per dimension to the mean of
//! `X_p − A·|C·X_p − X|` over p ∈ {α, β, δ}, `A = 2a·r1 − a`, `C = 2·r2`
//! (draw order per dimension: r1, r2 for α, then β, then δ). The whole
//! pack is clipped and evaluated as one batch, then the leaders are
//! updated. No greedy selection: wolves always take their new positions.

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::Algorithm;
use crate::optim::core::{
    choice_info, order_by_cost, uniform_population, BufferShape, Context, Elite, OptimError,
    ParameterInfo, Solver,
};

/// GWO has no preset parameters (Table 1); its one switch chooses between
/// two readings of the leader update.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq, utoipa::ToSchema)]
#[serde(default, deny_unknown_fields)]
pub struct GwoParams {
    /// Leader update.
    #[schema(inline)]
    pub leader_update: LeaderUpdate,
}

/// How a newly evaluated wolf enters the leaders α, β, δ. Default `demote`:
/// they are the three best positions ever seen; a wolf better than a leader
/// takes its rank and the leaders below move down one (the old α becomes
/// β). `replace`: Mirjalili's GWO.m, `if fitness < Alpha_score` replace α,
/// else if between α and β replace β, else if between β and δ replace δ,
/// each comparison strict; the replaced leader is dropped, not demoted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum LeaderUpdate {
    /// Best three ever; a newcomer demotes the leaders below it.
    #[default]
    Demote,
    /// GWO.m: the newcomer overwrites one leader, nobody is demoted.
    Replace,
}

impl LeaderUpdate {
    /// Every variant, the default first.
    pub const ALL: [LeaderUpdate; 2] = [LeaderUpdate::Demote, LeaderUpdate::Replace];
}

impl Algorithm for GwoParams {
    const NAME: &'static str = "gwo";
    const SUMMARY: &'static str = "Grey Wolf Optimizer.";
    const TITLE: &'static str = "Grey Wolf Optimizer (GWO)";
    const REFERENCE: &'static str =
        "Mirjalili, Mirjalili & Lewis, Advances in Engineering Software 69:46-61, 2014";

    fn parameters() -> Vec<ParameterInfo> {
        vec![choice_info(
            "leader_update",
            GwoParams::default().leader_update,
            &LeaderUpdate::ALL,
            "How a newly evaluated wolf enters alpha, beta, delta: `demote` (default) keeps \
             the three best ever, a newcomer pushes the leaders below it down one; `replace` \
             overwrites only the slot it beats (strictly, alpha first) and drops the old \
             leader, as Mirjalili's GWO.m.",
        )]
    }

    /// Always valid.
    fn validate(&self) -> Result<(), OptimError> {
        Ok(())
    }

    fn min_population(&self) -> usize {
        // Three distinct leaders.
        3
    }

    fn solver(&self, population: usize) -> Result<Box<dyn Solver>, OptimError> {
        Ok(Box::new(Gwo::new(self.clone(), population)))
    }

    fn state_bytes(&self, shape: &BufferShape) -> u128 {
        // One population moved in place, its costs and (at init) the order
        // that picks the three leaders.
        shape.populations_and_scalars(1, 2)
    }
}

/// The GWO solver.
#[derive(Clone, Debug)]
pub struct Gwo {
    params: GwoParams,
    population_size: usize,
    positions: Vec<Vec<f64>>,
    /// α, β, δ in that order.
    leaders: Vec<Elite>,
}

impl Gwo {
    /// A pack of `population_size` wolves (`>= 3`).
    pub fn new(params: GwoParams, population_size: usize) -> Gwo {
        Gwo {
            params,
            population_size,
            positions: Vec::new(),
            leaders: Vec::new(),
        }
    }

    /// Offers `(x, cost)` to the leaders as `leader_update` says.
    fn offer(&mut self, x: &[f64], cost: f64) {
        match self.params.leader_update {
            LeaderUpdate::Demote => {
                if let Some(rank) = self.leaders.iter().position(|l| cost < l.cost) {
                    self.leaders.pop();
                    self.leaders.insert(rank, Elite::new(x.to_vec(), cost));
                }
            }
            LeaderUpdate::Replace => {
                // GWO.m's three tests; at most one holds, as each leaves
                // `cost` equal to the score it set.
                let slot = match self.leaders.as_slice() {
                    [alpha, ..] if cost < alpha.cost => Some(0),
                    [alpha, beta, ..] if cost > alpha.cost && cost < beta.cost => Some(1),
                    [alpha, beta, delta]
                        if cost > alpha.cost && cost > beta.cost && cost < delta.cost =>
                    {
                        Some(2)
                    }
                    _ => None,
                };
                if let Some(slot) = slot {
                    self.leaders[slot] = Elite::new(x.to_vec(), cost);
                }
            }
        }
    }
}

impl Solver for Gwo {
    fn init(&mut self, ctx: &mut Context<'_>) -> Result<(), OptimError> {
        let n = self.population_size;
        self.positions = uniform_population(ctx.bounds(), n, ctx.rng());
        ctx.seed_population(&mut self.positions);
        let costs = ctx.evaluate_batch(&self.positions);
        self.leaders = order_by_cost(&costs)
            .into_iter()
            .take(3)
            .map(|i| Elite::new(self.positions[i].clone(), costs[i]))
            .collect();
        Ok(())
    }

    fn next_iter(&mut self, ctx: &mut Context<'_>) {
        let bounds = ctx.bounds();
        let a = 2.0 - 2.0 * ctx.progress_fraction();
        let rng = ctx.rng();
        for x in &mut self.positions {
            for (d, v) in x.iter_mut().enumerate() {
                let mut sum = 0.0;
                for leader in &self.leaders {
                    let r1 = rng.random::<f64>();
                    let r2 = rng.random::<f64>();
                    let big_a = 2.0 * a * r1 - a;
                    let c = 2.0 * r2;
                    let xp = leader.position[d];
                    sum += xp - big_a * (c * xp - *v).abs();
                }
                *v = sum / 3.0;
            }
            bounds.clip(x);
        }
        let costs = ctx.evaluate_batch(&self.positions);
        let positions = std::mem::take(&mut self.positions);
        for (x, &c) in positions.iter().zip(&costs) {
            self.offer(x, c);
        }
        self.positions = positions;
    }

    fn best(&self) -> (&[f64], f64) {
        match self.leaders.first() {
            Some(alpha) => (&alpha.position, alpha.cost),
            None => (&[], f64::INFINITY),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The leaders after offering wolves of the given costs in turn to
    /// α, β, δ = 10, 20, 30: their costs, and which wolf each is (`None`:
    /// an initial leader; `Some(k)`: the k-th offered).
    fn leaders_after(update: LeaderUpdate, costs: &[f64]) -> Vec<(f64, Option<usize>)> {
        let mut gwo = Gwo::new(
            GwoParams {
                leader_update: update,
            },
            3,
        );
        gwo.leaders = [10.0, 20.0, 30.0]
            .iter()
            .map(|&c| Elite::new(vec![-1.0], c))
            .collect();
        for (k, &c) in costs.iter().enumerate() {
            gwo.offer(&[k as f64], c);
        }
        gwo.leaders
            .iter()
            .map(|l| {
                (
                    l.cost,
                    (l.position[0] >= 0.0).then_some(l.position[0] as usize),
                )
            })
            .collect()
    }

    fn costs(leaders: Vec<(f64, Option<usize>)>) -> Vec<f64> {
        leaders.into_iter().map(|(c, _)| c).collect()
    }

    #[test]
    fn demote_keeps_the_best_three_ever() {
        // 5 → (5, 10, 20); 15 → (5, 10, 15); 1 → (1, 5, 10).
        let demote = LeaderUpdate::Demote;
        assert_eq!(costs(leaders_after(demote, &[5.0])), vec![5.0, 10.0, 20.0]);
        assert_eq!(
            leaders_after(demote, &[5.0, 15.0, 1.0]),
            vec![(1.0, Some(2)), (5.0, Some(0)), (10.0, None)]
        );
        // A tie enters below the leader it ties (strictly better only).
        assert_eq!(
            leaders_after(demote, &[10.0]),
            vec![(10.0, None), (10.0, Some(0)), (20.0, None)]
        );
    }

    #[test]
    fn replace_overwrites_one_leader_as_gwo_m() {
        // 5 → α (5, 20, 30); 15 → β (5, 15, 30); 1 → α (1, 15, 30).
        let replace = LeaderUpdate::Replace;
        assert_eq!(costs(leaders_after(replace, &[5.0])), vec![5.0, 20.0, 30.0]);
        assert_eq!(
            costs(leaders_after(replace, &[5.0, 15.0])),
            vec![5.0, 15.0, 30.0]
        );
        assert_eq!(
            leaders_after(replace, &[5.0, 15.0, 1.0]),
            vec![(1.0, Some(2)), (15.0, Some(1)), (30.0, None)]
        );
        // 25 → δ; a tie with any leader, or worse than δ, changes nothing.
        assert_eq!(
            leaders_after(replace, &[25.0]),
            vec![(10.0, None), (20.0, None), (25.0, Some(0))]
        );
        assert_eq!(
            leaders_after(replace, &[10.0, 20.0, 30.0, 40.0]),
            vec![(10.0, None), (20.0, None), (30.0, None)]
        );
    }
}
