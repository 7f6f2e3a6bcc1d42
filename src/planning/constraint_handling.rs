//! How violated constraints enter the one number the optimizers minimise.
//!
//! Every algorithm compares candidates by a scalar cost: greedy replacement
//! (MTBO, NQSMA, DBO, L-SHADE, SPSO's personal bests), sorting (GWO's
//! leaders, CMA-ES's ranking, MTBO's sweep order) and elitism (every
//! best-so-far record). A rule that is a total order on candidates works in
//! all of them at once if it is written as a scalar, so both rules here are.

use serde::{Deserialize, Serialize};

/// The rule that ranks infeasible candidates against feasible ones.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ConstraintHandling {
    /// Deb's feasibility rules (Deb 2000, "An efficient constraint handling
    /// method for genetic algorithms"): a feasible path beats every
    /// infeasible one, feasible paths are compared by cost, infeasible ones
    /// by their total violation Σ v alone. As a scalar: the cost when
    /// feasible, else `offset + Σ v`, where the offset is an upper bound on
    /// the cost of any feasible path of the scenario.
    #[default]
    FeasibilityRules,
    /// The paper's static penalty: each violated constraint with measure
    /// v > 0 adds λ·(1 + v) to the cost (λ = `penalty_weight`). With long
    /// real-terrain legs an infeasible shortcut can cost less than every
    /// feasible detour, which is why it is no longer the default.
    StaticPenalty,
}

impl ConstraintHandling {
    /// The name used in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            ConstraintHandling::FeasibilityRules => "feasibility_rules",
            ConstraintHandling::StaticPenalty => "static_penalty",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_names() {
        for h in [
            ConstraintHandling::FeasibilityRules,
            ConstraintHandling::StaticPenalty,
        ] {
            let json = serde_json::to_string(&h).unwrap();
            assert_eq!(json, format!("\"{}\"", h.as_str()));
            assert_eq!(
                serde_json::from_str::<ConstraintHandling>(&json).unwrap(),
                h
            );
        }
        assert!(serde_json::from_str::<ConstraintHandling>("\"deb\"").is_err());
    }
}
