//! Typed ids, parsed once where a request names them.
//!
//! A job, study or uploaded terrain is named by its prefix and a UUIDv7
//! (`job-0193d5e2-4b7a-7c1e-9f3a-2d6b8e0c4a51`): 74 random bits, so one
//! key cannot guess another's ids, and a creation time that sorts. Records
//! made before ids were random keep their serial ids (`job-12`), which
//! still resolve. Built-in terrains are `builtin:NAME`.
//!
//! An id has exactly one spelling: the UUID lower-case and hyphenated, a
//! serial in canonical decimal (no sign, no leading zero). So `job-01`,
//! `job-+1` and an upper-case UUID are no ids at all (404), never aliases,
//! and the stores compare ids as they are written.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::str::FromStr;
use std::time::{SystemTime, UNIX_EPOCH};
use uuid::Uuid;

pub const JOB_PREFIX: &str = "job-";
pub const STUDY_PREFIX: &str = "study-";
pub const TERRAIN_PREFIX: &str = "terrain-";
pub const BUILTIN_PREFIX: &str = "builtin:";

/// Not an id of the kind asked for.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0:?} is not an id of this kind")]
pub struct BadId(pub String);

/// What follows an id's prefix.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Token {
    /// A number from a sequence: ids issued before they were random.
    Serial(u64),
    /// A UUIDv7: every id issued now.
    Random(Uuid),
}

impl Token {
    /// A new UUIDv7 from the clock and 74 bits of the thread's CSPRNG.
    /// No counter within the millisecond (as `Uuid::now_v7` keeps), so no
    /// id can be derived from another; the stores order records by their
    /// own sequence, not by id.
    pub fn fresh() -> Token {
        let millis = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| u64::try_from(d.as_millis()).unwrap_or(u64::MAX));
        let random: [u8; 10] = rand::random();
        Token::Random(uuid::Builder::from_unix_timestamp_millis(millis, &random).into_uuid())
    }

    /// The token of `PREFIX` + token, when written the one canonical way.
    fn parse(prefix: &str, text: &str) -> Option<Token> {
        let rest = text.strip_prefix(prefix)?;
        if let Ok(n) = rest.parse::<u64>() {
            return (n.to_string() == rest).then_some(Token::Serial(n));
        }
        let uuid = Uuid::try_parse(rest).ok()?;
        (uuid.get_version_num() == 7
            && uuid.get_variant() == uuid::Variant::RFC4122
            && uuid.hyphenated().to_string() == rest)
            .then_some(Token::Random(uuid))
    }
}

impl fmt::Display for Token {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Token::Serial(n) => write!(f, "{n}"),
            Token::Random(uuid) => write!(f, "{}", uuid.hyphenated()),
        }
    }
}

/// A schema pattern for `PREFIX` + token.
macro_rules! token_pattern {
    ($prefix:literal) => {
        concat!(
            "^",
            $prefix,
            "([0-9a-f]{8}-[0-9a-f]{4}-7[0-9a-f]{3}-[89ab][0-9a-f]{3}-[0-9a-f]{12}|0|[1-9][0-9]*)$"
        )
    };
}

macro_rules! sequence_id {
    ($name:ident, $prefix:ident, $doc:literal, $pattern:expr, $example:literal) => {
        #[doc = $doc]
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub struct $name(pub Token);

        impl $name {
            /// A new random id.
            pub fn fresh() -> $name {
                $name(Token::fresh())
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "{}{}", $prefix, self.0)
            }
        }

        impl FromStr for $name {
            type Err = BadId;
            fn from_str(text: &str) -> Result<Self, BadId> {
                Token::parse($prefix, text)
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
    "A job: `job-` and a UUIDv7 (or the serial of a job made before ids were random).",
    token_pattern!("job-"),
    "job-0193d5e2-4b7a-7c1e-9f3a-2d6b8e0c4a51"
);
sequence_id!(
    StudyId,
    STUDY_PREFIX,
    "A study: `study-` and a UUIDv7 (or the serial of a study made before ids were random).",
    token_pattern!("study-"),
    "study-0193d5e2-6a10-7b2c-8e4f-5c7d9a1b3e62"
);

/// A terrain: an uploaded one (`terrain-` and a token) or a built-in
/// (`builtin:NAME`).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum TerrainId {
    User(Token),
    Builtin(String),
}

impl TerrainId {
    /// `builtin:NAME`.
    pub fn builtin(name: &str) -> TerrainId {
        TerrainId::Builtin(name.to_string())
    }

    /// A new random id for an upload.
    pub fn fresh() -> TerrainId {
        TerrainId::User(Token::fresh())
    }
}

impl fmt::Display for TerrainId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TerrainId::User(token) => write!(f, "{TERRAIN_PREFIX}{token}"),
            TerrainId::Builtin(name) => write!(f, "{BUILTIN_PREFIX}{name}"),
        }
    }
}

impl FromStr for TerrainId {
    type Err = BadId;
    fn from_str(text: &str) -> Result<Self, BadId> {
        if let Some(token) = Token::parse(TERRAIN_PREFIX, text) {
            return Ok(TerrainId::User(token));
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
            concat!(
                "^(terrain-([0-9a-f]{8}-[0-9a-f]{4}-7[0-9a-f]{3}-[89ab][0-9a-f]{3}-[0-9a-f]{12}",
                "|0|[1-9][0-9]*)|builtin:[a-z0-9-]+)$"
            ),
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

    const UUID: &str = "0193d5e2-4b7a-7c1e-9f3a-2d6b8e0c4a51";

    #[test]
    fn every_id_has_one_spelling() {
        let random = Token::Random(Uuid::parse_str(UUID).expect("uuid"));
        assert_eq!(format!("job-{UUID}").parse(), Ok(JobId(random)));
        assert_eq!(JobId(random).to_string(), format!("job-{UUID}"));
        assert_eq!("job-1".parse(), Ok(JobId(Token::Serial(1))));
        assert_eq!("job-0".parse(), Ok(JobId(Token::Serial(0))));
        assert_eq!(JobId(Token::Serial(12)).to_string(), "job-12");
        for alias in [
            "job-01".to_string(),
            "job-+1".into(),
            "job- 1".into(),
            "job-1 ".into(),
            "job-".into(),
            "job-1e0".into(),
            "jobs-1".into(),
            "study-1".into(),
            "job-18446744073709551616".into(),
            format!("job-{}", UUID.to_uppercase()),
            format!("job-{}", UUID.replace('-', "")),
            format!("job-{{{UUID}}}"),
            format!("job-urn:uuid:{UUID}"),
            format!("study-{UUID}"),
            // A version-4 UUID, or one of another variant, is not one this
            // service issues.
            "job-0193d5e2-4b7a-4c1e-9f3a-2d6b8e0c4a51".into(),
            "job-0193d5e2-4b7a-7c1e-0f3a-2d6b8e0c4a51".into(),
            "job-0193d5e2-4b7a-7c1e-cf3a-2d6b8e0c4a51".into(),
        ] {
            assert!(alias.parse::<JobId>().is_err(), "{alias}");
        }
        assert_eq!(format!("study-{UUID}").parse(), Ok(StudyId(random)));
        assert!("study-07".parse::<StudyId>().is_err());
        assert_eq!(
            format!("terrain-{UUID}").parse(),
            Ok(TerrainId::User(random))
        );
        assert_eq!("terrain-3".parse(), Ok(TerrainId::User(Token::Serial(3))));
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
        for id in [
            "terrain-3".to_string(),
            format!("terrain-{UUID}"),
            "builtin:paper".into(),
        ] {
            assert_eq!(id.parse::<TerrainId>().map(|t| t.to_string()), Ok(id));
        }
    }

    #[test]
    fn fresh_ids_are_version_7_with_the_time_and_random_bits() {
        let before = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_millis())
            .unwrap_or(0);
        let ids: Vec<JobId> = (0..64).map(|_| JobId::fresh()).collect();
        for id in &ids {
            let Token::Random(uuid) = id.0 else {
                panic!("{id} is not random");
            };
            assert_eq!(uuid.get_version_num(), 7);
            assert_eq!(id.to_string().parse(), Ok(*id), "{id} reads back");
            let (secs, nanos) = uuid.get_timestamp().expect("v7 has a time").to_unix();
            let millis = u128::from(secs) * 1000 + u128::from(nanos / 1_000_000);
            assert!(millis >= before && millis < before + 60_000, "{id}");
        }
        // Ids made in one millisecond share the time, never the rest: the
        // 74 bits after it are drawn afresh (no counter to step through).
        let tails: std::collections::HashSet<u128> = ids
            .iter()
            .filter_map(|id| match id.0 {
                Token::Random(uuid) => Some(uuid.as_u128() & ((1 << 80) - 1)),
                Token::Serial(_) => None,
            })
            .collect();
        assert_eq!(tails.len(), ids.len());
        // A counter (as `Uuid::now_v7` keeps in the 12 bits after the
        // version and the next 30) changes few of those 42 bits from one
        // id to the next; fresh random bits change half of them.
        const COUNTER_BITS: u128 = ((1 << 12) - 1) << 64 | ((1 << 30) - 1) << 32;
        let flips: Vec<u32> = ids
            .windows(2)
            .filter_map(|w| match (w[0].0, w[1].0) {
                (Token::Random(a), Token::Random(b)) => {
                    Some(((a.as_u128() ^ b.as_u128()) & COUNTER_BITS).count_ones())
                }
                _ => None,
            })
            .collect();
        let mean = f64::from(flips.iter().sum::<u32>()) / flips.len() as f64;
        assert!(mean > 15.0, "{mean} of 42 bits change from id to id");
    }

    #[test]
    fn ids_are_json_strings_parsed_strictly() {
        assert_eq!(
            serde_json::to_string(&JobId(Token::Serial(4))).ok(),
            Some("\"job-4\"".into())
        );
        assert!(serde_json::from_str::<JobId>("\"job-04\"").is_err());
        assert_eq!(
            serde_json::from_str::<TerrainId>(&format!("\"terrain-{UUID}\"")).ok(),
            Some(TerrainId::User(Token::Random(
                Uuid::parse_str(UUID).expect("uuid")
            )))
        );
    }
}
