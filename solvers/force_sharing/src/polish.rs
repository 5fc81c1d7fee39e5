//! Newton's method on the dual of the smooth problem
//! `min Σ (x_i/a_i)^p  s.t.  R x = t,  0 <= x <= u` (scaled units).
//!
//! For multipliers `mu` (one per kept row), with `c_i = Σ_j R_ji mu_j`, the
//! minimising variables are `x_i(c_i) = min(u_i, (max(c_i, 0) a_i^p / p)^(1/(p-1)))`
//! (exactly 0 where `c_i <= 0`), and `mu` solves `R x(mu) = t`: the gradient
//! of the convex negative dual
//! `ψ(mu) = Σ_i max_{0<=x<=u_i} (c_i x - (x/a_i)^p) - mu·t`.
//! Started from Clarabel's equality multipliers it takes a few iterations.

use crate::dense;
use crate::scaling::Scaled;
use crate::settings::PolishSettings;

/// Levenberg–Marquardt damping attempts per Newton iteration.
const DAMPING_ATTEMPTS: usize = 8;
/// Step halvings per damping attempt.
const LINE_SEARCH_STEPS: usize = 40;
/// Armijo's sufficient-decrease constant.
const ARMIJO: f64 = 1e-4;
/// `ψ` counts as flat when it rises by at most this fraction of `|ψ|`.
const FLAT: f64 = 1e-14;

/// The smooth problem in scaled units, on the kept rows.
pub(crate) struct SmoothProblem<'a> {
    scaled: &'a Scaled,
    /// `a / a_ref`.
    weights: Vec<f64>,
    exponent: f64,
}

/// The dual's value, gradient and Hessian at one `mu`.
struct DualPoint {
    mu: Vec<f64>,
    psi: f64,
    grad: Vec<f64>,
    /// Row-major `k x k`.
    hess: Vec<f64>,
    gnorm: f64,
}

impl DualPoint {
    fn new(k: usize) -> Self {
        Self {
            mu: vec![0.0; k],
            psi: 0.0,
            grad: vec![0.0; k],
            hess: vec![0.0; k * k],
            gnorm: 0.0,
        }
    }
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

impl<'a> SmoothProblem<'a> {
    /// The smooth problem of `scaled`, whose caller's weights are `weights`.
    pub fn new(scaled: &'a Scaled, weights: &[f64], exponent: f64) -> Self {
        Self {
            scaled,
            weights: weights.iter().map(|a| a / scaled.weight_scale).collect(),
            exponent,
        }
    }

    /// `(Σ (x_i/a_i)^p)^(1/p)` (scaled; `x >= 0` expected).
    pub fn objective(&self, x: &[f64]) -> f64 {
        x.iter()
            .zip(&self.weights)
            .map(|(xi, a)| (xi / a).powf(self.exponent))
            .sum::<f64>()
            .powf(1.0 / self.exponent)
    }

    /// `c_i = Σ_j R_ji mu_j`.
    fn column_dot(&self, i: usize, mu: &[f64]) -> f64 {
        self.scaled
            .column(i)
            .iter()
            .zip(mu)
            .map(|(r, m)| r * m)
            .sum()
    }

    /// The minimiser of `(x/a_i)^p - c x` over `0 <= x <= u_i`, and whether
    /// it sits on its upper bound.
    fn variable(&self, i: usize, c: f64) -> (f64, bool) {
        let p = self.exponent;
        if c > 0.0 {
            let x = (c * self.weights[i].powf(p) / p).powf(1.0 / (p - 1.0));
            match &self.scaled.upper {
                Some(u) if x >= u[i] => (u[i], true),
                _ => (x, false),
            }
        } else {
            (0.0, false)
        }
    }

    /// Writes `ψ(mu)`, its gradient `R x - t` and its Hessian
    /// `Σ_{0 < x_i < u_i} R_i R_iᵀ x_i / ((p-1) c_i)` into `out` (whose `mu`
    /// is the point).
    fn dual(&self, out: &mut DualPoint) {
        let p = self.exponent;
        let t = &self.scaled.rhs;
        let k = t.len();
        let mu = &out.mu;
        out.psi = -(0..k).map(|j| mu[j] * t[j]).sum::<f64>();
        for (g, tj) in out.grad.iter_mut().zip(t) {
            *g = -tj;
        }
        out.hess.fill(0.0);
        for i in 0..self.weights.len() {
            let r = self.scaled.column(i);
            let c = self.column_dot(i, mu);
            let (x, clamped) = self.variable(i, c);
            if x > 0.0 {
                let df = if clamped {
                    out.psi += c * x - (x / self.weights[i]).powf(p);
                    0.0
                } else {
                    out.psi += (p - 1.0) * (x / self.weights[i]).powf(p);
                    x / ((p - 1.0) * c)
                };
                for j in 0..k {
                    out.grad[j] += r[j] * x;
                    if !clamped {
                        for l in 0..k {
                            out.hess[j * k + l] += r[j] * r[l] * df;
                        }
                    }
                }
            }
        }
        out.gnorm = max_abs(&out.grad);
    }

    /// Newton's method on the dual from `mu0`, with a Levenberg–Marquardt
    /// safeguard and a backtracking line search (Armijo on `ψ`, or, once `ψ`
    /// is flat to rounding, a halving of the gradient). If the dual gradient
    /// falls below `settings.accept`, `x(mu)` is projected onto `R x = t` and
    /// returned, provided its objective agrees with `reference` to
    /// `settings.objective_slack` (and it stays within its bounds).
    pub fn polish(
        &self,
        mu0: &[f64],
        reference: f64,
        settings: &PolishSettings,
    ) -> Option<Vec<f64>> {
        let k = self.scaled.rows();
        if !mu0.iter().all(|m| m.is_finite()) {
            return None;
        }
        let mut point = DualPoint::new(k);
        point.mu.copy_from_slice(mu0);
        self.dual(&mut point);
        let mut trial = DualPoint::new(k);
        let mut h = vec![0.0; k * k];
        let mut rhs = vec![0.0; k];
        let mut d = vec![0.0; k];
        for _ in 0..settings.max_iter {
            if point.gnorm <= settings.tolerance {
                break;
            }
            if !self.newton_step(&point, &mut trial, &mut h, &mut rhs, &mut d) {
                return None;
            }
            std::mem::swap(&mut point, &mut trial);
        }
        if point.gnorm.is_nan() || point.gnorm > settings.accept {
            return None;
        }
        let x = self.project(&point.mu, &mut h, &mut rhs, &mut d)?;
        let objective = self.objective(&x);
        ((objective - reference).abs() <= settings.objective_slack * reference).then_some(x)
    }

    /// One damped Newton step from `point`; the accepted point goes to
    /// `trial`. `h`, `rhs`, `d` are scratch. `false` if no damping gives a
    /// descent step that the line search accepts.
    fn newton_step(
        &self,
        point: &DualPoint,
        trial: &mut DualPoint,
        h: &mut [f64],
        rhs: &mut [f64],
        d: &mut [f64],
    ) -> bool {
        let k = point.mu.len();
        let trace: f64 = (0..k).map(|j| point.hess[j * k + j]).sum();
        let mut lm = 1e-14 * trace;
        for _ in 0..DAMPING_ATTEMPTS {
            h.copy_from_slice(&point.hess);
            for j in 0..k {
                h[j * k + j] += lm;
            }
            lm = (lm * 1e3).max(1e-12 * trace.max(f64::MIN_POSITIVE));
            for (r, g) in rhs.iter_mut().zip(&point.grad) {
                *r = -g;
            }
            if !dense::solve(h, rhs, d) {
                continue;
            }
            let slope: f64 = d.iter().zip(&point.grad).map(|(d, g)| d * g).sum();
            // Not a descent direction (or NaN): more damping.
            if slope.is_nan() || slope >= 0.0 {
                continue;
            }
            let mut step = 1.0;
            for _ in 0..LINE_SEARCH_STEPS {
                for ((t, m), dj) in trial.mu.iter_mut().zip(&point.mu).zip(&*d) {
                    *t = m + step * dj;
                }
                self.dual(trial);
                let armijo = trial.psi <= point.psi + ARMIJO * step * slope;
                let flat = trial.psi <= point.psi + FLAT * point.psi.abs()
                    && trial.gnorm <= 0.5 * point.gnorm;
                if armijo || flat {
                    return true;
                }
                step *= 0.5;
            }
        }
        false
    }

    /// `x(mu)` restored to `R x = t` to rounding with the
    /// value-weighted least change `Δx = W Rᵀ (R W Rᵀ)⁻¹ (t - R x)`,
    /// `W = diag(x_i)` over the variables strictly inside their bounds: zero
    /// variables stay 0, variables on a bound stay there, the others change
    /// by a relative O(residual). `nm`, `rhs`, `lambda` are scratch. `None`
    /// if the system is singular or a variable leaves its bounds.
    fn project(
        &self,
        mu: &[f64],
        nm: &mut [f64],
        rhs: &mut [f64],
        lambda: &mut [f64],
    ) -> Option<Vec<f64>> {
        let k = mu.len();
        let n = self.weights.len();
        let mut x = vec![0.0; n];
        nm.fill(0.0);
        rhs.copy_from_slice(&self.scaled.rhs);
        for (i, xi) in x.iter_mut().enumerate() {
            let (v, clamped) = self.variable(i, self.column_dot(i, mu));
            *xi = v;
            let r = self.scaled.column(i);
            for j in 0..k {
                rhs[j] -= r[j] * v;
                if !clamped {
                    for l in 0..k {
                        nm[j * k + l] += r[j] * v * r[l];
                    }
                }
            }
        }
        for j in 0..k {
            if nm[j * k + j] == 0.0 {
                nm[j * k + j] = 1.0;
                rhs[j] = 0.0;
            }
        }
        if !dense::solve(nm, rhs, lambda) {
            return None;
        }
        let upper = self.scaled.upper.as_deref();
        for (i, xi) in x.iter_mut().enumerate() {
            // A variable on its bound has zero weight: it stays there.
            if !upper.is_some_and(|u| *xi >= u[i]) {
                *xi *= 1.0 + self.column_dot(i, lambda);
            }
        }
        upper
            .is_none_or(|u| x.iter().zip(u).all(|(xi, ui)| xi <= ui))
            .then_some(x)
    }
}

#[cfg(test)]
mod tests;
