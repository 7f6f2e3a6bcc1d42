//! How many free waypoints a path has: a number, or `"auto"`.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// `"waypoints": 24` or `"waypoints": "auto"`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WaypointCount {
    /// Exactly this many (1–64).
    Fixed(usize),
    /// Chosen by the guided planner from the terrain and the band (see
    /// `GuidedRoute::auto_waypoints`); the result reports the count used.
    Auto,
}

impl From<usize> for WaypointCount {
    fn from(n: usize) -> Self {
        WaypointCount::Fixed(n)
    }
}

impl Serialize for WaypointCount {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            WaypointCount::Fixed(n) => s.serialize_u64(*n as u64),
            WaypointCount::Auto => s.serialize_str("auto"),
        }
    }
}

impl<'de> Deserialize<'de> for WaypointCount {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Number(u64),
            Text(String),
        }
        match Raw::deserialize(d)
            .map_err(|_| serde::de::Error::custom("expected a whole number or \"auto\""))?
        {
            Raw::Number(n) => usize::try_from(n)
                .map(WaypointCount::Fixed)
                .map_err(|_| serde::de::Error::custom("too large")),
            Raw::Text(t) if t == "auto" => Ok(WaypointCount::Auto),
            Raw::Text(t) => Err(serde::de::Error::custom(format!(
                "expected a whole number or \"auto\", got {t:?}"
            ))),
        }
    }
}

impl utoipa::PartialSchema for WaypointCount {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        use utoipa::openapi::schema::{ObjectBuilder, OneOfBuilder, Type};
        OneOfBuilder::new()
            .item(
                ObjectBuilder::new()
                    .schema_type(Type::Integer)
                    .minimum(Some(1))
                    .maximum(Some(super::path::MAX_WAYPOINTS))
                    .description(Some("Exactly this many free waypoints.")),
            )
            .item(
                ObjectBuilder::new()
                    .schema_type(Type::String)
                    .enum_values(Some(["auto"]))
                    .description(Some(
                        "As many as the guided planner's route has turning points \
                         (at most 64); the result reports the count used.",
                    )),
            )
            .description(Some(
                "Free waypoints between start and goal: 1–64 (paper: 10), or \"auto\".",
            ))
            .into()
    }
}

impl utoipa::ToSchema for WaypointCount {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_and_auto_round_trip() {
        for (json, value) in [
            ("24", WaypointCount::Fixed(24)),
            ("\"auto\"", WaypointCount::Auto),
        ] {
            assert_eq!(serde_json::from_str::<WaypointCount>(json).unwrap(), value);
            assert_eq!(serde_json::to_string(&value).unwrap(), json);
        }
        for bad in ["\"many\"", "-1", "2.5", "null"] {
            let e = serde_json::from_str::<WaypointCount>(bad)
                .unwrap_err()
                .to_string();
            assert!(e.contains("auto"), "{bad}: {e}");
        }
    }
}
