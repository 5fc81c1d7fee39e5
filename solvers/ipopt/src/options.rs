//! Ipopt options as the caller gives them: typed values, an ordered list, the
//! wrapper's defaults, and the directory (if any) Ipopt may write a file into.

use std::path::{Path, PathBuf};

use crate::value::OptionValue;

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
        self.overlay(None)
    }

    /// The defaults, then `between` (if any), then these options: a name set
    /// later replaces the earlier value (so a caller's own setting wins).
    pub(crate) fn overlay(&self, between: Option<&Options>) -> Options {
        let mut all = Options::defaults();
        all.output_dir.clone_from(&self.output_dir);
        for (name, value) in between.into_iter().flat_map(|b| b.entries.iter()) {
            all.set(name, value.clone());
        }
        for (name, value) in &self.entries {
            all.set(name, value.clone());
        }
        all
    }
}
