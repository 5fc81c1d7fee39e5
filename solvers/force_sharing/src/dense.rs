//! Small dense linear systems (the polish's Newton and projection systems,
//! one row per equality constraint).

/// Solves `m x = v` for a square `k x k` row-major `m` (both overwritten) by
/// Gaussian elimination with partial pivoting; `false` if a pivot is at or
/// below `1e-14 max|m|`, `m` is zero or not finite, or the result is not
/// finite.
pub(crate) fn solve(m: &mut [f64], v: &mut [f64], x: &mut [f64]) -> bool {
    let k = v.len();
    debug_assert!(m.len() == k * k && x.len() == k);
    let scale = m.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    if !(scale > 0.0 && scale.is_finite()) {
        return false;
    }
    for c in 0..k {
        let Some(piv) = (c..k).max_by(|&a, &b| m[a * k + c].abs().total_cmp(&m[b * k + c].abs()))
        else {
            return false;
        };
        if m[piv * k + c].abs() <= 1e-14 * scale {
            return false;
        }
        if piv != c {
            for col in 0..k {
                m.swap(c * k + col, piv * k + col);
            }
            v.swap(c, piv);
        }
        for r in c + 1..k {
            let f = m[r * k + c] / m[c * k + c];
            for col in c..k {
                m[r * k + col] -= f * m[c * k + col];
            }
            v[r] -= f * v[c];
        }
    }
    for r in (0..k).rev() {
        let s: f64 = (r + 1..k).map(|col| m[r * k + col] * x[col]).sum();
        x[r] = (v[r] - s) / m[r * k + r];
    }
    x.iter().all(|v| v.is_finite())
}
