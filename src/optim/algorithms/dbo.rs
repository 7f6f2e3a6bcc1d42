//! Dung Beetle Optimizer (Xue & Shen, J. Supercomputing 2023), following
//! ALGORITHMS.md and, for ordering, the authors' official `DBO.m`.
//!
//! State: current positions `x` with costs `fit` (the latest candidates),
//! personal bests `pX`/`pFit`, the previous iteration's personal bests
//! `x_prev`, and the global best `X^b`. Per iteration:
//! 1. `X^w` = current position with the largest `fit`;
//! 2. rollers move from their personal bests (no obstacle: `pX + α·k·x_prev
//!    + b·|pX − X^w|`; dance: `pX + tan θ·|pX − x_prev|`) and are evaluated;
//! 3. `X*` = best current position (over `fit`, after the rollers);
//!    `R = 1 − t/T`;
//! 4. brood balls, small beetles and thieves move from their personal bests
//!    around `X*` / `X^b` and are evaluated together;
//! 5. greedy personal-best update, then the global best.
//!
//! Every member is evaluated once per iteration: N + N·T evaluations.
//!
//! Resolved ambiguities (documented where they occur):
//! - `t` in `R = 1 − t/T` is 1-based as in `DBO.m`, so the last iteration
//!   has `R = 0` (the brood region collapses onto `X*`).
//! - The obstacle test is drawn per roller (the paper's pseudo-code);
//!   `DBO.m` draws it once per iteration for all rollers.
//! - The dance angle is an integer number of degrees in 1..=180 as in
//!   `DBO.m` (`randperm(180,1)`); at 90° and 180° the roller stays at its
//!   personal best (`DBO.m` intends this but then overwrites it).
//! - `DBO.m` hard-codes the group boundaries at members 12 and 19, after
//!   `round(0.2·N)` rollers (6/6/7/11 at N = 30, 10/2/7/31 at N = 50); by
//!   default they are fractions of N, each group non-empty
//!   ([`GroupSplit`] selects `DBO.m`'s).
//! - Where `X*(1−R) > X*(1+R)` (negative coordinates) the two are swapped
//!   before clamping to the box (`DBO.m` does not swap).

use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use super::Algorithm;
use crate::optim::core::{
    argmax, argmin, choice_info, clip_between, uniform_population, Bounds, BufferShape, Context,
    Elite, NumberParam, OptimError, ParameterInfo, Solver,
};

/// DBO parameters. Defaults are the official code's constants.
///
/// The paper's Table 1 lists only "rolling ball ratio 0.5", which matches
/// no constant of the official `DBO.m` (its roller share is 0.2) except the
/// thief constant S = 0.5; the defaults here follow the official code.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, utoipa::ToSchema)]
#[serde(default, deny_unknown_fields)]
pub struct DboParams {
    /// Share of ball-rolling beetles (official: 6/30).
    pub roller_fraction: f64,
    /// Share of brood balls (official: 6/30).
    pub brood_fraction: f64,
    /// Share of small beetles (official: 7/30, default 0.2333); thieves get
    /// the rest.
    pub small_fraction: f64,
    /// Deflection coefficient k (0.1).
    pub k: f64,
    /// Light-intensity constant b (0.3).
    pub b: f64,
    /// Thief constant S (0.5).
    pub s: f64,
    /// Probability that a roller meets an obstacle and dances (0.1).
    pub obstacle_probability: f64,
    /// Probability that the roller's deflection sign α is +1 (0.9).
    pub alpha_sign_probability: f64,
    /// Group split.
    #[schema(inline)]
    pub group_split: GroupSplit,
}

/// How the population is split into rollers, brood balls, small beetles and
/// thieves. Default `proportional`: `round(N·fraction)` of each, at least
/// one each, thieves the rest (the official 6/6/7/11 at N = 30).
/// `reference`: the official DBO.m's hard-coded member indices, rollers
/// `1..round(N·roller_fraction)` (DBO.m: `pNum = round(pop·0.2)`), brood
/// balls up to member 12, small beetles 13..19, thieves 20..N (10/2/7/31 at
/// N = 50); `brood_fraction` and `small_fraction` are unused. DBO.m's split
/// holds exactly for N in 20..=57 at the default `roller_fraction`; other N
/// are clamped so that every group keeps a member: the small beetles end
/// at member min(19, N − 1), the brood balls at min(12, that − 1), and at
/// most all but one of those are rollers (N = 60: 11/1/7/41, N = 10:
/// 2/6/1/1): clamped, never scaled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum GroupSplit {
    /// Group sizes proportional to N (the three fractions).
    #[default]
    Proportional,
    /// DBO.m's fixed member indices 12 and 19, clamped to N.
    Reference,
}

impl GroupSplit {
    /// Every variant, the default first.
    pub const ALL: [GroupSplit; 2] = [GroupSplit::Proportional, GroupSplit::Reference];
}

impl Default for DboParams {
    fn default() -> Self {
        DboParams {
            roller_fraction: 6.0 / 30.0,
            brood_fraction: 6.0 / 30.0,
            // 7/30 rounded to 4 digits: serde_json (without its
            // `float_roundtrip` feature) does not parse 0.23333333333333334
            // back to the same f64, which would break round trips.
            small_fraction: 0.2333,
            k: 0.1,
            b: 0.3,
            s: 0.5,
            obstacle_probability: 0.1,
            alpha_sign_probability: 0.9,
            group_split: GroupSplit::Proportional,
        }
    }
}

const fn unit_fraction(name: &'static str, description: &'static str) -> NumberParam {
    NumberParam {
        name,
        min: 0.0,
        max: 1.0,
        min_inclusive: false,
        max_inclusive: false,
        description,
    }
}

const fn probability(name: &'static str, description: &'static str) -> NumberParam {
    NumberParam {
        name,
        min: 0.0,
        max: 1.0,
        min_inclusive: true,
        max_inclusive: true,
        description,
    }
}

const ROLLER: NumberParam = unit_fraction(
    "roller_fraction",
    "Share of the population that rolls balls (official code: 6/30).",
);
const BROOD: NumberParam = unit_fraction(
    "brood_fraction",
    "Share of the population that are brood balls (official code: 6/30).",
);
const SMALL: NumberParam = unit_fraction(
    "small_fraction",
    "Share of small beetles (official code: 7/30 = 0.2333); thieves are the rest.",
);
const K: NumberParam = probability("k", "Deflection coefficient of rollers (0.1).");
const B: NumberParam = probability("b", "Light-intensity constant of rollers (0.3).");
const S: NumberParam = NumberParam {
    name: "s",
    min: 0.0,
    max: f64::INFINITY,
    min_inclusive: false,
    max_inclusive: false,
    description: "Thief step constant S (0.5; the only official constant equal to the \
                  paper's \"rolling ball ratio 0.5\").",
};
const OBSTACLE: NumberParam = probability(
    "obstacle_probability",
    "Probability that a roller meets an obstacle and dances (0.1).",
);
const ALPHA_SIGN: NumberParam = probability(
    "alpha_sign_probability",
    "Probability that a roller's deflection sign is +1 rather than -1 (0.9).",
);

impl Algorithm for DboParams {
    const NAME: &'static str = "dbo";
    const SUMMARY: &'static str = "Dung Beetle Optimizer.";
    const TITLE: &'static str = "Dung Beetle Optimizer (DBO)";
    const REFERENCE: &'static str = "Xue & Shen, The Journal of Supercomputing 79:7305-7336, 2023";

    fn parameters() -> Vec<ParameterInfo> {
        let d = DboParams::default();
        vec![
            ROLLER.info(d.roller_fraction),
            BROOD.info(d.brood_fraction),
            SMALL.info(d.small_fraction),
            K.info(d.k),
            B.info(d.b),
            S.info(d.s),
            OBSTACLE.info(d.obstacle_probability),
            ALPHA_SIGN.info(d.alpha_sign_probability),
            choice_info(
                "group_split",
                d.group_split,
                &GroupSplit::ALL,
                "How the population is split into rollers, brood balls, small beetles and \
                 thieves: `proportional` (default) by the three fractions; `reference` by the \
                 official DBO.m's fixed member indices (rollers round(N·roller_fraction), \
                 brood balls to member 12, small beetles 13-19, thieves 20-N: 10/2/7/31 at \
                 N = 50), clamped so that every group keeps a member.",
            ),
        ]
    }

    /// Checks every parameter and that the three fractions leave room for
    /// thieves.
    fn validate(&self) -> Result<(), OptimError> {
        ROLLER.check(Self::NAME, self.roller_fraction)?;
        BROOD.check(Self::NAME, self.brood_fraction)?;
        SMALL.check(Self::NAME, self.small_fraction)?;
        let sum = self.roller_fraction + self.brood_fraction + self.small_fraction;
        if sum >= 1.0 {
            return Err(OptimError::parameter(
                "dbo.roller_fraction + dbo.brood_fraction + dbo.small_fraction",
                format!("must be < 1 (thieves are the rest), got {sum}"),
            ));
        }
        K.check(Self::NAME, self.k)?;
        B.check(Self::NAME, self.b)?;
        S.check(Self::NAME, self.s)?;
        OBSTACLE.check(Self::NAME, self.obstacle_probability)?;
        ALPHA_SIGN.check(Self::NAME, self.alpha_sign_probability)
    }

    fn min_population(&self) -> usize {
        // Four non-empty groups.
        4
    }

    fn solver(&self, population: usize) -> Result<Box<dyn Solver>, OptimError> {
        Ok(Box::new(Dbo::new(self.clone(), population)?))
    }

    fn state_bytes(&self, shape: &BufferShape) -> u128 {
        // Current positions x, personal bests, the previous iteration's
        // personal bests, and the moved beetles, built before they replace
        // x: four populations; costs fit, pbest_fit and a batch.
        shape.populations_and_scalars(4, 3)
    }
}

impl DboParams {
    /// Sizes of the rollers, brood balls, small beetles and thieves for a
    /// population of `n >= 4`, each at least 1, as `group_split` says.
    pub fn group_sizes(&self, n: usize) -> Result<[usize; 4], OptimError> {
        if n < 4 {
            return Err(OptimError::budget(
                "population",
                format!("must be at least 4 for dbo (four non-empty groups), got {n}"),
            ));
        }
        Ok(match self.group_split {
            GroupSplit::Proportional => self.proportional_sizes(n),
            GroupSplit::Reference => self.reference_sizes(n),
        })
    }

    /// `round(n·fraction)`, at least 1 each; while no thief is left, the
    /// largest of the first three groups (the first among equals) gives up
    /// a member. N = 30 gives the official 6/6/7/11.
    fn proportional_sizes(&self, n: usize) -> [usize; 4] {
        let mut g = [
            self.roller_fraction,
            self.brood_fraction,
            self.small_fraction,
        ]
        .map(|f| ((n as f64 * f).round() as usize).max(1));
        while g.iter().sum::<usize>() > n - 1 {
            let mut largest = 0;
            for i in 1..3 {
                if g[i] > g[largest] {
                    largest = i;
                }
            }
            g[largest] -= 1;
        }
        [g[0], g[1], g[2], n - g.iter().sum::<usize>()]
    }

    /// DBO.m's boundaries (1-based members): rollers `1..=pNum`, brood
    /// balls to 12, small beetles to 19, thieves to n; each end clamped so
    /// that every group keeps a member (see [`GroupSplit::Reference`]).
    fn reference_sizes(&self, n: usize) -> [usize; 4] {
        let small_end = 19.min(n - 1);
        let brood_end = 12.min(small_end - 1);
        let p_num = (n as f64 * self.roller_fraction).round() as usize;
        let rollers = p_num.clamp(1, brood_end - 1);
        [
            rollers,
            brood_end - rollers,
            small_end - brood_end,
            n - small_end,
        ]
    }
}

/// `[X(1−R), X(1+R)]` per dimension, ends swapped where needed, clamped to
/// the box.
fn shrunk_region(center: &[f64], r: f64, bounds: &Bounds) -> (Vec<f64>, Vec<f64>) {
    let mut lo = Vec::with_capacity(center.len());
    let mut hi = Vec::with_capacity(center.len());
    for ((&c, &lb), &ub) in center.iter().zip(bounds.lower()).zip(bounds.upper()) {
        let (mut a, mut b) = (c * (1.0 - r), c * (1.0 + r));
        if a > b {
            std::mem::swap(&mut a, &mut b);
        }
        lo.push(a.max(lb).min(ub));
        hi.push(b.min(ub).max(lb));
    }
    (lo, hi)
}

/// The DBO solver.
#[derive(Clone, Debug)]
pub struct Dbo {
    params: DboParams,
    groups: [usize; 4],
    x: Vec<Vec<f64>>,
    fit: Vec<f64>,
    pbest: Vec<Vec<f64>>,
    pbest_fit: Vec<f64>,
    prev_pbest: Vec<Vec<f64>>,
    best: Elite,
}

impl Dbo {
    /// A DBO solver for `population` beetles (`>= 4`).
    pub fn new(params: DboParams, population: usize) -> Result<Dbo, OptimError> {
        let groups = params.group_sizes(population)?;
        Ok(Dbo {
            params,
            groups,
            x: Vec::new(),
            fit: Vec::new(),
            pbest: Vec::new(),
            pbest_fit: Vec::new(),
            prev_pbest: Vec::new(),
            best: Elite::new(Vec::new(), f64::INFINITY),
        })
    }

    fn roll(&self, i: usize, worst: &[f64], rng: &mut impl Rng) -> Vec<f64> {
        let p = &self.params;
        let px = &self.pbest[i];
        let prev = &self.prev_pbest[i];
        if rng.random::<f64>() < 1.0 - p.obstacle_probability {
            // No obstacle: Eq. (1).
            let alpha = if rng.random::<f64>() < p.alpha_sign_probability {
                1.0
            } else {
                -1.0
            };
            px.iter()
                .zip(prev)
                .zip(worst)
                .map(|((&x, &xp), &w)| x + alpha * p.k * xp + p.b * (x - w).abs())
                .collect()
        } else {
            // Dance: Eq. (2), θ in whole degrees 1..=180.
            let degrees: u32 = rng.random_range(1..=180);
            if degrees == 90 || degrees == 180 {
                return px.clone();
            }
            let tan = (f64::from(degrees).to_radians()).tan();
            px.iter()
                .zip(prev)
                .map(|(&x, &xp)| x + tan * (x - xp).abs())
                .collect()
        }
    }
}

impl Solver for Dbo {
    fn init(&mut self, ctx: &mut Context<'_>) -> Result<(), OptimError> {
        let n: usize = self.groups.iter().sum();
        self.x = uniform_population(ctx.bounds(), n, ctx.rng());
        ctx.seed_population(&mut self.x);
        self.fit = ctx.evaluate_batch(&self.x);
        self.pbest = self.x.clone();
        self.pbest_fit = self.fit.clone();
        self.prev_pbest = self.x.clone();
        let i = argmin(&self.fit);
        self.best = Elite::new(self.x[i].clone(), self.fit[i]);
        Ok(())
    }

    fn next_iter(&mut self, ctx: &mut Context<'_>) {
        let bounds = ctx.bounds();
        let [rollers, brood, small, _] = self.groups;
        let n = self.x.len();
        let worst = self.x[argmax(&self.fit)].clone();

        // Rollers, evaluated first: X* is taken after them.
        let moved: Vec<Vec<f64>> = (0..rollers)
            .map(|i| {
                let mut y = self.roll(i, &worst, ctx.rng());
                bounds.clip(&mut y);
                y
            })
            .collect();
        let costs = ctx.evaluate_batch(&moved);
        for (i, (y, c)) in moved.into_iter().zip(costs).enumerate() {
            self.x[i] = y;
            self.fit[i] = c;
        }
        let local_best = self.x[argmin(&self.fit)].clone();

        // R = 1 − t/T with DBO.m's 1-based t.
        let by_iterations = (ctx.iteration() + 1) as f64 / ctx.max_iterations().max(1) as f64;
        let r = 1.0 - by_iterations.max(ctx.progress_fraction()).min(1.0);
        let (lo_star, hi_star) = shrunk_region(&local_best, r, bounds);
        let (lo_b, hi_b) = shrunk_region(&self.best.position, r, bounds);
        let s = self.params.s;
        let rng = ctx.rng();
        let mut moved = Vec::with_capacity(n - rollers);
        for i in rollers..n {
            let px = &self.pbest[i];
            let mut y: Vec<f64>;
            if i < rollers + brood {
                // Brood ball: Eq. (4), kept inside [Lb*, Ub*].
                y = (0..px.len())
                    .map(|d| {
                        let b1 = rng.random::<f64>();
                        let b2 = rng.random::<f64>();
                        local_best[d] + b1 * (px[d] - lo_star[d]) + b2 * (px[d] - hi_star[d])
                    })
                    .collect();
                clip_between(&mut y, &lo_star, &hi_star);
            } else if i < rollers + brood + small {
                // Small beetle: Eq. (6), C1 ~ N(0,1) scalar, C2 ~ U(0,1)^D.
                let c1: f64 = rng.sample(StandardNormal);
                y = (0..px.len())
                    .map(|d| {
                        let c2 = rng.random::<f64>();
                        px[d] + c1 * (px[d] - lo_b[d]) + c2 * (px[d] - hi_b[d])
                    })
                    .collect();
            } else {
                // Thief: Eq. (7).
                let xb = &self.best.position;
                y = (0..px.len())
                    .map(|d| {
                        let g: f64 = rng.sample(StandardNormal);
                        xb[d] + s * g * ((px[d] - local_best[d]).abs() + (px[d] - xb[d]).abs())
                    })
                    .collect();
            }
            bounds.clip(&mut y);
            moved.push(y);
        }
        let costs = ctx.evaluate_batch(&moved);
        for (k, (y, c)) in moved.into_iter().zip(costs).enumerate() {
            self.x[rollers + k] = y;
            self.fit[rollers + k] = c;
        }

        // Greedy personal bests, then the global best.
        self.prev_pbest.clone_from(&self.pbest);
        for i in 0..n {
            if self.fit[i] < self.pbest_fit[i] {
                self.pbest_fit[i] = self.fit[i];
                self.pbest[i].clone_from(&self.x[i]);
            }
            self.best.offer(&self.pbest[i], self.pbest_fit[i]);
        }
    }

    fn best(&self) -> (&[f64], f64) {
        (&self.best.position, self.best.cost)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn group_sizes_match_official_code_and_stay_non_empty() {
        let p = DboParams::default();
        assert_eq!(p.group_sizes(30).unwrap(), [6, 6, 7, 11]);
        assert_eq!(p.group_sizes(4).unwrap(), [1, 1, 1, 1]);
        assert_eq!(p.group_sizes(50).unwrap(), [10, 10, 12, 18]);
        assert!(p.group_sizes(3).is_err());
        let greedy = DboParams {
            roller_fraction: 0.33,
            brood_fraction: 0.33,
            small_fraction: 0.33,
            ..DboParams::default()
        };
        for n in 4..200 {
            let g = greedy.group_sizes(n).unwrap();
            assert_eq!(g.iter().sum::<usize>(), n);
            assert!(g.iter().all(|&s| s >= 1), "{n}: {g:?}");
        }
    }

    #[test]
    fn reference_split_is_dbo_m_indices() {
        let p = DboParams {
            group_split: GroupSplit::Reference,
            ..DboParams::default()
        };
        // DBO.m: pNum = round(0.2·N); brood pNum+1..12, small 13..19,
        // thieves 20..N.
        assert_eq!(p.group_sizes(50).unwrap(), [10, 2, 7, 31]);
        assert_eq!(p.group_sizes(30).unwrap(), [6, 6, 7, 11]);
        assert_eq!(p.group_sizes(20).unwrap(), [4, 8, 7, 1]);
        assert_eq!(p.group_sizes(57).unwrap(), [11, 1, 7, 38]);
        // Clamped: DBO.m would leave the brood balls (N = 60) or the
        // thieves (N = 19) empty, and index past the population below 19.
        assert_eq!(p.group_sizes(60).unwrap(), [11, 1, 7, 41]);
        assert_eq!(p.group_sizes(200).unwrap(), [11, 1, 7, 181]);
        assert_eq!(p.group_sizes(19).unwrap(), [4, 8, 6, 1]);
        assert_eq!(p.group_sizes(10).unwrap(), [2, 6, 1, 1]);
        assert_eq!(p.group_sizes(4).unwrap(), [1, 1, 1, 1]);
        assert!(p.group_sizes(3).is_err());
        // roller_fraction is DBO.m's P_percent; the other two are unused.
        let mut other = p.clone();
        other.roller_fraction = 0.1;
        other.brood_fraction = 0.5;
        assert_eq!(other.group_sizes(50).unwrap(), [5, 7, 7, 31]);
        for n in 4..300 {
            let g = p.group_sizes(n).unwrap();
            assert_eq!(g.iter().sum::<usize>(), n);
            assert!(g.iter().all(|&s| s >= 1), "{n}: {g:?}");
        }
    }

    #[test]
    fn shrunk_region_swaps_negative_coordinates() {
        let bounds = Bounds::cube(2, -10.0, 10.0).unwrap();
        let (lo, hi) = shrunk_region(&[-4.0, 8.0], 0.5, &bounds);
        assert_eq!(lo, vec![-6.0, 4.0]);
        assert_eq!(hi, vec![-2.0, 10.0]);
    }
}
