//! The objective as a weighted sum of cost terms (OMPL's
//! `MultiOptimizationObjective`): each term is a small type, a cost profile
//! is a list of terms and weights over the same decoded path.

use super::constraint_handling::ConstraintHandling;
use super::dynamics::{self, CornerPass, DynamicsViolations};
use super::geometry::Point;
use super::profile::{ObjectiveSpec, SpsoCostParams};
use super::sampling::{sampled_violations, SampledViolations};
use super::scenario::Scenario;
use super::terms;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::cell::OnceCell;

/// Whether a term is minimised (a cost) or must be zero (a constraint).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum TermKind {
    Cost,
    Constraint,
}

/// What a term sees: the scenario and the decoded path, with the shared
/// measurements (one sampling pass, one pass over the corners) computed at
/// most once.
pub struct EvalContext<'a> {
    pub scenario: &'a Scenario,
    pub points: &'a [Point],
    sampled: OnceCell<SampledViolations>,
    corners: OnceCell<CornerPass>,
}

impl<'a> EvalContext<'a> {
    pub fn new(scenario: &'a Scenario, points: &'a [Point]) -> Self {
        Self {
            scenario,
            points,
            sampled: OnceCell::new(),
            corners: OnceCell::new(),
        }
    }

    pub fn sampled(&self) -> &SampledViolations {
        self.sampled
            .get_or_init(|| sampled_violations(self.scenario, self.points))
    }

    pub fn dynamics(&self) -> &DynamicsViolations {
        &self.corners().violations
    }

    /// The pass over the corners: dynamics and total turning together.
    pub fn corners(&self) -> &CornerPass {
        self.corners
            .get_or_init(|| dynamics::corner_pass(self.points, self.scenario.vehicle()))
    }
}

/// One term of an objective.
pub trait CostTerm: Send + Sync {
    /// Stable identifier, used in breakdowns and violation lists.
    fn name(&self) -> &'static str;
    fn kind(&self) -> TermKind;
    /// Unit of [`CostTerm::value`], for reports.
    fn unit(&self) -> &'static str;
    /// The raw value: a cost, or a constraint's violation measure (≥ 0).
    fn value(&self, ctx: &EvalContext<'_>) -> f64;
}

struct WeightedTerm {
    term: Box<dyn CostTerm>,
    weight: f64,
}

/// One term's share of a cost.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct TermValue {
    #[schema(value_type = String)]
    pub name: Cow<'static, str>,
    pub kind: TermKind,
    #[schema(value_type = String)]
    pub unit: Cow<'static, str>,
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub value: f64,
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub weight: f64,
    /// What the term adds: weight · value for a cost; for a violated
    /// constraint weight · (1 + value) under the static penalty, its
    /// measure under the feasibility rules; 0 for a satisfied one.
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub contribution: f64,
}

/// Every term of one evaluation, and their sums.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct CostBreakdown {
    #[schema(value_type = String)]
    pub profile: Cow<'static, str>,
    /// How violated constraints were ranked (see `total`).
    pub constraint_handling: ConstraintHandling,
    pub terms: Vec<TermValue>,
    /// Σ of the cost terms' contributions.
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub cost: f64,
    /// Σ of the constraint terms' contributions.
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub penalty: f64,
    /// What the optimizer minimised. Static penalty: cost + penalty.
    /// Feasibility rules: cost when every constraint holds, otherwise
    /// `infeasible_offset` + penalty (an infeasible path is ranked by its
    /// violation alone, behind every feasible path).
    #[serde(deserialize_with = "crate::optim::nonfinite::f64")]
    pub total: f64,
    /// Feasibility rules: the scenario's bound on any feasible path's cost,
    /// added to the violation of an infeasible one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub infeasible_offset: Option<f64>,
}

/// A cost profile: terms with weights, and the rule that folds violated
/// constraints into the total (see [`ConstraintHandling`]).
///
/// Static penalty: a constraint with violation measure v > 0 adds λ·(1 + v).
/// The constant part makes an infeasible path cost more than a feasible one
/// that is not too long (λ defaults to 1000, above any difference in the
/// paper's cost between sensible paths on its 1 km area); the v part guides
/// an infeasible population towards feasibility.
///
/// Feasibility rules: an infeasible path costs `offset + Σ v`, with the
/// offset above the cost of every feasible path of the scenario, so any
/// feasible path ranks first whatever its length.
pub struct Objective {
    profile: &'static str,
    terms: Vec<WeightedTerm>,
    handling: ConstraintHandling,
    /// Bound on the cost of a feasible path (feasibility rules).
    offset: f64,
}

impl Objective {
    /// The profile the scenario asks for.
    pub fn for_scenario(scenario: &Scenario) -> Objective {
        match &scenario.spec().objective {
            ObjectiveSpec::Paper => Self::paper(scenario),
            ObjectiveSpec::Spso(p) => {
                // Its terms are all costs (a collision is +∞), so both rules
                // give the same total; the breakdown names the one asked for.
                let mut objective = Self::spso(p);
                objective.handling = scenario.constraint_handling();
                objective
            }
        }
    }

    /// The SPSO benchmark's profile: F = 5·J1 + J2 + 10·J3 + J4 (length,
    /// threats, altitude, smoothness), +∞ on collision.
    pub fn spso(p: &SpsoCostParams) -> Objective {
        let terms: Vec<(Box<dyn CostTerm>, f64)> = vec![
            (Box::new(terms::Length), p.length_weight),
            (
                Box::new(terms::SpsoThreats {
                    drone_size: p.drone_size,
                    danger_distance: p.danger_distance,
                }),
                p.threat_weight,
            ),
            (Box::new(terms::SpsoAltitude), p.altitude_weight),
            (
                Box::new(terms::SpsoSmoothness {
                    max_turn_deg: p.max_turn_deg,
                    max_climb_change_deg: p.max_climb_change_deg,
                }),
                p.smoothness_weight,
            ),
        ];
        Self::from_terms("spso", terms)
    }

    fn from_terms(profile: &'static str, terms: Vec<(Box<dyn CostTerm>, f64)>) -> Objective {
        Objective {
            profile,
            terms: terms
                .into_iter()
                .map(|(term, weight)| WeightedTerm { term, weight })
                .collect(),
            handling: ConstraintHandling::StaticPenalty,
            offset: 0.0,
        }
    }

    /// The paper's profile: f = w1·L + w2·H + w3·S + penalties (terrain
    /// clearance, obstacles, altitude limits, turn speed, climb angle).
    pub fn paper(scenario: &Scenario) -> Objective {
        let w = scenario.weights();
        let lambda = scenario.penalty_weight();
        let terms: Vec<(Box<dyn CostTerm>, f64)> = vec![
            (Box::new(terms::Length), w.length),
            (Box::new(terms::AltitudeChange), w.altitude),
            (Box::new(terms::Turning), w.smoothness),
            (Box::new(terms::TERRAIN_CLEARANCE), lambda),
            (Box::new(terms::OBSTACLES), lambda),
            (Box::new(terms::ALTITUDE_LIMITS), lambda),
            (Box::new(terms::TURN_SPEED), lambda),
            (Box::new(terms::CLIMB_ANGLE), lambda),
        ];
        let mut objective = Self::from_terms("paper", terms);
        objective.handling = scenario.constraint_handling();
        objective.offset = feasible_cost_bound(scenario);
        objective
    }

    pub fn profile(&self) -> &'static str {
        self.profile
    }

    pub fn constraint_handling(&self) -> ConstraintHandling {
        self.handling
    }

    fn contribution(&self, kind: TermKind, weight: f64, value: f64) -> f64 {
        match kind {
            // A zero weight switches a term off, even an infinite one (0·∞ is NaN).
            _ if weight == 0.0 => 0.0,
            TermKind::Cost => weight * value,
            TermKind::Constraint if value > 0.0 => match self.handling {
                ConstraintHandling::StaticPenalty => weight * (1.0 + value),
                ConstraintHandling::FeasibilityRules => value,
            },
            TermKind::Constraint => 0.0,
        }
    }

    /// The total cost (the hot path).
    pub fn cost(&self, ctx: &EvalContext<'_>) -> f64 {
        match self.handling {
            ConstraintHandling::StaticPenalty => self
                .terms
                .iter()
                .map(|t| self.contribution(t.term.kind(), t.weight, t.term.value(ctx)))
                .sum(),
            ConstraintHandling::FeasibilityRules => {
                let (mut cost, mut violation) = (0.0, 0.0);
                for t in &self.terms {
                    let c = self.contribution(t.term.kind(), t.weight, t.term.value(ctx));
                    match t.term.kind() {
                        TermKind::Cost => cost += c,
                        TermKind::Constraint => violation += c,
                    }
                }
                self.fold(cost, violation)
            }
        }
    }

    /// [`Objective::cost`] when it is below `bound`, otherwise a value ≥
    /// `bound`: every contribution is ≥ 0 (weights and measures are), so
    /// the sum so far bounds the total from below, and the terms after it
    /// (the terrain walk among them) are not computed once it reaches
    /// `bound`. Below the bound the sum is the same, in the same order, as
    /// `cost`'s. Feasibility rules: the cost terms come first; once they
    /// reach a bound at most the offset, the total does too (feasible, it
    /// is the cost; infeasible, at least the offset).
    pub fn cost_below(&self, ctx: &EvalContext<'_>, bound: f64) -> f64 {
        match self.handling {
            ConstraintHandling::StaticPenalty => {
                let mut total = 0.0;
                for t in &self.terms {
                    total += self.contribution(t.term.kind(), t.weight, t.term.value(ctx));
                    if total >= bound {
                        return total;
                    }
                }
                total
            }
            ConstraintHandling::FeasibilityRules => {
                // Each sum in term order, as `cost` adds them.
                let sum = |kind: TermKind| -> f64 {
                    let mut total = 0.0;
                    for t in self.terms.iter().filter(|t| t.term.kind() == kind) {
                        total += self.contribution(kind, t.weight, t.term.value(ctx));
                    }
                    total
                };
                let cost = sum(TermKind::Cost);
                if cost >= bound && bound <= self.offset {
                    return cost;
                }
                self.fold(cost, sum(TermKind::Constraint))
            }
        }
    }

    /// The feasibility rules' scalar: the cost when nothing is violated,
    /// else the offset plus the violation.
    fn fold(&self, cost: f64, violation: f64) -> f64 {
        if violation > 0.0 {
            self.offset + violation
        } else {
            cost
        }
    }

    /// Every term, with its contribution.
    pub fn breakdown(&self, ctx: &EvalContext<'_>) -> CostBreakdown {
        let terms: Vec<TermValue> = self
            .terms
            .iter()
            .map(|t| {
                let kind = t.term.kind();
                let value = t.term.value(ctx);
                TermValue {
                    name: Cow::Borrowed(t.term.name()),
                    kind,
                    unit: Cow::Borrowed(t.term.unit()),
                    value,
                    weight: t.weight,
                    contribution: self.contribution(kind, t.weight, value),
                }
            })
            .collect();
        let sum = |k: TermKind| -> f64 {
            terms
                .iter()
                .filter(|t| t.kind == k)
                .map(|t| t.contribution)
                .sum()
        };
        let (cost, penalty) = (sum(TermKind::Cost), sum(TermKind::Constraint));
        let (total, infeasible_offset) = match self.handling {
            ConstraintHandling::StaticPenalty => (cost + penalty, None),
            ConstraintHandling::FeasibilityRules => (self.fold(cost, penalty), Some(self.offset)),
        };
        CostBreakdown {
            profile: Cow::Borrowed(self.profile),
            constraint_handling: self.handling,
            terms,
            cost,
            penalty,
            total,
            infeasible_offset,
        }
    }

    /// The violated terms with their measures: constraints above 0, and
    /// costs that are infinite (a profile's way of saying "collision").
    pub fn violated(&self, ctx: &EvalContext<'_>) -> Vec<(&'static str, f64, &'static str)> {
        self.terms
            .iter()
            .filter(|t| t.weight != 0.0)
            .filter_map(|t| {
                let v = t.term.value(ctx);
                let violated = match t.term.kind() {
                    TermKind::Constraint => v > 0.0,
                    TermKind::Cost => !v.is_finite(),
                };
                violated.then(|| (t.term.name(), v, t.term.unit()))
            })
            .collect()
    }
}

/// An upper bound on w1·L + w2·H + w3·S of any feasible path of the
/// scenario, with up to the most points any path may have: every segment is
/// at most the diagonal of the box it must stay in (terrain extent × the
/// altitudes the band allows), every altitude change at most its height, and
/// every turn at most π.
fn feasible_cost_bound(scenario: &Scenario) -> f64 {
    use super::limits::AltitudeReference;
    use super::path::MAX_POINTS;
    let e = scenario.terrain().extent();
    let stats = scenario.terrain().stats();
    let limits = scenario.altitude();
    let (start, goal) = (scenario.start(), scenario.goal());
    let (mut lo, mut hi) = match limits.reference {
        AltitudeReference::Absolute => (limits.min, limits.max),
        AltitudeReference::AboveGround => (stats.min + limits.min, stats.max + limits.max),
    };
    lo = lo.min(start.z).min(goal.z);
    hi = hi.max(start.z).max(goal.z);
    let vertical = hi - lo;
    let diagonal = (e.width().powi(2) + e.height().powi(2) + vertical.powi(2)).sqrt();
    let segments = (MAX_POINTS - 1) as f64;
    let w = scenario.weights();
    // Rounded up to a power of ten so that the offset reads as a marker.
    let bound = w.length * segments * diagonal
        + w.altitude * vertical
        + w.smoothness * segments * std::f64::consts::PI;
    10f64.powi(bound.max(1.0).log10().ceil() as i32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::presets::preset;
    use crate::planning::Point;
    use rand::{Rng, SeedableRng};

    /// Below the bound the cost, bit for bit; at or above it, some value
    /// at or above the bound; for both constraint rules.
    #[test]
    fn cost_below_is_the_cost_or_a_bound_that_loses() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for handling in [
            ConstraintHandling::StaticPenalty,
            ConstraintHandling::FeasibilityRules,
        ] {
            let mut spec = preset("paper-s2").unwrap().scenario;
            spec.constraint_handling = handling;
            let s = Scenario::new(spec, std::sync::Arc::new(crate::terrain::paper())).unwrap();
            let objective = Objective::paper(&s);
            let mut early = 0;
            for _ in 0..3000 {
                let mut points = vec![s.start()];
                let spread = rng.random_range(5.0..500.0);
                for k in 1..=10 {
                    let on_line = s.start() + (s.goal() - s.start()) * (k as f64 / 11.0);
                    points.push(Point::new(
                        (on_line.x + rng.random_range(-spread..spread)).clamp(0.0, 1000.0),
                        (on_line.y + rng.random_range(-spread..spread)).clamp(0.0, 1000.0),
                        rng.random_range(50.0..450.0),
                    ));
                }
                points.push(s.goal());
                let ctx = EvalContext::new(&s, &points);
                let exact = objective.cost(&ctx);
                let bound = if rng.random_bool(0.5) {
                    rng.random_range(300.0..2000.0)
                } else {
                    exact * rng.random_range(0.5..1.5)
                };
                let lazy = objective.cost_below(&EvalContext::new(&s, &points), bound);
                if exact < bound {
                    assert_eq!(lazy.to_bits(), exact.to_bits(), "{handling:?}");
                } else {
                    assert!(
                        lazy >= bound,
                        "{handling:?}: {lazy} < {bound} (exact {exact})"
                    );
                    early += usize::from(lazy != exact);
                }
            }
            // The shortcut is taken, and not always.
            assert!((100..3000).contains(&early), "{handling:?}: {early}");
        }
    }
}
