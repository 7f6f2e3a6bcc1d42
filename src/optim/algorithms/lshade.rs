//! L-SHADE (Tanabe & Fukunaga, CEC 2014): differential evolution with
//! current-to-pbest/1 mutation, an external archive, success-history
//! adaptation of F and CR, and linear population size reduction.
//!
//! The initial population is the budget's population N_init; it shrinks
//! linearly to `min_population` over the run's progress: the evaluations
//! used of an evaluation cap, as in the paper, or else the iterations done. Out-of-box mutants are repaired to the
//! midpoint between the parent and the violated bound, as in SHADE.
//! Success weights use |Δf|; improvements from +∞ parents share the weight
//! equally among themselves so that no weight becomes NaN.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Cauchy, Distribution, Normal};
use serde::{Deserialize, Serialize};

use super::Algorithm;
use crate::optim::core::{
    order_by_cost, uniform_population, BufferShape, Context, Elite, NumberParam, OptimError,
    ParameterInfo, Solver,
};

/// L-SHADE parameters (defaults from the paper).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, utoipa::ToSchema)]
#[serde(default, deny_unknown_fields)]
pub struct LshadeParams {
    /// Share of the population that forms the p-best pool (0.11).
    pub p_best: f64,
    /// Archive size as a multiple of the population (2.6).
    pub archive_rate: f64,
    /// Entries of the success-history memory (6).
    pub memory_size: f64,
    /// Population at the end of the run (4).
    pub min_population: f64,
}

impl Default for LshadeParams {
    fn default() -> Self {
        LshadeParams {
            p_best: 0.11,
            archive_rate: 2.6,
            memory_size: 6.0,
            min_population: 4.0,
        }
    }
}

const P_BEST: NumberParam = NumberParam {
    name: "p_best",
    min: 0.0,
    max: 1.0,
    min_inclusive: false,
    max_inclusive: true,
    description: "Share of the population in the p-best pool (0.11).",
};
const ARCHIVE_RATE: NumberParam = NumberParam {
    name: "archive_rate",
    min: 0.0,
    max: 10.0,
    min_inclusive: true,
    max_inclusive: true,
    description: "Archive size as a multiple of the population (2.6).",
};
const MEMORY_SIZE: NumberParam = NumberParam {
    name: "memory_size",
    min: 1.0,
    max: 100.0,
    min_inclusive: true,
    max_inclusive: true,
    description: "Entries of the success-history memory for F and CR (6).",
};
const MIN_POPULATION: NumberParam = NumberParam {
    name: "min_population",
    min: 4.0,
    max: 1e6,
    min_inclusive: true,
    max_inclusive: true,
    description: "Population after the last iteration of the linear reduction (4).",
};

impl Algorithm for LshadeParams {
    const NAME: &'static str = "lshade";
    const SUMMARY: &'static str = "Success-history DE with linear population reduction.";
    const TITLE: &'static str =
        "L-SHADE (success-history DE with linear population size reduction)";
    const REFERENCE: &'static str = "Tanabe & Fukunaga, IEEE CEC 2014, 1658-1665";

    fn parameters() -> Vec<ParameterInfo> {
        let d = LshadeParams::default();
        vec![
            P_BEST.info(d.p_best),
            ARCHIVE_RATE.info(d.archive_rate),
            MEMORY_SIZE.info(d.memory_size),
            MIN_POPULATION.info(d.min_population),
        ]
    }

    fn validate(&self) -> Result<(), OptimError> {
        P_BEST.check(Self::NAME, self.p_best)?;
        ARCHIVE_RATE.check(Self::NAME, self.archive_rate)?;
        MEMORY_SIZE.check(Self::NAME, self.memory_size)?;
        MIN_POPULATION.check(Self::NAME, self.min_population)
    }

    fn min_population(&self) -> usize {
        // Mutation needs four distinct members; never below min_population.
        (self.min_population.round() as usize).max(4)
    }

    fn solver(&self, population: usize) -> Result<Box<dyn Solver>, OptimError> {
        Ok(Box::new(Lshade::new(self.clone(), population)))
    }

    fn state_bytes(&self, shape: &BufferShape) -> u128 {
        let n = shape.members();
        // Positions, trials, and the archive (`archive_rate` × N after the
        // last trim, plus up to N parents moved in by this iteration's
        // successes), and, when the population shrinks, the kept members
        // cloned before the old population goes; F/CR settings, trial
        // costs, orders and success lists per member.
        let archive = (self.archive_rate * shape.population() as f64).ceil() as u128 + n;
        (3 * n + archive)
            .saturating_mul(shape.position())
            .saturating_add(shape.scalars(9 * n))
    }
}

/// The L-SHADE solver state.
#[derive(Clone, Debug)]
pub struct Lshade {
    params: LshadeParams,
    initial_size: usize,
    positions: Vec<Vec<f64>>,
    costs: Vec<f64>,
    archive: Vec<Vec<f64>>,
    /// Success-history means of F and CR; `None` is CR's terminal value ⊥.
    memory_f: Vec<f64>,
    memory_cr: Vec<Option<f64>>,
    memory_next: usize,
    best: Elite,
}

impl Lshade {
    pub fn new(params: LshadeParams, population: usize) -> Lshade {
        Lshade {
            params,
            initial_size: population,
            positions: Vec::new(),
            costs: Vec::new(),
            archive: Vec::new(),
            memory_f: Vec::new(),
            memory_cr: Vec::new(),
            memory_next: 0,
            best: Elite::new(Vec::new(), f64::INFINITY),
        }
    }

    /// F ~ Cauchy(m, 0.1), redrawn while ≤ 0, truncated to 1.
    fn draw_f(rng: &mut ChaCha8Rng, m: f64) -> f64 {
        let cauchy = Cauchy::new(m, 0.1).unwrap_or_else(|_| unreachable!("scale 0.1 is valid"));
        for _ in 0..100 {
            let f = cauchy.sample(rng);
            if f > 0.0 {
                return f.min(1.0);
            }
        }
        // A memory mean far below zero: fall back to a small step.
        0.01
    }

    /// CR ~ N(m, 0.1) clipped to [0, 1]; 0 once the memory holds ⊥.
    fn draw_cr(rng: &mut ChaCha8Rng, m: Option<f64>) -> f64 {
        match m {
            None => 0.0,
            Some(m) => {
                let normal = Normal::new(m, 0.1).unwrap_or_else(|_| unreachable!("σ 0.1 is valid"));
                normal.sample(rng).clamp(0.0, 1.0)
            }
        }
    }

    /// Weighted Lehmer mean Σ w s² / Σ w s.
    fn lehmer(values: &[f64], weights: &[f64]) -> f64 {
        let num: f64 = values.iter().zip(weights).map(|(v, w)| w * v * v).sum();
        let den: f64 = values.iter().zip(weights).map(|(v, w)| w * v).sum();
        if den > 0.0 {
            num / den
        } else {
            0.0
        }
    }

    /// Improvement weights |Δf| / Σ|Δf|, with infinite improvements sharing
    /// all the weight equally.
    fn success_weights(deltas: &[f64]) -> Vec<f64> {
        let infinite = deltas.iter().filter(|d| !d.is_finite()).count();
        if infinite > 0 {
            return deltas
                .iter()
                .map(|d| {
                    if d.is_finite() {
                        0.0
                    } else {
                        1.0 / infinite as f64
                    }
                })
                .collect();
        }
        let sum: f64 = deltas.iter().sum();
        if sum > 0.0 {
            deltas.iter().map(|d| d / sum).collect()
        } else {
            vec![1.0 / deltas.len() as f64; deltas.len()]
        }
    }

    fn target_size(&self, progress: f64) -> usize {
        let min = self.params.min_population.round() as usize;
        let n0 = self.initial_size as f64;
        let n = (n0 + (min as f64 - n0) * progress).round() as usize;
        n.clamp(min.min(self.initial_size), self.initial_size)
    }
}

impl Solver for Lshade {
    fn init(&mut self, ctx: &mut Context<'_>) -> Result<(), OptimError> {
        self.positions = uniform_population(ctx.bounds(), self.initial_size, ctx.rng());
        ctx.seed_population(&mut self.positions);
        self.costs = ctx.evaluate_batch(&self.positions);
        let order = order_by_cost(&self.costs);
        self.best = Elite::new(self.positions[order[0]].clone(), self.costs[order[0]]);
        let h = self.params.memory_size.round() as usize;
        self.memory_f = vec![0.5; h];
        self.memory_cr = vec![Some(0.5); h];
        self.memory_next = 0;
        self.archive.clear();
        Ok(())
    }

    fn next_iter(&mut self, ctx: &mut Context<'_>) {
        let bounds = ctx.bounds();
        let (lower, upper) = (bounds.lower(), bounds.upper());
        let n = self.positions.len();
        let dim = bounds.dimension();
        let order = order_by_cost(&self.costs);
        let pool = ((self.params.p_best * n as f64).round() as usize).clamp(2, n);
        let h = self.memory_f.len();
        let rng = ctx.rng();

        let mut trials = Vec::with_capacity(n);
        let mut settings = Vec::with_capacity(n);
        for i in 0..n {
            let r = rng.random_range(0..h);
            let f = Self::draw_f(rng, self.memory_f[r]);
            let cr = Self::draw_cr(rng, self.memory_cr[r]);
            let pbest = &self.positions[order[rng.random_range(0..pool)]];
            let r1 = loop {
                let k = rng.random_range(0..n);
                if k != i {
                    break k;
                }
            };
            let union = n + self.archive.len();
            let r2 = loop {
                let k = rng.random_range(0..union);
                if k != i && k != r1 {
                    break k;
                }
            };
            let x2 = if r2 < n {
                &self.positions[r2]
            } else {
                &self.archive[r2 - n]
            };
            let (x, x1) = (&self.positions[i], &self.positions[r1]);
            let j_rand = rng.random_range(0..dim);
            let trial: Vec<f64> = (0..dim)
                .map(|j| {
                    if j == j_rand || rng.random::<f64>() < cr {
                        let v = x[j] + f * (pbest[j] - x[j]) + f * (x1[j] - x2[j]);
                        if v < lower[j] {
                            0.5 * (lower[j] + x[j])
                        } else if v > upper[j] {
                            0.5 * (upper[j] + x[j])
                        } else {
                            v
                        }
                    } else {
                        x[j]
                    }
                })
                .collect();
            trials.push(trial);
            settings.push((f, cr));
        }

        let trial_costs = ctx.evaluate_batch(&trials);
        let (mut s_f, mut s_cr, mut deltas) = (Vec::new(), Vec::new(), Vec::new());
        for (i, trial) in trials.into_iter().enumerate() {
            let cost = trial_costs[i];
            if cost <= self.costs[i] {
                if cost < self.costs[i] {
                    s_f.push(settings[i].0);
                    s_cr.push(settings[i].1);
                    deltas.push(self.costs[i] - cost);
                    self.archive
                        .push(std::mem::replace(&mut self.positions[i], trial));
                } else {
                    self.positions[i] = trial;
                }
                self.costs[i] = cost;
                self.best.offer(&self.positions[i], cost);
            }
        }

        if !s_f.is_empty() {
            let w = Self::success_weights(&deltas);
            self.memory_f[self.memory_next] = Self::lehmer(&s_f, &w);
            let cr_max = s_cr.iter().copied().fold(0.0, f64::max);
            self.memory_cr[self.memory_next] = match self.memory_cr[self.memory_next] {
                Some(_) if cr_max > 0.0 => Some(Self::lehmer(&s_cr, &w)),
                _ => None,
            };
            self.memory_next = (self.memory_next + 1) % h;
        }

        // Linear population size reduction: drop the worst. Progress now
        // counts this iteration's evaluations (or the iteration itself).
        let by_iterations = (ctx.iteration() + 1) as f64 / ctx.max_iterations().max(1) as f64;
        let target = self.target_size(ctx.progress_fraction().max(by_iterations).min(1.0));
        if target < self.positions.len() {
            let keep = order_by_cost(&self.costs);
            let keep = &keep[..target];
            self.positions = keep.iter().map(|&k| self.positions[k].clone()).collect();
            self.costs = keep.iter().map(|&k| self.costs[k]).collect();
        }
        let archive_cap = (self.params.archive_rate * self.positions.len() as f64).round() as usize;
        while self.archive.len() > archive_cap {
            let k = ctx.rng().random_range(0..self.archive.len());
            self.archive.swap_remove(k);
        }
    }

    fn best(&self) -> (&[f64], f64) {
        (&self.best.position, self.best.cost)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::{run_solver, Budget, NoObserver, Problem, Rastrigin, Rosenbrock};

    fn solve(problem: &dyn Problem, n: usize, iterations: usize, seed: u64) -> (f64, u64) {
        let mut solver = Lshade::new(LshadeParams::default(), n);
        let out = run_solver(
            problem,
            &mut solver,
            &Budget::new(n, iterations),
            seed,
            Vec::new(),
            &mut NoObserver,
        )
        .unwrap();
        (out.best_cost, out.evaluations)
    }

    #[test]
    fn rosenbrock_and_rastrigin_reach_their_optima_in_10d() {
        let rosen = Rosenbrock::new(10).unwrap();
        let rastrigin = Rastrigin::new(10).unwrap().shifted(vec![0.7; 10]).unwrap();
        for seed in 0..3 {
            let (r, _) = solve(&rosen, 180, 1000, seed);
            assert!(r < 1e-6, "rosenbrock seed {seed}: {r}");
            let (q, evals) = solve(&rastrigin, 180, 1000, seed);
            assert!(q < 1e-6, "rastrigin seed {seed}: {q}");
            // The population shrinks, so fewer than N·(T+1) evaluations are used.
            assert!(evals < 180 * 1001 * 6 / 10, "{evals}");
        }
    }

    #[test]
    fn success_weights_never_produce_nan() {
        let w = Lshade::success_weights(&[f64::INFINITY, 2.0, f64::INFINITY]);
        assert_eq!(w, vec![0.5, 0.0, 0.5]);
        let w = Lshade::success_weights(&[1.0, 3.0]);
        assert_eq!(w, vec![0.25, 0.75]);
    }
}
