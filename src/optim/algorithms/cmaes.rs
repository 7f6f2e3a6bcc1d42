//! CMA-ES, the (μ/μ_w, λ) covariance matrix adaptation evolution strategy
//! (Hansen, "The CMA Evolution Strategy: A Tutorial", 2016), with the
//! tutorial's default learning rates. λ is the budget's population.
//!
//! Box handling: every sample is clipped to the box before evaluation, and
//! the update uses the clipped points (y = (x_clipped − m)/σ), so the
//! distribution learns from what was evaluated. Robustness: σ is kept in
//! [1e-12, 10 × widest box side] and a covariance that stops being finite
//! and positive definite is reset to the identity; +∞ costs are ranked last
//! and never enter arithmetic.

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use super::Algorithm;
use crate::optim::core::{
    order_by_cost, BufferShape, Context, Elite, NumberParam, OptimError, ParameterInfo, Solver,
};

/// CMA-ES parameters.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, utoipa::ToSchema)]
#[serde(default, deny_unknown_fields)]
pub struct CmaesParams {
    /// Initial step size σ₀ as a fraction of the widest box side.
    pub sigma0: f64,
}

impl Default for CmaesParams {
    fn default() -> Self {
        CmaesParams { sigma0: 0.3 }
    }
}

const SIGMA0: NumberParam = NumberParam {
    name: "sigma0",
    min: 0.0,
    max: 1.0,
    min_inclusive: false,
    max_inclusive: true,
    description: "Initial step size as a fraction of the widest box side (0.3); a run with \
                  seeds (guided initialisation) starts with their spread instead.",
};

impl Algorithm for CmaesParams {
    const NAME: &'static str = "cmaes";
    const SUMMARY: &'static str = "Covariance matrix adaptation evolution strategy.";
    const TITLE: &'static str = "Covariance Matrix Adaptation Evolution Strategy (CMA-ES)";
    const REFERENCE: &'static str =
        "Hansen, The CMA Evolution Strategy: A Tutorial, arXiv:1604.00772, 2016";

    fn parameters() -> Vec<ParameterInfo> {
        vec![SIGMA0.info(CmaesParams::default().sigma0)]
    }

    fn validate(&self) -> Result<(), OptimError> {
        SIGMA0.check(Self::NAME, self.sigma0)
    }

    fn min_population(&self) -> usize {
        // μ = λ/2 ≥ 2 parents.
        4
    }

    fn solver(&self, population: usize) -> Result<Box<dyn Solver>, OptimError> {
        Ok(Box::new(Cmaes::new(self.clone(), population)))
    }

    fn state_bytes(&self, shape: &BufferShape) -> u128 {
        let (n, v, d) = (shape.members(), shape.position(), shape.dimension());
        // λ = N samples, the μ = λ/2 selected steps, costs and order, the
        // weights (twice: the constants are cloned each generation), and
        // about eight n × n matrices at once (C, B, the symmetrised copy and
        // its transpose, the eigenvectors, the rank-one and rank-μ terms, a
        // product).
        (n + n / 2)
            .saturating_mul(v)
            .saturating_add(shape.scalars(3 * n))
            .saturating_add(shape.scalars(d.saturating_mul(d).saturating_mul(8)))
    }
}

/// Strategy constants that depend only on n and λ.
#[derive(Clone, Debug)]
struct Constants {
    weights: Vec<f64>,
    mu_eff: f64,
    c_sigma: f64,
    d_sigma: f64,
    c_c: f64,
    c_1: f64,
    c_mu: f64,
    /// E‖N(0, I)‖.
    chi_n: f64,
}

impl Constants {
    fn new(n: usize, lambda: usize) -> Self {
        let nf = n as f64;
        let mu = lambda / 2;
        let raw: Vec<f64> = (1..=mu)
            .map(|i| ((mu as f64) + 0.5).ln() - (i as f64).ln())
            .collect();
        let sum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let c_sigma = (mu_eff + 2.0) / (nf + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / nf) / (nf + 4.0 + 2.0 * mu_eff / nf);
        let c_1 = 2.0 / ((nf + 1.3).powi(2) + mu_eff);
        let c_mu =
            (1.0 - c_1).min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((nf + 2.0).powi(2) + mu_eff));
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        Self {
            weights,
            mu_eff,
            c_sigma,
            d_sigma,
            c_c,
            c_1,
            c_mu,
            chi_n,
        }
    }
}

/// The CMA-ES solver state.
#[derive(Clone, Debug)]
pub struct Cmaes {
    params: CmaesParams,
    lambda: usize,
    constants: Option<Constants>,
    mean: DVector<f64>,
    sigma: f64,
    sigma_max: f64,
    cov: DMatrix<f64>,
    /// Eigenvectors B and square roots of the eigenvalues D of `cov`.
    basis: DMatrix<f64>,
    scales: DVector<f64>,
    path_sigma: DVector<f64>,
    path_c: DVector<f64>,
    generation: usize,
    best: Elite,
}

impl Cmaes {
    pub fn new(params: CmaesParams, lambda: usize) -> Cmaes {
        Cmaes {
            params,
            lambda,
            constants: None,
            mean: DVector::zeros(0),
            sigma: 0.0,
            sigma_max: 0.0,
            cov: DMatrix::zeros(0, 0),
            basis: DMatrix::zeros(0, 0),
            scales: DVector::zeros(0),
            path_sigma: DVector::zeros(0),
            path_c: DVector::zeros(0),
            generation: 0,
            best: Elite::new(Vec::new(), f64::INFINITY),
        }
    }

    fn reset_covariance(&mut self, n: usize) {
        self.cov = DMatrix::identity(n, n);
        self.basis = DMatrix::identity(n, n);
        self.scales = DVector::from_element(n, 1.0);
        self.path_c = DVector::zeros(n);
    }

    /// B and D from C, or a reset when C is no longer usable.
    fn decompose(&mut self) {
        let n = self.mean.len();
        let symmetric = (&self.cov + self.cov.transpose()) * 0.5;
        let eigen = SymmetricEigen::new(symmetric);
        let usable = eigen
            .eigenvalues
            .iter()
            .all(|&v| v.is_finite() && v > 1e-300)
            && eigen.eigenvectors.iter().all(|v| v.is_finite());
        if usable {
            self.scales = eigen.eigenvalues.map(f64::sqrt);
            self.basis = eigen.eigenvectors;
        } else {
            self.reset_covariance(n);
        }
    }
}

impl Solver for Cmaes {
    fn init(&mut self, ctx: &mut Context<'_>) -> Result<(), OptimError> {
        let bounds = ctx.bounds();
        let n = bounds.dimension();
        let widest = bounds
            .lower()
            .iter()
            .zip(bounds.upper())
            .map(|(l, u)| u - l)
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        let start = bounds.uniform(ctx.rng());
        // Without seeds the mean starts at one uniform point with step size
        // σ₀ × the widest side. With seeds (all evaluated) it starts at the
        // best of them, with the step size their spread around it: the
        // seeds say where to search and how far, as a user's x₀ and σ₀ would.
        self.sigma = self.params.sigma0 * widest;
        self.best = if ctx.seeds().is_empty() {
            let cost = ctx.evaluate(&start);
            Elite::new(start, cost)
        } else {
            let mut seeds = ctx.seeds().to_vec();
            for x in &mut seeds {
                bounds.clip(x);
            }
            let costs = ctx.evaluate_batch(&seeds);
            let i = crate::optim::core::argmin(&costs);
            let spread = seed_spread(&seeds, i);
            if spread > 0.0 {
                self.sigma = spread;
            }
            Elite::new(seeds[i].clone(), costs[i])
        };
        self.mean = DVector::from_vec(self.best.position.clone());
        self.sigma_max = 10.0 * widest;
        self.path_sigma = DVector::zeros(n);
        self.reset_covariance(n);
        self.constants = Some(Constants::new(n, self.lambda));
        Ok(())
    }

    fn next_iter(&mut self, ctx: &mut Context<'_>) {
        let Some(k) = self.constants.clone() else {
            return;
        };
        let bounds = ctx.bounds();
        let n = self.mean.len();
        let rng = ctx.rng();
        let mut points = Vec::with_capacity(self.lambda);
        for _ in 0..self.lambda {
            let z = DVector::from_fn(n, |_, _| rng.sample::<f64, _>(StandardNormal));
            let y = &self.basis * z.component_mul(&self.scales);
            let mut x: Vec<f64> = (&self.mean + y * self.sigma).iter().copied().collect();
            bounds.clip(&mut x);
            points.push(x);
        }
        let costs = ctx.evaluate_batch(&points);
        let order = order_by_cost(&costs);
        self.best.offer(&points[order[0]], costs[order[0]]);

        // Steps of the selected (clipped) points, in units of σ.
        let steps: Vec<DVector<f64>> = order
            .iter()
            .take(k.weights.len())
            .map(|&i| (DVector::from_column_slice(&points[i]) - &self.mean) / self.sigma)
            .collect();
        let y_w = steps
            .iter()
            .zip(&k.weights)
            .fold(DVector::zeros(n), |acc, (y, w)| acc + y * *w);
        self.mean += &y_w * self.sigma;

        // C^{-1/2} y_w = B D^{-1} Bᵀ y_w.
        let whitened = &self.basis * (self.basis.transpose() * &y_w).component_div(&self.scales);
        self.path_sigma = &self.path_sigma * (1.0 - k.c_sigma)
            + whitened * (k.c_sigma * (2.0 - k.c_sigma) * k.mu_eff).sqrt();
        self.generation += 1;
        let norm = self.path_sigma.norm();
        let correction = (1.0 - (1.0 - k.c_sigma).powi(2 * self.generation as i32)).sqrt();
        let h_sigma = if norm / correction < (1.4 + 2.0 / (n as f64 + 1.0)) * k.chi_n {
            1.0
        } else {
            0.0
        };
        self.path_c = &self.path_c * (1.0 - k.c_c)
            + &y_w * (h_sigma * (k.c_c * (2.0 - k.c_c) * k.mu_eff).sqrt());
        let rank_one = &self.path_c * self.path_c.transpose();
        let rank_mu = steps
            .iter()
            .zip(&k.weights)
            .fold(DMatrix::zeros(n, n), |acc, (y, w)| {
                acc + (y * y.transpose()) * *w
            });
        let lost = (1.0 - h_sigma) * k.c_c * (2.0 - k.c_c);
        self.cov =
            &self.cov * (1.0 - k.c_1 - k.c_mu + k.c_1 * lost) + rank_one * k.c_1 + rank_mu * k.c_mu;
        let factor = ((k.c_sigma / k.d_sigma) * (norm / k.chi_n - 1.0)).exp();
        self.sigma = (self.sigma * factor).clamp(1e-12, self.sigma_max);
        if !self.mean.iter().all(|v| v.is_finite()) {
            self.mean = DVector::from_column_slice(&self.best.position);
        }
        self.decompose();
    }

    fn best(&self) -> (&[f64], f64) {
        (&self.best.position, self.best.cost)
    }
}

/// Root mean square distance per coordinate of the seeds from seed
/// `centre` (0 for a single seed).
fn seed_spread(seeds: &[Vec<f64>], centre: usize) -> f64 {
    let c = &seeds[centre];
    let (mut sum, mut count) = (0.0, 0usize);
    for (j, x) in seeds.iter().enumerate() {
        if j != centre {
            sum += x.iter().zip(c).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
            count += x.len();
        }
    }
    if count == 0 {
        0.0
    } else {
        (sum / count as f64).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::{run_solver, Budget, NoObserver, Problem, Rastrigin, Rosenbrock, Sphere};

    fn solve(problem: &dyn Problem, lambda: usize, iterations: usize, seed: u64) -> f64 {
        let mut solver = Cmaes::new(CmaesParams::default(), lambda);
        run_solver(
            problem,
            &mut solver,
            &Budget::new(lambda, iterations),
            seed,
            Vec::new(),
            &mut NoObserver,
        )
        .unwrap()
        .best_cost
    }

    #[test]
    fn sphere_and_rosenbrock_converge_in_10d() {
        let sphere = Sphere::new(10).unwrap().shifted(vec![1.5; 10]).unwrap();
        let rosen = Rosenbrock::new(10).unwrap();
        for seed in 0..4 {
            assert!(solve(&sphere, 10, 300, seed) < 1e-12, "sphere seed {seed}");
            let r = solve(&rosen, 12, 1500, seed);
            assert!(r < 1e-8, "rosenbrock seed {seed}: {r}");
        }
    }

    #[test]
    fn rastrigin_is_solved_with_a_large_population() {
        let rastrigin = Rastrigin::new(10).unwrap().shifted(vec![0.7; 10]).unwrap();
        // λ = 400, 400 generations (160,400 evaluations): measured 4/4 at 0.
        let values: Vec<f64> = (0..4)
            .map(|seed| solve(&rastrigin, 400, 400, seed))
            .collect();
        let hits = values.iter().filter(|&&v| v < 1e-6).count();
        assert!(hits >= 3, "{values:?}");
    }
}
