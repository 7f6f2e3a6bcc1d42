//! Algorithm selection: the serde-tagged [`AlgorithmSpec`] (request schema),
//! parameter validation and the catalogue served by `GET /v1/algorithms`.

use serde::{Deserialize, Serialize};

use super::budget::Budget;
use super::cmaes::{Cmaes, CmaesParams};
use super::dbo::{Dbo, DboParams};
use super::error::OptimError;
use super::gwo::{Gwo, GwoParams};
use super::lshade::{Lshade, LshadeParams};
use super::mtbo::{MtboEngine, MtboParams};
use super::nqsma::NqsmaParams;
use super::solver::Solver;
use super::spso::{Spso, SpsoParams};
use super::woa::{Woa, WoaParams};

/// Which algorithm to run, with its parameters.
///
/// JSON form: `{"name": "nqsma", "alpha": 0.6}`; omitted parameters take
/// their defaults (the paper's Table 1), unknown parameters are rejected.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "name", rename_all = "lowercase")]
pub enum AlgorithmSpec {
    /// The seed paper's improved MTBO.
    Nqsma(NqsmaParams),
    /// Mountaineering Team-Based Optimization (the paper's "QSMA").
    Mtbo(MtboParams),
    /// Dung Beetle Optimizer.
    Dbo(DboParams),
    /// Grey Wolf Optimizer.
    Gwo(GwoParams),
    /// Whale Optimization Algorithm.
    Woa(WoaParams),
    /// The SPSO benchmark's particle swarm.
    Spso(SpsoParams),
    /// Covariance matrix adaptation evolution strategy.
    Cmaes(CmaesParams),
    /// Success-history DE with linear population reduction.
    Lshade(LshadeParams),
}

// Written out by hand (see `tagged_schema`): the derived schema could
// validate no object with its `name`.
impl utoipa::PartialSchema for AlgorithmSpec {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        use super::tagged_schema::{one_of, variant};
        one_of(
            vec![
                variant::<NqsmaParams>("name", "nqsma", "The seed paper's improved MTBO."),
                variant::<MtboParams>(
                    "name",
                    "mtbo",
                    "Mountaineering Team-Based Optimization (the paper's \"QSMA\").",
                ),
                variant::<DboParams>("name", "dbo", "Dung Beetle Optimizer."),
                variant::<GwoParams>("name", "gwo", "Grey Wolf Optimizer."),
                variant::<WoaParams>("name", "woa", "Whale Optimization Algorithm."),
                variant::<SpsoParams>("name", "spso", "The SPSO benchmark's particle swarm."),
                variant::<CmaesParams>(
                    "name",
                    "cmaes",
                    "Covariance matrix adaptation evolution strategy.",
                ),
                variant::<LshadeParams>(
                    "name",
                    "lshade",
                    "Success-history DE with linear population reduction.",
                ),
            ],
            "Which algorithm to run, with its parameters: `{\"name\": \"nqsma\", \"alpha\": 0.6}`; \
             omitted parameters take their defaults (the paper's Table 1), unknown ones are rejected.",
        )
    }
}

impl utoipa::ToSchema for AlgorithmSpec {}

impl Default for AlgorithmSpec {
    fn default() -> Self {
        AlgorithmSpec::Nqsma(NqsmaParams::default())
    }
}

impl AlgorithmSpec {
    /// Names accepted by [`AlgorithmSpec::from_name`] and in JSON.
    pub const NAMES: &'static [&'static str] = &[
        "nqsma", "mtbo", "dbo", "gwo", "woa", "spso", "cmaes", "lshade",
    ];

    /// The seed paper's algorithm and its four baselines.
    pub const PAPER_NAMES: &'static [&'static str] = &["nqsma", "mtbo", "dbo", "gwo", "woa"];

    /// The algorithm with default parameters, by (lower-case) name.
    pub fn from_name(name: &str) -> Option<AlgorithmSpec> {
        match name {
            "nqsma" => Some(AlgorithmSpec::Nqsma(NqsmaParams::default())),
            "mtbo" => Some(AlgorithmSpec::Mtbo(MtboParams::default())),
            "dbo" => Some(AlgorithmSpec::Dbo(DboParams::default())),
            "gwo" => Some(AlgorithmSpec::Gwo(GwoParams::default())),
            "woa" => Some(AlgorithmSpec::Woa(WoaParams::default())),
            "spso" => Some(AlgorithmSpec::Spso(SpsoParams::default())),
            "cmaes" => Some(AlgorithmSpec::Cmaes(CmaesParams::default())),
            "lshade" => Some(AlgorithmSpec::Lshade(LshadeParams::default())),
            _ => None,
        }
    }

    /// The algorithm's name as used in JSON.
    pub fn name(&self) -> &'static str {
        match self {
            AlgorithmSpec::Nqsma(_) => "nqsma",
            AlgorithmSpec::Mtbo(_) => "mtbo",
            AlgorithmSpec::Dbo(_) => "dbo",
            AlgorithmSpec::Gwo(_) => "gwo",
            AlgorithmSpec::Woa(_) => "woa",
            AlgorithmSpec::Spso(_) => "spso",
            AlgorithmSpec::Cmaes(_) => "cmaes",
            AlgorithmSpec::Lshade(_) => "lshade",
        }
    }

    /// Checks every parameter; the error names the field and its range,
    /// e.g. `nqsma.alpha must be in (0, 1), got 1.3`.
    pub fn validate(&self) -> Result<(), OptimError> {
        match self {
            AlgorithmSpec::Nqsma(p) => p.validate(),
            AlgorithmSpec::Mtbo(p) => p.validate(),
            AlgorithmSpec::Dbo(p) => p.validate(),
            AlgorithmSpec::Gwo(p) => p.validate(),
            AlgorithmSpec::Woa(p) => p.validate(),
            AlgorithmSpec::Spso(p) => p.validate(),
            AlgorithmSpec::Cmaes(p) => p.validate(),
            AlgorithmSpec::Lshade(p) => p.validate(),
        }
    }

    /// Smallest population the algorithm works with.
    pub fn min_population(&self) -> usize {
        match self {
            // Phase 1 pairs each member with a different teammate.
            AlgorithmSpec::Nqsma(_) | AlgorithmSpec::Mtbo(_) => 2,
            // Four non-empty groups.
            AlgorithmSpec::Dbo(_) => 4,
            // Three distinct leaders.
            AlgorithmSpec::Gwo(_) => 3,
            AlgorithmSpec::Woa(_) | AlgorithmSpec::Spso(_) => 2,
            // μ = λ/2 ≥ 2 parents.
            AlgorithmSpec::Cmaes(_) => 4,
            // Mutation needs four distinct members; never below min_population.
            AlgorithmSpec::Lshade(p) => (p.min_population.round() as usize).max(4),
        }
    }

    /// Builds the solver for a population of `population` (validates first).
    pub fn build_solver(&self, population: usize) -> Result<Box<dyn Solver>, OptimError> {
        self.validate()?;
        // A solver is never built too small, so none checks its own size.
        Budget::new(population, 1).check(self)?;
        Ok(match self {
            AlgorithmSpec::Nqsma(p) => Box::new(MtboEngine::new(p.strategies(), population)),
            AlgorithmSpec::Mtbo(p) => Box::new(MtboEngine::new(p.strategies(), population)),
            AlgorithmSpec::Dbo(p) => Box::new(Dbo::new(p.clone(), population)?),
            AlgorithmSpec::Gwo(p) => Box::new(Gwo::new(p.clone(), population)),
            AlgorithmSpec::Woa(p) => Box::new(Woa::new(p.clone(), population)),
            AlgorithmSpec::Spso(p) => Box::new(Spso::new(p.clone(), population)),
            AlgorithmSpec::Cmaes(p) => Box::new(Cmaes::new(p.clone(), population)),
            AlgorithmSpec::Lshade(p) => Box::new(Lshade::new(p.clone(), population)),
        })
    }
}

/// One entry of the algorithm catalogue.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct AlgorithmInfo {
    /// Name used in requests.
    pub name: &'static str,
    /// Human-readable title.
    pub title: &'static str,
    /// Literature reference.
    pub reference: &'static str,
    /// Tunable parameters.
    pub parameters: Vec<ParameterInfo>,
}

/// One tunable parameter.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct ParameterInfo {
    /// Field name in the request.
    pub name: &'static str,
    /// `"number"`, `"boolean"` or `"string"` (one of `choices`).
    pub kind: &'static str,
    /// Default value.
    pub default: serde_json::Value,
    /// Smallest allowed value (see `description` for open/closed ends).
    pub minimum: Option<f64>,
    /// Largest allowed value (see `description` for open/closed ends).
    pub maximum: Option<f64>,
    /// The allowed values of a `"string"` parameter (else none).
    pub choices: Option<Vec<String>>,
    /// What it does, including the allowed range.
    pub description: String,
}

/// Every algorithm with its parameters and defaults.
pub fn catalogue() -> Vec<AlgorithmInfo> {
    vec![
        AlgorithmInfo {
            name: "nqsma",
            title: "Improved Mountaineering Team Optimization (NQSMA)",
            reference: "\"Improved Mountaineering Team Optimization for 3D Path Planning of \
                        Unmanned Aerial Vehicles\" (seed paper): MTBO with SEL0 chaotic \
                        initialisation, refraction opposition-based learning, sine-cosine \
                        disaster phase and Gaussian mutation",
            parameters: NqsmaParams::parameters(),
        },
        AlgorithmInfo {
            name: "mtbo",
            title: "Mountaineering Team-Based Optimization (MTBO, the paper's QSMA)",
            reference: "Faridmehr, Nehdi, Faraji Davoudkhani, Poolad, Mathematics 11(5):1273, 2023",
            parameters: MtboParams::parameters(),
        },
        AlgorithmInfo {
            name: "dbo",
            title: "Dung Beetle Optimizer (DBO)",
            reference: "Xue & Shen, The Journal of Supercomputing 79:7305-7336, 2023",
            parameters: DboParams::parameters(),
        },
        AlgorithmInfo {
            name: "gwo",
            title: "Grey Wolf Optimizer (GWO)",
            reference:
                "Mirjalili, Mirjalili & Lewis, Advances in Engineering Software 69:46-61, 2014",
            parameters: GwoParams::parameters(),
        },
        AlgorithmInfo {
            name: "woa",
            title: "Whale Optimization Algorithm (WOA)",
            reference: "Mirjalili & Lewis, Advances in Engineering Software 95:51-67, 2016",
            parameters: WoaParams::parameters(),
        },
        AlgorithmInfo {
            name: "spso",
            title: "Particle swarm of the SPSO UAV benchmark",
            reference: "Phung & Ha, Applied Soft Computing 107:107376, 2021 (SPSO_MAIN.m)",
            parameters: SpsoParams::parameters(),
        },
        AlgorithmInfo {
            name: "cmaes",
            title: "Covariance Matrix Adaptation Evolution Strategy (CMA-ES)",
            reference: "Hansen, The CMA Evolution Strategy: A Tutorial, arXiv:1604.00772, 2016",
            parameters: CmaesParams::parameters(),
        },
        AlgorithmInfo {
            name: "lshade",
            title: "L-SHADE (success-history DE with linear population size reduction)",
            reference: "Tanabe & Fukunaga, IEEE CEC 2014, 1658-1665",
            parameters: LshadeParams::parameters(),
        },
    ]
}

/// A numeric parameter with its allowed interval: the one source for both
/// validation and the catalogue.
#[derive(Clone, Copy, Debug)]
pub(crate) struct NumberParam {
    pub name: &'static str,
    pub min: f64,
    pub max: f64,
    pub min_inclusive: bool,
    pub max_inclusive: bool,
    pub description: &'static str,
}

fn bound_text(v: f64) -> String {
    if v == f64::INFINITY {
        "inf".into()
    } else if v == f64::NEG_INFINITY {
        "-inf".into()
    } else {
        format!("{v}")
    }
}

impl NumberParam {
    /// The interval in mathematical notation, e.g. `(0, 1]`.
    pub fn interval(&self) -> String {
        format!(
            "{}{}, {}{}",
            if self.min_inclusive { '[' } else { '(' },
            bound_text(self.min),
            bound_text(self.max),
            if self.max_inclusive { ']' } else { ')' },
        )
    }

    /// Whether `v` is finite and inside the interval.
    pub fn contains(&self, v: f64) -> bool {
        let above = if self.min_inclusive {
            v >= self.min
        } else {
            v > self.min
        };
        let below = if self.max_inclusive {
            v <= self.max
        } else {
            v < self.max
        };
        v.is_finite() && above && below
    }

    /// `Err` naming `algorithm.name`, the interval and `v` unless `v` fits.
    pub fn check(&self, algorithm: &str, v: f64) -> Result<(), OptimError> {
        if self.contains(v) {
            Ok(())
        } else {
            Err(OptimError::parameter(
                format!("{algorithm}.{}", self.name),
                format!("must be in {}, got {v}", self.interval()),
            ))
        }
    }

    /// Catalogue entry with the given default.
    pub fn info(&self, default: f64) -> ParameterInfo {
        ParameterInfo {
            name: self.name,
            kind: "number",
            default: serde_json::json!(default),
            minimum: self.min.is_finite().then_some(self.min),
            maximum: self.max.is_finite().then_some(self.max),
            choices: None,
            description: format!("{} Allowed: {}.", self.description, self.interval()),
        }
    }
}

/// Catalogue entry of a boolean switch.
pub(crate) fn bool_info(name: &'static str, default: bool, description: &str) -> ParameterInfo {
    ParameterInfo {
        name,
        kind: "boolean",
        default: serde_json::Value::Bool(default),
        minimum: None,
        maximum: None,
        choices: None,
        description: description.to_string(),
    }
}

/// Catalogue entry of a parameter that names one of a few variants: `all`
/// lists them, each as its JSON (snake_case) string.
pub(crate) fn choice_info<C: Serialize>(
    name: &'static str,
    default: C,
    all: &[C],
    description: &str,
) -> ParameterInfo {
    let label = |c: &C| {
        serde_json::json!(c)
            .as_str()
            .unwrap_or_default()
            .to_string()
    };
    ParameterInfo {
        name,
        kind: "string",
        default: serde_json::Value::String(label(&default)),
        minimum: None,
        maximum: None,
        choices: Some(all.iter().map(label).collect()),
        description: description.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::{RandomWhale, SpiralL};

    #[test]
    fn parses_partial_params_with_defaults() {
        let spec: AlgorithmSpec = serde_json::from_str(r#"{"name":"nqsma","alpha":0.6}"#).unwrap();
        let expected = NqsmaParams {
            alpha: 0.6,
            ..NqsmaParams::default()
        };
        assert_eq!(spec, AlgorithmSpec::Nqsma(expected));
        let spec: AlgorithmSpec = serde_json::from_str(r#"{"name":"mtbo"}"#).unwrap();
        assert_eq!(spec, AlgorithmSpec::Mtbo(MtboParams::default()));
        let spec: AlgorithmSpec = serde_json::from_str(r#"{"name":"woa","spiral_b":2}"#).unwrap();
        let expected = WoaParams {
            spiral_b: 2.0,
            ..WoaParams::default()
        };
        assert_eq!(spec, AlgorithmSpec::Woa(expected));
        let spec: AlgorithmSpec = serde_json::from_str(
            r#"{"name":"woa","spiral_l":"reference","random_whale":"per_dimension"}"#,
        )
        .unwrap();
        let expected = WoaParams {
            spiral_l: SpiralL::Reference,
            random_whale: RandomWhale::PerDimension,
            ..WoaParams::default()
        };
        assert_eq!(spec, AlgorithmSpec::Woa(expected));
    }

    #[test]
    fn rejects_unknown_fields_and_names() {
        for bad in [
            r#"{"name":"nqsma","alpha":0.6,"beta":1}"#,
            r#"{"name":"mtbo","alpha":0.6}"#,
            r#"{"name":"gwo","a":2}"#,
            r#"{"name":"dbo","rolling_ball_ratio":0.5}"#,
            r#"{"name":"woa","b":1}"#,
            r#"{"name":"woa","spiral_l":"mirjalili"}"#,
            r#"{"name":"gwo","leader_update":"Replace"}"#,
            r#"{"name":"dbo","group_split":0}"#,
            r#"{"name":"pso"}"#,
            r#"{"alpha":0.6}"#,
            r#"{"name":"nqsma","alpha":"high"}"#,
        ] {
            let parsed = serde_json::from_str::<AlgorithmSpec>(bad);
            assert!(parsed.is_err(), "{bad} parsed as {parsed:?}");
        }
        let err = serde_json::from_str::<AlgorithmSpec>(r#"{"name":"nqsma","beta":1}"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("beta"), "{err}");
    }

    #[test]
    fn round_trips_every_algorithm() {
        for name in AlgorithmSpec::NAMES {
            let spec = AlgorithmSpec::from_name(name).unwrap();
            assert_eq!(spec.name(), *name);
            let json = serde_json::to_string(&spec).unwrap();
            assert!(json.contains(&format!("\"name\":\"{name}\"")), "{json}");
            let back: AlgorithmSpec = serde_json::from_str(&json).unwrap();
            assert_eq!(back, spec);
            spec.validate().unwrap();
        }
        assert!(AlgorithmSpec::from_name("NQSMA").is_none());
    }

    #[test]
    fn validation_names_field_and_range() {
        let spec = AlgorithmSpec::Nqsma(NqsmaParams {
            alpha: 1.3,
            ..NqsmaParams::default()
        });
        let err = spec.validate().unwrap_err();
        assert_eq!(err.to_string(), "nqsma.alpha must be in (0, 1), got 1.3");
        assert!(
            matches!(err, OptimError::InvalidParameter { ref field, .. } if field == "nqsma.alpha")
        );

        let nan = AlgorithmSpec::Woa(WoaParams {
            spiral_b: f64::NAN,
            ..WoaParams::default()
        });
        assert!(nan
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("woa.spiral_b"));
        let dbo = AlgorithmSpec::Dbo(DboParams {
            roller_fraction: 0.5,
            brood_fraction: 0.3,
            small_fraction: 0.3,
            ..DboParams::default()
        });
        assert!(dbo.validate().unwrap_err().to_string().contains("dbo."));
        let sigma = AlgorithmSpec::Nqsma(NqsmaParams {
            sigma: -0.1,
            ..NqsmaParams::default()
        });
        assert!(sigma
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("nqsma.sigma"));
    }

    #[test]
    fn catalogue_lists_every_algorithm_with_valid_defaults() {
        let cat = catalogue();
        let names: Vec<_> = cat.iter().map(|a| a.name).collect();
        assert_eq!(names, AlgorithmSpec::NAMES);
        let nqsma = &cat[0];
        let alpha = nqsma.parameters.iter().find(|p| p.name == "alpha").unwrap();
        assert_eq!(alpha.default, serde_json::json!(0.7));
        assert_eq!((alpha.minimum, alpha.maximum), (Some(0.0), Some(1.0)));
        assert_eq!(nqsma.parameters.len(), 9);
        let woa = &cat[4];
        assert_eq!(woa.parameters[0].default, serde_json::json!(1.0));
        // Every catalogue default parses back into the algorithm's params.
        for info in &cat {
            let mut obj = serde_json::Map::new();
            obj.insert("name".into(), info.name.into());
            for p in &info.parameters {
                assert!(["number", "boolean", "string"].contains(&p.kind));
                assert_eq!(p.kind == "string", p.choices.is_some(), "{}", p.name);
                obj.insert(p.name.into(), p.default.clone());
            }
            let spec: AlgorithmSpec = serde_json::from_value(obj.clone().into()).unwrap();
            assert_eq!(spec, AlgorithmSpec::from_name(info.name).unwrap());
            // Every listed choice parses, and changes the parameters.
            for p in info.parameters.iter().filter(|p| p.kind == "string") {
                let choices = p.choices.as_ref().unwrap();
                assert_eq!(choices[0], p.default, "{}: default first", p.name);
                for choice in &choices[1..] {
                    let mut other = obj.clone();
                    other.insert(p.name.into(), choice.as_str().into());
                    let spec: AlgorithmSpec = serde_json::from_value(other.into()).unwrap();
                    assert_ne!(spec, AlgorithmSpec::from_name(info.name).unwrap());
                }
            }
        }
        let gwo = &cat[3].parameters[0];
        assert_eq!((gwo.name, gwo.kind), ("leader_update", "string"));
        assert_eq!(gwo.default, serde_json::json!("demote"));
        assert_eq!(gwo.choices, Some(vec!["demote".into(), "replace".into()]));
        serde_json::to_string(&cat).unwrap();
    }
}
