//! The option check that runs before any solve: every option against Ipopt's
//! option table (name, type, range or setting, finite numbers), the MUMPS-only
//! rule, and the rules for options that name files.

use std::path::{Component, Path, PathBuf};

use crate::error::{FileOptionFault, IpoptError, OptionFault};
use crate::options::Options;
use crate::registry::{self, OptionKind, OptionSpec};
use crate::value::OptionValue;

/// Checks one option against Ipopt's option table: a known name, a value of
/// the option's type, finite, and inside its range or among its settings.
/// (The file and linear-solver rules of [`Options::check`] come on top.)
pub fn check_option(name: &str, value: &OptionValue) -> Result<&'static OptionSpec, OptionFault> {
    // (Lazily: the suggestion's edit distances to every name in the table
    // took a third of the time of checking a sweep's variants.)
    let spec = registry::option_spec(name).ok_or_else(|| OptionFault::UnknownName {
        suggestion: registry::closest_option_name(name),
    })?;
    let expected = spec.kind;
    let wrong_type = || OptionFault::WrongType {
        expected,
        given: value.value_type(),
    };
    let ok = match (spec.kind, value) {
        (OptionKind::Number { lower, upper, .. }, OptionValue::Num(v)) => {
            if !v.is_finite() {
                return Err(OptionFault::NotFinite { expected });
            }
            lower.admits(*v, true) && upper.admits(*v, false)
        }
        (OptionKind::Integer { lower, upper, .. }, OptionValue::Int(v)) => {
            lower.is_none_or(|l| *v >= l) && upper.is_none_or(|u| *v <= u)
        }
        (OptionKind::Choice { choices, .. }, OptionValue::Str(s)) => {
            if !choices.iter().any(|c| c.eq_ignore_ascii_case(s)) {
                return Err(OptionFault::NotAChoice { expected });
            }
            true
        }
        (OptionKind::AnyString { .. }, OptionValue::Str(_)) => true,
        _ => return Err(wrong_type()),
    };
    if ok {
        Ok(spec)
    } else {
        Err(OptionFault::OutOfRange { expected })
    }
}

/// The options to hand to Ipopt, in order, after every check; `output_file`
/// comes back as the path inside the allowed directory.
pub(crate) fn checked_options(
    effective: &Options,
) -> Result<Vec<(String, OptionValue)>, IpoptError> {
    effective
        .iter()
        .map(|(name, value)| {
            let spec = check_option(name, value).map_err(|_| rejected(name, value))?;
            let value = match (spec.kind, value) {
                (OptionKind::AnyString { .. }, OptionValue::Str(s)) => {
                    OptionValue::Str(file_option(spec.name, s, effective.output_dir()).map_err(
                        |fault| IpoptError::FileOption {
                            name: name.to_string(),
                            value: s.clone(),
                            fault,
                        },
                    )?)
                }
                _ => value.clone(),
            };
            if let (true, OptionValue::Str(s)) = (spec.name == "linear_solver", &value) {
                if !s.eq_ignore_ascii_case("mumps") {
                    return Err(IpoptError::UnsupportedLinearSolver(s.clone()));
                }
            }
            Ok((name.to_string(), value))
        })
        .collect()
}

/// The rules for a file-valued option (`base` is its registered name): the
/// value to pass to Ipopt, or why it is refused.
fn file_option(base: &str, value: &str, dir: Option<&Path>) -> Result<String, FileOptionFault> {
    match base {
        "option_file_name" if value.is_empty() => Ok(String::new()),
        "option_file_name" => Err(FileOptionFault::OptionsFileRefused),
        "output_file" if value.is_empty() => Ok(String::new()),
        "output_file" => {
            let dir = dir.ok_or(FileOptionFault::NoOutputDir)?;
            output_path(value, dir)
        }
        _ => Err(FileOptionFault::NotSupported),
    }
}

/// `dir/name` for an output file: `name` a plain file name, `dir` an existing
/// directory, and `dir/name` absent or a regular file (not a symbolic link).
fn output_path(name: &str, dir: &Path) -> Result<String, FileOptionFault> {
    let plain = !name.contains(['/', '\\', '\0'])
        && matches!(
            Path::new(name).components().collect::<Vec<_>>()[..],
            [Component::Normal(_)]
        );
    if !plain {
        return Err(FileOptionFault::NotAPlainName);
    }
    if !dir.is_dir() {
        return Err(FileOptionFault::OutputDirMissing {
            dir: dir.to_path_buf(),
        });
    }
    let path: PathBuf = dir.join(name);
    if let Ok(meta) = std::fs::symlink_metadata(&path) {
        if !meta.file_type().is_file() {
            return Err(FileOptionFault::NotARegularFile { path });
        }
    }
    path.into_os_string()
        .into_string()
        .map_err(|_| FileOptionFault::NotUtf8 {
            dir: dir.to_path_buf(),
        })
}

impl Options {
    /// Checks every option, defaults included, as a solve would before it
    /// starts Ipopt: the name, the type and the range or setting against
    /// Ipopt's option table; finite numbers; `linear_solver mumps` only; the
    /// file rules above. Touches no Ipopt (only the file system, to look at
    /// the output directory).
    pub fn check(&self) -> Result<(), crate::IpoptError> {
        checked_options(&self.effective()).map(|_| ())
    }
}

/// The error for an option that the check or Ipopt refused, with what is
/// wrong with it (from the same option table the check uses).
pub(crate) fn rejected(name: &str, value: &OptionValue) -> IpoptError {
    IpoptError::RejectedOption {
        name: name.to_string(),
        value: value.clone(),
        fault: check_option(name, value)
            .err()
            .unwrap_or(OptionFault::RefusedByIpopt),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::registry::{Bound, ValueType};

    #[test]
    fn table_checks() {
        let num = |v: f64| OptionValue::Num(v);
        assert!(check_option("tol", &num(1e-8)).is_ok());
        assert!(check_option("resto.tol", &num(1e-8)).is_ok());
        let tol_kind = OptionKind::Number {
            lower: Bound::Strict(0.0),
            upper: Bound::Unbounded,
            default: 1e-8,
        };
        assert_eq!(
            check_option("tol", &num(0.0)),
            Err(OptionFault::OutOfRange { expected: tol_kind })
        );
        for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(
                check_option("tol", &num(v)),
                Err(OptionFault::NotFinite { expected: tol_kind })
            );
        }
        assert_eq!(
            check_option("tol", &OptionValue::Int(1)),
            Err(OptionFault::WrongType {
                expected: tol_kind,
                given: ValueType::Integer
            })
        );
        assert!(check_option("print_level", &OptionValue::Int(12)).is_ok());
        assert!(matches!(
            check_option("print_level", &OptionValue::Int(13)),
            Err(OptionFault::OutOfRange { .. })
        ));
        assert!(check_option("mu_strategy", &"ADAPTIVE".into()).is_ok());
        assert!(matches!(
            check_option("mu_strategy", &"x\0".into()),
            Err(OptionFault::NotAChoice { .. })
        ));
        assert_eq!(
            check_option("max_iters", &OptionValue::Int(1)),
            Err(OptionFault::UnknownName {
                suggestion: Some("max_iter")
            })
        );
        assert!(check_option("max_iters", &OptionValue::Int(1))
            .unwrap_err()
            .is_name_fault());
        assert!(!check_option("tol", &num(-1.0)).unwrap_err().is_name_fault());
    }

    #[test]
    fn file_names() {
        let dir = std::env::temp_dir();
        for bad in ["", "a/b", "/etc/passwd", "..", ".", "a\\b", "x\0y"] {
            let r = output_path(bad, &dir);
            assert_eq!(r, Err(FileOptionFault::NotAPlainName), "{bad:?}");
        }
        assert_eq!(
            output_path("ipopt.out", &dir),
            Ok(dir.join("ipopt.out").to_str().unwrap().to_string())
        );
        let missing = dir.join("colloc-ipopt-no-such-dir");
        assert!(matches!(
            output_path("ipopt.out", &missing),
            Err(FileOptionFault::OutputDirMissing { .. })
        ));
        assert_eq!(file_option("output_file", "", None), Ok(String::new()));
        assert_eq!(
            file_option("output_file", "a.out", None),
            Err(FileOptionFault::NoOutputDir)
        );
        assert_eq!(
            file_option("option_file_name", "ipopt.opt", Some(&dir)),
            Err(FileOptionFault::OptionsFileRefused)
        );
        assert_eq!(
            file_option("some_new_file_option", "f", Some(&dir)),
            Err(FileOptionFault::NotSupported)
        );
    }
}
