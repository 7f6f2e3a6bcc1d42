//! Mountaineering Team-Based Optimization (Faridmehr et al., 2023), the
//! seed paper's "QSMA", written once as an engine whose strategy switches
//! also give NQSMA (see [`super::nqsma`]).
//!
//! Per iteration: `mean` = population mean (frozen for the sweep),
//! `leader` = best member, `worst` = last member of the population as
//! sorted at the end of the previous iteration. For each member i (teammate
//! j = i+1, cyclic) draw `L = 0.25+0.25·rand`, `A = 0.75+0.25·rand`,
//! `M = 0.75+0.25·rand`, then the cascade (each test a fresh `rand`):
//! 1. `rand < L`: coordinated climbing `x_i + r1⊙(x_j − x_i) + r2⊙(leader − x_j)`;
//! 2. else `rand < A`: avalanche `x_i + r3⊙(x_i − worst)`
//!    (NQSMA: sine-cosine move around the leader);
//! 3. else `rand < M`: defence `x_i + r4⊙(mean − x_i)`;
//! 4. else: replacement `U(lb, ub)` (NQSMA: Gaussian mutation).
//!
//! The candidate is clipped and evaluated; greedy in place: it replaces
//! member i if strictly better, and the leader at once if it beats it.
//! The sweep is sequential (phase 1 reads the current x_j), so members are
//! evaluated one at a time. After the sweep the population is sorted.
//!
//! Resolved ambiguities:
//! - The population is also sorted after initialisation, so that `worst` in
//!   the first iteration really is the worst member (the authors' MATLAB
//!   code uses the unsorted last member there).
//! - `worst` is read live as the last member; it only changes when that
//!   member itself is processed, where the avalanche step is then zero
//!   (exactly as in the MATLAB code).
//! - Random vectors are drawn per dimension, interleaved (`r1_d, r2_d`).

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use super::Algorithm;
use crate::optim::core::{
    refraction_opposite, sel0_population, uniform_population, Bounds, BufferShape, Context, Elite,
    OptimError, ParameterInfo, Population, Sel0Orbit, Solver,
};

/// MTBO has no tunable constants besides population and iterations; the
/// empty struct keeps the request schema uniform (`{"name": "mtbo"}`).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq, utoipa::ToSchema)]
#[serde(default, deny_unknown_fields)]
pub struct MtboParams {}

impl Algorithm for MtboParams {
    const NAME: &'static str = "mtbo";
    const SUMMARY: &'static str = "Mountaineering Team-Based Optimization (the paper's \"QSMA\").";
    const TITLE: &'static str = "Mountaineering Team-Based Optimization (MTBO, the paper's QSMA)";
    const REFERENCE: &'static str =
        "Faridmehr, Nehdi, Faraji Davoudkhani, Poolad, Mathematics 11(5):1273, 2023";

    /// No parameters.
    fn parameters() -> Vec<ParameterInfo> {
        Vec::new()
    }

    /// Always valid.
    fn validate(&self) -> Result<(), OptimError> {
        Ok(())
    }

    fn min_population(&self) -> usize {
        // Phase 1 pairs each member with a different teammate.
        2
    }

    fn solver(&self, population: usize) -> Result<Box<dyn Solver>, OptimError> {
        Ok(Box::new(MtboEngine::new(self.strategies(), population)))
    }

    fn state_bytes(&self, shape: &BufferShape) -> u128 {
        MtboEngine::state_bytes(shape, 1)
    }
}

impl MtboParams {
    /// Plain MTBO: uniform start, avalanche, random restart.
    pub fn strategies(&self) -> Strategies {
        Strategies::MTBO
    }
}

/// How the initial population is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Initialisation {
    /// Uniform in the box.
    Uniform,
    /// Guarded SEL0 chaotic map with parameter `alpha`.
    Chaotic {
        /// Map parameter in (0, 1).
        alpha: f64,
        /// Which way the map runs through the population.
        orbit: Sel0Orbit,
    },
}

/// The disaster-threat phase (phase 2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DisasterPhase {
    /// MTBO's avalanche: `x + r⊙(x − worst)`.
    Avalanche,
    /// NQSMA's sine-cosine move (SCA conventions): per dimension
    /// `x + r1·sin(r2)·|r3·leader − x|` if `r4 < threshold`, else with cos;
    /// `r1 = 2(1 − t/T)`, `r2 ~ U(0, 2π)`, `r3 ~ U(0, 2)`, `r4 ~ U(0, 1)`.
    SineCosine {
        /// Probability of the sine branch.
        threshold: f64,
    },
}

/// The member-replacement phase (phase 4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReplacementPhase {
    /// MTBO's random restart `U(lb, ub)`.
    Restart,
    /// NQSMA's Gaussian mutation `x ⊙ (1 + N(0, σ))` per dimension.
    GaussianMutation {
        /// Standard deviation σ.
        sigma: f64,
    },
}

/// The engine's strategy switches. MTBO is [`Strategies::MTBO`]; NQSMA
/// switches any subset of its four changes on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Strategies {
    /// Initial population.
    pub initialisation: Initialisation,
    /// Refraction opposition-based learning coefficient `k`, if enabled:
    /// evaluate the N initial members and their N opposites, keep the best N.
    pub opposition: Option<f64>,
    /// Phase 2.
    pub disaster: DisasterPhase,
    /// Phase 4.
    pub replacement: ReplacementPhase,
}

impl Strategies {
    /// Plain MTBO.
    pub const MTBO: Strategies = Strategies {
        initialisation: Initialisation::Uniform,
        opposition: None,
        disaster: DisasterPhase::Avalanche,
        replacement: ReplacementPhase::Restart,
    };
}

/// The MTBO / NQSMA solver.
#[derive(Clone, Debug)]
pub struct MtboEngine {
    strategies: Strategies,
    population_size: usize,
    population: Population,
    leader: Elite,
}

impl MtboEngine {
    /// Peak bytes of an engine whose initialisation sorts `k` × N members
    /// (k = 2 with refraction opposition): the population and, per
    /// iteration, the sort's order, new buffer and costs
    /// (`Population::sort_by_cost`), the mean and one candidate.
    pub(super) fn state_bytes(shape: &BufferShape, k: u128) -> u128 {
        shape.populations_and_scalars(k, 5 * k)
    }

    /// An engine for `population_size` members (initialised by `init`).
    pub fn new(strategies: Strategies, population_size: usize) -> MtboEngine {
        MtboEngine {
            strategies,
            population_size,
            population: Population::default(),
            leader: Elite::new(Vec::new(), f64::INFINITY),
        }
    }

    /// The current population (sorted by cost after every iteration).
    #[cfg(test)]
    pub fn population(&self) -> &Population {
        &self.population
    }

    /// Writes member i's candidate into `out` (unclipped).
    fn propose(
        &self,
        i: usize,
        rng: &mut ChaCha8Rng,
        bounds: &Bounds,
        mean: &[f64],
        sca_r1: f64,
        out: &mut [f64],
    ) {
        let n = self.population.len();
        let xi = &self.population.positions[i];
        let li = 0.25 + 0.25 * rng.random::<f64>();
        let ai = 0.75 + 0.25 * rng.random::<f64>();
        let mi = 0.75 + 0.25 * rng.random::<f64>();
        if rng.random::<f64>() < li {
            // Phase 1: coordinated climbing with teammate j and the leader.
            let xj = &self.population.positions[(i + 1) % n];
            let leader = &self.leader.position;
            for d in 0..out.len() {
                let r1 = rng.random::<f64>();
                let r2 = rng.random::<f64>();
                out[d] = xi[d] + r1 * (xj[d] - xi[d]) + r2 * (leader[d] - xj[d]);
            }
        } else if rng.random::<f64>() < ai {
            // Phase 2: disaster threat.
            match self.strategies.disaster {
                DisasterPhase::Avalanche => {
                    let worst = &self.population.positions[n - 1];
                    for d in 0..out.len() {
                        let r3 = rng.random::<f64>();
                        out[d] = xi[d] + r3 * (xi[d] - worst[d]);
                    }
                }
                DisasterPhase::SineCosine { threshold } => {
                    let leader = &self.leader.position;
                    for d in 0..out.len() {
                        let r2 = std::f64::consts::TAU * rng.random::<f64>();
                        let r3 = 2.0 * rng.random::<f64>();
                        let r4 = rng.random::<f64>();
                        let wave = if r4 < threshold { r2.sin() } else { r2.cos() };
                        out[d] = xi[d] + sca_r1 * wave * (r3 * leader[d] - xi[d]).abs();
                    }
                }
            }
        } else if rng.random::<f64>() < mi {
            // Phase 3: coordinated defence towards the frozen mean.
            for d in 0..out.len() {
                let r4 = rng.random::<f64>();
                out[d] = xi[d] + r4 * (mean[d] - xi[d]);
            }
        } else {
            // Phase 4: member replacement.
            match self.strategies.replacement {
                ReplacementPhase::Restart => out.copy_from_slice(&bounds.uniform(rng)),
                ReplacementPhase::GaussianMutation { sigma } => {
                    for d in 0..out.len() {
                        let g: f64 = rng.sample(StandardNormal);
                        out[d] = xi[d] * (1.0 + sigma * g);
                    }
                }
            }
        }
    }
}

impl Solver for MtboEngine {
    fn init(&mut self, ctx: &mut Context<'_>) -> Result<(), OptimError> {
        let n = self.population_size;
        let bounds = ctx.bounds();
        let mut positions = match self.strategies.initialisation {
            Initialisation::Uniform => uniform_population(bounds, n, ctx.rng()),
            Initialisation::Chaotic { alpha, orbit } => {
                sel0_population(bounds, n, alpha, orbit, ctx.rng())
            }
        };
        // Seeds take the place of the first members; opposition then
        // applies to the whole initial set, as the paper defines it.
        ctx.seed_population(&mut positions);
        if let Some(k) = self.strategies.opposition {
            let opposite: Vec<Vec<f64>> = positions
                .iter()
                .map(|x| refraction_opposite(bounds, x, k))
                .collect();
            positions.extend(opposite);
        }
        let costs = ctx.evaluate_batch(&positions);
        let mut population = Population::new(positions, costs);
        // Stable sort: on ties the original members precede their opposites.
        population.sort_by_cost();
        population.truncate(n);
        self.leader = Elite::best_of(&population);
        self.population = population;
        Ok(())
    }

    fn next_iter(&mut self, ctx: &mut Context<'_>) {
        let bounds = ctx.bounds();
        let mean = self.population.mean();
        self.leader = Elite::best_of(&self.population);
        let sca_r1 = 2.0 * (1.0 - ctx.progress_fraction());
        let mut candidate = vec![0.0; bounds.dimension()];
        for i in 0..self.population.len() {
            self.propose(i, ctx.rng(), bounds, &mean, sca_r1, &mut candidate);
            bounds.clip(&mut candidate);
            // Only `cost < costs[i]` decides, so a lower bound that already
            // loses is as good as the cost (Problem::evaluate_below).
            let cost = ctx.evaluate_below(&candidate, self.population.costs[i]);
            if cost < self.population.costs[i] {
                self.population.positions[i].copy_from_slice(&candidate);
                self.population.costs[i] = cost;
                self.leader.offer(&candidate, cost);
            }
        }
        self.population.sort_by_cost();
    }

    fn best(&self) -> (&[f64], f64) {
        (&self.leader.position, self.leader.cost)
    }
}
