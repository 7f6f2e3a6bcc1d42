//! Which cost profile a scenario is scored with, and how it reads the ground.

use super::error::ValidationErrors;
use super::reading::PaperReading;
use crate::terrain::Terrain;
use serde::{Deserialize, Serialize};

/// The cost profile: `{"profile": "paper"}` (default; optionally with the
/// readings of [`PaperReading`], e.g. `{"profile": "paper", "altitude":
/// "std", "smoothness_unit": "degrees", "penalty": "point_wise"}`) or
/// `{"profile": "spso", ...}` (the SPSO benchmark, `reference/SPSO.md`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "profile", rename_all = "lowercase", deny_unknown_fields)]
pub enum ObjectiveSpec {
    /// f = w1·L + w2·H + w3·S + penalties (the seed paper), under one
    /// reading of its ambiguities (default: Ridgeline's, written
    /// `{"profile": "paper"}` as before the readings existed).
    Paper(PaperReading),
    /// F = b1·J1 + b2·J2 + b3·J3 + b4·J4 (Phung & Ha 2021).
    Spso(SpsoCostParams),
}

impl Default for ObjectiveSpec {
    fn default() -> Self {
        ObjectiveSpec::Paper(PaperReading::default())
    }
}

/// The SPSO benchmark's constants (`MyCost.m`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(default, deny_unknown_fields)]
pub struct SpsoCostParams {
    /// b1, on the path length J1 (5).
    pub length_weight: f64,
    /// b2, on the threat cost J2 (1).
    pub threat_weight: f64,
    /// b3, on the altitude cost J3 (10).
    pub altitude_weight: f64,
    /// b4, on the smoothness cost J4 (1).
    pub smoothness_weight: f64,
    /// Drone size D (1).
    pub drone_size: f64,
    /// Danger distance S beyond a threat's radius (10).
    pub danger_distance: f64,
    /// Turns sharper than this add their angle to J4 (45°).
    pub max_turn_deg: f64,
    /// Climb-angle changes larger than this add to J4 (45°).
    pub max_climb_change_deg: f64,
}

impl Default for SpsoCostParams {
    fn default() -> Self {
        Self {
            length_weight: 5.0,
            threat_weight: 1.0,
            altitude_weight: 10.0,
            smoothness_weight: 1.0,
            drone_size: 1.0,
            danger_distance: 10.0,
            max_turn_deg: 45.0,
            max_climb_change_deg: 45.0,
        }
    }
}

// Written out by hand (see `optim::tagged_schema`): the derived schema
// could validate no object with its `profile`.
impl utoipa::PartialSchema for ObjectiveSpec {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        use crate::optim::tagged_schema::{one_of, variant};
        one_of(
            vec![
                variant::<PaperReading>(
                    "profile",
                    "paper",
                    "f = w1·L + w2·H + w3·S + penalties (the seed paper), under the \
                     reading its optional fields choose (default: rms, radians, integrated).",
                ),
                variant::<SpsoCostParams>(
                    "profile",
                    "spso",
                    "F = b1·J1 + b2·J2 + b3·J3 + b4·J4 (Phung & Ha 2021).",
                ),
            ],
            "The cost profile: `{\"profile\": \"paper\"}` (default; with optional \
             `altitude`, `smoothness_unit` and `penalty` readings) or \
             `{\"profile\": \"spso\", ...}` (the SPSO benchmark, `reference/SPSO.md`).",
        )
    }
}

impl utoipa::ToSchema for ObjectiveSpec {}

/// How a profile reads the ground under a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GroundModel {
    /// Bilinear interpolation between samples.
    Bilinear,
    /// The nearest sample, MATLAB-rounded (the SPSO benchmark's `H(round(y), round(x))`).
    NearestSample,
}

impl GroundModel {
    pub fn height(self, terrain: &Terrain, x: f64, y: f64) -> f64 {
        match self {
            GroundModel::Bilinear => terrain.height_at(x, y),
            GroundModel::NearestSample => terrain.height_nearest(x, y),
        }
    }
}

impl ObjectiveSpec {
    pub fn name(&self) -> &'static str {
        match self {
            ObjectiveSpec::Paper(_) => "paper",
            ObjectiveSpec::Spso(_) => "spso",
        }
    }

    pub fn ground_model(&self) -> GroundModel {
        match self {
            ObjectiveSpec::Paper(_) => GroundModel::Bilinear,
            ObjectiveSpec::Spso(_) => GroundModel::NearestSample,
        }
    }

    /// The paper profile's reading (none for another profile).
    pub fn paper_reading(&self) -> Option<PaperReading> {
        match self {
            ObjectiveSpec::Paper(r) => Some(*r),
            ObjectiveSpec::Spso(_) => None,
        }
    }

    pub(crate) fn validate(&self, errors: &mut ValidationErrors) {
        if let ObjectiveSpec::Spso(p) = self {
            for (name, v) in [
                ("length_weight", p.length_weight),
                ("threat_weight", p.threat_weight),
                ("altitude_weight", p.altitude_weight),
                ("smoothness_weight", p.smoothness_weight),
                ("drone_size", p.drone_size),
                ("danger_distance", p.danger_distance),
                ("max_turn_deg", p.max_turn_deg),
                ("max_climb_change_deg", p.max_climb_change_deg),
            ] {
                let pointer = format!("/objective/{name}");
                if errors.check_finite(&pointer, v) && v < 0.0 {
                    errors.push(pointer, format!("must be ≥ 0, got {v}"));
                }
            }
        }
    }
}
