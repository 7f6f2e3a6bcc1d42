//! Whale Optimization Algorithm (Mirjalili & Lewis 2016), per ALGORITHMS.md.
//!
//! `a = 2 − 2t/T`; per whale (draw order: r1, r2, p, u for l, then the
//! random member's index, or one index per dimension, when needed)
//! `A = 2a·r1 − a`, `C = 2·r2` (scalars), `p ~ U(0,1)`, and `l` from `u`
//! as [`SpiralL`] says (default `l = 2u − 1 ~ U(−1,1)`):
//! - `p < 0.5`, `|A| < 1`: encircle `X* − A·|C·X* − X|`;
//! - `p < 0.5`, `|A| ≥ 1`: search `X_rand − A·|C·X_rand − X|`;
//! - `p ≥ 0.5`: spiral `|X* − X|·e^{b·l}·cos(2πl) + X*`.
//!
//! `X*` is the best-ever position. Resolved ambiguities: by default one
//! random member per whale (Mirjalili's `WOA.m` re-draws it per dimension,
//! [`RandomWhale::PerDimension`]) and the paper's `l ~ U(−1, 1)` (`WOA.m`
//! draws `l = (a2 − 1)·rand + 1`, [`SpiralL::Reference`]); moves are
//! synchronous: every whale reads the positions of the start of the
//! iteration, then the whole pod is evaluated as one batch (the reference
//! codes update in place).

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::Algorithm;
use crate::optim::core::{
    argmin, choice_info, uniform_population, BufferShape, Context, Elite, NumberParam, OptimError,
    ParameterInfo, Solver,
};

/// WOA parameters.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, utoipa::ToSchema)]
#[serde(default, deny_unknown_fields)]
pub struct WoaParams {
    /// Logarithmic spiral shape constant b (Table 1: 1).
    pub spiral_b: f64,
    /// Spiral parameter l.
    #[schema(inline)]
    pub spiral_l: SpiralL,
    /// Random whale of the exploration move (|A| ≥ 1).
    #[schema(inline)]
    pub random_whale: RandomWhale,
}

impl Default for WoaParams {
    fn default() -> Self {
        WoaParams {
            spiral_b: 1.0,
            spiral_l: SpiralL::Paper,
            random_whale: RandomWhale::PerWhale,
        }
    }
}

/// How the spiral parameter l is drawn from u ~ U(0, 1). Default `paper`:
/// l = 2u − 1 ~ U(−1, 1), as the paper states. `reference`: Mirjalili's
/// WOA.m, `l = (a2 − 1)·rand + 1` with a2 = −1 − t/T falling linearly from
/// −1 to −2, so l lies in (a2, 1] and reaches below −1 as the run goes on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum SpiralL {
    /// l ~ U(−1, 1) (the paper).
    #[default]
    Paper,
    /// l = (a2 − 1)·u + 1, a2 = −1 − t/T (WOA.m).
    Reference,
}

impl SpiralL {
    /// Every variant, the default first.
    pub const ALL: [SpiralL; 2] = [SpiralL::Paper, SpiralL::Reference];

    /// l from the draw `u ~ U(0, 1)` at run progress `t/T` (the schedule of
    /// `a`).
    pub fn l(self, u: f64, progress: f64) -> f64 {
        match self {
            SpiralL::Paper => 2.0 * u - 1.0,
            SpiralL::Reference => {
                // WOA.m: a2 = -1 + t*((-1)/Max_iter), t counted from 0.
                let a2 = -1.0 - progress;
                (a2 - 1.0) * u + 1.0
            }
        }
    }
}

/// Which random whale the exploration move follows. Default `per_whale`:
/// one random member per whale and move. `per_dimension`: a fresh random
/// member for every dimension, as Mirjalili's WOA.m (its
/// `rand_leader_index` is drawn inside the loop over dimensions), so one
/// move mixes the coordinates of several whales.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum RandomWhale {
    /// One random whale per move.
    #[default]
    PerWhale,
    /// One random whale per dimension (WOA.m).
    PerDimension,
}

impl RandomWhale {
    /// Every variant, the default first.
    pub const ALL: [RandomWhale; 2] = [RandomWhale::PerWhale, RandomWhale::PerDimension];
}

const SPIRAL_B: NumberParam = NumberParam {
    name: "spiral_b",
    min: 0.0,
    max: 100.0,
    min_inclusive: false,
    max_inclusive: true,
    description: "Shape constant b of the logarithmic spiral e^(b·l) (paper: 1).",
};

impl Algorithm for WoaParams {
    const NAME: &'static str = "woa";
    const SUMMARY: &'static str = "Whale Optimization Algorithm.";
    const TITLE: &'static str = "Whale Optimization Algorithm (WOA)";
    const REFERENCE: &'static str =
        "Mirjalili & Lewis, Advances in Engineering Software 95:51-67, 2016";

    fn parameters() -> Vec<ParameterInfo> {
        let d = WoaParams::default();
        vec![
            SPIRAL_B.info(d.spiral_b),
            choice_info(
                "spiral_l",
                d.spiral_l,
                &SpiralL::ALL,
                "How the spiral parameter l is drawn: `paper` (default) l ~ U(-1, 1) as the \
                 paper states; `reference` l = (a2 - 1)·rand + 1 with a2 falling linearly from \
                 -1 to -2 over the run, as Mirjalili's WOA.m (l in (a2, 1]).",
            ),
            choice_info(
                "random_whale",
                d.random_whale,
                &RandomWhale::ALL,
                "Whale followed by the exploration move (|A| >= 1): `per_whale` (default) one \
                 random member per move; `per_dimension` a fresh random member for every \
                 dimension, as Mirjalili's WOA.m.",
            ),
        ]
    }

    /// Checks `spiral_b`.
    fn validate(&self) -> Result<(), OptimError> {
        SPIRAL_B.check(Self::NAME, self.spiral_b)
    }

    fn min_population(&self) -> usize {
        2
    }

    fn solver(&self, population: usize) -> Result<Box<dyn Solver>, OptimError> {
        Ok(Box::new(Woa::new(self.clone(), population)))
    }

    fn state_bytes(&self, shape: &BufferShape) -> u128 {
        // The population and the next one, built before it replaces it.
        shape.populations_and_scalars(2, 1)
    }
}

/// The exploration move `X_rand − A·|C·X_rand − X|` of whale `x`, with
/// `X_rand` drawn from `pod` as `choice` says (one index per move, or one
/// per dimension in order).
fn search_move(
    pod: &[Vec<f64>],
    x: &[f64],
    big_a: f64,
    c: f64,
    choice: RandomWhale,
    rng: &mut impl Rng,
) -> Vec<f64> {
    let n = pod.len();
    let step = |t: f64, v: f64| t - big_a * (c * t - v).abs();
    match choice {
        RandomWhale::PerWhale => {
            let target = &pod[rng.random_range(0..n)];
            target.iter().zip(x).map(|(&t, &v)| step(t, v)).collect()
        }
        RandomWhale::PerDimension => x
            .iter()
            .enumerate()
            .map(|(d, &v)| step(pod[rng.random_range(0..n)][d], v))
            .collect(),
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
        let progress = ctx.progress_fraction();
        let a = 2.0 - 2.0 * progress;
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
            let l = self.params.spiral_l.l(rng.random::<f64>(), progress);
            let mut y: Vec<f64> = if p < 0.5 && big_a.abs() < 1.0 {
                star.iter()
                    .zip(x)
                    .map(|(&s, &v)| s - big_a * (c * s - v).abs())
                    .collect()
            } else if p < 0.5 {
                search_move(&self.positions, x, big_a, c, self.params.random_whale, rng)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::{Bounds, Sphere};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn spiral_l_known_answers() {
        assert_eq!(SpiralL::Paper.l(0.25, 0.7), -0.5);
        // a2 = -1 at t = 0: l = -2u + 1.
        assert_eq!(SpiralL::Reference.l(0.25, 0.0), 0.5);
        // a2 = -1.5 halfway: l = -2.5u + 1, from 1 (u = 0) to a2 (u = 1).
        assert_eq!(SpiralL::Reference.l(0.5, 0.5), -0.25);
        assert_eq!(SpiralL::Reference.l(0.0, 0.5), 1.0);
        assert_eq!(SpiralL::Reference.l(1.0, 0.5), -1.5);
    }

    #[test]
    fn reference_l_lies_in_a2_to_1_at_every_iteration_of_a_run() {
        // The draws a run makes: its context's progress at every iteration,
        // one l per whale from the context's generator.
        let problem = Sphere::with_bounds(Bounds::cube(2, -1.0, 1.0).unwrap()).unwrap();
        let (n, t_max) = (30, 40);
        let mut ctx = Context::new(&problem, 9, t_max);
        let mut below_minus_one = 0;
        for t in 0..t_max {
            ctx.set_iteration(t);
            let progress = ctx.progress_fraction();
            let a2 = -1.0 - t as f64 / t_max as f64;
            let ls: Vec<f64> = (0..n)
                .map(|_| SpiralL::Reference.l(ctx.rng().random::<f64>(), progress))
                .collect();
            for &l in &ls {
                assert!((a2..=1.0).contains(&l), "t {t}: l {l} outside [{a2}, 1]");
            }
            below_minus_one += ls.iter().filter(|&&l| l < -1.0).count();
            // The whole range is used at every iteration, not a part of it.
            let lo = ls.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = ls.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            assert!(lo < a2 + 1.0 && hi > 0.0, "t {t}: l in [{lo}, {hi}]");
        }
        // U(-1, 1) never goes below -1; the reference does once a2 < -1.
        assert!(below_minus_one > 100, "{below_minus_one}");
    }

    #[test]
    fn per_dimension_follows_a_different_whale_in_each_dimension() {
        // Whale k sits at (k, k, ..., k); with C = 0 and X = 0 the move is
        // X_rand itself, so each coordinate names the whale it came from.
        let pod: Vec<Vec<f64>> = (0..5).map(|k| vec![k as f64; 6]).collect();
        let x = vec![0.0; 6];
        let mv = |choice, seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            search_move(&pod, &x, 1.5, 0.0, choice, &mut rng)
        };
        // Seed 4 draws the indices 4, 3, 3, 0, 2, 4: per whale only the
        // first is used, per dimension all six.
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let indices: Vec<f64> = (0..6).map(|_| rng.random_range(0..5) as f64).collect();
        assert_eq!(indices, vec![4.0, 3.0, 3.0, 0.0, 2.0, 4.0]);
        assert_eq!(mv(RandomWhale::PerWhale, 4), vec![4.0; 6]);
        assert_eq!(mv(RandomWhale::PerDimension, 4), indices);
    }
}
