//! Checks of single values, with errors at their JSON path.

use super::ProblemError;

pub(super) fn err(path: impl Into<String>, message: impl Into<String>) -> ProblemError {
    ProblemError {
        path: path.into(),
        message: message.into(),
    }
}

/// Names end up in CSV headers, OpenSim labels and stimulation-CSV columns:
/// letters, digits, `_`, `-` and `.` only.
pub(super) fn check_name(path: &str, name: &str, what: &str) -> Result<(), ProblemError> {
    if name.is_empty() {
        return Err(err(path, format!("expected a non-empty {what} name")));
    }
    if name.chars().all(|c| c == '.') {
        return Err(err(
            path,
            format!("expected a {what} name with a letter or digit, got `{name}` (OpenSim paths read `.` and `..` as directories)"),
        ));
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.')))
    {
        return Err(err(
            path,
            format!("expected a {what} name of letters, digits, `_`, `-` and `.` (it is used in CSV headers), got `{name}` (contains {c:?})"),
        ));
    }
    Ok(())
}

pub(super) fn finite(path: &str, v: f64) -> Result<f64, ProblemError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(err(path, format!("expected a finite number, got {v}")))
    }
}

pub(super) fn positive(path: &str, v: f64, what: &str) -> Result<f64, ProblemError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(err(path, format!("expected a positive {what}, got {v}")))
    }
}

pub(super) fn nonnegative(path: &str, v: f64, what: &str) -> Result<f64, ProblemError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(err(
            path,
            format!("expected a non-negative {what}, got {v}"),
        ))
    }
}
