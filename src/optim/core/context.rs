//! What a solver sees of the run: the problem, the RNG, the clock and the
//! evaluation counter.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::problem::{Bounds, Problem};

/// The run state handed to a [`Solver`](super::Solver) by the executor.
///
/// All randomness comes from the one seeded [`ChaCha8Rng`], drawn
/// sequentially; objective evaluations (the only parallel part) use no
/// randomness, so a run is bit-identical on any number of threads.
pub struct Context<'a> {
    problem: &'a dyn Problem,
    rng: ChaCha8Rng,
    iteration: usize,
    max_iterations: usize,
    max_evaluations: Option<u64>,
    evaluations: u64,
    seeds: Vec<Vec<f64>>,
}

/// `NaN` costs are treated as the worst possible cost.
fn sanitize(cost: f64) -> f64 {
    if cost.is_nan() {
        f64::INFINITY
    } else {
        cost
    }
}

impl<'a> Context<'a> {
    /// A fresh context: RNG seeded with `ChaCha8Rng::seed_from_u64(seed)`,
    /// iteration 0, no evaluations.
    pub fn new(problem: &'a dyn Problem, seed: u64, max_iterations: usize) -> Context<'a> {
        Context {
            problem,
            rng: ChaCha8Rng::seed_from_u64(seed),
            iteration: 0,
            max_iterations,
            max_evaluations: None,
            evaluations: 0,
            seeds: Vec::new(),
        }
    }

    /// The same, with positions to seed the initial population with (a
    /// constructive planner's path and its perturbations), best first.
    pub fn with_seeds(mut self, seeds: Vec<Vec<f64>>) -> Context<'a> {
        self.seeds = seeds;
        self
    }

    /// The seeds of the initial population, best first (empty: none).
    pub fn seeds(&self) -> &[Vec<f64>] {
        &self.seeds
    }

    /// Overwrites the first members of a freshly drawn initial population
    /// with the seeds, clipped to the box (at most all members). The
    /// algorithm's own initialiser has drawn every member first, so its
    /// random stream is the same with or without seeds.
    pub fn seed_population(&self, positions: &mut [Vec<f64>]) {
        let bounds = self.problem.bounds();
        for (x, seed) in positions.iter_mut().zip(&self.seeds) {
            x.clear();
            x.extend_from_slice(seed);
            bounds.clip(x);
        }
    }

    /// The same, for a run capped at `max_evaluations` evaluations: its
    /// schedules then end with the evaluation budget (see
    /// [`Context::progress_fraction`]).
    pub fn with_max_evaluations(mut self, max_evaluations: Option<u64>) -> Context<'a> {
        self.max_evaluations = max_evaluations;
        self
    }

    /// Evaluates one point (counts one evaluation; `NaN` becomes `+inf`).
    pub fn evaluate(&mut self, x: &[f64]) -> f64 {
        self.evaluations += 1;
        sanitize(self.problem.evaluate(x))
    }

    /// [`Problem::evaluate_below`]: the cost of `x` if below `bound`, else
    /// some value ≥ `bound` (one evaluation; `NaN` becomes `+inf`). Only for
    /// a caller that uses the value in no other way than `cost < bound`.
    pub fn evaluate_below(&mut self, x: &[f64], bound: f64) -> f64 {
        self.evaluations += 1;
        sanitize(self.problem.evaluate_below(x, bound))
    }

    /// Evaluates many points in parallel (rayon), results in input order.
    /// Counts `xs.len()` evaluations; `NaN` becomes `+inf`.
    pub fn evaluate_batch(&mut self, xs: &[Vec<f64>]) -> Vec<f64> {
        self.evaluations += xs.len() as u64;
        let problem = self.problem;
        xs.par_iter()
            .map(|x| sanitize(problem.evaluate(x)))
            .collect()
    }

    /// The run's random number generator.
    pub fn rng(&mut self) -> &mut ChaCha8Rng {
        &mut self.rng
    }

    /// The search box (borrowed from the problem, not from the context, so
    /// it can be held while drawing random numbers).
    pub fn bounds(&self) -> &'a Bounds {
        self.problem.bounds()
    }

    /// Number of decision variables.
    pub fn dimension(&self) -> usize {
        self.problem.dimension()
    }

    /// 0-based index t of the iteration being computed (0 during `init`).
    pub fn iteration(&self) -> usize {
        self.iteration
    }

    /// The budget's iteration count T.
    pub fn max_iterations(&self) -> usize {
        self.max_iterations
    }

    /// Evaluations counted so far.
    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }

    /// How far the run is, in `[0, 1)`: `t / T` of the iteration being
    /// computed or, when the run has an evaluation cap E, `evaluations / E`
    /// if that is further. Schedules (GWO's and WOA's a, NQSMA's sine-cosine
    /// r1, DBO's R, L-SHADE's population size) follow it, so an
    /// equal-evaluation study ends every algorithm's schedule together.
    pub fn progress_fraction(&self) -> f64 {
        let by_iterations = if self.max_iterations == 0 {
            0.0
        } else {
            self.iteration as f64 / self.max_iterations as f64
        };
        let by_evaluations = match self.max_evaluations {
            Some(e) if e > 0 => self.evaluations as f64 / e as f64,
            _ => 0.0,
        };
        by_iterations.max(by_evaluations).min(1.0)
    }

    pub(crate) fn set_iteration(&mut self, iteration: usize) {
        self.iteration = iteration;
    }
}
