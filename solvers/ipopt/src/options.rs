//! Ipopt options as the caller gives them: typed values, an ordered list, the
//! wrapper's defaults, and the directory (if any) Ipopt may write a file into.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::registry::{self, OptionKind};
use crate::start::Start;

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

/// An ordered list of Ipopt options set by the user. A solve applies
/// [`Options::defaults`] first and these on top (a name set here replaces the
/// default of the same name).
///
/// Every option is checked against Ipopt's option table before a solve
/// starts (see [`Options::check`]). Options that name files are refused,
/// except `output_file` when [`Options::allow_output_dir`] names a directory
/// (the file is then written inside it) and `option_file_name ""` (no
/// options file is ever read).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Options {
    entries: Vec<(String, OptionValue)>,
    output_dir: Option<PathBuf>,
}

impl Options {
    /// No user options (the defaults still apply).
    pub fn new() -> Self {
        Self::default()
    }

    /// The defaults this wrapper applies unless overridden: `option_file_name
    /// ""`, `sb yes`, `print_level 5`, `tol 1e-6`, `max_iter 3000`,
    /// `hessian_approximation exact`, `linear_solver mumps`.
    pub fn defaults() -> Self {
        Options::new()
            .with("option_file_name", "")
            .with("sb", "yes")
            .with("print_level", 5)
            .with("tol", 1e-6)
            .with("max_iter", 3000)
            .with("hessian_approximation", "exact")
            .with("linear_solver", "mumps")
    }

    /// Sets `name` (replacing an earlier value of the same name, in place).
    pub fn set(&mut self, name: &str, value: impl Into<OptionValue>) -> &mut Self {
        let value = value.into();
        match self.entries.iter_mut().find(|(n, _)| n == name) {
            Some(entry) => entry.1 = value,
            None => self.entries.push((name.to_string(), value)),
        }
        self
    }

    /// Builder form of [`Options::set`].
    pub fn with(mut self, name: &str, value: impl Into<OptionValue>) -> Self {
        self.set(name, value);
        self
    }

    /// Sets a number, typed by [`OptionValue::from_number`].
    pub fn set_number(&mut self, name: &str, value: f64) -> &mut Self {
        self.set(name, OptionValue::from_number(name, value))
    }

    /// The value of `name`, if set.
    pub fn get(&self, name: &str) -> Option<&OptionValue> {
        self.entries.iter().find(|(n, _)| n == name).map(|(_, v)| v)
    }

    /// The options in the order they were first set.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &OptionValue)> {
        self.entries.iter().map(|(n, v)| (n.as_str(), v))
    }

    /// Lets Ipopt write its `output_file` into `dir` (an existing directory):
    /// `output_file` must then be a plain file name, and the file is
    /// `dir/name`. Without this, `output_file` is refused.
    pub fn allow_output_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.output_dir = Some(dir.into());
        self
    }

    /// The directory given to [`Options::allow_output_dir`], if any.
    pub fn output_dir(&self) -> Option<&Path> {
        self.output_dir.as_deref()
    }

    /// The defaults overlaid with these options: what a cold solve passes to
    /// Ipopt (before the `nlp_scaling_method` it adds for an NLP with
    /// scaling, and with `output_file` still a bare name).
    pub fn effective(&self) -> Options {
        self.effective_with_start(None)
    }

    /// As [`Options::effective`], for a solve from `start`: when the start
    /// carries multipliers, [`Start::warm_start_options`] come between the
    /// defaults and these options (so a caller's own setting wins).
    pub fn effective_with_start(&self, start: Option<&Start>) -> Options {
        let mut all = Options::defaults();
        all.output_dir.clone_from(&self.output_dir);
        if start.is_some_and(Start::has_multipliers) {
            for (name, value) in Start::warm_start_options().iter() {
                all.set(name, value.clone());
            }
        }
        for (name, value) in &self.entries {
            all.set(name, value.clone());
        }
        all
    }

    /// Checks every option, defaults included, as a solve would before it
    /// starts Ipopt: the name, the type and the range or setting against
    /// Ipopt's option table; finite numbers; `linear_solver mumps` only; the
    /// file rules above. Touches no Ipopt (only the file system, to look at
    /// the output directory).
    pub fn check(&self) -> Result<(), crate::IpoptError> {
        crate::check::checked_options(&self.effective()).map(|_| ())
    }
}
