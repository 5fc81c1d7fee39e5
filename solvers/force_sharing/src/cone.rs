//! The cone program handed to Clarabel.
//!
//! Variables `z = [x (n), r (n), s]`; minimise `s` subject to
//!
//! * `R x = t` and `Σ_i r_i = s` (zero cone),
//! * `x >= 0` and `u - x >= 0` for each finite bound (nonnegative cone),
//! * `(r_i, s, x_i / a_i)` in the 3-D power cone with `α = 1/p`, one per
//!   variable (Clarabel's `PowerConeT(α)`: `x^α y^(1-α) >= |z|`,
//!   `x, y >= 0`), i.e. `|x_i/a_i|^p <= r_i s^(p-1)`; summing over `i` with
//!   `Σ r_i = s` gives `Σ |x_i/a_i|^p <= s^p`, so at the optimum
//!   `s = ||x ./ a||_p`.
//!
//! All data are the scaled ones of [`scaling`](crate::scaling).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use crate::error::Error;
use crate::scaling::Scaled;
use crate::settings::Settings;
use crate::solution::ConeStats;

/// Clarabel's answer, in scaled units.
pub(crate) struct ConeSolution {
    /// Clarabel's status.
    pub status: SolverStatus,
    /// The primal solution `[x, r, s]`.
    pub primal: Vec<f64>,
    /// The dual solution (the equality duals come first, one per kept row).
    pub dual: Vec<f64>,
    /// Iterations, time and residuals.
    pub stats: ConeStats,
}

impl ConeSolution {
    /// The optimal `s` (the scaled objective).
    pub fn norm(&self) -> f64 {
        self.primal[self.primal.len() - 1]
    }
}

/// Builds the cone program of the scaled problem and solves it. `weights`
/// are the caller's (unscaled) weights.
pub(crate) fn solve(
    sc: &Scaled,
    weights: &[f64],
    exponent: f64,
    settings: &Settings,
) -> Result<ConeSolution, Error> {
    let n = weights.len();
    let rows = Rows::new(sc, n);
    let nv = 2 * n + 1;
    let (a, b) = constraints(sc, weights, &rows);
    let p = CscMatrix::zeros((nv, nv));
    let mut q = vec![0.0; nv];
    q[2 * n] = 1.0;
    let cones = [
        SupportedConeT::ZeroConeT(rows.equalities + 1),
        SupportedConeT::NonnegativeConeT(n + rows.bounded),
    ]
    .into_iter()
    .chain((0..n).map(|_| SupportedConeT::PowerConeT(1.0 / exponent)))
    .collect::<Vec<_>>();
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, clarabel_settings(settings)?)
        .map_err(|e| Error::Solver(e.to_string()))?;
    solver.solve();
    let sol = &mut solver.solution;
    Ok(ConeSolution {
        status: sol.status,
        stats: ConeStats {
            iterations: sol.iterations,
            solve_time_s: sol.solve_time,
            primal_residual: sol.r_prim,
            dual_residual: sol.r_dual,
        },
        primal: std::mem::take(&mut sol.x),
        dual: std::mem::take(&mut sol.z),
    })
}

/// Whether variable i has a finite upper bound.
fn bounded(sc: &Scaled, i: usize) -> bool {
    sc.upper.as_ref().is_some_and(|u| u[i].is_finite())
}

/// The blocks of constraint rows: the kept equalities, `Σ r = s`, `x >= 0`,
/// `u - x >= 0` (one per bounded variable), then the power cones
/// `(r_i, s, x_i / a_i)`, three rows each.
struct Rows {
    /// Kept equalities (rows `0..equalities`).
    equalities: usize,
    /// Variables with a finite upper bound.
    bounded: usize,
    sum: usize,
    nonneg: usize,
    bound: usize,
    cone: usize,
    total: usize,
}

impl Rows {
    /// The rows of the program over `n` variables.
    fn new(sc: &Scaled, n: usize) -> Self {
        let mk = sc.rows();
        let nb = (0..n).filter(|&i| bounded(sc, i)).count();
        let nonneg = mk + 1;
        let bound = nonneg + n;
        let cone = bound + nb;
        Rows {
            equalities: mk,
            bounded: nb,
            sum: mk,
            nonneg,
            bound,
            cone,
            total: cone + 3 * n,
        }
    }
}

/// The constraint matrix `A` (compressed columns: `x`, then `r`, then `s`)
/// and the right-hand side `b` of `A z + slack = b`, slack in the cones.
fn constraints(sc: &Scaled, weights: &[f64], rows: &Rows) -> (CscMatrix<f64>, Vec<f64>) {
    let n = weights.len();
    let mk = rows.equalities;
    let nv = 2 * n + 1;
    let mut colptr = Vec::with_capacity(nv + 1);
    let mut rowval = Vec::with_capacity(n * (mk + 4) + n + 1 + rows.bounded);
    let mut nzval = Vec::with_capacity(rowval.capacity());
    colptr.push(0);
    let mut b = vec![0.0; rows.total];
    b[..mk].copy_from_slice(&sc.rhs);
    let mut bound = rows.bound;
    for (i, a) in weights.iter().enumerate() {
        for (eq, &v) in sc.column(i).iter().enumerate() {
            if v != 0.0 {
                rowval.push(eq);
                nzval.push(v);
            }
        }
        rowval.push(rows.nonneg + i);
        nzval.push(-1.0);
        if let Some(u) = sc.upper.as_ref().filter(|_| bounded(sc, i)) {
            rowval.push(bound);
            nzval.push(1.0);
            b[bound] = u[i];
            bound += 1;
        }
        rowval.push(rows.cone + 3 * i + 2);
        nzval.push(-sc.weight_scale / a);
        colptr.push(rowval.len());
    }
    for i in 0..n {
        rowval.push(rows.sum);
        nzval.push(1.0);
        rowval.push(rows.cone + 3 * i);
        nzval.push(-1.0);
        colptr.push(rowval.len());
    }
    rowval.push(rows.sum);
    nzval.push(-1.0);
    for i in 0..n {
        rowval.push(rows.cone + 3 * i + 1);
        nzval.push(-1.0);
    }
    colptr.push(rowval.len());
    (CscMatrix::new(rows.total, nv, colptr, rowval, nzval), b)
}

/// Clarabel's settings from ours.
fn clarabel_settings(settings: &Settings) -> Result<DefaultSettings<f64>, Error> {
    DefaultSettingsBuilder::default()
        .verbose(settings.verbose)
        .max_iter(settings.max_iter)
        .tol_gap_abs(settings.tol_gap)
        .tol_gap_rel(settings.tol_gap)
        .tol_feas(settings.tol_feas)
        .tol_infeas_abs(settings.tol_infeas)
        .tol_infeas_rel(settings.tol_infeas)
        .build()
        .map_err(|e| Error::Solver(e.to_string()))
}
