//! Reading back floats that `serde_json` wrote as `null`.
//!
//! serde_json writes NaN and ±∞ as `null` and refuses `null` for an `f64`.
//! Results are stored as JSON (the durable store), and their only
//! non-finite values with a meaning are +∞ costs (a collision, nothing
//! finite found), so `null` reads back as +∞; the API writes it as `null`
//! again either way. Use with `#[serde(deserialize_with = "...")]`.

use serde::{Deserialize, Deserializer};
use std::collections::BTreeMap;

/// An `f64` whose `null` means +∞.
pub fn f64<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
}

/// A list of `f64` whose `null`s mean +∞.
pub fn vec_f64<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let values = Vec::<Option<f64>>::deserialize(d)?;
    Ok(values
        .into_iter()
        .map(|v| v.unwrap_or(f64::INFINITY))
        .collect())
}

/// A map to `f64` whose `null`s mean +∞.
pub fn map_f64<'de, D: Deserializer<'de>>(d: D) -> Result<BTreeMap<String, f64>, D::Error> {
    let values = BTreeMap::<String, Option<f64>>::deserialize(d)?;
    Ok(values
        .into_iter()
        .map(|(k, v)| (k, v.unwrap_or(f64::INFINITY)))
        .collect())
}

#[cfg(test)]
mod tests {
    #[derive(serde::Serialize, serde::Deserialize, Debug, PartialEq)]
    struct Costs {
        #[serde(deserialize_with = "super::f64")]
        best: f64,
        #[serde(deserialize_with = "super::vec_f64")]
        all: Vec<f64>,
        #[serde(deserialize_with = "super::map_f64")]
        by_name: std::collections::BTreeMap<String, f64>,
    }

    #[test]
    fn infinite_values_survive_a_json_round_trip() {
        let costs = Costs {
            best: f64::INFINITY,
            all: vec![1.5, f64::INFINITY, 0.1 + 0.2],
            by_name: [("a".to_string(), f64::INFINITY), ("b".to_string(), 2.0)].into(),
        };
        let text = serde_json::to_string(&costs).expect("json");
        assert_eq!(
            text,
            r#"{"best":null,"all":[1.5,null,0.30000000000000004],"by_name":{"a":null,"b":2.0}}"#
        );
        let back: Costs = serde_json::from_str(&text).expect("back");
        assert_eq!(back, costs);
    }
}
