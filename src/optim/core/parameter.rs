//! A tunable parameter: its allowed range, its check and its catalogue
//! entry, from one description (algorithms declare theirs as constants).

use serde::Serialize;

use super::error::OptimError;

/// One tunable parameter.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct ParameterInfo {
    /// Field name in the request.
    pub name: &'static str,
    /// `"number"`, `"boolean"` or `"string"` (one of `choices`).
    pub kind: &'static str,
    /// Default value.
    pub default: serde_json::Value,
    /// Smallest allowed value (see `description` for open/closed ends).
    pub minimum: Option<f64>,
    /// Largest allowed value (see `description` for open/closed ends).
    pub maximum: Option<f64>,
    /// The allowed values of a `"string"` parameter (else none).
    pub choices: Option<Vec<String>>,
    /// What it does, including the allowed range.
    pub description: String,
}

/// A numeric parameter with its allowed interval: the one source for both
/// validation and the catalogue.
#[derive(Clone, Copy, Debug)]
pub(crate) struct NumberParam {
    pub name: &'static str,
    pub min: f64,
    pub max: f64,
    pub min_inclusive: bool,
    pub max_inclusive: bool,
    pub description: &'static str,
}

fn bound_text(v: f64) -> String {
    if v == f64::INFINITY {
        "inf".into()
    } else if v == f64::NEG_INFINITY {
        "-inf".into()
    } else {
        format!("{v}")
    }
}

impl NumberParam {
    /// The interval in mathematical notation, e.g. `(0, 1]`.
    pub fn interval(&self) -> String {
        format!(
            "{}{}, {}{}",
            if self.min_inclusive { '[' } else { '(' },
            bound_text(self.min),
            bound_text(self.max),
            if self.max_inclusive { ']' } else { ')' },
        )
    }

    /// Whether `v` is finite and inside the interval.
    pub fn contains(&self, v: f64) -> bool {
        let above = if self.min_inclusive {
            v >= self.min
        } else {
            v > self.min
        };
        let below = if self.max_inclusive {
            v <= self.max
        } else {
            v < self.max
        };
        v.is_finite() && above && below
    }

    /// `Err` naming `algorithm.name`, the interval and `v` unless `v` fits.
    pub fn check(&self, algorithm: &str, v: f64) -> Result<(), OptimError> {
        if self.contains(v) {
            Ok(())
        } else {
            Err(OptimError::parameter(
                format!("{algorithm}.{}", self.name),
                format!("must be in {}, got {v}", self.interval()),
            ))
        }
    }

    /// Catalogue entry with the given default.
    pub fn info(&self, default: f64) -> ParameterInfo {
        ParameterInfo {
            name: self.name,
            kind: "number",
            default: serde_json::json!(default),
            minimum: self.min.is_finite().then_some(self.min),
            maximum: self.max.is_finite().then_some(self.max),
            choices: None,
            description: format!("{} Allowed: {}.", self.description, self.interval()),
        }
    }
}

/// Catalogue entry of a boolean switch.
pub(crate) fn bool_info(name: &'static str, default: bool, description: &str) -> ParameterInfo {
    ParameterInfo {
        name,
        kind: "boolean",
        default: serde_json::Value::Bool(default),
        minimum: None,
        maximum: None,
        choices: None,
        description: description.to_string(),
    }
}

/// Catalogue entry of a parameter that names one of a few variants: `all`
/// lists them, each as its JSON (snake_case) string.
pub(crate) fn choice_info<C: Serialize>(
    name: &'static str,
    default: C,
    all: &[C],
    description: &str,
) -> ParameterInfo {
    let label = |c: &C| {
        serde_json::json!(c)
            .as_str()
            .unwrap_or_default()
            .to_string()
    };
    ParameterInfo {
        name,
        kind: "string",
        default: serde_json::Value::String(label(&default)),
        minimum: None,
        maximum: None,
        choices: Some(all.iter().map(label).collect()),
        description: description.to_string(),
    }
}
