//! The objective as a weighted sum of cost terms (OMPL's
//! `MultiOptimizationObjective`): each term is a small type, a cost profile
//! is a list of terms and weights over the same decoded path.

use super::constraint_handling::ConstraintHandling;
use super::dynamics::{self, CornerPass, DynamicsViolations};
use super::geometry::Point;
use super::point_sampling::{interpolated_violations, point_violations};
use super::profile::{ObjectiveSpec, SpsoCostParams};
use super::reading::{PaperReading, SmoothnessUnit};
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
    /// The `point_wise` and `linear` readings' measures.
    at_points: OnceCell<SampledViolations>,
    interpolated: OnceCell<SampledViolations>,
    corners: OnceCell<CornerPass>,
}

impl<'a> EvalContext<'a> {
    pub fn new(scenario: &'a Scenario, points: &'a [Point]) -> Self {
        Self {
            scenario,
            points,
            sampled: OnceCell::new(),
            at_points: OnceCell::new(),
            interpolated: OnceCell::new(),
            corners: OnceCell::new(),
        }
    }

    /// The sampled constraints integrated along the segments (the
    /// `integrated` penalty reading).
    pub fn sampled(&self) -> &SampledViolations {
        self.sampled
            .get_or_init(|| sampled_violations(self.scenario, self.points))
    }

    /// The sampled constraints at the path's points (`point_wise`).
    pub fn at_points(&self) -> &SampledViolations {
        self.at_points
            .get_or_init(|| point_violations(self.scenario, self.points))
    }

    /// The sampled constraints summed at points along the segments (`linear`).
    pub fn interpolated(&self) -> &SampledViolations {
        self.interpolated
            .get_or_init(|| interpolated_violations(self.scenario, self.points))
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
    /// The paper profile's reading, when it is not the default (rms,
    /// radians, integrated); absent otherwise, so that a default breakdown
    /// reads as before the readings existed (see `paper_reading`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reading: Option<PaperReading>,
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

impl CostBreakdown {
    /// The reading the paper profile's terms were computed under (none for
    /// another profile).
    pub fn paper_reading(&self) -> Option<PaperReading> {
        (self.profile == "paper").then(|| self.reading.unwrap_or_default())
    }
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
    /// The paper profile's reading (none for another profile).
    reading: Option<PaperReading>,
    terms: Vec<WeightedTerm>,
    handling: ConstraintHandling,
    /// Bound on the cost of a feasible path (feasibility rules).
    offset: f64,
}

impl Objective {
    /// The profile the scenario asks for.
    pub fn for_scenario(scenario: &Scenario) -> Objective {
        match &scenario.spec().objective {
            ObjectiveSpec::Paper(_) => Self::paper(scenario),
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
            reading: None,
            terms: terms
                .into_iter()
                .map(|(term, weight)| WeightedTerm { term, weight })
                .collect(),
            handling: ConstraintHandling::StaticPenalty,
            offset: 0.0,
        }
    }

    /// The paper's profile: f = w1·L + w2·H + w3·S + penalties (terrain
    /// clearance, obstacles, altitude limits, turn speed, climb angle),
    /// under the scenario's reading of it (the default one if the scenario
    /// has another profile). The terms keep their names under every
    /// reading (`altitude_change` is H, `turning` is S); their units and
    /// the breakdown's `reading` say which.
    pub fn paper(scenario: &Scenario) -> Objective {
        let reading = scenario
            .spec()
            .objective
            .paper_reading()
            .unwrap_or_default();
        let w = scenario.weights();
        let lambda = scenario.penalty_weight();
        let [terrain, obstacles, altitude] = terms::sampled_constraints(reading.penalty);
        let terms: Vec<(Box<dyn CostTerm>, f64)> = vec![
            (Box::new(terms::Length), w.length),
            (
                Box::new(terms::AltitudeChange(reading.altitude)),
                w.altitude,
            ),
            (
                Box::new(terms::Turning(reading.smoothness_unit)),
                w.smoothness,
            ),
            (Box::new(terrain), lambda),
            (Box::new(obstacles), lambda),
            (Box::new(altitude), lambda),
            (Box::new(terms::TURN_SPEED), lambda),
            (Box::new(terms::CLIMB_ANGLE), lambda),
        ];
        let mut objective = Self::from_terms("paper", terms);
        objective.reading = Some(reading);
        objective.handling = scenario.constraint_handling();
        objective.offset = feasible_cost_bound(scenario, reading.smoothness_unit);
        objective
    }

    /// The paper profile's reading (none for another profile).
    pub fn reading(&self) -> Option<PaperReading> {
        self.reading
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
            reading: self.reading.filter(|r| !r.is_default()),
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
/// altitudes the band allows), every altitude change (and the altitudes'
/// spread) at most its height, and every turn at most π (180 in degrees).
fn feasible_cost_bound(scenario: &Scenario, smoothness: SmoothnessUnit) -> f64 {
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
    let half_turn = match smoothness {
        SmoothnessUnit::Radians => std::f64::consts::PI,
        SmoothnessUnit::Degrees => 180.0,
    };
    // Rounded up to a power of ten so that the offset reads as a marker.
    let bound = w.length * segments * diagonal
        + w.altitude * vertical
        + w.smoothness * segments * half_turn;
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

    /// A path that breaks every constraint the paper presets can break:
    /// low over the hill, through the columns, above the ceiling, with a
    /// hairpin.
    fn rough_path(s: &Scenario) -> Vec<Point> {
        vec![
            s.start(),
            Point::new(210.0, 390.0, 60.0),
            Point::new(300.0, 300.0, 120.0),
            Point::new(330.0, 300.0, 460.0),
            Point::new(320.0, 310.0, 200.0),
            Point::new(395.0, 205.0, 80.0),
            Point::new(450.0, 150.0, 250.0),
            s.goal(),
        ]
    }

    /// The default reading scores bit for bit as before the readings
    /// existed: the totals and terms below were printed by the code of
    /// commit eb86745 (`cost`, and `breakdown` term by term).
    #[test]
    fn the_default_reading_costs_exactly_what_it_cost_before() {
        let expected: [(&str, ConstraintHandling, u64); 4] = [
            (
                "paper-s1",
                ConstraintHandling::StaticPenalty,
                0x4193b74ce5385824,
            ),
            (
                "paper-s1",
                ConstraintHandling::FeasibilityRules,
                0x41064d11e426c6d6,
            ),
            (
                "paper-s2",
                ConstraintHandling::StaticPenalty,
                0x4193d67bd0884e38,
            ),
            (
                "paper-s2",
                ConstraintHandling::FeasibilityRules,
                0x41065d092555dc61,
            ),
        ];
        // length, altitude_change, turning, terrain_clearance, obstacles
        // (paper-s1; paper-s2's below), altitude_limits, turn_speed, climb_angle.
        let terms_s1: [u64; 8] = [
            0x40952336aa79805f,
            0x4066dd36c993ae26,
            0x4020460d7f9cb22a,
            0x40e99b77c6c198cc,
            0x40dd706f93af89ef,
            0x40591129af125ae6,
            0x3fded65468ca6f50,
            0,
        ];
        for (name, handling, bits) in expected {
            let mut spec = preset(name).unwrap().scenario;
            spec.constraint_handling = handling;
            let s = Scenario::new(spec, std::sync::Arc::new(crate::terrain::paper())).unwrap();
            let o = Objective::for_scenario(&s);
            assert_eq!(o.reading(), Some(PaperReading::default()));
            let pts = rough_path(&s);
            let cost = o.cost(&EvalContext::new(&s, &pts));
            assert_eq!(cost.to_bits(), bits, "{name} {handling:?}: {cost}");
            let lazy = o.cost_below(&EvalContext::new(&s, &pts), f64::INFINITY);
            assert_eq!(lazy.to_bits(), bits, "{name} {handling:?}");
            let b = o.breakdown(&EvalContext::new(&s, &pts));
            assert_eq!(b.total.to_bits(), bits);
            assert_eq!(b.reading, None);
            let mut terms = terms_s1;
            if name == "paper-s2" {
                terms[4] = 0x40ddf0299d283649;
            }
            let got: Vec<u64> = b.terms.iter().map(|t| t.value.to_bits()).collect();
            assert_eq!(got, terms, "{name}");
        }
    }

    /// A guided, polished NQSMA plan on paper-s1 ends at the same cost, and
    /// its breakdown writes the same JSON, as before the readings existed.
    #[test]
    fn a_default_plan_is_byte_identical_to_before() {
        use crate::optim::{AlgorithmSpec, Budget};
        use crate::planning::{plan, PlanSettings, Planner};
        let s = Scenario::new(
            preset("paper-s1").unwrap().scenario,
            std::sync::Arc::new(crate::terrain::paper()),
        )
        .unwrap();
        let planner = Planner::new(std::sync::Arc::new(s)).unwrap();
        let settings = PlanSettings::job(AlgorithmSpec::default(), Budget::new(20, 10), 7);
        let r = plan(&planner, &settings, &mut crate::optim::NoObserver).unwrap();
        assert_eq!(r.report.breakdown.total.to_bits(), 0x4075f53032466116);
        assert_eq!(
            serde_json::to_string(&r.report.breakdown).unwrap(),
            concat!(
                r#"{"profile":"paper","constraint_handling":"static_penalty","terms":["#,
                r#"{"name":"length","kind":"cost","unit":"m","value":691.2355232008025,"weight":0.5,"contribution":345.61776160040125},"#,
                r#"{"name":"altitude_change","kind":"cost","unit":"m","value":18.318783706082247,"weight":0.3,"contribution":5.495635111824674},"#,
                r#"{"name":"turning","kind":"cost","unit":"rad","value":1.0543499183650127,"weight":0.2,"contribution":0.21086998367300255},"#,
                r#"{"name":"terrain_clearance","kind":"constraint","unit":"m²","value":0.0,"weight":1000.0,"contribution":0.0},"#,
                r#"{"name":"obstacles","kind":"constraint","unit":"m²","value":0.0,"weight":1000.0,"contribution":0.0},"#,
                r#"{"name":"altitude_limits","kind":"constraint","unit":"m²","value":0.0,"weight":1000.0,"contribution":0.0},"#,
                r#"{"name":"turn_speed","kind":"constraint","unit":"m/s","value":0.0,"weight":1000.0,"contribution":0.0},"#,
                r#"{"name":"climb_angle","kind":"constraint","unit":"deg","value":0.0,"weight":1000.0,"contribution":0.0}],"#,
                r#""cost":351.3242666958989,"penalty":0.0,"total":351.3242666958989}"#
            )
        );
    }

    /// Every reading: `cost_below` is still `cost` below the bound, and the
    /// contributions add up to the total under the static penalty.
    #[test]
    fn every_reading_keeps_the_lazy_sum_exact() {
        use crate::planning::reading::{AltitudeReading, PenaltyReading};
        for altitude in [AltitudeReading::Rms, AltitudeReading::Std] {
            for unit in [SmoothnessUnit::Radians, SmoothnessUnit::Degrees] {
                for penalty in [
                    PenaltyReading::Integrated,
                    PenaltyReading::Linear,
                    PenaltyReading::PointWise,
                ] {
                    let reading = PaperReading {
                        altitude,
                        smoothness_unit: unit,
                        penalty,
                    };
                    let mut spec = preset("paper-s2").unwrap().scenario;
                    spec.objective = ObjectiveSpec::Paper(reading);
                    let s =
                        Scenario::new(spec, std::sync::Arc::new(crate::terrain::paper())).unwrap();
                    let o = Objective::for_scenario(&s);
                    let pts = rough_path(&s);
                    let cost = o.cost(&EvalContext::new(&s, &pts));
                    let below = o.cost_below(&EvalContext::new(&s, &pts), cost * 2.0);
                    assert_eq!(cost.to_bits(), below.to_bits(), "{reading:?}");
                    let b = o.breakdown(&EvalContext::new(&s, &pts));
                    assert_eq!(b.paper_reading(), Some(reading));
                    let sum: f64 = b.terms.iter().map(|t| t.contribution).sum();
                    assert!((sum - cost).abs() <= 1e-9 * cost, "{reading:?}");
                    // Every sampled constraint is violated by this path,
                    // under every reading.
                    assert!(b.terms[3..6].iter().all(|t| t.value > 0.0), "{reading:?}");
                }
            }
        }
    }
}
