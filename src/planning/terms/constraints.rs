//! The constraints of the paper's profile. Each measures its violation from
//! the shared sampling or dynamics pass, so a constraint is just a name, a
//! unit and which measurement it reads.

use crate::planning::objective::{CostTerm, EvalContext, TermKind};
use crate::planning::reading::PenaltyReading;

/// A constraint term: its violation measure is 0 when satisfied.
pub struct Constraint {
    name: &'static str,
    unit: &'static str,
    measure: fn(&EvalContext<'_>) -> f64,
}

impl CostTerm for Constraint {
    fn name(&self) -> &'static str {
        self.name
    }
    fn kind(&self) -> TermKind {
        TermKind::Constraint
    }
    fn unit(&self) -> &'static str {
        self.unit
    }
    fn value(&self, ctx: &EvalContext<'_>) -> f64 {
        (self.measure)(ctx)
    }
}

/// Flying lower than `min_clearance` above the ground:
/// ∫ max(0, ground + clearance − z) ds.
pub const TERRAIN_CLEARANCE: Constraint = Constraint {
    name: "terrain_clearance",
    unit: "m²",
    measure: |ctx| ctx.sampled().terrain,
};

/// Entering obstacles: ∫ Σ max(0, r − d) ds, the paper's Σ max(0, d − r)
/// with its sign corrected.
pub const OBSTACLES: Constraint = Constraint {
    name: "obstacles",
    unit: "m²",
    measure: |ctx| ctx.sampled().obstacles,
};

/// Leaving the altitude band (absolute or above ground): ∫ distance outside ds.
pub const ALTITUDE_LIMITS: Constraint = Constraint {
    name: "altitude_limits",
    unit: "m²",
    measure: |ctx| ctx.sampled().altitude,
};

/// Terrain clearance, obstacles and altitude limits under a penalty
/// reading (see [`PenaltyReading`] for the formulas): the constants above
/// for `integrated`, the same names measured at points otherwise.
pub fn sampled_constraints(reading: PenaltyReading) -> [Constraint; 3] {
    const fn at(name: &'static str, measure: fn(&EvalContext<'_>) -> f64) -> Constraint {
        Constraint {
            name,
            unit: "m",
            measure,
        }
    }
    match reading {
        PenaltyReading::Integrated => [TERRAIN_CLEARANCE, OBSTACLES, ALTITUDE_LIMITS],
        PenaltyReading::Linear => [
            at(TERRAIN_CLEARANCE.name, |ctx| ctx.interpolated().terrain),
            at(OBSTACLES.name, |ctx| ctx.interpolated().obstacles),
            at(ALTITUDE_LIMITS.name, |ctx| ctx.interpolated().altitude),
        ],
        PenaltyReading::PointWise => [
            at(TERRAIN_CLEARANCE.name, |ctx| ctx.at_points().terrain),
            at(OBSTACLES.name, |ctx| ctx.at_points().obstacles),
            at(ALTITUDE_LIMITS.name, |ctx| ctx.at_points().altitude),
        ],
    }
}

/// Corners too sharp to fly at the minimum speed: Σ max(0, v_min − v_corner)
/// (see `planning::dynamics`).
pub const TURN_SPEED: Constraint = Constraint {
    name: "turn_speed",
    unit: "m/s",
    measure: |ctx| ctx.dynamics().turn_speed,
};

/// Segments steeper than `max_climb_deg`: Σ of the excess angle.
pub const CLIMB_ANGLE: Constraint = Constraint {
    name: "climb_angle",
    unit: "deg",
    measure: |ctx| ctx.dynamics().climb,
};
