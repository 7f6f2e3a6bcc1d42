//! NQSMA, the seed paper's improved MTBO: four strategy switches of the
//! [MTBO engine](super::mtbo::MtboEngine), each with its Table 1 parameter.
//! With all four switched off NQSMA is MTBO, bit for bit.

use serde::{Deserialize, Serialize};

use super::error::OptimError;
use super::init::Sel0Orbit;
use super::mtbo::{DisasterPhase, Initialisation, ReplacementPhase, Strategies};
use super::spec::{bool_info, choice_info, NumberParam, ParameterInfo};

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

impl NqsmaParams {
    /// Every numeric parameter is checked, even when its switch is off.
    pub fn validate(&self) -> Result<(), OptimError> {
        ALPHA.check("nqsma", self.alpha)?;
        K.check("nqsma", self.k)?;
        THRESHOLD.check("nqsma", self.sine_cosine_threshold)?;
        SIGMA.check("nqsma", self.sigma)
    }

    /// Catalogue entries.
    pub fn parameters() -> Vec<ParameterInfo> {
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
