//! Ipopt's option registry, as a static table: every option's name, type,
//! range or settings, and default.
//!
//! The table (`registry/table.rs`) is generated from the Ipopt this crate
//! links, by asking that Ipopt about every option (see the example
//! `option_table`; its command line is in the table's header). It is static,
//! rather than read from Ipopt at run time, so that options can be checked
//! without creating an Ipopt problem (no lock, no output on stdout, no
//! parsing of Ipopt's console text at run time) and so that a check gives the
//! same answer on every machine. Ipopt's own check still runs when the
//! options are handed over, so an Ipopt that disagrees with the table (another
//! version) refuses with [`crate::OptionFault::RefusedByIpopt`] rather than
//! silently.

use std::fmt;

mod table;

/// The Ipopt version the table was generated from.
pub const IPOPT_REGISTRY_VERSION: &str = table::IPOPT_VERSION;

/// The names of the integer options, sorted.
pub(crate) const INTEGER_NAMES: &[&str] = table::INTEGER_NAMES;

/// One end of a numeric option's range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    /// No bound on this side.
    Unbounded,
    /// The value may equal the bound.
    Inclusive(f64),
    /// The value must differ from the bound.
    Strict(f64),
}

impl Bound {
    /// True if `v` lies on the allowed side of this bound, read as a lower
    /// bound (`lower = true`) or an upper one. NaN is on no side.
    pub fn admits(self, v: f64, lower: bool) -> bool {
        match (self, lower) {
            (Bound::Unbounded, _) => !v.is_nan(),
            (Bound::Inclusive(b), true) => v >= b,
            (Bound::Inclusive(b), false) => v <= b,
            (Bound::Strict(b), true) => v > b,
            (Bound::Strict(b), false) => v < b,
        }
    }
}

/// The type of an Ipopt option and the values it accepts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OptionKind {
    /// A real number in a range ([`crate::OptionValue::Num`]).
    Number {
        lower: Bound,
        upper: Bound,
        default: f64,
    },
    /// An integer in a range ([`crate::OptionValue::Int`]); a missing end is
    /// unbounded.
    Integer {
        lower: Option<i32>,
        upper: Option<i32>,
        default: i32,
    },
    /// One of a list of settings (matched ignoring ASCII case, as Ipopt does).
    Choice {
        choices: &'static [&'static str],
        default: &'static str,
    },
    /// Any string. In Ipopt 3.11 only the file names `output_file` and
    /// `option_file_name` are of this kind; this wrapper treats every option
    /// of this kind as a file name.
    AnyString { default: &'static str },
}

impl OptionKind {
    /// The [`ValueType`] this kind takes.
    pub fn value_type(&self) -> ValueType {
        match self {
            OptionKind::Number { .. } => ValueType::Number,
            OptionKind::Integer { .. } => ValueType::Integer,
            OptionKind::Choice { .. } | OptionKind::AnyString { .. } => ValueType::String,
        }
    }
}

/// Describes the accepted values, e.g. "a real number > 0",
/// "an integer in [0, 12]", "one of: no, yes".
impl fmt::Display for OptionKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            OptionKind::Number { lower, upper, .. } => {
                f.write_str("a finite real number")?;
                write_range(f, lower, upper)
            }
            OptionKind::Integer { lower, upper, .. } => {
                f.write_str("an integer")?;
                let lower = lower.map_or(Bound::Unbounded, |v| Bound::Inclusive(v.into()));
                let upper = upper.map_or(Bound::Unbounded, |v| Bound::Inclusive(v.into()));
                write_range(f, lower, upper)
            }
            OptionKind::Choice { choices, .. } => write!(f, "one of: {}", choices.join(", ")),
            OptionKind::AnyString { .. } => f.write_str("a file name"),
        }
    }
}

fn write_range(f: &mut fmt::Formatter<'_>, lower: Bound, upper: Bound) -> fmt::Result {
    let lo = |b: Bound| match b {
        Bound::Inclusive(v) => Some(("<=", v)),
        Bound::Strict(v) => Some(("<", v)),
        Bound::Unbounded => None,
    };
    match (lo(lower), lo(upper)) {
        (None, None) => Ok(()),
        (Some((op, a)), None) => write!(f, " {} {a}", if op == "<" { ">" } else { ">=" }),
        (None, Some((op, b))) => write!(f, " {op} {b}"),
        (Some((op1, a)), Some((op2, b))) => write!(f, " with {a} {op1} value {op2} {b}"),
    }
}

/// The type of a value: what [`crate::OptionValue`] holds or an option takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValueType {
    Number,
    Integer,
    String,
}

impl fmt::Display for ValueType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ValueType::Number => "a real number",
            ValueType::Integer => "an integer",
            ValueType::String => "a string",
        })
    }
}

/// One registered Ipopt option.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptionSpec {
    pub name: &'static str,
    pub kind: OptionKind,
}

/// Every option in the table, sorted by name.
pub fn option_specs() -> &'static [OptionSpec] {
    table::OPTIONS
}

/// The option called `name`. Ipopt also accepts the prefix `resto.` (an
/// option for the restoration phase only), so `resto.tol` is `tol`'s entry.
/// Names are case-sensitive, as in Ipopt.
pub fn option_spec(name: &str) -> Option<&'static OptionSpec> {
    let base = name.strip_prefix("resto.").unwrap_or(name);
    table::OPTIONS
        .binary_search_by(|s| s.name.cmp(base))
        .ok()
        .map(|i| &table::OPTIONS[i])
}

/// The registered name closest to `name` (by edit distance, at most a third
/// of the name's length away), for "did you mean" messages.
pub fn closest_option_name(name: &str) -> Option<&'static str> {
    let base = name.strip_prefix("resto.").unwrap_or(name);
    let limit = (base.chars().count() / 3).max(1);
    table::OPTIONS
        .iter()
        .map(|s| (edit_distance(&base.to_ascii_lowercase(), s.name), s.name))
        .filter(|&(d, _)| d <= limit)
        .min()
        .map(|(_, n)| n)
}

/// Levenshtein distance, by characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diag = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let next = (diag + usize::from(ca != cb))
                .min(row[j] + 1)
                .min(row[j + 1] + 1);
            diag = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_sorted_unique_and_consistent() {
        let t = option_specs();
        assert!(t.len() > 200, "{} options", t.len());
        assert!(t.windows(2).all(|w| w[0].name < w[1].name));
        for s in t {
            match s.kind {
                OptionKind::Number {
                    lower,
                    upper,
                    default,
                } => {
                    // Ipopt 3.11.9 registers this one with default 0 and
                    // range > 0 (the default is used unless the option is set).
                    let quirk = s.name == "neg_curv_test_tol" && default == 0.0;
                    assert!(
                        quirk || (lower.admits(default, true) && upper.admits(default, false)),
                        "{s:?}"
                    )
                }
                OptionKind::Integer {
                    lower,
                    upper,
                    default,
                } => assert!(
                    lower.is_none_or(|l| l <= default) && upper.is_none_or(|u| default <= u),
                    "{s:?}"
                ),
                OptionKind::Choice { choices, default } => assert!(
                    choices.iter().any(|c| c.eq_ignore_ascii_case(default)),
                    "{s:?}"
                ),
                OptionKind::AnyString { .. } => {}
            }
        }
    }

    #[test]
    fn lookups() {
        let tol = option_spec("tol").unwrap();
        assert_eq!(tol.kind.value_type(), ValueType::Number);
        assert_eq!(tol.kind.to_string(), "a finite real number > 0");
        assert_eq!(option_spec("resto.tol"), Some(tol));
        assert!(option_spec("Tol").is_none());
        assert!(option_spec("no_such_option").is_none());
        let pl = option_spec("print_level").unwrap();
        assert_eq!(pl.kind.to_string(), "an integer with 0 <= value <= 12");
        let ms = option_spec("mu_strategy").unwrap();
        assert_eq!(ms.kind.to_string(), "one of: monotone, adaptive");
        assert_eq!(closest_option_name("max_iters"), Some("max_iter"));
        assert_eq!(closest_option_name("Tol"), Some("tol"));
        assert_eq!(closest_option_name("completely_different_thing"), None);
        for name in [
            "output_file",
            "option_file_name",
            "sb",
            "warm_start_init_point",
        ] {
            assert!(option_spec(name).is_some(), "{name}");
        }
    }

    #[test]
    fn edit_distances() {
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("tol", "tol"), 0);
    }
}
