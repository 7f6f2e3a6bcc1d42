//! Grey Wolf Optimizer (Mirjalili, Mirjalili & Lewis 2014), canonical form.
//!
//! α, β, δ are the three best positions ever seen (distinct entries of a
//! best-three list; a newcomer must be strictly better to enter). With
//! `a = 2 − 2t/T`, every wolf moves per dimension to the mean of
//! `X_p − A·|C·X_p − X|` over p ∈ {α, β, δ}, `A = 2a·r1 − a`, `C = 2·r2`
//! (draw order per dimension: r1, r2 for α, then β, then δ). The whole
//! pack is clipped and evaluated as one batch, then the leaders are
//! updated. No greedy selection: wolves always take their new positions.

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::context::Context;
use super::error::OptimError;
use super::init::uniform_population;
use super::population::{order_by_cost, Elite};
use super::solver::Solver;
use super::spec::ParameterInfo;

/// GWO has no preset parameters (Table 1).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq, utoipa::ToSchema)]
#[serde(default, deny_unknown_fields)]
pub struct GwoParams {}

impl GwoParams {
    /// Always valid.
    pub fn validate(&self) -> Result<(), OptimError> {
        Ok(())
    }

    /// No parameters.
    pub fn parameters() -> Vec<ParameterInfo> {
        Vec::new()
    }
}

/// The GWO solver.
#[derive(Clone, Debug)]
pub struct Gwo {
    population_size: usize,
    positions: Vec<Vec<f64>>,
    /// α, β, δ in that order.
    leaders: Vec<Elite>,
}

impl Gwo {
    /// A pack of `population_size` wolves (`>= 3`).
    pub fn new(population_size: usize) -> Gwo {
        Gwo {
            population_size,
            positions: Vec::new(),
            leaders: Vec::new(),
        }
    }

    /// Inserts `(x, cost)` into the best-three list if it beats one of them.
    fn offer(&mut self, x: &[f64], cost: f64) {
        if let Some(rank) = self.leaders.iter().position(|l| cost < l.cost) {
            self.leaders.pop();
            self.leaders.insert(rank, Elite::new(x.to_vec(), cost));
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
