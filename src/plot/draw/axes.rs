//! Axis ranges from the data and tick labels.

use super::Scale;

pub(super) fn finite_range(values: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in values {
        if v.is_finite() && (!log || v > 0.0) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (lo <= hi).then_some((lo, hi))
}

/// Axis range of data spanning [lo, hi]: 4 % margins (linear), a factor
/// 1.3 each way (log); a flat or empty range widened to `min_span`.
pub(super) fn padded(range: Option<(f64, f64)>, scale: Scale, min_span: f64) -> (f64, f64) {
    match scale {
        Scale::Linear => {
            let (lo, hi) = range.unwrap_or((0.0, 1.0));
            let span = (hi - lo).max(min_span);
            let span = if span > 0.0 {
                span
            } else {
                lo.abs().max(1.0) * 0.1
            };
            let mid = 0.5 * (lo + hi);
            let (mut a, mut b) = (lo.min(mid - 0.5 * span), hi.max(mid + 0.5 * span));
            // Widening does not take a one-signed range across zero (a
            // bound met to a solver's tolerance, -1e-9, counts as met).
            let tol = 1e-6 * span;
            if lo >= -tol && a < lo.min(0.0) {
                (a, b) = (lo.min(0.0), lo.min(0.0) + (b - a));
            } else if hi <= tol && b > hi.max(0.0) {
                (a, b) = (hi.max(0.0) - (b - a), hi.max(0.0));
            }
            (a - 0.04 * span, b + 0.04 * span)
        }
        Scale::Log => {
            let (lo, hi) = range.unwrap_or((0.1, 10.0));
            let (lo, hi) = if hi / lo < 10.0 {
                let mid = (lo * hi).sqrt();
                (lo.min(mid / 10f64.sqrt()), hi.max(mid * 10f64.sqrt()))
            } else {
                (lo, hi)
            };
            (lo / 1.3, hi * 1.3)
        }
    }
}

/// Tick label with as many decimals as the axis' tick spacing needs.
pub(super) fn tick_label(v: f64, span: f64, scale: Scale) -> String {
    match scale {
        Scale::Log => {
            let e = v.log10();
            if (e - e.round()).abs() < 1e-6 && !(-2.0..=3.0).contains(&e.round()) {
                format!("1e{}", e.round() as i32)
            } else {
                trim(format!("{v:.6}"))
            }
        }
        Scale::Linear => {
            // The fewest decimals that show the tick's value (plotters puts
            // ticks on round numbers).
            let tol = span.abs() * 1e-6;
            let mut s = format!("{v:.0}");
            for d in 0..=9 {
                s = format!("{v:.d$}");
                if s.parse::<f64>().is_ok_and(|x| (x - v).abs() <= tol) {
                    break;
                }
            }
            if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
                s[1..].to_string()
            } else {
                s
            }
        }
    }
}

fn trim(s: String) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_padded_and_flat_ones_widened() {
        let (lo, hi) = padded(Some((0.0, 10.0)), Scale::Linear, 0.0);
        assert!(lo < 0.0 && hi > 10.0 && hi - lo < 11.0);
        let (lo, hi) = padded(Some((5.0, 5.0)), Scale::Linear, 2.0);
        assert!(lo <= 4.0 && hi >= 6.0);
        // A small non-negative series keeps zero at the bottom.
        let (lo, hi) = padded(Some((0.0, 0.01)), Scale::Linear, 0.1);
        assert!((-0.01..0.0).contains(&lo) && hi > 0.1, "{lo} {hi}");
        let (lo, _) = padded(Some((-1e-9, 0.01)), Scale::Linear, 0.1);
        assert!((-0.01..0.0).contains(&lo), "{lo}");
        let (_, hi) = padded(Some((-20.0, 0.0)), Scale::Linear, 100.0);
        assert!((0.0..5.0).contains(&hi), "{hi}");
        let (lo, hi) = padded(Some((1e-6, 1e-2)), Scale::Log, 0.0);
        assert!(lo < 1e-6 && hi > 1e-2);
    }

    #[test]
    fn tick_labels_follow_the_spacing() {
        assert_eq!(tick_label(0.25, 1.0, Scale::Linear), "0.25");
        assert_eq!(tick_label(200.0, 1000.0, Scale::Linear), "200");
        assert_eq!(tick_label(-0.0, 1000.0, Scale::Linear), "0");
        assert_eq!(tick_label(0.1 + 0.2, 1.0, Scale::Linear), "0.3");
        assert_eq!(tick_label(1e-6, 1.0, Scale::Log), "1e-6");
        assert_eq!(tick_label(10.0, 1.0, Scale::Log), "10");
    }
}
