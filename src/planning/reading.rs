//! Readings of the paper's objective where its text is ambiguous.
//!
//! The paper states f = w1·L + w2·H + w3·S + penalties, with H "the root
//! mean square of altitude variations", S "path smoothness" and the
//! obstacle penalty P = Σ_{i=1}^{m} max(0, d_i − r_i) at "a path point".
//! Each choice below changes how algorithms rank (on paper-s1, S is
//! 0.1–0.3 % of f in radians, 4–13 % in degrees; the point-wise penalty
//! puts MTBO ahead of NQSMA: docs/science.md, "Readings of the paper's objective"),
//! so each is an option of `{"profile": "paper"}`, defaulting to
//! what Ridgeline has always computed. A default field is not written, so
//! `{"profile": "paper"}` still reads and writes as before.
//!
//! Notation: the path is p_0 (start), p_1 … p_{n−2} (the free waypoints),
//! p_{n−1} (goal), p_j = (x_j, y_j, z_j).

use serde::{Deserialize, Deserializer, Serialize};

/// One reading of the paper's objective: how H, S and the sampled
/// penalties are computed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct PaperReading {
    /// H, the altitude term: `rms` (default) or `std`.
    #[serde(skip_serializing_if = "is_default")]
    pub altitude: AltitudeReading,
    /// The unit S, the sum of turning angles, is counted in: `radians`
    /// (default) or `degrees`.
    #[serde(skip_serializing_if = "is_default")]
    pub smoothness_unit: SmoothnessUnit,
    /// How terrain clearance, obstacles and altitude limits are measured:
    /// `integrated` (default), `linear` or `point_wise`. (Turn speed and
    /// climb angle are sums over corners and segments under every reading.)
    #[serde(skip_serializing_if = "is_default")]
    pub penalty: PenaltyReading,
}

// Written out by hand (see `optim::tagged_schema`): derived, each inlined
// enum field with a default would be an `allOf` no string satisfies.
impl utoipa::PartialSchema for PaperReading {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        use crate::optim::tagged_schema::enum_field;
        use utoipa::openapi::schema::{AdditionalProperties, ObjectBuilder};
        ObjectBuilder::new()
            .property(
                "altitude",
                enum_field::<AltitudeReading>("H, the altitude term: `rms` (default) or `std`."),
            )
            .property(
                "smoothness_unit",
                enum_field::<SmoothnessUnit>(
                    "The unit S, the sum of turning angles, is counted in: `radians` \
                     (default) or `degrees`.",
                ),
            )
            .property(
                "penalty",
                enum_field::<PenaltyReading>(
                    "How terrain clearance, obstacles and altitude limits are measured: \
                     `integrated` (default), `linear` or `point_wise` (turn speed and \
                     climb angle are sums over corners and segments under every reading).",
                ),
            )
            .additional_properties(Some(AdditionalProperties::FreeForm(false)))
            .description(Some(
                "One reading of the paper's objective: how H, S and the sampled \
                 penalties are computed. Every field is optional (its default).",
            ))
            .build()
            .into()
    }
}

impl utoipa::ToSchema for PaperReading {}

fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

/// [`PaperReading`] as it is read.
#[derive(Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Fields {
    altitude: AltitudeReading,
    smoothness_unit: SmoothnessUnit,
    penalty: PenaltyReading,
}

impl<'de> Deserialize<'de> for PaperReading {
    /// Inside the profile's tagged object serde keeps no path, so a bad
    /// value's error would not say whose it is: it is prefixed with the
    /// field's name (`penalty: unknown variant ...`).
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let f: Fields = serde_path_to_error::deserialize(d).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            if path == "." {
                inner
            } else {
                D::Error::custom(format_args!("{path}: {inner}"))
            }
        })?;
        Ok(PaperReading {
            altitude: f.altitude,
            smoothness_unit: f.smoothness_unit,
            penalty: f.penalty,
        })
    }
}

impl PaperReading {
    /// Whether this is the reading Ridgeline has always used.
    pub fn is_default(&self) -> bool {
        is_default(self)
    }

    /// `altitude rms, smoothness radians, penalty integrated`, for reports.
    pub fn describe(&self) -> String {
        format!(
            "altitude {}, smoothness {}, penalty {}",
            self.altitude.as_str(),
            self.smoothness_unit.as_str(),
            self.penalty.as_str()
        )
    }
}

/// H, the paper's "root mean square of altitude variations".
///
/// - `rms` (default): the RMS of the altitude changes between successive
///   points, H = √( Σ_{j=1}^{n−1} (z_j − z_{j−1})² / (n − 1) ) (m).
/// - `std`: the (population) standard deviation of the points' altitudes,
///   start and goal included, H = √( Σ_{j=0}^{n−1} (z_j − z̄)² / n ),
///   z̄ = Σ z_j / n (m): "variation" read as spread about the mean.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum AltitudeReading {
    /// √(mean of (z_j − z_{j−1})²) over the n − 1 segments.
    #[default]
    Rms,
    /// √(mean of (z_j − z̄)²) over the n points.
    Std,
}

impl AltitudeReading {
    pub fn as_str(self) -> &'static str {
        match self {
            AltitudeReading::Rms => "rms",
            AltitudeReading::Std => "std",
        }
    }
}

/// The unit of S = Σ_{j=1}^{n−2} θ_j, θ_j the 3-D angle between
/// p_j − p_{j−1} and p_{j+1} − p_j.
///
/// - `radians` (default): S = Σ θ_j (rad).
/// - `degrees`: S = (180/π)·Σ θ_j (deg), the same path's S times 57.3.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum SmoothnessUnit {
    /// S = Σ θ_j (rad).
    #[default]
    Radians,
    /// S = (180/π)·Σ θ_j (deg).
    Degrees,
}

impl SmoothnessUnit {
    pub fn as_str(self) -> &'static str {
        match self {
            SmoothnessUnit::Radians => "radians",
            SmoothnessUnit::Degrees => "degrees",
        }
    }
}

/// How the paper's point penalty P = Σ_i max(0, ·) is applied to a path,
/// for the three constraints measured against the ground and obstacles.
/// With g(p) the violation at one point p (each constraint its own):
/// terrain clearance g = max(0, ground(x, y) + min_clearance − z);
/// obstacles g = Σ_i max(0, r_i − d_i(p)) (the paper's sign corrected:
/// d_i to a column's axis or a sphere's centre, or the depth under a
/// tower's top); altitude limits g = max(0, min − h) + max(0, h − max),
/// h = z (absolute) or z − ground (above ground).
///
/// - `integrated` (default): g integrated along every segment,
///   v = Σ_segments ∫ g ds (m²), exactly (`planning::sampling`: the ground
///   on each DEM piece, obstacle chords in closed form).
/// - `linear`: g summed at points linearly interpolated along the
///   segments, v = g(p_{n−1}) + Σ_{j=0}^{n−2} Σ_{k=0}^{K_j−1}
///   g(p_j + (k/K_j)·(p_{j+1} − p_j)), K_j = max(1, ⌈|p_{j+1} − p_j| / Δ⌉)
///   (at most 65,536), Δ the scenario's sample step (≤ one DEM cell, ≤
///   half the smallest obstacle radius) (m): the paper's sum over "path
///   points" with the path read as the polyline it flies, sampled every
///   ≤ Δ; it is at least the `point_wise` sum (every p_j is a sample), about
///   the `integrated` measure over Δ, and a violation thinner than Δ can
///   be missed. (The violation is linear in its depth under every reading:
///   what the paper leaves open is where it is taken, not its shape.)
/// - `point_wise`: the paper's literal sum over the path's points only,
///   v = Σ_{j=0}^{n−1} g(p_j) (m): a segment may cross an obstacle or the
///   ground between two clear points at no cost.
///
/// The reading also decides feasibility (every measure 0), so under
/// `linear` and `point_wise` a "feasible" path may cut a corner of an
/// obstacle or the ground; the metrics (least terrain clearance, closest
/// obstacle approach) stay exact along the segments.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum PenaltyReading {
    /// Σ_segments ∫ g ds, exact (m²).
    #[default]
    Integrated,
    /// Σ of g at points every ≤ Δ along the segments (m).
    Linear,
    /// Σ of g at the path's points: start, waypoints, goal (m).
    PointWise,
}

impl PenaltyReading {
    pub fn as_str(self) -> &'static str {
        match self {
            PenaltyReading::Integrated => "integrated",
            PenaltyReading::Linear => "linear",
            PenaltyReading::PointWise => "point_wise",
        }
    }

    /// Unit of the three sampled constraints' measures.
    pub fn unit(self) -> &'static str {
        match self {
            PenaltyReading::Integrated => "m²",
            PenaltyReading::Linear | PenaltyReading::PointWise => "m",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::ObjectiveSpec;
    use serde_json::json;

    /// The schemas accept every reading as its JSON string, with the
    /// defaults documented, and refuse anything else.
    #[test]
    fn schemas_validate_the_readings() {
        let objective = serde_json::to_value(<ObjectiveSpec as utoipa::PartialSchema>::schema())
            .expect("schema");
        let reading = serde_json::to_value(<PaperReading as utoipa::PartialSchema>::schema())
            .expect("schema");
        let objective = jsonschema::validator_for(&objective).expect("valid schema");
        let reading_schema = jsonschema::validator_for(&reading).expect("valid schema");
        for good in [
            json!({}),
            json!({"altitude": "std"}),
            json!({"altitude": "rms", "smoothness_unit": "degrees", "penalty": "point_wise"}),
            json!({"penalty": "linear"}),
        ] {
            assert!(reading_schema.is_valid(&good), "{good}");
            let mut tagged = good.clone();
            tagged["profile"] = json!("paper");
            assert!(objective.is_valid(&tagged), "{tagged}");
            serde_json::from_value::<ObjectiveSpec>(tagged).expect("parses");
        }
        for bad in [
            json!({"altitude": "mean"}),
            json!({"penalty": "pointwise"}),
            json!({"smoothness_unit": 1}),
            json!({"smoothness": "degrees"}),
        ] {
            assert!(!reading_schema.is_valid(&bad), "{bad}");
            let mut tagged = bad.clone();
            tagged["profile"] = json!("paper");
            assert!(!objective.is_valid(&tagged), "{tagged}");
        }
        let penalty = &reading["properties"]["penalty"];
        assert_eq!(penalty["default"], "integrated");
        assert_eq!(
            penalty["enum"],
            json!(["integrated", "linear", "point_wise"])
        );
        let note = penalty["description"].as_str().expect("description");
        assert!(note.starts_with("How terrain clearance"), "{note}");
        assert!(note.contains("Σ_{j=0}^{n−1} g(p_j)"), "{note}");
    }

    #[test]
    fn a_bad_value_names_its_field() {
        for (field, value, expected) in [
            (
                "altitude",
                json!("mean"),
                "altitude: unknown variant `mean`, expected `rms` or `std`",
            ),
            (
                "smoothness_unit",
                json!("gon"),
                "smoothness_unit: unknown variant `gon`",
            ),
            (
                "penalty",
                json!(true),
                "penalty: invalid type: boolean `true`",
            ),
        ] {
            let e =
                serde_json::from_value::<ObjectiveSpec>(json!({"profile": "paper", field: value}))
                    .expect_err("refused");
            assert!(e.to_string().starts_with(expected), "{e}");
        }
        let e = serde_json::from_value::<ObjectiveSpec>(json!({"profile": "paper", "unit": "deg"}))
            .expect_err("refused");
        assert!(
            e.to_string().starts_with("unit: unknown field `unit`"),
            "{e}"
        );
    }

    #[test]
    fn describe_names_every_choice() {
        let r = PaperReading {
            altitude: AltitudeReading::Std,
            smoothness_unit: SmoothnessUnit::Degrees,
            penalty: PenaltyReading::PointWise,
        };
        assert_eq!(
            r.describe(),
            "altitude std, smoothness degrees, penalty point_wise"
        );
        assert!(!r.is_default() && PaperReading::default().is_default());
        // `as_str` is the JSON name.
        assert_eq!(serde_json::to_value(r.penalty).unwrap(), r.penalty.as_str());
        assert_eq!(
            serde_json::to_value(r.altitude).unwrap(),
            r.altitude.as_str()
        );
        assert_eq!(
            serde_json::to_value(r.smoothness_unit).unwrap(),
            r.smoothness_unit.as_str()
        );
    }
}
