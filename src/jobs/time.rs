//! Time in records: [`Timestamp`], a UTC instant to the millisecond, and
//! Unix milliseconds for leases.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::str::FromStr;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// Now, in milliseconds since the Unix epoch (leases).
pub fn unix_ms() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_millis()).unwrap_or(u64::MAX))
}

/// An instant in UTC, to the millisecond: every record's `*_at`.
///
/// Written `YYYY-MM-DDTHH:MM:SS.mmmZ` in JSON and in the stores. The width
/// is fixed, so the stores' text columns sort in time order, which the
/// retention cut-offs rely on; in Rust, instants compare as instants.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Timestamp(jiff::Timestamp);

impl Timestamp {
    pub const UNIX_EPOCH: Timestamp = Timestamp(jiff::Timestamp::UNIX_EPOCH);

    /// Now, to the millisecond.
    pub fn now() -> Timestamp {
        Timestamp::from_unix_ms(i64::try_from(unix_ms()).unwrap_or(i64::MAX))
    }

    /// The instant `ago` before now (the epoch at the earliest).
    pub fn ago(ago: Duration) -> Timestamp {
        let ms = i64::try_from(ago.as_millis()).unwrap_or(i64::MAX);
        Timestamp::from_unix_ms(Timestamp::now().unix_ms().saturating_sub(ms).max(0))
    }

    /// `ms` after the epoch, clamped to four-digit years (from 0000, to
    /// the end of jiff's range late in 9999), so the width stays fixed.
    pub fn from_unix_ms(ms: i64) -> Timestamp {
        const FIRST: i64 = -62_167_219_200_000; // 0000-01-01T00:00:00Z
        let last = jiff::Timestamp::MAX.as_millisecond();
        let ms = ms.clamp(FIRST, last);
        Timestamp(jiff::Timestamp::from_millisecond(ms).unwrap_or(jiff::Timestamp::UNIX_EPOCH))
    }

    /// Milliseconds since the epoch.
    pub fn unix_ms(self) -> i64 {
        self.0.as_millisecond()
    }
}

impl fmt::Display for Timestamp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0.strftime("%Y-%m-%dT%H:%M:%S%.3fZ"))
    }
}

/// Not an RFC 3339 instant.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0:?} is not an RFC 3339 instant")]
pub struct BadTimestamp(pub String);

impl FromStr for Timestamp {
    type Err = BadTimestamp;
    /// Any RFC 3339 instant (with `Z` or an offset), to the millisecond.
    fn from_str(text: &str) -> Result<Self, BadTimestamp> {
        let instant: jiff::Timestamp = text.parse().map_err(|_| BadTimestamp(text.into()))?;
        Ok(Timestamp::from_unix_ms(instant.as_millisecond()))
    }
}

impl Serialize for Timestamp {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for Timestamp {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

impl utoipa::PartialSchema for Timestamp {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        use utoipa::openapi::schema::{KnownFormat, ObjectBuilder, SchemaFormat, Type};
        ObjectBuilder::new()
            .schema_type(Type::String)
            .format(Some(SchemaFormat::KnownFormat(KnownFormat::DateTime)))
            .description(Some(
                "An instant: RFC 3339 in UTC, to the millisecond (`YYYY-MM-DDTHH:MM:SS.mmmZ`).",
            ))
            .examples([serde_json::Value::from("2026-12-15T13:12:32.532Z")])
            .into()
    }
}

impl utoipa::ToSchema for Timestamp {}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(ms: i64) -> String {
        Timestamp::from_unix_ms(ms).to_string()
    }

    #[test]
    fn formats_known_instants_at_a_fixed_width() {
        assert_eq!(at(0), "1970-01-01T00:00:00.000Z");
        assert_eq!(at(951_782_400_005), "2000-02-29T00:00:00.005Z");
        assert_eq!(at(1_781_000_000_999), "2026-06-09T10:13:20.999Z");
        assert_eq!(at(i64::MAX), "9999-12-30T22:00:00.999Z");
        assert_eq!(at(i64::MIN), "0000-01-01T00:00:00.000Z");
    }

    #[test]
    fn reads_rfc_3339_back_and_orders_as_instants() {
        let written = "2026-12-15T13:12:32.532Z";
        let t: Timestamp = written.parse().expect("instant");
        assert_eq!(t.to_string(), written);
        assert_eq!(t.unix_ms(), 1_797_340_352_532);
        // An offset is the same instant; finer digits are cut to the ms.
        let offset: Timestamp = "2026-12-15T14:12:32.532999+01:00".parse().expect("offset");
        assert_eq!(offset, t);
        for bad in ["", "2026-12-15", "2026-12-15T13:12:32", "yesterday"] {
            assert!(bad.parse::<Timestamp>().is_err(), "{bad}");
        }
        // Instants compare as instants, and their text in the same order.
        let later: Timestamp = "2026-12-15T13:12:33.001Z".parse().expect("later");
        assert!(later > t && later.to_string() > t.to_string());
        assert_eq!(
            serde_json::to_string(&t).expect("json"),
            format!("\"{written}\"")
        );
    }

    #[test]
    fn now_and_ago_are_to_the_millisecond() {
        let now = Timestamp::now();
        let ago = Timestamp::ago(Duration::from_secs(60));
        assert!((now.unix_ms() - ago.unix_ms() - 60_000).abs() < 1_000);
        assert_eq!(Timestamp::ago(Duration::MAX), Timestamp::UNIX_EPOCH);
        assert_eq!(now.to_string().parse(), Ok(now));
    }
}
