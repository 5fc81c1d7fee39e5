//! The option check that runs before any solve: every option against Ipopt's
//! option table (name, type, range or setting, finite numbers), the MUMPS-only
//! rule, and the rules for options that name files.

use std::path::{Component, Path, PathBuf};

use crate::error::{FileOptionFault, IpoptError, OptionFault, Unsupported};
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
            if let Some(why) = unsupported(name, &value) {
                return Err(IpoptError::Unsupported(why));
            }
            Ok((name.to_string(), value))
        })
        .collect()
}

/// Why this Ipopt build cannot run the option `name` (as given: a `resto.`
/// prefix is kept in the message) at `value`, a value its option table
/// accepts; `None` if it can (or if the table has no such name). Found by
/// running every option of the table at its other settings and at values
/// across its range, cold and warm-started, through colloc (Ipopt 3.11.9,
/// Debian 12): these were the settings that ended or crashed the process
/// or that Ipopt refused for a missing library.
pub fn unsupported(name: &str, value: &OptionValue) -> Option<Unsupported> {
    let spec = registry::option_spec(name)?;
    let setting = |s: &str| matches!(value, OptionValue::Str(v) if v.eq_ignore_ascii_case(s));
    let missing = |library, instead| {
        Some(Unsupported::MissingLibrary {
            name: name.to_string(),
            value: match value {
                OptionValue::Str(v) => v.clone(),
                other => other.to_string(),
            },
            library,
            instead,
        })
    };
    match (spec.name, value) {
        ("linear_solver", OptionValue::Str(s)) if !setting("mumps") => {
            Some(Unsupported::LinearSolver(s.clone()))
        }
        ("nlp_scaling_method", _) if setting("equilibration-based") => missing(
            "HSL's MC19 (without it Ipopt ends the process)",
            "use gradient-based (the default), user-scaling or none",
        ),
        ("linear_system_scaling", _) if setting("mc19") => {
            missing("HSL's MC19", "use none (the default) or slack-based")
        }
        ("dependency_detector", _) if setting("ma28") => {
            missing("HSL's MA28", "use none (the default) or mumps")
        }
        ("dependency_detector", _) if setting("wsmp") => {
            missing("the WSMP library", "use none (the default) or mumps")
        }
        ("warm_start_target_mu", OptionValue::Num(v)) if *v > 0.0 => {
            Some(Unsupported::WarmStartTargetMu(*v))
        }
        _ => None,
    }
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
    /// Ipopt's option table; finite numbers; the settings this Ipopt build
    /// cannot run ([`unsupported`]); the file rules above. Touches no Ipopt
    /// (only the file system, to look at the output directory).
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
    fn settings_this_build_cannot_run() {
        let refused = |name: &str, value: OptionValue| {
            assert!(check_option(name, &value).is_ok(), "{name}: in the table");
            unsupported(name, &value)
        };
        assert_eq!(
            refused("linear_solver", "MA27".into()),
            Some(Unsupported::LinearSolver("MA27".into()))
        );
        assert_eq!(refused("linear_solver", "Mumps".into()), None);
        for (name, value, library) in [
            ("nlp_scaling_method", "equilibration-based", "MC19"),
            ("resto.nlp_scaling_method", "Equilibration-Based", "MC19"),
            ("linear_system_scaling", "mc19", "MC19"),
            ("dependency_detector", "ma28", "MA28"),
            ("dependency_detector", "wsmp", "WSMP"),
        ] {
            let why = refused(name, value.into()).expect(name);
            let text = why.to_string();
            assert!(text.starts_with(&format!("{name} {value} needs")), "{text}");
            assert!(text.contains(library), "{text}");
            assert!(text.contains("use "), "{text}: says what to use instead");
        }
        for (name, value) in [
            ("nlp_scaling_method", "gradient-based"),
            ("nlp_scaling_method", "none"),
            ("linear_system_scaling", "slack-based"),
            ("dependency_detector", "mumps"),
        ] {
            assert_eq!(refused(name, value.into()), None, "{name} {value}");
        }
        for v in [1e-20, 1e-4, 1.0, 1e10] {
            assert_eq!(
                refused("warm_start_target_mu", OptionValue::Num(v)),
                Some(Unsupported::WarmStartTargetMu(v))
            );
        }
        assert!(Unsupported::WarmStartTargetMu(1e-20)
            .to_string()
            .starts_with("warm_start_target_mu 1e-20 crashes"));
        for v in [0.0, -1e-4, -1e10] {
            assert_eq!(refused("warm_start_target_mu", OptionValue::Num(v)), None);
        }
        // Refused before Ipopt, with the option's name in the error.
        let err = checked_options(
            &Options::new()
                .with("nlp_scaling_method", "equilibration-based")
                .effective(),
        )
        .unwrap_err();
        assert!(matches!(err, IpoptError::Unsupported(_)), "{err}");
        assert!(err
            .to_string()
            .starts_with("nlp_scaling_method equilibration-based needs"));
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
