//! Altitude limits, vehicle limits and objective weights of a scenario.

use super::bounds::{MAX_ACCELERATION, MAX_ALTITUDE, MAX_SPEED, MAX_WEIGHT};
use super::error::ValidationErrors;
use serde::{Deserialize, Serialize};

/// What the altitude limits are measured from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum AltitudeReference {
    /// Altitude in the terrain's height reference (the paper's 50–450 m).
    Absolute,
    /// Height above the ground directly below (a fleet's 120 m AGL ceiling).
    AboveGround,
}

impl AltitudeReference {
    /// The name used in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            AltitudeReference::Absolute => "absolute",
            AltitudeReference::AboveGround => "above_ground",
        }
    }
}

/// z ∈ [min, max], measured as `reference` says.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AltitudeLimits {
    pub reference: AltitudeReference,
    /// Lowest allowed altitude (m; above ground: ≥ 0).
    #[schema(minimum = -100000.0, maximum = 100000.0)]
    pub min: f64,
    /// Highest allowed altitude (m), above `min`.
    #[schema(minimum = -100000.0, maximum = 100000.0)]
    pub max: f64,
}

impl AltitudeLimits {
    pub fn absolute(min: f64, max: f64) -> Self {
        Self {
            reference: AltitudeReference::Absolute,
            min,
            max,
        }
    }

    /// How far `z` (absolute) lies outside the limits given the ground below.
    pub fn violation(&self, z: f64, ground: f64) -> f64 {
        let h = match self.reference {
            AltitudeReference::Absolute => z,
            AltitudeReference::AboveGround => z - ground,
        };
        (self.min - h).max(0.0) + (h - self.max).max(0.0)
    }

    pub(crate) fn validate(&self, errors: &mut ValidationErrors) {
        let ok_min =
            errors.check_within("/altitude/min", self.min, -MAX_ALTITUDE, MAX_ALTITUDE, " m");
        let ok_max =
            errors.check_within("/altitude/max", self.max, -MAX_ALTITUDE, MAX_ALTITUDE, " m");
        if ok_min && ok_max && self.min >= self.max {
            errors.push(
                "/altitude/max",
                format!(
                    "must be greater than altitude.min ({} m), got {} m",
                    self.min, self.max
                ),
            );
        }
        if ok_min && self.reference == AltitudeReference::AboveGround && self.min < 0.0 {
            errors.push(
                "/altitude/min",
                format!("an above-ground minimum must be ≥ 0 m, got {}", self.min),
            );
        }
    }
}

/// Speed and acceleration limits of the vehicle (paper: v 5–30 m/s, a −5…5 m/s²).
///
/// The dynamic model checks them along the path: the speed profile the
/// turns allow, and the climb and descent angles.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct VehicleLimits {
    /// Slowest speed the vehicle may fly (m/s); > 0 for a fixed wing, small for a multirotor.
    #[schema(exclusive_minimum = 0.0, maximum = 1000.0)]
    pub speed_min: f64,
    /// Fastest speed (m/s), at least `speed_min`.
    #[schema(exclusive_minimum = 0.0, maximum = 1000.0)]
    pub speed_max: f64,
    /// Strongest deceleration along the path (m/s², negative).
    #[schema(minimum = -1000.0, exclusive_maximum = 0.0)]
    pub accel_min: f64,
    /// Strongest acceleration along the path (m/s², positive).
    #[schema(exclusive_minimum = 0.0, maximum = 1000.0)]
    pub accel_max: f64,
    /// Steepest climb or descent of a segment (degrees); none when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(exclusive_minimum = 0.0, maximum = 90.0)]
    pub max_climb_deg: Option<f64>,
}

impl VehicleLimits {
    /// The paper's vehicle: v ∈ [5, 30] m/s, a ∈ [−5, 5] m/s², no climb limit.
    pub fn paper() -> Self {
        Self {
            speed_min: 5.0,
            speed_max: 30.0,
            accel_min: -5.0,
            accel_max: 5.0,
            max_climb_deg: None,
        }
    }

    /// Largest sideways (centripetal) acceleration in a turn: the dynamic
    /// model allows no more than the along-track limits in either sense.
    pub fn lateral_accel(&self) -> f64 {
        self.accel_max.min(-self.accel_min)
    }

    pub(crate) fn validate(&self, errors: &mut ValidationErrors) {
        let p = "/vehicle";
        let speed = |errors: &mut ValidationErrors, name: &str, v: f64| {
            errors.check_within(&format!("{p}/{name}"), v, f64::MIN, MAX_SPEED, " m/s")
        };
        let vmin = speed(errors, "speed_min", self.speed_min);
        let vmax = speed(errors, "speed_max", self.speed_max);
        if vmin && self.speed_min <= 0.0 {
            errors.push(
                format!("{p}/speed_min"),
                format!("must be greater than 0 m/s, got {}", self.speed_min),
            );
        }
        if vmin && vmax && self.speed_max < self.speed_min {
            errors.push(
                format!("{p}/speed_max"),
                format!(
                    "must be at least speed_min ({} m/s), got {}",
                    self.speed_min, self.speed_max
                ),
            );
        }
        let accel = |errors: &mut ValidationErrors, name: &str, v: f64| {
            errors.check_within(
                &format!("{p}/{name}"),
                v,
                -MAX_ACCELERATION,
                MAX_ACCELERATION,
                " m/s²",
            )
        };
        if accel(errors, "accel_min", self.accel_min) && self.accel_min >= 0.0 {
            errors.push(
                format!("{p}/accel_min"),
                format!(
                    "must be negative (a deceleration), got {} m/s²",
                    self.accel_min
                ),
            );
        }
        if accel(errors, "accel_max", self.accel_max) && self.accel_max <= 0.0 {
            errors.push(
                format!("{p}/accel_max"),
                format!("must be positive, got {} m/s²", self.accel_max),
            );
        }
        if let Some(c) = self.max_climb_deg {
            if errors.check_finite(&format!("{p}/max_climb_deg"), c) && !(c > 0.0 && c <= 90.0) {
                errors.push(
                    format!("{p}/max_climb_deg"),
                    format!("must be in (0, 90] degrees, got {c}"),
                );
            }
        }
    }
}

/// Weights of the paper's objective f = w1·L + w2·H + w3·S (paper: 0.5, 0.3, 0.2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Weights {
    /// w1, on the path length L (m).
    #[schema(minimum = 0.0, maximum = 1e6)]
    pub length: f64,
    /// w2, on the RMS altitude change H (m).
    #[schema(minimum = 0.0, maximum = 1e6)]
    pub altitude: f64,
    /// w3, on the total turning S (radians).
    #[schema(minimum = 0.0, maximum = 1e6)]
    pub smoothness: f64,
}

impl Weights {
    pub fn paper() -> Self {
        Self {
            length: 0.5,
            altitude: 0.3,
            smoothness: 0.2,
        }
    }

    pub(crate) fn validate(&self, errors: &mut ValidationErrors) {
        for (name, w) in [
            ("length", self.length),
            ("altitude", self.altitude),
            ("smoothness", self.smoothness),
        ] {
            let pointer = format!("/weights/{name}");
            if errors.check_within(&pointer, w, f64::MIN, MAX_WEIGHT, "") && w < 0.0 {
                errors.push(pointer, format!("must be ≥ 0, got {w}"));
            }
        }
    }
}

impl Default for Weights {
    fn default() -> Self {
        Self::paper()
    }
}

impl Default for VehicleLimits {
    fn default() -> Self {
        Self::paper()
    }
}
