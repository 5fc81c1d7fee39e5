//! The value of one Ipopt option, typed as Ipopt types it.

use std::fmt;

use crate::registry::{self, OptionKind};

/// The value of one Ipopt option. Ipopt options are typed: an integer option
/// (such as `max_iter`) must be given as [`OptionValue::Int`], a numeric one
/// (such as `tol`) as [`OptionValue::Num`]; see [`OptionValue::from_number`].
#[derive(Debug, Clone, PartialEq)]
pub enum OptionValue {
    Str(String),
    Num(f64),
    Int(i32),
}

/// Ipopt's integer options (those of the Ipopt the option table was made
/// from, see [`crate::IPOPT_REGISTRY_VERSION`]), sorted.
pub const INTEGER_OPTIONS: &[&str] = registry::INTEGER_NAMES;

impl OptionValue {
    /// The value for a number read from, say, JSON: [`OptionValue::Int`] when
    /// `name` is an integer option and `value` is a whole number that fits an
    /// `i32`, [`OptionValue::Num`] otherwise (so `max_iter 2.5` is passed as
    /// a number, and the option check refuses it by name).
    pub fn from_number(name: &str, value: f64) -> OptionValue {
        let whole = value.fract() == 0.0 && value.abs() <= i32::MAX as f64;
        let integer = matches!(
            registry::option_spec(name).map(|s| s.kind),
            Some(OptionKind::Integer { .. })
        );
        if whole && integer {
            OptionValue::Int(value as i32)
        } else {
            OptionValue::Num(value)
        }
    }

    /// The type of this value.
    pub fn value_type(&self) -> registry::ValueType {
        match self {
            OptionValue::Str(_) => registry::ValueType::String,
            OptionValue::Num(_) => registry::ValueType::Number,
            OptionValue::Int(_) => registry::ValueType::Integer,
        }
    }
}

impl fmt::Display for OptionValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OptionValue::Str(s) => write!(f, "\"{s}\""),
            OptionValue::Num(v) => write!(f, "{v:e}"),
            OptionValue::Int(v) => write!(f, "{v}"),
        }
    }
}

impl From<&str> for OptionValue {
    fn from(s: &str) -> Self {
        OptionValue::Str(s.to_string())
    }
}
impl From<String> for OptionValue {
    fn from(s: String) -> Self {
        OptionValue::Str(s)
    }
}
impl From<f64> for OptionValue {
    fn from(v: f64) -> Self {
        OptionValue::Num(v)
    }
}
impl From<i32> for OptionValue {
    fn from(v: i32) -> Self {
        OptionValue::Int(v)
    }
}
