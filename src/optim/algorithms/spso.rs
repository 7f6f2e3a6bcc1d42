//! The particle swarm of the SPSO UAV benchmark (Phung & Ha, Applied Soft
//! Computing 107:107376, 2021; `SPSO_MAIN.m`): inertia weight w damped by a
//! constant factor every iteration, cognitive and social factors c1, c2,
//! velocities clamped to ±`velocity_limit` × box side, a particle leaving
//! the box has its velocity reversed ("mirror effect") and is clipped.
//! (The spherical-vector part of SPSO is an encoding, not part of the swarm.)
//!
//! As in the reference, each particle is moved and evaluated in turn and the
//! global best is updated at once, so later particles of the same iteration
//! follow it (`synchronous: false`). `synchronous: true` moves the whole
//! swarm from the iteration's start and evaluates it as one parallel batch.

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::Algorithm;
use crate::optim::core::{
    bool_info, uniform_population, BufferShape, Context, Elite, NumberParam, OptimError,
    ParameterInfo, Solver,
};

/// Swarm parameters (defaults: the benchmark's `SPSO_MAIN.m`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, utoipa::ToSchema)]
#[serde(default, deny_unknown_fields)]
pub struct SpsoParams {
    /// Initial inertia weight w (1).
    pub inertia: f64,
    /// Factor applied to w after every iteration (0.98).
    pub inertia_damping: f64,
    /// Cognitive factor c1 (1.5).
    pub c1: f64,
    /// Social factor c2 (1.5).
    pub c2: f64,
    /// Velocity limit as a fraction of each box side (0.5).
    pub velocity_limit: f64,
    /// Move the whole swarm, then evaluate it in parallel (false: the reference's sequential update).
    pub synchronous: bool,
}

impl Default for SpsoParams {
    fn default() -> Self {
        SpsoParams {
            inertia: 1.0,
            inertia_damping: 0.98,
            c1: 1.5,
            c2: 1.5,
            velocity_limit: 0.5,
            synchronous: false,
        }
    }
}

const INERTIA: NumberParam = NumberParam {
    name: "inertia",
    min: 0.0,
    max: 2.0,
    min_inclusive: true,
    max_inclusive: true,
    description: "Initial inertia weight w (1).",
};
const DAMPING: NumberParam = NumberParam {
    name: "inertia_damping",
    min: 0.0,
    max: 1.0,
    min_inclusive: false,
    max_inclusive: true,
    description: "Factor applied to the inertia weight after every iteration (0.98).",
};
const C1: NumberParam = NumberParam {
    name: "c1",
    min: 0.0,
    max: 4.0,
    min_inclusive: true,
    max_inclusive: true,
    description: "Cognitive (personal best) factor (1.5).",
};
const C2: NumberParam = NumberParam {
    name: "c2",
    min: 0.0,
    max: 4.0,
    min_inclusive: true,
    max_inclusive: true,
    description: "Social (global best) factor (1.5).",
};
const VELOCITY_LIMIT: NumberParam = NumberParam {
    name: "velocity_limit",
    min: 0.0,
    max: 1.0,
    min_inclusive: false,
    max_inclusive: true,
    description: "Velocity limit as a fraction of each box side (0.5).",
};

impl Algorithm for SpsoParams {
    const NAME: &'static str = "spso";
    const SUMMARY: &'static str = "The SPSO benchmark's particle swarm.";
    const TITLE: &'static str = "Particle swarm of the SPSO UAV benchmark";
    const REFERENCE: &'static str =
        "Phung & Ha, Applied Soft Computing 107:107376, 2021 (SPSO_MAIN.m)";

    fn parameters() -> Vec<ParameterInfo> {
        let d = SpsoParams::default();
        vec![
            INERTIA.info(d.inertia),
            DAMPING.info(d.inertia_damping),
            C1.info(d.c1),
            C2.info(d.c2),
            VELOCITY_LIMIT.info(d.velocity_limit),
            bool_info(
                "synchronous",
                d.synchronous,
                "Move the whole swarm, then evaluate it as one parallel batch \
                 (false: each particle in turn, following the global best at once, \
                 as the reference does).",
            ),
        ]
    }

    fn validate(&self) -> Result<(), OptimError> {
        INERTIA.check(Self::NAME, self.inertia)?;
        DAMPING.check(Self::NAME, self.inertia_damping)?;
        C1.check(Self::NAME, self.c1)?;
        C2.check(Self::NAME, self.c2)?;
        VELOCITY_LIMIT.check(Self::NAME, self.velocity_limit)
    }

    fn min_population(&self) -> usize {
        2
    }

    fn solver(&self, population: usize) -> Result<Box<dyn Solver>, OptimError> {
        Ok(Box::new(Spso::new(self.clone(), population)))
    }

    fn state_bytes(&self, shape: &BufferShape) -> u128 {
        // Positions, velocities and personal bests (an `Elite` each).
        shape.populations_and_scalars(3, 2)
    }
}

/// The swarm.
#[derive(Clone, Debug)]
pub struct Spso {
    params: SpsoParams,
    population_size: usize,
    positions: Vec<Vec<f64>>,
    velocities: Vec<Vec<f64>>,
    personal: Vec<Elite>,
    global: Elite,
    inertia: f64,
}

impl Spso {
    pub fn new(params: SpsoParams, population_size: usize) -> Spso {
        Spso {
            inertia: params.inertia,
            params,
            population_size,
            positions: Vec::new(),
            velocities: Vec::new(),
            personal: Vec::new(),
            global: Elite::new(Vec::new(), f64::INFINITY),
        }
    }

    /// Moves particle `i` (velocity update, clamp, mirror, clip).
    fn move_particle(&mut self, i: usize, ctx: &mut Context<'_>) {
        let bounds = ctx.bounds();
        let (lower, upper) = (bounds.lower(), bounds.upper());
        let (w, c1, c2) = (self.inertia, self.params.c1, self.params.c2);
        let rng = ctx.rng();
        let x = &mut self.positions[i];
        let v = &mut self.velocities[i];
        let p = &self.personal[i].position;
        let g = &self.global.position;
        for d in 0..x.len() {
            let vmax = self.params.velocity_limit * (upper[d] - lower[d]);
            let r1 = rng.random::<f64>();
            let r2 = rng.random::<f64>();
            v[d] =
                (w * v[d] + c1 * r1 * (p[d] - x[d]) + c2 * r2 * (g[d] - x[d])).clamp(-vmax, vmax);
            x[d] += v[d];
            if x[d] < lower[d] || x[d] > upper[d] {
                v[d] = -v[d];
                x[d] = x[d].clamp(lower[d], upper[d]);
            }
        }
    }

    fn accept(&mut self, i: usize, cost: f64) {
        if cost < self.personal[i].cost {
            self.personal[i] = Elite::new(self.positions[i].clone(), cost);
            self.global.offer(&self.positions[i], cost);
        }
    }
}

impl Solver for Spso {
    fn init(&mut self, ctx: &mut Context<'_>) -> Result<(), OptimError> {
        let n = self.population_size;
        self.positions = uniform_population(ctx.bounds(), n, ctx.rng());
        ctx.seed_population(&mut self.positions);
        self.velocities = vec![vec![0.0; ctx.dimension()]; n];
        let costs = ctx.evaluate_batch(&self.positions);
        self.personal = self
            .positions
            .iter()
            .zip(&costs)
            .map(|(x, &c)| Elite::new(x.clone(), c))
            .collect();
        self.global = Elite::new(self.positions[0].clone(), costs[0]);
        for (x, &c) in self.positions.iter().zip(&costs) {
            self.global.offer(x, c);
        }
        self.inertia = self.params.inertia;
        Ok(())
    }

    fn next_iter(&mut self, ctx: &mut Context<'_>) {
        let n = self.positions.len();
        if self.params.synchronous {
            for i in 0..n {
                self.move_particle(i, ctx);
            }
            let costs = ctx.evaluate_batch(&self.positions);
            for (i, cost) in costs.into_iter().enumerate() {
                self.accept(i, cost);
            }
        } else {
            for i in 0..n {
                self.move_particle(i, ctx);
                let cost = ctx.evaluate(&self.positions[i]);
                self.accept(i, cost);
            }
        }
        self.inertia *= self.params.inertia_damping;
    }

    fn best(&self) -> (&[f64], f64) {
        (&self.global.position, self.global.cost)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::{run_solver, Budget, NoObserver, Sphere};

    #[test]
    fn converges_on_the_shifted_sphere_either_way() {
        let sphere = Sphere::new(10).unwrap().shifted(vec![1.5; 10]).unwrap();
        for synchronous in [false, true] {
            for seed in 0..6 {
                let params = SpsoParams {
                    synchronous,
                    ..SpsoParams::default()
                };
                let mut solver = Spso::new(params, 50);
                let out = run_solver(
                    &sphere,
                    &mut solver,
                    &Budget::new(50, 500),
                    seed,
                    Vec::new(),
                    &mut NoObserver,
                )
                .unwrap();
                // Measured over seeds 0–5: sequential ≤ 5e-27, synchronous ≤ 3.2e-3
                // (the synchronous swarm follows a best that is one iteration old).
                let tolerance = if synchronous { 1e-2 } else { 1e-20 };
                assert!(
                    out.best_cost < tolerance,
                    "synchronous {synchronous} seed {seed}: {}",
                    out.best_cost
                );
            }
        }
    }
}
