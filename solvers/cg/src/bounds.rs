//! The box: which bounds bind, the projected gradient, and where a search
//! direction meets the bounds (see the crate documentation, "Method" and
//! "Bounds").

/// Writes the projected gradient and the binding flags; returns the
/// projected gradient's infinity norm, its squared 2-norm and the number of
/// binding bounds.
pub(crate) fn project_gradient(
    x: &[f64],
    g: &[f64],
    lo: &[f64],
    hi: &[f64],
    pg: &mut [f64],
    binding: &mut [bool],
) -> (f64, f64, usize) {
    let (mut norm, mut sq, mut active) = (0.0f64, 0.0, 0);
    for i in 0..x.len() {
        let b = (x[i] <= lo[i] && g[i] > 0.0) || (x[i] >= hi[i] && g[i] < 0.0);
        binding[i] = b;
        pg[i] = if b { 0.0 } else { g[i] };
        norm = norm.max(pg[i].abs());
        sq += pg[i] * pg[i];
        active += usize::from(b);
    }
    (norm, sq, active)
}

/// Writes each variable's breakpoint `t_i`, the step at which `x_i + t d_i`
/// reaches its bound (infinity where `d_i = 0` or the bound is infinite).
/// Returns the largest useful step (the last breakpoint along the projected
/// path, beyond which nothing moves; or the first along the straight line)
/// and whether the direction can move at all (false if the straight line
/// leaves the box at once).
pub(crate) fn breakpoints(
    x: &[f64],
    d: &[f64],
    lo: &[f64],
    hi: &[f64],
    t: &mut [f64],
    path: bool,
) -> (f64, bool) {
    let (mut first, mut last) = (f64::INFINITY, 0.0f64);
    let mut moves = false;
    for i in 0..x.len() {
        t[i] = if d[i] > 0.0 {
            (hi[i] - x[i]) / d[i]
        } else if d[i] < 0.0 {
            (lo[i] - x[i]) / d[i]
        } else {
            f64::INFINITY
        };
        if d[i] != 0.0 {
            // (bound - x) / d is -0.0 or +0.0 for a variable on the bound it
            // heads for; treat both as 0.
            t[i] = t[i].max(0.0);
            first = first.min(t[i]);
            last = last.max(t[i]);
            moves |= t[i] > 0.0;
        }
    }
    if path {
        (last, moves)
    } else {
        (first, first > 0.0)
    }
}
