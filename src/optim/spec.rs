//! Algorithm selection: the serde-tagged [`AlgorithmSpec`] (request schema)
//! and the catalogue served by `GET /v1/algorithms`.
//!
//! The enum's declaration is the one list of algorithms: `algorithm_spec!`
//! derives from it every method that differs per algorithm, each a
//! delegation to the variant's [`Algorithm`] impl in its own file.

use serde::{Deserialize, Serialize};
use utoipa::openapi::schema::Object;

use super::algorithms::{
    Algorithm, AlgorithmInfo, CmaesParams, DboParams, GwoParams, LshadeParams, MtboParams,
    NqsmaParams, SpsoParams, WoaParams,
};
use super::core::{Budget, BufferShape, OptimError, Solver};
use super::tagged_schema::{one_of, variant};

/// Declares `AlgorithmSpec` as written, then its per-algorithm methods
/// from the same list of variants, so that adding an algorithm is one
/// line here (and its file).
macro_rules! algorithm_spec {
    (
        $(#[$meta:meta])*
        pub enum AlgorithmSpec {
            $($(#[$variant_meta:meta])* $variant:ident($params:ty),)+
        }
    ) => {
        $(#[$meta])*
        pub enum AlgorithmSpec {
            $($(#[$variant_meta])* $variant($params),)+
        }

        impl AlgorithmSpec {
            /// Names accepted by [`AlgorithmSpec::from_name`] and in JSON.
            pub const NAMES: &'static [&'static str] = &[$(<$params as Algorithm>::NAME),+];

            /// The algorithm with default parameters, by (lower-case) name.
            pub fn from_name(name: &str) -> Option<AlgorithmSpec> {
                $(if name == <$params as Algorithm>::NAME {
                    return Some(AlgorithmSpec::$variant(<$params>::default()));
                })+
                None
            }

            /// The algorithm's name as used in JSON.
            pub fn name(&self) -> &'static str {
                match self {
                    $(AlgorithmSpec::$variant(_) => <$params as Algorithm>::NAME,)+
                }
            }

            /// Checks every parameter; the error names the field and its range,
            /// e.g. `nqsma.alpha must be in (0, 1), got 1.3`.
            pub fn validate(&self) -> Result<(), OptimError> {
                match self {
                    $(AlgorithmSpec::$variant(p) => p.validate(),)+
                }
            }

            /// Smallest population the algorithm works with.
            pub fn min_population(&self) -> usize {
                match self {
                    $(AlgorithmSpec::$variant(p) => p.min_population(),)+
                }
            }

            /// The solver, unchecked (see [`AlgorithmSpec::build_solver`]).
            fn solver(&self, population: usize) -> Result<Box<dyn Solver>, OptimError> {
                match self {
                    $(AlgorithmSpec::$variant(p) => p.solver(population),)+
                }
            }

            /// Bytes the solver holds at its peak ([`Algorithm::state_bytes`]).
            pub(crate) fn state_bytes(&self, shape: &BufferShape) -> u128 {
                match self {
                    $(AlgorithmSpec::$variant(p) => p.state_bytes(shape),)+
                }
            }

            /// Each variant's request schema, in declaration order.
            fn variant_schemas() -> Vec<Object> {
                vec![$(variant::<$params>(
                    "name",
                    <$params as Algorithm>::NAME,
                    <$params as Algorithm>::SUMMARY,
                )),+]
            }
        }

        /// Every algorithm with its parameters and defaults.
        pub fn catalogue() -> Vec<AlgorithmInfo> {
            vec![$(<$params as Algorithm>::info()),+]
        }
    };
}

algorithm_spec! {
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
}

// Written out by hand (see `tagged_schema`): the derived schema could
// validate no object with its `name`.
impl utoipa::PartialSchema for AlgorithmSpec {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        one_of(
            AlgorithmSpec::variant_schemas(),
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
    /// The seed paper's algorithm and its four baselines.
    pub const PAPER_NAMES: &'static [&'static str] = &[
        NqsmaParams::NAME,
        MtboParams::NAME,
        DboParams::NAME,
        GwoParams::NAME,
        WoaParams::NAME,
    ];

    /// Builds the solver for a population of `population` (validates first).
    pub fn build_solver(&self, population: usize) -> Result<Box<dyn Solver>, OptimError> {
        self.validate()?;
        // A solver is never built too small, so none checks its own size.
        Budget::new(population, 1).check(self.name(), self.min_population())?;
        self.solver(population)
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
