//! Whale Optimization Algorithm (Mirjalili & Lewis 2016), per ALGORITHMS.md.
//!
//! `a = 2 − 2t/T`; per whale (draw order: r1, r2, p, l, then the random
//! member's index when needed) `A = 2a·r1 − a`, `C = 2·r2` (scalars),
//! `p ~ U(0,1)`, `l ~ U(−1,1)`:
//! - `p < 0.5`, `|A| < 1`: encircle `X* − A·|C·X* − X|`;
//! - `p < 0.5`, `|A| ≥ 1`: search `X_rand − A·|C·X_rand − X|`;
//! - `p ≥ 0.5`: spiral `|X* − X|·e^{b·l}·cos(2πl) + X*`.
//!
//! `X*` is the best-ever position. Resolved ambiguities: one random member
//! per whale (the reference codes re-draw it per dimension), and moves are
//! synchronous: every whale reads the positions of the start of the
//! iteration, then the whole pod is evaluated as one batch (the reference
//! codes update in place).

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::context::Context;
use super::error::OptimError;
use super::init::uniform_population;
use super::population::{argmin, Elite};
use super::solver::Solver;
use super::spec::{NumberParam, ParameterInfo};

/// WOA parameters.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, utoipa::ToSchema)]
#[serde(default, deny_unknown_fields)]
pub struct WoaParams {
    /// Logarithmic spiral shape constant b (Table 1: 1).
    pub spiral_b: f64,
}

impl Default for WoaParams {
    fn default() -> Self {
        WoaParams { spiral_b: 1.0 }
    }
}

const SPIRAL_B: NumberParam = NumberParam {
    name: "spiral_b",
    min: 0.0,
    max: 100.0,
    min_inclusive: false,
    max_inclusive: true,
    description: "Shape constant b of the logarithmic spiral e^(b·l) (paper: 1).",
};

impl WoaParams {
    /// Checks `spiral_b`.
    pub fn validate(&self) -> Result<(), OptimError> {
        SPIRAL_B.check("woa", self.spiral_b)
    }

    /// Catalogue entries.
    pub fn parameters() -> Vec<ParameterInfo> {
        vec![SPIRAL_B.info(WoaParams::default().spiral_b)]
    }
}

/// The WOA solver.
#[derive(Clone, Debug)]
pub struct Woa {
    params: WoaParams,
    population_size: usize,
    positions: Vec<Vec<f64>>,
    leader: Elite,
}

impl Woa {
    /// A pod of `population_size` whales (`>= 2`).
    pub fn new(params: WoaParams, population_size: usize) -> Woa {
        Woa {
            params,
            population_size,
            positions: Vec::new(),
            leader: Elite::new(Vec::new(), f64::INFINITY),
        }
    }
}

impl Solver for Woa {
    fn init(&mut self, ctx: &mut Context<'_>) -> Result<(), OptimError> {
        let n = self.population_size;
        self.positions = uniform_population(ctx.bounds(), n, ctx.rng());
        ctx.seed_population(&mut self.positions);
        let costs = ctx.evaluate_batch(&self.positions);
        let i = argmin(&costs);
        self.leader = Elite::new(self.positions[i].clone(), costs[i]);
        Ok(())
    }

    fn next_iter(&mut self, ctx: &mut Context<'_>) {
        let bounds = ctx.bounds();
        let n = self.positions.len();
        let a = 2.0 - 2.0 * ctx.progress_fraction();
        let b = self.params.spiral_b;
        let rng = ctx.rng();
        let star = &self.leader.position;
        let mut next = Vec::with_capacity(n);
        for x in &self.positions {
            let r1 = rng.random::<f64>();
            let r2 = rng.random::<f64>();
            let big_a = 2.0 * a * r1 - a;
            let c = 2.0 * r2;
            let p = rng.random::<f64>();
            let l = 2.0 * rng.random::<f64>() - 1.0;
            let mut y: Vec<f64> = if p < 0.5 {
                let target = if big_a.abs() < 1.0 {
                    star
                } else {
                    &self.positions[rng.random_range(0..n)]
                };
                target
                    .iter()
                    .zip(x)
                    .map(|(&t, &v)| t - big_a * (c * t - v).abs())
                    .collect()
            } else {
                let spiral = (b * l).exp() * (std::f64::consts::TAU * l).cos();
                star.iter()
                    .zip(x)
                    .map(|(&s, &v)| (s - v).abs() * spiral + s)
                    .collect()
            };
            bounds.clip(&mut y);
            next.push(y);
        }
        let costs = ctx.evaluate_batch(&next);
        let i = argmin(&costs);
        self.leader.offer(&next[i], costs[i]);
        self.positions = next;
    }

    fn best(&self) -> (&[f64], f64) {
        (&self.leader.position, self.leader.cost)
    }
}
