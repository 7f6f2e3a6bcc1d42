//! Typed ids, parsed once where a request names them.
//!
//! An id has exactly one spelling: `job-N`, `study-N` and `terrain-N` with N
//! in canonical decimal (no sign, no leading zero), or `builtin:NAME`. So
//! `job-01`, `job-+1` and `terrain-03` are no ids at all (404), never
//! aliases of `job-1` or `terrain-3`, and the store compares numbers, not
//! strings.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::str::FromStr;

pub const JOB_PREFIX: &str = "job-";
pub const STUDY_PREFIX: &str = "study-";
pub const TERRAIN_PREFIX: &str = "terrain-";
pub const BUILTIN_PREFIX: &str = "builtin:";

/// Not an id of the kind asked for.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0:?} is not an id of this kind")]
pub struct BadId(pub String);

/// N of `PREFIX` + N, when N is written the one canonical way.
fn sequence(prefix: &str, text: &str) -> Option<u64> {
    let digits = text.strip_prefix(prefix)?;
    let n: u64 = digits.parse().ok()?;
    (n.to_string() == digits).then_some(n)
}

macro_rules! sequence_id {
    ($name:ident, $prefix:ident, $doc:literal, $pattern:literal, $example:literal) => {
        #[doc = $doc]
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub struct $name(pub u64);

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "{}{}", $prefix, self.0)
            }
        }

        impl FromStr for $name {
            type Err = BadId;
            fn from_str(text: &str) -> Result<Self, BadId> {
                sequence($prefix, text)
                    .map($name)
                    .ok_or_else(|| BadId(text.to_string()))
            }
        }

        impl Serialize for $name {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.collect_str(self)
            }
        }

        impl<'de> Deserialize<'de> for $name {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let text = String::deserialize(d)?;
                text.parse().map_err(serde::de::Error::custom)
            }
        }

        impl utoipa::PartialSchema for $name {
            fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
                id_schema($pattern, $example)
            }
        }

        impl utoipa::ToSchema for $name {}
    };
}

sequence_id!(
    JobId,
    JOB_PREFIX,
    "A job: `job-N`.",
    "^job-(0|[1-9][0-9]*)$",
    "job-1"
);
sequence_id!(
    StudyId,
    STUDY_PREFIX,
    "A study: `study-N`.",
    "^study-(0|[1-9][0-9]*)$",
    "study-1"
);

/// A terrain: an uploaded one (`terrain-N`) or a built-in (`builtin:NAME`).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum TerrainId {
    User(u64),
    Builtin(String),
}

impl TerrainId {
    /// `builtin:NAME`.
    pub fn builtin(name: &str) -> TerrainId {
        TerrainId::Builtin(name.to_string())
    }

    /// The sequence number of an uploaded terrain.
    pub fn user_seq(&self) -> Option<u64> {
        match self {
            TerrainId::User(n) => Some(*n),
            TerrainId::Builtin(_) => None,
        }
    }
}

impl fmt::Display for TerrainId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TerrainId::User(n) => write!(f, "{TERRAIN_PREFIX}{n}"),
            TerrainId::Builtin(name) => write!(f, "{BUILTIN_PREFIX}{name}"),
        }
    }
}

impl FromStr for TerrainId {
    type Err = BadId;
    fn from_str(text: &str) -> Result<Self, BadId> {
        if let Some(n) = sequence(TERRAIN_PREFIX, text) {
            return Ok(TerrainId::User(n));
        }
        // Built-in names are lower-case words joined by hyphens.
        match text.strip_prefix(BUILTIN_PREFIX) {
            Some(name)
                if !name.is_empty()
                    && name
                        .bytes()
                        .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-') =>
            {
                Ok(TerrainId::Builtin(name.to_string()))
            }
            _ => Err(BadId(text.to_string())),
        }
    }
}

impl Serialize for TerrainId {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for TerrainId {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

impl utoipa::PartialSchema for TerrainId {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        id_schema(
            "^(terrain-(0|[1-9][0-9]*)|builtin:[a-z0-9-]+)$",
            "builtin:paper",
        )
    }
}

impl utoipa::ToSchema for TerrainId {}

fn id_schema(
    pattern: &str,
    example: &str,
) -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
    use utoipa::openapi::schema::{ObjectBuilder, Type};
    ObjectBuilder::new()
        .schema_type(Type::String)
        .pattern(Some(pattern))
        .examples([serde_json::Value::from(example)])
        .into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_id_has_one_spelling() {
        assert_eq!("job-1".parse(), Ok(JobId(1)));
        assert_eq!("job-0".parse(), Ok(JobId(0)));
        assert_eq!(JobId(12).to_string(), "job-12");
        for alias in [
            "job-01",
            "job-+1",
            "job- 1",
            "job-1 ",
            "job-",
            "job-1e0",
            "jobs-1",
            "study-1",
            "job-18446744073709551616",
        ] {
            assert!(alias.parse::<JobId>().is_err(), "{alias}");
        }
        assert_eq!("study-7".parse(), Ok(StudyId(7)));
        assert!("study-07".parse::<StudyId>().is_err());
        assert_eq!("terrain-3".parse(), Ok(TerrainId::User(3)));
        assert_eq!(
            "builtin:spso-christmas".parse(),
            Ok(TerrainId::builtin("spso-christmas"))
        );
        for alias in [
            "terrain-03",
            "terrain-+3",
            "builtin:",
            "builtin:Paper",
            "paper",
        ] {
            assert!(alias.parse::<TerrainId>().is_err(), "{alias}");
        }
        for id in ["terrain-3", "builtin:paper"] {
            assert_eq!(
                id.parse::<TerrainId>().map(|t| t.to_string()),
                Ok(id.into())
            );
        }
    }

    #[test]
    fn ids_are_json_strings_parsed_strictly() {
        assert_eq!(
            serde_json::to_string(&JobId(4)).ok(),
            Some("\"job-4\"".into())
        );
        assert!(serde_json::from_str::<JobId>("\"job-04\"").is_err());
        assert_eq!(
            serde_json::from_str::<TerrainId>("\"terrain-9\"").ok(),
            Some(TerrainId::User(9))
        );
    }
}
