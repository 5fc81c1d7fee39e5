//! Problem data: the objective `||x ./ a||_p` and the constraints
//! `R x = t`, `0 <= x <= u`.

use crate::error::Error;
use crate::matrix::Matrix;

/// The weighted p-norm `||x ./ a||_p = (Σ_i |x_i / a_i|^p)^(1/p)` with
/// `p > 1` and weights `a_i > 0`; validated on construction.
#[derive(Debug, Clone, PartialEq)]
pub struct WeightedPNorm {
    exponent: f64,
    weights: Vec<f64>,
}

impl WeightedPNorm {
    /// Checks `p` finite and `> 1`, at least one weight, every weight finite
    /// and `> 0`.
    pub fn new(exponent: f64, weights: Vec<f64>) -> Result<Self, Error> {
        if !(exponent.is_finite() && exponent > 1.0) {
            return Err(Error::Exponent { value: exponent });
        }
        if weights.is_empty() {
            return Err(Error::NoVariables);
        }
        if let Some((index, &value)) = weights
            .iter()
            .enumerate()
            .find(|(_, a)| !(a.is_finite() && **a > 0.0))
        {
            return Err(Error::Weight { index, value });
        }
        Ok(Self { exponent, weights })
    }

    /// The exponent `p`.
    pub fn exponent(&self) -> f64 {
        self.exponent
    }

    /// The weights `a`.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Number of variables `n`.
    pub fn len(&self) -> usize {
        self.weights.len()
    }

    /// Always `false`: a norm has at least one variable.
    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }

    /// `||x ./ a||_p` (negative entries count by magnitude), computed
    /// relative to the largest `|x_i / a_i|` so it neither overflows nor
    /// underflows. `x` must have [`len`](Self::len) entries (extra ones are
    /// ignored).
    pub fn value(&self, x: &[f64]) -> f64 {
        let peak = x
            .iter()
            .zip(&self.weights)
            .map(|(f, a)| (f / a).abs())
            .fold(0.0, f64::max);
        if peak == 0.0 || !peak.is_finite() {
            return peak;
        }
        let sum: f64 = x
            .iter()
            .zip(&self.weights)
            .map(|(f, a)| ((f / a).abs() / peak).powf(self.exponent))
            .sum();
        peak * sum.powf(1.0 / self.exponent)
    }
}

/// Checks the constraint data against `n` variables: `R` is `m x n` with
/// finite entries, `t` has `m` finite entries, `upper` (if any) has `n`
/// entries, each `>= 0` or `+inf`.
pub(crate) fn validate(
    n: usize,
    r: &Matrix<'_>,
    t: &[f64],
    upper: Option<&[f64]>,
) -> Result<(), Error> {
    if r.cols() != n {
        return Err(Error::Columns {
            columns: r.cols(),
            weights: n,
        });
    }
    if t.len() != r.rows() {
        return Err(Error::Rows {
            rows: r.rows(),
            rhs: t.len(),
        });
    }
    if let Some((row, col, value)) = r.first_non_finite() {
        return Err(Error::Entry { row, col, value });
    }
    if let Some((row, &value)) = t.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(Error::Rhs { row, value });
    }
    if let Some(u) = upper {
        if u.len() != n {
            return Err(Error::UpperLength {
                upper: u.len(),
                weights: n,
            });
        }
        if let Some((index, &value)) = u.iter().enumerate().find(|(_, v)| v.is_nan() || **v < 0.0) {
            return Err(Error::Upper { index, value });
        }
    }
    Ok(())
}
