//! Validation errors that name the offending field, ready for RFC 9457.

use serde::Serialize;
use std::fmt;

/// One invalid field: a JSON pointer into the request and what is wrong.
#[derive(Clone, Debug, PartialEq, Serialize, utoipa::ToSchema)]
pub struct FieldError {
    pub pointer: String,
    pub message: String,
}

/// Every problem found in a scenario, collected rather than stopping at the first.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ValidationErrors {
    pub errors: Vec<FieldError>,
}

impl ValidationErrors {
    pub fn push(&mut self, pointer: impl Into<String>, message: impl Into<String>) {
        self.errors.push(FieldError {
            pointer: pointer.into(),
            message: message.into(),
        });
    }

    pub fn single(pointer: impl Into<String>, message: impl Into<String>) -> Self {
        let mut errors = Self::default();
        errors.push(pointer, message);
        errors
    }

    pub fn is_empty(&self) -> bool {
        self.errors.is_empty()
    }

    /// `Ok(value)` when nothing was found, otherwise the collected errors.
    pub fn into_result<T>(self, value: T) -> Result<T, Self> {
        if self.is_empty() {
            Ok(value)
        } else {
            Err(self)
        }
    }

    /// Checks that `value` is finite and within [min, max] (`f64::MIN`: no
    /// lower bound), recording an error naming the range at `pointer` if not.
    pub fn check_within(
        &mut self,
        pointer: &str,
        value: f64,
        min: f64,
        max: f64,
        unit: &str,
    ) -> bool {
        if !self.check_finite(pointer, value) {
            return false;
        }
        if value < min || value > max {
            let range = if min == f64::MIN {
                format!("at most {max}{unit}")
            } else {
                format!("between {min} and {max}{unit}")
            };
            self.push(pointer, format!("must be {range}, got {value}"));
            return false;
        }
        true
    }

    /// Checks that `value` is finite, recording an error at `pointer` if not.
    pub fn check_finite(&mut self, pointer: &str, value: f64) -> bool {
        if value.is_finite() {
            true
        } else {
            self.push(pointer, format!("must be a finite number, got {value}"));
            false
        }
    }
}

impl fmt::Display for ValidationErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, e) in self.errors.iter().enumerate() {
            if i > 0 {
                write!(f, "; ")?;
            }
            write!(f, "{}: {}", e.pointer, e.message)?;
        }
        Ok(())
    }
}

impl std::error::Error for ValidationErrors {}
