//! The dimensionless problem Clarabel and the polish see, and the rows that
//! enter it.
//!
//! With `ρ = max |R_ji|`, `M = max_j |t_j|` over the rows kept and
//! `a_ref = max_i a_i`, the scaled problem has matrix `R/ρ`, right-hand side
//! `t/M`, weights `a/a_ref`, bounds `u ρ/M` and variables `x ρ/M`, so a single
//! variable that meets the largest right-hand side with the largest
//! coefficient has a scaled value of 1 whatever the units.

use crate::matrix::Matrix;
use crate::settings::Settings;

/// What the row reduction leaves to solve.
pub(crate) enum Reduction {
    /// A row with no (nonzero) entry has a right-hand side that is not zero.
    Infeasible,
    /// Every kept right-hand side is zero: `x = 0` is optimal.
    Zero,
    /// A problem for Clarabel.
    Scaled(Scaled),
}

/// The scaled problem on the kept rows.
pub(crate) struct Scaled {
    /// Rows of `R` in use (their equations come first, in this order).
    pub kept: Vec<usize>,
    /// `R_ji / ρ` for the kept rows, column by column (`kept.len()` entries
    /// per column); entries treated as zero are exactly 0.
    pub columns: Vec<f64>,
    /// `t_j / M` for the kept rows.
    pub rhs: Vec<f64>,
    /// `a_ref = max_i a_i`.
    pub weight_scale: f64,
    /// `M / ρ`: `x = x_scale * x_scaled`.
    pub x_scale: f64,
    /// `u_i ρ / M` for each variable (`+inf` if unbounded), if bounds are given.
    pub upper: Option<Vec<f64>>,
}

impl Scaled {
    /// Number of kept rows.
    pub fn rows(&self) -> usize {
        self.kept.len()
    }

    /// The scaled column of variable `i` (kept rows only).
    pub fn column(&self, i: usize) -> &[f64] {
        let m = self.kept.len();
        &self.columns[i * m..(i + 1) * m]
    }
}

/// Drops the rows that no variable enters (when their right-hand side is
/// zero up to rounding) and scales the rest; validated data expected.
pub(crate) fn reduce(
    r: &Matrix<'_>,
    t: &[f64],
    weights: &[f64],
    upper: Option<&[f64]>,
    settings: &Settings,
) -> Reduction {
    let (m, n) = (r.rows(), r.cols());
    let matrix_scale = r.max_abs();
    let entry_zero = settings.zero_entry * matrix_scale;
    let rhs_zero = settings.zero_rhs * t.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    let mut kept = Vec::with_capacity(m);
    for (j, &tj) in t.iter().enumerate() {
        if (0..n).any(|i| r.get(j, i).abs() > entry_zero) {
            kept.push(j);
        } else if tj.abs() > rhs_zero {
            return Reduction::Infeasible;
        }
    }
    let rhs_scale = kept.iter().fold(0.0f64, |m, &j| m.max(t[j].abs()));
    if rhs_scale == 0.0 {
        return Reduction::Zero;
    }
    let mut columns = Vec::with_capacity(n * kept.len());
    for i in 0..n {
        columns.extend(kept.iter().map(|&j| {
            let v = r.get(j, i);
            if v.abs() > entry_zero {
                v / matrix_scale
            } else {
                0.0
            }
        }));
    }
    let rhs = kept.iter().map(|&j| t[j] / rhs_scale).collect();
    let x_scale = rhs_scale / matrix_scale;
    Reduction::Scaled(Scaled {
        kept,
        columns,
        rhs,
        weight_scale: weights.iter().fold(0.0f64, |m, a| m.max(*a)),
        x_scale,
        upper: upper.map(|u| u.iter().map(|v| v / x_scale).collect()),
    })
}
