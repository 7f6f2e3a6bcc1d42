//! NQSMA, the seed paper's improved MTBO: four strategy switches of the
//! [MTBO engine](super::mtbo::MtboEngine), each with its Table 1 parameter.
//! With all four switched off NQSMA is MTBO, bit for bit.

use serde::{Deserialize, Serialize};

use super::mtbo::{DisasterPhase, Initialisation, MtboEngine, ReplacementPhase, Strategies};
use super::Algorithm;
use crate::optim::core::{
    bool_info, choice_info, BufferShape, NumberParam, OptimError, ParameterInfo, Sel0Orbit, Solver,
};

/// NQSMA parameters (defaults: the paper's Table 1, all improvements on).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, utoipa::ToSchema)]
#[serde(default, deny_unknown_fields)]
pub struct NqsmaParams {
    /// SEL0 chaotic initialisation (else uniform).
    pub chaotic_init: bool,
    /// SEL0 chaos parameter α in (0, 1).
    pub alpha: f64,
    /// SEL0 orbit.
    #[schema(inline)]
    pub sel0_orbit: Sel0Orbit,
    /// Refraction opposition-based learning at initialisation.
    pub refraction_opposition: bool,
    /// Refraction coefficient k > 0.
    pub k: f64,
    /// Sine-cosine strategy in the disaster-threat phase (else avalanche).
    pub sine_cosine: bool,
    /// Probability of the sine branch, in [0, 1].
    pub sine_cosine_threshold: f64,
    /// Gaussian mutation in the member-replacement phase (else restart).
    pub gaussian_mutation: bool,
    /// Gaussian standard deviation σ > 0.
    pub sigma: f64,
}

impl Default for NqsmaParams {
    fn default() -> Self {
        NqsmaParams {
            chaotic_init: true,
            alpha: 0.7,
            sel0_orbit: Sel0Orbit::PerIndividual,
            refraction_opposition: true,
            k: 0.5,
            sine_cosine: true,
            sine_cosine_threshold: 0.5,
            gaussian_mutation: true,
            sigma: 0.1,
        }
    }
}

const ALPHA: NumberParam = NumberParam {
    name: "alpha",
    min: 0.0,
    max: 1.0,
    min_inclusive: false,
    max_inclusive: false,
    description: "SEL0 chaos parameter (paper: 0.7).",
};
const K: NumberParam = NumberParam {
    name: "k",
    min: 0.0,
    max: f64::INFINITY,
    min_inclusive: false,
    max_inclusive: false,
    description: "Refraction coefficient of opposition-based learning (paper: 0.5).",
};
const THRESHOLD: NumberParam = NumberParam {
    name: "sine_cosine_threshold",
    min: 0.0,
    max: 1.0,
    min_inclusive: true,
    max_inclusive: true,
    description: "Probability of the sine (vs cosine) branch in the disaster phase (paper: 0.5).",
};
const SIGMA: NumberParam = NumberParam {
    name: "sigma",
    min: 0.0,
    max: f64::INFINITY,
    min_inclusive: false,
    max_inclusive: false,
    description: "Standard deviation of the multiplicative Gaussian mutation (paper: 0.1).",
};

impl Algorithm for NqsmaParams {
    const NAME: &'static str = "nqsma";
    const SUMMARY: &'static str = "The seed paper's improved MTBO.";
    const TITLE: &'static str = "Improved Mountaineering Team Optimization (NQSMA)";
    const REFERENCE: &'static str =
        "\"Improved Mountaineering Team Optimization for 3D Path Planning of \
         Unmanned Aerial Vehicles\" (seed paper): MTBO with SEL0 chaotic \
         initialisation, refraction opposition-based learning, sine-cosine \
         disaster phase and Gaussian mutation";

    fn parameters() -> Vec<ParameterInfo> {
        let d = NqsmaParams::default();
        vec![
            bool_info(
                "chaotic_init",
                d.chaotic_init,
                "SEL0 chaotic-map initialisation instead of uniform sampling.",
            ),
            ALPHA.info(d.alpha),
            choice_info(
                "sel0_orbit",
                d.sel0_orbit,
                &Sel0Orbit::ALL,
                "Which way the SEL0 map runs: `per_individual` (default) one orbit per member \
                 chained along its dimensions, x_ij = f(x_i,j-1) as the paper's formula reads; \
                 `per_coordinate` one orbit per coordinate chained across the members, \
                 x_ij = f(x_i-1,j).",
            ),
            bool_info(
                "refraction_opposition",
                d.refraction_opposition,
                "Refraction opposition-based learning: evaluate the initial population and \
                 its opposites (2N evaluations), keep the best N.",
            ),
            K.info(d.k),
            bool_info(
                "sine_cosine",
                d.sine_cosine,
                "Sine-cosine move around the leader in the disaster-threat phase.",
            ),
            THRESHOLD.info(d.sine_cosine_threshold),
            bool_info(
                "gaussian_mutation",
                d.gaussian_mutation,
                "Gaussian mutation instead of random restart in the member-replacement phase.",
            ),
            SIGMA.info(d.sigma),
        ]
    }

    /// Every numeric parameter is checked, even when its switch is off.
    fn validate(&self) -> Result<(), OptimError> {
        ALPHA.check(Self::NAME, self.alpha)?;
        K.check(Self::NAME, self.k)?;
        THRESHOLD.check(Self::NAME, self.sine_cosine_threshold)?;
        SIGMA.check(Self::NAME, self.sigma)
    }

    fn min_population(&self) -> usize {
        // Phase 1 pairs each member with a different teammate.
        2
    }

    fn solver(&self, population: usize) -> Result<Box<dyn Solver>, OptimError> {
        Ok(Box::new(MtboEngine::new(self.strategies(), population)))
    }

    fn state_bytes(&self, shape: &BufferShape) -> u128 {
        // Refraction opposition first evaluates 2N members (the N drawn and
        // their N opposites) and sorts all 2N.
        let k = if self.refraction_opposition { 2 } else { 1 };
        MtboEngine::state_bytes(shape, k)
    }
}

impl NqsmaParams {
    /// The MTBO engine configuration these switches select.
    pub fn strategies(&self) -> Strategies {
        Strategies {
            initialisation: if self.chaotic_init {
                Initialisation::Chaotic {
                    alpha: self.alpha,
                    orbit: self.sel0_orbit,
                }
            } else {
                Initialisation::Uniform
            },
            opposition: self.refraction_opposition.then_some(self.k),
            disaster: if self.sine_cosine {
                DisasterPhase::SineCosine {
                    threshold: self.sine_cosine_threshold,
                }
            } else {
                DisasterPhase::Avalanche
            },
            replacement: if self.gaussian_mutation {
                ReplacementPhase::GaussianMutation { sigma: self.sigma }
            } else {
                ReplacementPhase::Restart
            },
        }
    }

    /// All four improvements off: plain MTBO.
    pub fn ablated() -> NqsmaParams {
        NqsmaParams {
            chaotic_init: false,
            refraction_opposition: false,
            sine_cosine: false,
            gaussian_mutation: false,
            ..NqsmaParams::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_switches_off_is_mtbo() {
        assert_eq!(NqsmaParams::ablated().strategies(), Strategies::MTBO);
    }
}
