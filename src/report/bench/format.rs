//! How the bench's tables and CSVs write numbers and times, and the
//! machine line every report starts with.

/// Median of a non-empty list (mean of the middle two for an even length).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let n = s.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

pub(super) fn min_max(v: &[f64]) -> (f64, f64) {
    (
        v.iter().cloned().fold(f64::INFINITY, f64::min),
        v.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    )
}

/// A CSV number: shortest round-trip form, exponent notation when very
/// small or large; empty when not finite.
pub(super) fn num(x: f64) -> String {
    if !x.is_finite() {
        String::new()
    } else if x == 0.0 || (1e-4..1e9).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

pub(super) fn opt_num(x: Option<f64>) -> String {
    x.map(num).unwrap_or_default()
}

/// A CSV text field: commas and line breaks replaced (no quoting needed).
pub(super) fn field(s: &str) -> String {
    s.replace([',', '\n', '\r'], ";")
}

/// Six significant digits, for the table.
pub(super) fn sig(x: f64) -> String {
    if !x.is_finite() {
        return "n/a".into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let e = x.abs().log10().floor() as i32;
    if !(-3..6).contains(&e) {
        format!("{x:.4e}")
    } else {
        let d = (5 - e).max(0) as usize;
        format!("{x:.d$}")
    }
}

pub(super) fn seconds(s: f64) -> String {
    if s < 0.01 {
        format!("{:.2} ms", 1e3 * s)
    } else if s < 1.0 {
        format!("{:.1} ms", 1e3 * s)
    } else if s < 10.0 {
        format!("{s:.2} s")
    } else {
        format!("{s:.1} s")
    }
}

/// The machine and build profile, in one line.
pub fn machine() -> String {
    let nproc = std::thread::available_parallelism()
        .map(|n| n.get().to_string())
        .unwrap_or_else(|_| "?".into());
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    let profile = if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    };
    format!("nproc {nproc}, CPU {cpu}; build profile {profile}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_lists() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&[]).is_nan());
    }

    #[test]
    fn significant_digits() {
        assert_eq!(sig(0.631108123), "0.631108");
        assert_eq!(sig(12.3456789), "12.3457");
        assert_eq!(sig(2.5e-5), "2.5000e-5");
        assert_eq!(num(f64::NAN), "");
        assert_eq!(field("a,b"), "a;b");
    }
}
