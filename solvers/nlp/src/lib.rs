//! The nonlinear program (NLP) every colloc back-end consumes.
//!
//! An NLP here is
//!
//! ```text
//!     minimise    f(x)
//!     subject to  g_lo <= g(x) <= g_hi,   x_lo <= x <= x_hi
//! ```
//!
//! with sparse first derivatives of `g` and a sparse Hessian of the Lagrangian
//! `sigma f(x) + lambda' g(x)`. It knows nothing of muscles, grids or solvers:
//! the transcription produces one, a back-end (Ipopt, ...) solves one.
//!
//! Sparse structures are lists of (row, column) pairs, zero-based. The Hessian
//! structure holds the lower triangle only (row >= column). Values are written
//! in place, in the order of the structure, so no allocation happens per call.

use std::fmt;

/// A smooth nonlinear program with sparse derivatives.
///
/// Evaluation methods take `&mut self` so an implementation may keep scratch
/// buffers and caches; they return `false` when the point cannot be evaluated
/// (for example a non-finite value), which a solver treats as a failed trial
/// step.
pub trait Nlp {
    /// Number of variables.
    fn num_variables(&self) -> usize;
    /// Number of constraints.
    fn num_constraints(&self) -> usize;
    /// Variable bounds (use +-infinity, or +-1e19 and beyond, for none).
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]);
    /// Constraint bounds; equal bounds make an equality.
    fn constraint_bounds(&self, lower: &mut [f64], upper: &mut [f64]);
    /// The start point.
    fn initial_point(&self, x: &mut [f64]);

    /// Objective value f(x).
    fn objective(&mut self, x: &[f64]) -> Option<f64>;
    /// Objective gradient, dense (length `num_variables`).
    fn gradient(&mut self, x: &[f64], grad: &mut [f64]) -> bool;
    /// Constraint values g(x) (length `num_constraints`).
    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> bool;

    /// Structure of the constraint Jacobian: (constraint, variable) pairs.
    fn jacobian_structure(&self) -> &[(usize, usize)];
    /// Jacobian values in the order of `jacobian_structure`.
    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> bool;

    /// Structure of the lower triangle of the Hessian of the Lagrangian.
    fn hessian_structure(&self) -> &[(usize, usize)];
    /// Values of the Hessian of `sigma f + sum_i lambda_i g_i`, lower triangle,
    /// in the order of `hessian_structure`.
    fn hessian_values(&mut self, x: &[f64], sigma: f64, lambda: &[f64], values: &mut [f64])
        -> bool;

    /// Optional scaling: objective factor, one factor per variable and per
    /// constraint (the solver works with `factor * quantity`). `None` leaves
    /// scaling to the solver.
    fn scaling(&self) -> Option<Scaling> {
        None
    }
}

/// Scaling factors for an NLP: the solver sees `objective * f`,
/// `variables[i] * x_i` and `constraints[j] * g_j`.
#[derive(Debug, Clone, PartialEq)]
pub struct Scaling {
    pub objective: f64,
    pub variables: Vec<f64>,
    pub constraints: Vec<f64>,
}

/// One iteration of a solver, as a solver's progress callback reports it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Iterate {
    pub iter: usize,
    pub objective: f64,
    /// Primal infeasibility (constraint violation).
    pub inf_pr: f64,
    /// Dual infeasibility (stationarity residual).
    pub inf_du: f64,
    /// Barrier parameter (0 where it does not apply).
    pub mu: f64,
    /// Norm of the step.
    pub step_norm: f64,
    /// Primal step length.
    pub alpha_pr: f64,
    /// Seconds since the solve started.
    pub time_s: f64,
}

/// Seconds spent in each of the NLP's evaluation callbacks during a solve,
/// and how often each was called.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EvalTimes {
    pub objective_s: f64,
    pub gradient_s: f64,
    pub constraints_s: f64,
    pub jacobian_s: f64,
    pub hessian_s: f64,
    pub objective_calls: usize,
    pub gradient_calls: usize,
    pub constraints_calls: usize,
    pub jacobian_calls: usize,
    pub hessian_calls: usize,
}

impl EvalTimes {
    /// Total seconds in all evaluations.
    pub fn total_s(&self) -> f64 {
        self.objective_s + self.gradient_s + self.constraints_s + self.jacobian_s + self.hessian_s
    }
}

impl fmt::Display for EvalTimes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "objective {:.4} s ({}), gradient {:.4} s ({}), constraints {:.4} s ({}), \
             jacobian {:.4} s ({}), hessian {:.4} s ({})",
            self.objective_s,
            self.objective_calls,
            self.gradient_s,
            self.gradient_calls,
            self.constraints_s,
            self.constraints_calls,
            self.jacobian_s,
            self.jacobian_calls,
            self.hessian_s,
            self.hessian_calls
        )
    }
}

/// Checks an NLP's derivatives against central finite differences at `x`.
///
/// Returns the largest mismatch found, scaled as
/// `|exact - fd| / max(1, |exact|, |fd|)`, for the gradient and for the
/// Jacobian, and reports structure holes: a finite-difference entry larger
/// than `hole_tol` at a (row, column) the structure does not list.
pub fn check_first_derivatives<P: Nlp + ?Sized>(
    nlp: &mut P,
    x: &[f64],
    step: f64,
    hole_tol: f64,
) -> DerivativeCheck {
    let n = nlp.num_variables();
    let m = nlp.num_constraints();
    let mut grad = vec![0.0; n];
    nlp.gradient(x, &mut grad);
    let structure: Vec<(usize, usize)> = nlp.jacobian_structure().to_vec();
    let mut jac = vec![0.0; structure.len()];
    nlp.jacobian_values(x, &mut jac);
    // Column-wise finite differences of objective and constraints.
    let mut xp = x.to_vec();
    let mut gp = vec![0.0; m];
    let mut gm = vec![0.0; m];
    let mut fd_cols: Vec<Vec<(usize, f64)>> = Vec::with_capacity(n);
    let mut worst_grad: f64 = 0.0;
    for j in 0..n {
        let h = step * (1.0 + x[j].abs());
        xp[j] = x[j] + h;
        let fp = nlp.objective(&xp).unwrap_or(f64::NAN);
        nlp.constraints(&xp, &mut gp);
        xp[j] = x[j] - h;
        let fm = nlp.objective(&xp).unwrap_or(f64::NAN);
        nlp.constraints(&xp, &mut gm);
        xp[j] = x[j];
        let fd = (fp - fm) / (2.0 * h);
        worst_grad = worst_grad.max(rel_err(grad[j], fd));
        let col: Vec<(usize, f64)> = (0..m)
            .map(|i| (i, (gp[i] - gm[i]) / (2.0 * h)))
            .filter(|(_, v)| *v != 0.0)
            .collect();
        fd_cols.push(col);
    }
    let mut worst_jac: f64 = 0.0;
    let mut listed = std::collections::HashMap::new();
    for (k, &(i, j)) in structure.iter().enumerate() {
        *listed.entry((i, j)).or_insert(0.0) += jac[k];
    }
    let mut holes = Vec::new();
    for (j, col) in fd_cols.iter().enumerate() {
        let mut dense = vec![0.0; m];
        for &(i, v) in col {
            dense[i] = v;
        }
        for (i, &fd) in dense.iter().enumerate() {
            match listed.get(&(i, j)) {
                Some(&exact) => worst_jac = worst_jac.max(rel_err(exact, fd)),
                None => {
                    if fd.abs() > hole_tol {
                        holes.push((i, j, fd));
                    }
                }
            }
        }
    }
    DerivativeCheck {
        worst_gradient: worst_grad,
        worst_jacobian: worst_jac,
        holes,
    }
}

/// Result of [`check_first_derivatives`].
#[derive(Debug, Clone)]
pub struct DerivativeCheck {
    pub worst_gradient: f64,
    pub worst_jacobian: f64,
    /// (row, column, finite-difference value) of entries missing from the structure.
    pub holes: Vec<(usize, usize, f64)>,
}

/// `|a - b| / max(1, |a|, |b|)`.
pub fn rel_err(a: f64, b: f64) -> f64 {
    (a - b).abs() / 1.0f64.max(a.abs()).max(b.abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock with one constraint, to prove the checker itself.
    struct Small {
        wrong: bool,
    }
    impl Nlp for Small {
        fn num_variables(&self) -> usize {
            2
        }
        fn num_constraints(&self) -> usize {
            1
        }
        fn variable_bounds(&self, l: &mut [f64], u: &mut [f64]) {
            l.fill(-10.0);
            u.fill(10.0);
        }
        fn constraint_bounds(&self, l: &mut [f64], u: &mut [f64]) {
            l[0] = 0.0;
            u[0] = 0.0;
        }
        fn initial_point(&self, x: &mut [f64]) {
            x.fill(0.5);
        }
        fn objective(&mut self, x: &[f64]) -> Option<f64> {
            Some((1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2))
        }
        fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> bool {
            g[0] = -2.0 * (1.0 - x[0]) - 400.0 * x[0] * (x[1] - x[0] * x[0]);
            g[1] = 200.0 * (x[1] - x[0] * x[0]);
            true
        }
        fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> bool {
            g[0] = x[0] * x[1].sin();
            true
        }
        fn jacobian_structure(&self) -> &[(usize, usize)] {
            if self.wrong {
                &[(0, 0)]
            } else {
                &[(0, 0), (0, 1)]
            }
        }
        fn jacobian_values(&mut self, x: &[f64], v: &mut [f64]) -> bool {
            v[0] = x[1].sin();
            if !self.wrong {
                v[1] = x[0] * x[1].cos();
            }
            true
        }
        fn hessian_structure(&self) -> &[(usize, usize)] {
            &[]
        }
        fn hessian_values(&mut self, _: &[f64], _: f64, _: &[f64], _: &mut [f64]) -> bool {
            true
        }
    }

    #[test]
    fn checker_passes_right_and_catches_missing_entry() {
        let x = [0.3, 0.7];
        let ok = check_first_derivatives(&mut Small { wrong: false }, &x, 1e-6, 1e-8);
        assert!(ok.worst_gradient < 1e-7 && ok.worst_jacobian < 1e-7 && ok.holes.is_empty());
        let bad = check_first_derivatives(&mut Small { wrong: true }, &x, 1e-6, 1e-8);
        assert_eq!(bad.holes.len(), 1);
    }
}
