//! Crowninshield–Brand force sharing at one instant (MODEL.md §7, eqs. (34)-(35)),
//! solved exactly as a convex cone program with Clarabel.
//!
//! # Problem
//!
//! Given the moment arms `r_ij` (m) of muscle `i` at joint `j` (hip, knee,
//! ankle), the net joint moments `T_j` (N m) from inverse dynamics, the muscles'
//! physiological cross-sectional areas `A_i` and an exponent `p > 1` (the paper
//! uses 3; 2 gives the sum of squared stresses), find the forces `f_i` (N) that
//!
//! ```text
//! minimise   J(f) = ( Σ_i (f_i / A_i)^p )^(1/p)          (the p-norm of the stresses)
//! subject to Σ_i r_ij f_i = T_j   (j = 1..3),   f_i >= 0.
//! ```
//!
//! # Cone program
//!
//! Variables `z = [f (n), r (n), s]`; minimise `s` subject to
//!
//! * `R f = T` and `Σ_i r_i = s` (zero cone),
//! * `f >= 0` (nonnegative cone),
//! * `(r_i, s, f_i / A_i)` in the 3-D power cone with `α = 1/p`, one per muscle
//!   (Clarabel's `PowerConeT(α)`: `x^α y^(1-α) >= |z|`, `x, y >= 0`), i.e.
//!   `|f_i/A_i|^p <= r_i s^(p-1)`; summing over `i` with `Σ r_i = s` gives
//!   `Σ |f_i/A_i|^p <= s^p`, so at the optimum `s = J(f)`.
//!
//! Minimising the p-norm and minimising `Σ (f_i/A_i)^p` have the same
//! minimiser. Clarabel is run with gap and feasibility tolerances of 1e-10
//! (it reports `AlmostSolved` at 1e-12 and below on these problems).
//!
//! # Polish
//!
//! With the nonsymmetric power cone, Clarabel's 1e-10 gap leaves the forces
//! accurate to only about 1e-5 relative for p = 3 (the objective is flat to
//! second order at the optimum; measured up to 1.1e-5 on random 9-muscle
//! instances), and worse for large p (3e-3 at p = 8: a muscle that should be
//! silent keeps a force of about 2 N). The solution is therefore polished by
//! Newton's method on the dual of the equivalent smooth problem
//! `min Σ (f_i/A_i)^p, R f = T, f >= 0`: for joint multipliers `mu`, with
//! `c_i = Σ_j r_ij mu_j`, the minimising forces are
//! `f_i = (max(c_i, 0) A_i^p / p)^(1/(p-1))` (inactive muscles exactly 0), and
//! `mu` solves `R f(mu) = T`, a smooth convex problem in three unknowns. It is
//! started from Clarabel's own equality multipliers (`mu = -p s^(p-1) z`), so
//! it takes a few iterations. The polish is accepted if the scaled moment
//! residual `|R f(mu) - T| / max|T|` falls below 1e-8 (it normally reaches
//! 1e-14; a muscle whose optimal `c_i` is nearly 0 can stall it near 1e-10);
//! the forces are then projected back onto `R f = T` by the force-weighted
//! least change, and kept if their objective agrees with Clarabel's to 1e-7.
//! Otherwise Clarabel's forces are returned unchanged
//! ([`SharingSolution::polished`] tells which). A Clarabel `AlmostSolved`
//! result that polishes is reported `Solved`: the polished point meets the
//! optimality conditions by construction.
//!
//! # Scaling
//!
//! The paper scales forces by 10 N. Here the problem is made dimensionless
//! before it reaches Clarabel: with `M = max_j |T_j|`, `ρ = max_ij |r_ij|` and
//! `A_ref = max_i A_i`, the solver sees moment arms `r/ρ`, moments `T/M`, areas
//! `A/A_ref` and forces `f ρ / M`, so a single muscle carrying the largest
//! moment with the largest arm has a scaled force of 1 whatever the units.
//! The results are returned in the caller's units.
//!
//! # Degenerate joints and infeasibility
//!
//! Moment arms with `|r_ij| <= 1e-9 ρ` are treated as zero. A joint that no
//! muscle crosses can carry no moment: if `|T_j| <= 1e-9 max(M, 1)` (a moment
//! that is zero up to rounding, in N m) its equation is dropped, otherwise the
//! instant is reported [`SharingStatus::Infeasible`] without calling the solver.
//! Moments that the muscles cannot produce with `f >= 0` (e.g. a dorsiflexion
//! moment with no dorsiflexor) are detected by Clarabel's infeasibility
//! certificate and also reported `Infeasible` (not as an error).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use thiserror::Error;

/// Number of joints (hip, knee, ankle).
pub const JOINTS: usize = 3;

/// Moment arms at or below this fraction of the largest one are treated as zero.
const ARM_ZERO_FRACTION: f64 = 1e-9;

/// A moment at an uncrossed joint counts as zero up to `MOMENT_ZERO * max(M, 1)`.
const MOMENT_ZERO: f64 = 1e-9;

/// Clarabel's gap and feasibility tolerances.
const TOLERANCE: f64 = 1e-10;

/// Clarabel's iteration limit.
const MAX_ITERATIONS: u32 = 200;

/// Dual-gradient (scaled moment residual) at which the polish stops.
const POLISH_TOLERANCE: f64 = 1e-14;

/// Largest dual gradient (scaled moment residual) at which the polish is
/// accepted. A muscle whose optimal `c_i` is close to 0 sits on the kink of
/// `f(c)`, where (for p > 2) the dual curvature is unbounded and Newton may
/// stall at about 1e-10; the remaining residual is then removed by a
/// feasibility projection.
const POLISH_ACCEPT: f64 = 1e-8;

/// Largest relative objective change the polish may make.
const POLISH_OBJECTIVE_SLACK: f64 = 1e-7;

/// Newton iterations of the polish.
const POLISH_ITERATIONS: usize = 60;

/// Errors from invalid input (an infeasible instant is not an error, see
/// [`SharingStatus::Infeasible`]).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SharingError {
    /// `exponent` not finite or not above 1.
    #[error("exponent must be finite and > 1 (the paper uses 3), got {value}")]
    Exponent {
        /// The value given.
        value: f64,
    },
    /// No muscles.
    #[error("areas must hold at least one muscle's cross-sectional area, got none")]
    NoMuscles,
    /// An area not finite and positive.
    #[error("areas[{index}] must be a finite cross-sectional area > 0, got {value}")]
    Area {
        /// Muscle index.
        index: usize,
        /// The value given.
        value: f64,
    },
    /// `moment_arms` and `areas` disagree on the number of muscles.
    #[error(
        "moment_arms has {moment_arms} rows but areas has {areas} entries \
         (one row of {JOINTS} joint moment arms per muscle expected)"
    )]
    LengthMismatch {
        /// Rows of `moment_arms`.
        moment_arms: usize,
        /// Entries of `areas`.
        areas: usize,
    },
    /// A moment arm not finite.
    #[error("moment_arms[{muscle}][{joint}] must be finite (m), got {value}")]
    MomentArm {
        /// Muscle index.
        muscle: usize,
        /// Joint index.
        joint: usize,
        /// The value given.
        value: f64,
    },
    /// A joint moment not finite.
    #[error("moments[{joint}] must be finite (N m), got {value}")]
    Moment {
        /// Joint index.
        joint: usize,
        /// The value given.
        value: f64,
    },
    /// Clarabel rejected the problem data or settings (a bug, not bad input).
    #[error("Clarabel setup failed: {0}")]
    Solver(String),
}

/// Outcome of one force-sharing solve.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SharingStatus {
    /// Optimal to the solver tolerances.
    Solved,
    /// The moments cannot be produced with `f >= 0`. Forces and objective are NaN.
    Infeasible,
    /// Clarabel stopped otherwise; the payload is its status name (e.g.
    /// `"AlmostSolved"`, `"MaxIterations"`, `"NumericalError"`). Forces and
    /// objective hold the last iterate (clamped to `f >= 0`).
    Failed(String),
}

/// Result of [`ForceSharing::solve`].
#[derive(Debug, Clone, PartialEq)]
pub struct SharingSolution {
    /// Muscle forces (N if the moments are in N m and the moment arms in m), `>= 0`.
    pub forces: Vec<f64>,
    /// `(Σ (f_i / A_i)^p)^(1/p)` of the returned forces (the p-norm of stresses).
    pub objective: f64,
    /// Solve outcome.
    pub status: SharingStatus,
    /// Clarabel interior-point iterations (0 if the solver was not needed).
    pub iterations: u32,
    /// Clarabel's solve time (s).
    pub solve_time_s: f64,
    /// Clarabel's primal residual (of the scaled problem).
    pub primal_residual: f64,
    /// Clarabel's dual residual (of the scaled problem).
    pub dual_residual: f64,
    /// `max_j |Σ_i r_ij f_i - T_j|` of the returned forces (N m).
    pub moment_residual: f64,
    /// Whether the Newton polish (module documentation) was applied; `false`
    /// means the forces are Clarabel's own (or trivially zero).
    pub polished: bool,
}

/// Crowninshield–Brand force sharing: exponent `p` and the muscles'
/// cross-sectional areas `A_i` (any consistent unit; the objective is in force
/// per that unit).
#[derive(Debug, Clone, PartialEq)]
pub struct ForceSharing {
    /// Exponent `p > 1` of the stress norm (the paper uses 3).
    pub exponent: f64,
    /// Cross-sectional area of each muscle, `> 0`.
    pub areas: Vec<f64>,
}

impl ForceSharing {
    /// Validated constructor.
    pub fn new(exponent: f64, areas: Vec<f64>) -> Result<Self, SharingError> {
        let sharing = Self { exponent, areas };
        sharing.validate()?;
        Ok(sharing)
    }

    /// Checks `exponent > 1` (finite) and every area finite and `> 0`.
    pub fn validate(&self) -> Result<(), SharingError> {
        if !(self.exponent.is_finite() && self.exponent > 1.0) {
            return Err(SharingError::Exponent {
                value: self.exponent,
            });
        }
        if self.areas.is_empty() {
            return Err(SharingError::NoMuscles);
        }
        if let Some((index, &value)) = self
            .areas
            .iter()
            .enumerate()
            .find(|(_, a)| !(a.is_finite() && **a > 0.0))
        {
            return Err(SharingError::Area { index, value });
        }
        Ok(())
    }

    /// Number of muscles.
    pub fn muscles(&self) -> usize {
        self.areas.len()
    }

    /// The objective `(Σ (f_i / A_i)^p)^(1/p)` for given forces (negative
    /// forces count by magnitude); computed relative to the largest stress so
    /// it neither overflows nor underflows.
    pub fn objective(&self, forces: &[f64]) -> f64 {
        let peak = forces
            .iter()
            .zip(&self.areas)
            .map(|(f, a)| (f / a).abs())
            .fold(0.0, f64::max);
        if peak == 0.0 || !peak.is_finite() {
            return peak;
        }
        let sum: f64 = forces
            .iter()
            .zip(&self.areas)
            .map(|(f, a)| ((f / a).abs() / peak).powf(self.exponent))
            .sum();
        peak * sum.powf(1.0 / self.exponent)
    }

    /// Solves the force-sharing problem at one instant.
    ///
    /// `moment_arms[i][j]` is the moment arm (m) of muscle `i` at joint `j`
    /// (same order as `moments`, N m); one row per muscle, in the order of
    /// [`areas`](Self::areas).
    pub fn solve(
        &self,
        moment_arms: &[[f64; JOINTS]],
        moments: [f64; JOINTS],
    ) -> Result<SharingSolution, SharingError> {
        self.solve_with(moment_arms, moments, true)
    }

    /// [`solve`](Self::solve) with the polish optional (for tests).
    fn solve_with(
        &self,
        moment_arms: &[[f64; JOINTS]],
        moments: [f64; JOINTS],
        polish: bool,
    ) -> Result<SharingSolution, SharingError> {
        self.validate()?;
        let n = self.areas.len();
        if moment_arms.len() != n {
            return Err(SharingError::LengthMismatch {
                moment_arms: moment_arms.len(),
                areas: n,
            });
        }
        for (muscle, row) in moment_arms.iter().enumerate() {
            for (joint, &value) in row.iter().enumerate() {
                if !value.is_finite() {
                    return Err(SharingError::MomentArm {
                        muscle,
                        joint,
                        value,
                    });
                }
            }
        }
        for (joint, &value) in moments.iter().enumerate() {
            if !value.is_finite() {
                return Err(SharingError::Moment { joint, value });
            }
        }

        // Scales and the joints that enter the problem.
        let arm_scale = moment_arms
            .iter()
            .flatten()
            .fold(0.0f64, |m, r| m.max(r.abs()));
        let arm_zero = ARM_ZERO_FRACTION * arm_scale;
        let moment_zero = MOMENT_ZERO * moments.iter().fold(1.0f64, |m, t| m.max(t.abs()));
        let mut kept = [0usize; JOINTS];
        let mut n_kept = 0;
        for j in 0..JOINTS {
            let crossed = moment_arms.iter().any(|row| row[j].abs() > arm_zero);
            if crossed {
                kept[n_kept] = j;
                n_kept += 1;
            } else if moments[j].abs() > moment_zero {
                return Ok(self.infeasible(0, 0.0));
            }
        }
        let kept = &kept[..n_kept];
        let moment_scale = kept.iter().fold(0.0f64, |m, &j| m.max(moments[j].abs()));
        if moment_scale == 0.0 {
            // Zero moments at every crossed joint: all forces zero.
            let forces = vec![0.0; n];
            return Ok(self.finish(
                moment_arms,
                moments,
                forces,
                SharingStatus::Solved,
                None,
                false,
            ));
        }
        let area_scale = self.areas.iter().fold(0.0f64, |m, a| m.max(*a));
        let force_scale = moment_scale / arm_scale; // f = force_scale * f_scaled

        // Problem data. Rows: kept joint equalities, Σ r = s, f >= 0, then the
        // power cones (r_i, s, f_i / A_i).
        let nv = 2 * n + 1;
        let sum_row = n_kept;
        let nonneg_row = n_kept + 1;
        let cone_row = nonneg_row + n;
        let rows = cone_row + 3 * n;
        let s_col = 2 * n;

        let mut colptr = Vec::with_capacity(nv + 1);
        let mut rowval = Vec::with_capacity(n * (n_kept + 4) + n + 1);
        let mut nzval = Vec::with_capacity(rowval.capacity());
        colptr.push(0);
        for (i, row) in moment_arms.iter().enumerate() {
            for (eq, &j) in kept.iter().enumerate() {
                if row[j].abs() > arm_zero {
                    rowval.push(eq);
                    nzval.push(row[j] / arm_scale);
                }
            }
            rowval.push(nonneg_row + i);
            nzval.push(-1.0);
            rowval.push(cone_row + 3 * i + 2);
            nzval.push(-area_scale / self.areas[i]);
            colptr.push(rowval.len());
        }
        for i in 0..n {
            rowval.push(sum_row);
            nzval.push(1.0);
            rowval.push(cone_row + 3 * i);
            nzval.push(-1.0);
            colptr.push(rowval.len());
        }
        rowval.push(sum_row);
        nzval.push(-1.0);
        for i in 0..n {
            rowval.push(cone_row + 3 * i + 1);
            nzval.push(-1.0);
        }
        colptr.push(rowval.len());
        let a = CscMatrix::new(rows, nv, colptr, rowval, nzval);
        let p = CscMatrix::zeros((nv, nv));
        let mut q = vec![0.0; nv];
        q[s_col] = 1.0;
        let mut b = vec![0.0; rows];
        for (eq, &j) in kept.iter().enumerate() {
            b[eq] = moments[j] / moment_scale;
        }
        let alpha = 1.0 / self.exponent;
        let mut cones = Vec::with_capacity(2 + n);
        cones.push(SupportedConeT::ZeroConeT(n_kept + 1));
        cones.push(SupportedConeT::NonnegativeConeT(n));
        cones.extend((0..n).map(|_| SupportedConeT::PowerConeT(alpha)));

        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(MAX_ITERATIONS)
            .tol_gap_abs(TOLERANCE)
            .tol_gap_rel(TOLERANCE)
            .tol_feas(TOLERANCE)
            .tol_infeas_abs(TOLERANCE)
            .tol_infeas_rel(TOLERANCE)
            .build()
            .map_err(|e| SharingError::Solver(e.to_string()))?;
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
            .map_err(|e| SharingError::Solver(e.to_string()))?;
        solver.solve();
        let sol = &solver.solution;
        let stats = Some((sol.iterations, sol.solve_time, sol.r_prim, sol.r_dual));

        let mut status = match sol.status {
            SolverStatus::Solved => SharingStatus::Solved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                return Ok(self.infeasible(sol.iterations, sol.solve_time));
            }
            other => SharingStatus::Failed(other.to_string()),
        };
        let mut forces_scaled: Vec<f64> = sol.x[..n].iter().map(|f| f.max(0.0)).collect();
        let mut polished = false;
        let almost = sol.status == SolverStatus::AlmostSolved;
        if polish && (status == SharingStatus::Solved || almost) {
            // Compact scaled data: kept joints first.
            let arms: Vec<[f64; JOINTS]> = moment_arms
                .iter()
                .map(|row| {
                    let mut out = [0.0; JOINTS];
                    for (eq, &j) in kept.iter().enumerate() {
                        if row[j].abs() > arm_zero {
                            out[eq] = row[j] / arm_scale;
                        }
                    }
                    out
                })
                .collect();
            let areas: Vec<f64> = self.areas.iter().map(|a| a / area_scale).collect();
            let mut t = [0.0; JOINTS];
            t[..n_kept].copy_from_slice(&b[..n_kept]);
            let problem = SmoothProblem {
                arms: &arms,
                areas: &areas,
                exponent: self.exponent,
                moments: t,
                joints: n_kept,
            };
            // Clarabel's equality duals z give the sensitivity of its optimal
            // value s to the moments, -z; the smooth problem's objective is
            // s^p, so its multipliers are mu = -p s^(p-1) z.
            let s_opt = sol.x[s_col];
            let factor = -self.exponent * s_opt.powf(self.exponent - 1.0);
            let mut mu0 = [0.0; JOINTS];
            for (m, z) in mu0.iter_mut().zip(&sol.z[..n_kept]) {
                *m = factor * z;
            }
            if let Some(f) = problem.polish(mu0, problem.objective(&forces_scaled)) {
                forces_scaled = f;
                polished = true;
                // The polished point satisfies the optimality conditions by
                // construction (f = f(mu), R f = T): an AlmostSolved iterate
                // that polishes is solved.
                status = SharingStatus::Solved;
            }
        }
        let forces = forces_scaled.iter().map(|f| f * force_scale).collect();
        Ok(self.finish(moment_arms, moments, forces, status, stats, polished))
    }

    fn infeasible(&self, iterations: u32, solve_time_s: f64) -> SharingSolution {
        SharingSolution {
            forces: vec![f64::NAN; self.areas.len()],
            objective: f64::NAN,
            status: SharingStatus::Infeasible,
            iterations,
            solve_time_s,
            primal_residual: f64::NAN,
            dual_residual: f64::NAN,
            moment_residual: f64::NAN,
            polished: false,
        }
    }

    fn finish(
        &self,
        moment_arms: &[[f64; JOINTS]],
        moments: [f64; JOINTS],
        forces: Vec<f64>,
        status: SharingStatus,
        stats: Option<(u32, f64, f64, f64)>,
        polished: bool,
    ) -> SharingSolution {
        let moment_residual = (0..JOINTS)
            .map(|j| {
                let produced: f64 = moment_arms.iter().zip(&forces).map(|(r, f)| r[j] * f).sum();
                (produced - moments[j]).abs()
            })
            .fold(0.0, f64::max);
        let (iterations, solve_time_s, primal_residual, dual_residual) =
            stats.unwrap_or((0, 0.0, 0.0, 0.0));
        SharingSolution {
            objective: self.objective(&forces),
            forces,
            status,
            iterations,
            solve_time_s,
            primal_residual,
            dual_residual,
            moment_residual,
            polished,
        }
    }
}

/// The smooth problem `min Σ (f_i/A_i)^p s.t. R f = T, f >= 0` in scaled units,
/// with the equations of the joints in use in the first `joints` entries.
struct SmoothProblem<'a> {
    arms: &'a [[f64; JOINTS]],
    areas: &'a [f64],
    exponent: f64,
    moments: [f64; JOINTS],
    joints: usize,
}

impl SmoothProblem<'_> {
    /// `(Σ (f_i/A_i)^p)^(1/p)`.
    fn objective(&self, f: &[f64]) -> f64 {
        f.iter()
            .zip(self.areas)
            .map(|(fi, a)| (fi / a).powf(self.exponent))
            .sum::<f64>()
            .powf(1.0 / self.exponent)
    }

    /// `c_i = Σ_j r_ij mu_j`.
    fn arm_dot(&self, i: usize, mu: &[f64; JOINTS]) -> f64 {
        (0..self.joints).map(|j| self.arms[i][j] * mu[j]).sum()
    }

    /// The force minimising `(f/A_i)^p - c f` over `f >= 0`.
    fn force(&self, i: usize, c: f64) -> f64 {
        let p = self.exponent;
        if c > 0.0 {
            (c * self.areas[i].powf(p) / p).powf(1.0 / (p - 1.0))
        } else {
            0.0
        }
    }

    /// The (convex) negative dual `ψ(mu) = Σ (p-1) (f_i/A_i)^p - mu·T` with
    /// `f_i = force(i, c_i)`, its gradient `R f - T` and its Hessian
    /// `Σ_{c_i > 0} r_i r_iᵀ f_i / ((p-1) c_i)`; rows and columns of joints not in
    /// use are the identity.
    #[allow(clippy::needless_range_loop)] // small dense algebra reads best indexed
    fn dual(&self, mu: &[f64; JOINTS]) -> (f64, [f64; JOINTS], [[f64; JOINTS]; JOINTS]) {
        let p = self.exponent;
        let mut psi = -(0..self.joints)
            .map(|j| mu[j] * self.moments[j])
            .sum::<f64>();
        let mut grad = [0.0; JOINTS];
        for j in 0..self.joints {
            grad[j] = -self.moments[j];
        }
        let mut hess = [[0.0; JOINTS]; JOINTS];
        for j in self.joints..JOINTS {
            hess[j][j] = 1.0;
        }
        for (i, r) in self.arms.iter().enumerate() {
            let c = self.arm_dot(i, mu);
            let f = self.force(i, c);
            if f > 0.0 {
                psi += (p - 1.0) * (f / self.areas[i]).powf(p);
                let df = f / ((p - 1.0) * c);
                for j in 0..self.joints {
                    grad[j] += r[j] * f;
                    for k in 0..self.joints {
                        hess[j][k] += r[j] * r[k] * df;
                    }
                }
            }
        }
        (psi, grad, hess)
    }

    /// Newton's method on the dual from `mu0`, with a Levenberg–Marquardt
    /// safeguard and a backtracking line search (Armijo on `ψ`, or, once `ψ`
    /// is flat to rounding, a halving of the gradient). If the dual gradient
    /// falls below `POLISH_ACCEPT`, the forces `f(mu)` are projected onto
    /// `R f = T` and returned, provided their objective agrees with
    /// `reference` to `POLISH_OBJECTIVE_SLACK`.
    fn polish(&self, mu0: [f64; JOINTS], reference: f64) -> Option<Vec<f64>> {
        let max_abs = |v: &[f64; JOINTS]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let mut mu = mu0;
        if !mu.iter().all(|m| m.is_finite()) {
            return None;
        }
        let (mut psi, mut grad, mut hess) = self.dual(&mu);
        let mut gnorm = max_abs(&grad);
        for _ in 0..POLISH_ITERATIONS {
            if gnorm <= POLISH_TOLERANCE {
                break;
            }
            let trace: f64 = (0..self.joints).map(|j| hess[j][j]).sum();
            let mut lm = 1e-14 * trace;
            let mut accepted = None;
            'damping: for _ in 0..8 {
                let mut h = hess;
                for (j, row) in h.iter_mut().enumerate().take(self.joints) {
                    row[j] += lm;
                }
                lm = (lm * 1e3).max(1e-12 * trace.max(f64::MIN_POSITIVE));
                let Some(d) = solve3(h, grad.map(|g| -g)) else {
                    continue;
                };
                let slope: f64 = (0..JOINTS).map(|j| d[j] * grad[j]).sum();
                // Not a descent direction (or NaN): more damping.
                if slope.is_nan() || slope >= 0.0 {
                    continue;
                }
                let mut step = 1.0;
                for _ in 0..40 {
                    let trial: [f64; JOINTS] = std::array::from_fn(|j| mu[j] + step * d[j]);
                    let (psi_t, grad_t, hess_t) = self.dual(&trial);
                    let gnorm_t = max_abs(&grad_t);
                    let armijo = psi_t <= psi + 1e-4 * step * slope;
                    let flat = psi_t <= psi + 1e-14 * psi.abs() && gnorm_t <= 0.5 * gnorm;
                    if armijo || flat {
                        accepted = Some((trial, psi_t, grad_t, hess_t, gnorm_t));
                        break 'damping;
                    }
                    step *= 0.5;
                }
            }
            let (m, p_, g, h, gn) = accepted?;
            (mu, psi, grad, hess, gnorm) = (m, p_, g, h, gn);
        }
        if gnorm.is_nan() || gnorm > POLISH_ACCEPT {
            return None;
        }
        let mut f: Vec<f64> = (0..self.arms.len())
            .map(|i| self.force(i, self.arm_dot(i, &mu)))
            .collect();
        // Restore R f = T to rounding with the force-weighted least change
        // Δf = W Rᵀ (R W Rᵀ)⁻¹ (T - R f), W = diag(f): silent muscles stay 0,
        // active forces change by a relative O(gnorm).
        let mut nm = [[0.0; JOINTS]; JOINTS];
        let mut rhs = [0.0; JOINTS];
        rhs[..self.joints].copy_from_slice(&self.moments[..self.joints]);
        for (r, fi) in self.arms.iter().zip(&f) {
            for j in 0..self.joints {
                rhs[j] -= r[j] * fi;
                for k in 0..self.joints {
                    nm[j][k] += r[j] * fi * r[k];
                }
            }
        }
        for j in 0..JOINTS {
            if nm[j][j] == 0.0 {
                nm[j][j] = 1.0;
                rhs[j] = 0.0;
            }
        }
        let lambda = solve3(nm, rhs)?;
        for (i, fi) in f.iter_mut().enumerate() {
            *fi *= 1.0 + self.arm_dot(i, &lambda);
        }
        let objective = self.objective(&f);
        ((objective - reference).abs() <= POLISH_OBJECTIVE_SLACK * reference).then_some(f)
    }
}

/// Solves the 3x3 system `m x = v` by Gaussian elimination with partial
/// pivoting; `None` if it is singular or the result not finite.
#[allow(clippy::needless_range_loop)]
fn solve3(mut m: [[f64; JOINTS]; JOINTS], mut v: [f64; JOINTS]) -> Option<[f64; JOINTS]> {
    let scale = m.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    for c in 0..JOINTS {
        let piv = (c..JOINTS).max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs()))?;
        if m[piv][c].abs() <= 1e-14 * scale {
            return None;
        }
        m.swap(c, piv);
        v.swap(c, piv);
        for r in c + 1..JOINTS {
            let f = m[r][c] / m[c][c];
            for k in c..JOINTS {
                m[r][k] -= f * m[c][k];
            }
            v[r] -= f * v[c];
        }
    }
    let mut x = [0.0; JOINTS];
    for r in (0..JOINTS).rev() {
        let s: f64 = (r + 1..JOINTS).map(|k| m[r][k] * x[k]).sum();
        x[r] = (v[r] - s) / m[r][r];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Sign of each muscle's moment arm at hip (+ flexion), knee (+ extension),
    /// ankle (+ dorsiflexion); 0 = does not cross. Order as MODEL.md §1.
    const PATTERN: [[i8; 3]; 9] = [
        [1, 0, 0],   // iliopsoas
        [-1, -1, 0], // hamstrings
        [1, 1, 0],   // rectus femoris
        [0, -1, -1], // gastrocnemius
        [0, -1, 0],  // biceps femoris, short head
        [0, 1, 0],   // vasti
        [0, 0, 1],   // tibialis anterior
        [0, 0, -1],  // soleus
        [-1, 0, 0],  // gluteus maximus
    ];

    struct Instance {
        arms: Vec<[f64; 3]>,
        areas: Vec<f64>,
        /// The strictly positive forces that generated `moments`.
        generating: Vec<f64>,
        moments: [f64; 3],
    }

    /// Moment arms 0.01-0.06 m with the anatomical sign pattern, areas
    /// 5-60 cm² (in m²), moments from a random positive force vector (0-1500 N).
    fn realistic(rng: &mut ChaCha8Rng) -> Instance {
        let arms: Vec<[f64; 3]> = PATTERN
            .iter()
            .map(|signs| signs.map(|s| s as f64 * rng.random_range(0.01..0.06)))
            .collect();
        let areas: Vec<f64> = (0..9).map(|_| rng.random_range(5e-4..6e-3)).collect();
        let generating: Vec<f64> = (0..9).map(|_| rng.random_range(1.0..1500.0)).collect();
        let moments = moments_of(&arms, &generating);
        Instance {
            arms,
            areas,
            generating,
            moments,
        }
    }

    fn moments_of(arms: &[[f64; 3]], f: &[f64]) -> [f64; 3] {
        let mut t = [0.0; 3];
        for (r, fi) in arms.iter().zip(f) {
            for j in 0..3 {
                t[j] += r[j] * fi;
            }
        }
        t
    }

    /// Solves the 3x3 system `m x = v` by Gaussian elimination with partial
    /// pivoting; `None` if singular.
    fn gauss3(mut m: [[f64; 3]; 3], mut v: [f64; 3]) -> Option<[f64; 3]> {
        for c in 0..3 {
            let piv = (c..3).max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs()))?;
            if m[piv][c].abs() < 1e-300 {
                return None;
            }
            m.swap(c, piv);
            v.swap(c, piv);
            for r in c + 1..3 {
                let f = m[r][c] / m[c][c];
                for k in c..3 {
                    m[r][k] -= f * m[c][k];
                }
                v[r] -= f * v[c];
            }
        }
        let mut x = [0.0; 3];
        for r in (0..3).rev() {
            let s: f64 = (r + 1..3).map(|k| m[r][k] * x[k]).sum();
            x[r] = (v[r] - s) / m[r][r];
        }
        Some(x)
    }

    /// Independent reference: a primal log-barrier method for
    /// `min Σ (f_i/A_i)^p s.t. R f = T, f >= 0`, started from the strictly
    /// positive force vector `start` that generated the moments:
    /// for t = 1, 0.1, ..., 1e-15, equality-constrained Newton on
    /// `Σ (f_i/A_i)^p - t Σ log f_i` with a fraction-to-boundary, backtracking
    /// line search. Works in scaled units (`r/ρ`, `T/M`, `A/A_max`).
    fn barrier_reference(arms: &[[f64; 3]], areas: &[f64], p: f64, start: &[f64]) -> Vec<f64> {
        let n = areas.len();
        let rho = arms.iter().flatten().fold(0.0f64, |m, r| m.max(r.abs()));
        let moments = moments_of(arms, start);
        let big_m = moments.iter().fold(0.0f64, |m, t| m.max(t.abs()));
        let amax = areas.iter().fold(0.0f64, |m, a| m.max(*a));
        let r: Vec<[f64; 3]> = arms.iter().map(|row| row.map(|v| v / rho)).collect();
        let a: Vec<f64> = areas.iter().map(|v| v / amax).collect();
        let mut f: Vec<f64> = start.iter().map(|v| v * rho / big_m).collect();
        let crossed: Vec<bool> = (0..3).map(|j| r.iter().any(|ri| ri[j] != 0.0)).collect();
        let phi = |f: &[f64], t: f64| -> f64 {
            f.iter()
                .zip(&a)
                .map(|(fi, ai)| (fi / ai).powf(p) - t * fi.ln())
                .sum()
        };
        let mut t = 1.0;
        while t > 1e-15 {
            for _ in 0..100 {
                let grad: Vec<f64> = (0..n)
                    .map(|i| p * (f[i] / a[i]).powf(p - 1.0) / a[i] - t / f[i])
                    .collect();
                let hdiag: Vec<f64> = (0..n)
                    .map(|i| {
                        p * (p - 1.0) * (f[i] / a[i]).powf(p - 2.0) / (a[i] * a[i])
                            + t / (f[i] * f[i])
                    })
                    .collect();
                // Δf = -H⁻¹ (grad + Rᵀ nu), R Δf = 0  =>  (R H⁻¹ Rᵀ) nu = -R H⁻¹ grad.
                let mut nm = [[0.0; 3]; 3];
                let mut rhs = [0.0; 3];
                for i in 0..n {
                    for j in 0..3 {
                        rhs[j] -= r[i][j] * grad[i] / hdiag[i];
                        for k in 0..3 {
                            nm[j][k] += r[i][j] * r[i][k] / hdiag[i];
                        }
                    }
                }
                for j in 0..3 {
                    if !crossed[j] {
                        nm[j][j] = 1.0;
                    }
                }
                let nu = gauss3(nm, rhs).expect("barrier Newton system");
                let df: Vec<f64> = (0..n)
                    .map(|i| -(grad[i] + (0..3).map(|j| r[i][j] * nu[j]).sum::<f64>()) / hdiag[i])
                    .collect();
                let decrement: f64 = -(0..n).map(|i| grad[i] * df[i]).sum::<f64>();
                if decrement < 1e-22 {
                    break;
                }
                let mut step = 1.0f64;
                for i in 0..n {
                    if df[i] < 0.0 {
                        step = step.min(0.99 * f[i] / -df[i]);
                    }
                }
                let base = phi(&f, t);
                loop {
                    let trial: Vec<f64> = (0..n).map(|i| f[i] + step * df[i]).collect();
                    if phi(&trial, t) <= base - 1e-4 * step * decrement || step < 1e-12 {
                        f = trial;
                        break;
                    }
                    step *= 0.5;
                }
            }
            t *= 0.1;
        }
        f.iter().map(|v| v * big_m / rho).collect()
    }

    /// KKT conditions of `min Σ (f_i/A_i)^p s.t. R f = T, f >= 0` at `f`:
    /// with the active set {f_i > 1e-6 max f}, the gradients
    /// `g_i = p (f_i/A_i)^(p-1) / A_i` must equal `Σ_j r_ij mu_j` for one `mu`
    /// (fitted by least squares over the active muscles), and inactive muscles
    /// must have `Σ_j r_ij mu_j <= 0`. Returns (stationarity residual,
    /// largest inactive `Σ r mu`), both relative to max g.
    fn kkt_residuals(arms: &[[f64; 3]], areas: &[f64], p: f64, f: &[f64]) -> (f64, f64) {
        let fmax = f.iter().fold(0.0f64, |m, v| m.max(*v));
        let active: Vec<usize> = (0..f.len()).filter(|&i| f[i] > 1e-6 * fmax).collect();
        let g: Vec<f64> = (0..f.len())
            .map(|i| p * (f[i] / areas[i]).powf(p - 1.0) / areas[i])
            .collect();
        let gmax = g.iter().fold(0.0f64, |m, v| m.max(*v));
        // Joints crossed by some active muscle carry a multiplier.
        let used: Vec<usize> = (0..3)
            .filter(|&j| active.iter().any(|&i| arms[i][j] != 0.0))
            .collect();
        let mut nm = [[0.0; 3]; 3];
        let mut rhs = [0.0; 3];
        for j in 0..3 {
            if !used.contains(&j) {
                nm[j][j] = 1.0;
            }
        }
        for &i in &active {
            for &j in &used {
                rhs[j] += arms[i][j] * g[i];
                for &k in &used {
                    nm[j][k] += arms[i][j] * arms[i][k];
                }
            }
        }
        let mu = gauss3(nm, rhs).expect("active moment arms span the used joints");
        let rmu = |i: usize| (0..3).map(|j| arms[i][j] * mu[j]).sum::<f64>();
        let stat = active
            .iter()
            .map(|&i| (g[i] - rmu(i)).abs())
            .fold(0.0, f64::max)
            / gmax;
        let inactive = (0..f.len())
            .filter(|i| !active.contains(i))
            .map(rmu)
            .fold(f64::NEG_INFINITY, f64::max)
            / gmax;
        (stat, inactive)
    }

    fn max_rel_diff(a: &[f64], b: &[f64]) -> f64 {
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
            / scale
    }

    /// (a) Random realistic instances: KKT conditions at the Clarabel optimum
    /// and agreement with the independent log-barrier solve to 1e-6 (forces,
    /// relative to the largest force) for p = 3 (the paper's), 2 and 4.
    #[test]
    fn optimum_satisfies_kkt_and_matches_log_barrier() {
        let mut rng = ChaCha8Rng::seed_from_u64(1987);
        let mut worst = (0.0f64, f64::NEG_INFINITY, 0.0f64, 0.0f64);
        let mut inactive_count = 0;
        let (mut worst_raw, mut worst_raw_obj) = (0.0f64, 0.0f64);
        for case in 0..60 {
            let p = [3.0, 2.0, 4.0][case % 3];
            let inst = realistic(&mut rng);
            let sharing = ForceSharing::new(p, inst.areas.clone()).unwrap();
            let sol = sharing.solve(&inst.arms, inst.moments).unwrap();
            assert_eq!(sol.status, SharingStatus::Solved, "case {case}");
            assert!(sol.polished, "case {case}: polish rejected");
            let raw = sharing.solve_with(&inst.arms, inst.moments, false).unwrap();
            assert!(!raw.polished);
            let m = inst.moments.iter().fold(0.0f64, |m, t| m.max(t.abs()));
            assert!(
                sol.moment_residual <= 1e-8 * m,
                "case {case}: {}",
                sol.moment_residual
            );
            let (stat, inactive) = kkt_residuals(&inst.arms, &inst.areas, p, &sol.forces);
            assert!(stat < 1e-6, "case {case}: stationarity residual {stat}");
            assert!(
                inactive < 1e-6,
                "case {case}: inactive muscle with Σ r mu = {inactive}"
            );
            inactive_count += sol
                .forces
                .iter()
                .filter(|&&f| f < 1e-6 * sol.objective)
                .count();

            let reference = barrier_reference(&inst.arms, &inst.areas, p, &inst.generating);
            let diff = max_rel_diff(&sol.forces, &reference);
            assert!(
                diff < 1e-6,
                "case {case} (p = {p}): forces differ by {diff}"
            );
            let raw_diff = max_rel_diff(&raw.forces, &reference);
            assert!(
                raw_diff < 1e-4,
                "case {case} (p = {p}): Clarabel forces differ by {raw_diff}"
            );
            worst_raw = worst_raw.max(raw_diff);
            worst_raw_obj =
                worst_raw_obj.max((raw.objective / sharing.objective(&reference) - 1.0).abs());
            let obj_ref = sharing.objective(&reference);
            let obj_diff = (sol.objective - obj_ref).abs() / obj_ref;
            assert!(
                obj_diff < 1e-8,
                "case {case}: objective differs by {obj_diff}"
            );
            // Never worse than the force vector that generated the moments.
            assert!(sol.objective <= sharing.objective(&inst.generating));
            worst = (
                worst.0.max(stat),
                worst.1.max(inactive),
                worst.2.max(diff),
                worst.3.max(obj_diff),
            );
        }
        println!(
            "60 instances: max stationarity residual {:.1e}, max inactive Σ r mu {:.1e}, \
             max force difference vs log barrier {:.1e}, max objective difference {:.1e}; \
             {inactive_count} inactive muscles in all; unpolished Clarabel: max force difference \
             {worst_raw:.1e}, objective {worst_raw_obj:.1e}",
            worst.0, worst.1, worst.2, worst.3
        );
        // Antagonists crossing one joint are never co-activated: the active
        // sets are genuinely non-trivial.
        assert!(inactive_count > 60);
    }

    /// Robustness over exponents: 480 realistic instances with p from 1.2 to
    /// 8, against the log-barrier reference. The objective (well conditioned)
    /// must agree to 1e-9 for every p. The forces are ill-conditioned for large
    /// p: the cost of a muscle with a small force grows like `f^p`, so its force
    /// barely changes the objective (for p = 8 two solutions whose objectives
    /// agree to 1e-11 were seen to differ by 2e-3 of the largest force), and no
    /// double-precision method pins them down; the forces must agree to 1e-6
    /// (relative to the largest) for p <= 4, and are only reported for p > 4.
    #[test]
    fn robust_over_exponents() {
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        let exponents = [1.2, 1.5, 2.5, 3.0, 4.0, 5.0, 8.0];
        let per = 70;
        let mut polished = [0usize; 7];
        let mut worst = [0.0f64; 7];
        let mut worst_obj = [0.0f64; 7];
        let mut iters = [0u32; 7];
        for case in 0..per * exponents.len() {
            let k = case % exponents.len();
            let p = exponents[k];
            let inst = realistic(&mut rng);
            let sharing = ForceSharing::new(p, inst.areas.clone()).unwrap();
            let sol = sharing.solve(&inst.arms, inst.moments).unwrap();
            assert_eq!(sol.status, SharingStatus::Solved, "case {case}, p = {p}");
            let big_m = inst.moments.iter().fold(0.0f64, |m, t| m.max(t.abs()));
            assert!(sol.moment_residual <= 1e-8 * big_m, "case {case}, p = {p}");
            let reference = barrier_reference(&inst.arms, &inst.areas, p, &inst.generating);
            let diff = max_rel_diff(&sol.forces, &reference);
            let obj_ref = sharing.objective(&reference);
            let obj_diff = (sol.objective - obj_ref).abs() / obj_ref;
            assert!(
                obj_diff < 1e-9,
                "case {case}, p = {p}: objective differs by {obj_diff}"
            );
            if p <= 4.0 {
                assert!(diff < 1e-6, "case {case}, p = {p}: forces differ by {diff}");
            }
            polished[k] += sol.polished as usize;
            worst[k] = worst[k].max(diff);
            worst_obj[k] = worst_obj[k].max(obj_diff);
            iters[k] = iters[k].max(sol.iterations);
        }
        for k in 0..exponents.len() {
            println!(
                "p = {}: polished {}/{per}, max force difference vs log barrier {:.1e}, \
                 objective {:.1e}, max Clarabel iterations {}",
                exponents[k], polished[k], worst[k], worst_obj[k], iters[k]
            );
        }
    }

    /// (b) p = 2 with every force positive: `f = A² ⊙ Rᵀ mu` with
    /// `R diag(A²) Rᵀ mu = T`.
    #[test]
    fn p2_matches_closed_form() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for _ in 0..10 {
            // All moment arms positive, with some muscles crossing one joint.
            let arms: Vec<[f64; 3]> = (0..9)
                .map(|i| {
                    let mut row = [0.0; 3];
                    for (j, v) in row.iter_mut().enumerate() {
                        if i % 3 == j || i >= 5 {
                            *v = rng.random_range(0.01..0.06);
                        }
                    }
                    row
                })
                .collect();
            let areas: Vec<f64> = (0..9).map(|_| rng.random_range(5e-4..6e-3)).collect();
            let mu: [f64; 3] = std::array::from_fn(|_| rng.random_range(1e6..1e7));
            let expected: Vec<f64> = arms
                .iter()
                .zip(&areas)
                .map(|(r, a)| a * a * (0..3).map(|j| r[j] * mu[j]).sum::<f64>())
                .collect();
            assert!(expected.iter().all(|&f| f > 0.0));
            let moments = moments_of(&arms, &expected);
            // Check the closed form itself: recover mu from R diag(A²) Rᵀ mu = T.
            let mut nm = [[0.0; 3]; 3];
            for (r, a) in arms.iter().zip(&areas) {
                for j in 0..3 {
                    for k in 0..3 {
                        nm[j][k] += r[j] * a * a * r[k];
                    }
                }
            }
            let mu2 = gauss3(nm, moments).unwrap();
            for j in 0..3 {
                assert!((mu2[j] / mu[j] - 1.0).abs() < 1e-10);
            }
            let sol = ForceSharing::new(2.0, areas.clone())
                .unwrap()
                .solve(&arms, moments)
                .unwrap();
            assert_eq!(sol.status, SharingStatus::Solved);
            let diff = max_rel_diff(&sol.forces, &expected);
            assert!(diff < 1e-7, "p = 2 closed form: forces differ by {diff}");
        }
    }

    /// (c) Moments that no muscle can produce.
    #[test]
    fn infeasible_instances_are_reported() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let inst = realistic(&mut rng);
        // Dorsiflexion moment without the tibialis anterior (muscle 7).
        let mut arms = inst.arms.clone();
        arms[6] = [0.0, 0.0, 0.0];
        let sharing = ForceSharing::new(3.0, inst.areas.clone()).unwrap();
        let sol = sharing.solve(&arms, [5.0, -10.0, 8.0]).unwrap();
        assert_eq!(sol.status, SharingStatus::Infeasible);
        assert!(sol.iterations > 0);
        assert!(sol.forces.iter().all(|f| f.is_nan()) && sol.objective.is_nan());
        // Hip flexion moment with only extensors crossing the hip.
        let mut arms = inst.arms.clone();
        arms[0][0] = 0.0;
        arms[2][0] = 0.0;
        let sol = sharing.solve(&arms, [12.0, 0.0, 0.0]).unwrap();
        assert_eq!(sol.status, SharingStatus::Infeasible);

        // A joint no muscle crosses: moment nonzero is infeasible (no solve) ...
        let mut arms = inst.arms.clone();
        for row in arms.iter_mut() {
            row[2] = 0.0;
        }
        let sol = sharing
            .solve(&arms, [inst.moments[0], inst.moments[1], 3.0])
            .unwrap();
        assert_eq!(sol.status, SharingStatus::Infeasible);
        assert_eq!(sol.iterations, 0);
        // ... zero or tiny is dropped and solved.
        for tiny in [0.0, 1e-12, -3e-10] {
            let t = [inst.moments[0], inst.moments[1], tiny];
            let sol = sharing.solve(&arms, t).unwrap();
            assert_eq!(sol.status, SharingStatus::Solved, "ankle moment {tiny}");
            assert!(sol.moment_residual < 1e-8);
            assert!(sol.forces[6] < 1e-9 && sol.forces[7] < 1e-9);
        }
    }

    /// (d) Bad input names the field.
    #[test]
    fn bad_input_names_the_field() {
        let arms = [[0.03, 0.0, 0.0]; 2];
        for p in [1.0, 0.5, -2.0, f64::NAN, f64::INFINITY] {
            let e = ForceSharing::new(p, vec![1.0, 1.0]).unwrap_err();
            assert!(matches!(e, SharingError::Exponent { .. }));
            assert!(
                e.to_string().contains("exponent") && e.to_string().contains("> 1"),
                "{e}"
            );
            // Also caught by solve() on a struct built without new().
            let direct = ForceSharing {
                exponent: p,
                areas: vec![1.0, 1.0],
            };
            assert!(matches!(
                direct.solve(&arms, [1.0, 0.0, 0.0]),
                Err(SharingError::Exponent { .. })
            ));
        }
        for a in [0.0, -1.0, f64::NAN] {
            let e = ForceSharing::new(3.0, vec![1.0, a]).unwrap_err();
            assert!(matches!(e, SharingError::Area { index: 1, .. }), "{e:?}");
            assert!(e.to_string().contains("areas[1]"), "{e}");
        }
        let e = ForceSharing::new(3.0, vec![]).unwrap_err();
        assert_eq!(e, SharingError::NoMuscles);
        assert!(e.to_string().contains("areas"));

        let sharing = ForceSharing::new(3.0, vec![1.0, 1.0, 1.0]).unwrap();
        let e = sharing.solve(&arms, [1.0, 0.0, 0.0]).unwrap_err();
        assert_eq!(
            e,
            SharingError::LengthMismatch {
                moment_arms: 2,
                areas: 3
            }
        );
        assert!(e.to_string().contains("moment_arms") && e.to_string().contains("areas"));
        let bad_arms = [[0.03, 0.0, 0.0], [0.02, f64::NAN, 0.0], [0.0, 0.0, 0.01]];
        let e = sharing.solve(&bad_arms, [1.0, 0.0, 0.0]).unwrap_err();
        assert!(matches!(
            e,
            SharingError::MomentArm {
                muscle: 1,
                joint: 1,
                ..
            }
        ));
        assert!(e.to_string().contains("moment_arms[1][1]"));
        let good_arms = [[0.03, 0.0, 0.0], [0.02, 0.01, 0.0], [0.0, 0.0, 0.01]];
        let e = sharing
            .solve(&good_arms, [1.0, f64::INFINITY, 0.0])
            .unwrap_err();
        assert!(matches!(e, SharingError::Moment { joint: 1, .. }));
        assert!(e.to_string().contains("moments[1]"));
    }

    #[test]
    fn zero_moments_give_zero_forces() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let inst = realistic(&mut rng);
        let sol = ForceSharing::new(3.0, inst.areas)
            .unwrap()
            .solve(&inst.arms, [0.0; 3])
            .unwrap();
        assert_eq!(sol.status, SharingStatus::Solved);
        assert!(sol.forces.iter().all(|&f| f == 0.0));
        assert_eq!(
            (sol.objective, sol.moment_residual, sol.iterations),
            (0.0, 0.0, 0)
        );
    }

    /// The internal scaling makes the result independent of units: scaling the
    /// moments scales the forces, scaling the areas scales only the objective,
    /// and moment arms in cm instead of m scale the forces by 1/100.
    #[test]
    fn results_are_unit_independent() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let inst = realistic(&mut rng);
        let base = ForceSharing::new(3.0, inst.areas.clone()).unwrap();
        let sol = base.solve(&inst.arms, inst.moments).unwrap();
        let t1000 = inst.moments.map(|t| t * 1e3);
        let big = base.solve(&inst.arms, t1000).unwrap();
        let scaled: Vec<f64> = big.forces.iter().map(|f| f / 1e3).collect();
        assert!(max_rel_diff(&scaled, &sol.forces) < 1e-7);
        let cm2 = ForceSharing::new(3.0, inst.areas.iter().map(|a| a * 1e4).collect()).unwrap();
        let sol_cm2 = cm2.solve(&inst.arms, inst.moments).unwrap();
        assert!(max_rel_diff(&sol_cm2.forces, &sol.forces) < 1e-7);
        assert!((sol_cm2.objective * 1e4 / sol.objective - 1.0).abs() < 1e-8);
        let arms_cm: Vec<[f64; 3]> = inst.arms.iter().map(|r| r.map(|v| v * 100.0)).collect();
        let sol_cm = base.solve(&arms_cm, inst.moments).unwrap();
        let rescaled: Vec<f64> = sol_cm.forces.iter().map(|f| f * 100.0).collect();
        assert!(max_rel_diff(&rescaled, &sol.forces) < 1e-7);
    }

    /// (e) Timing over 101 instants (the paper's swing phase); printed with
    /// `--nocapture`, not asserted.
    #[test]
    fn timing_per_instant() {
        let mut rng = ChaCha8Rng::seed_from_u64(101);
        let instants: Vec<Instance> = (0..101).map(|_| realistic(&mut rng)).collect();
        let sharing = ForceSharing::new(3.0, instants[0].areas.clone()).unwrap();
        let start = std::time::Instant::now();
        let mut iterations = Vec::with_capacity(101);
        let mut clarabel_time = 0.0;
        let mut worst_residual = 0.0f64;
        for inst in &instants {
            let sol = sharing.solve(&inst.arms, inst.moments).unwrap();
            assert_eq!(sol.status, SharingStatus::Solved);
            iterations.push(sol.iterations);
            clarabel_time += sol.solve_time_s;
            worst_residual = worst_residual.max(sol.primal_residual.max(sol.dual_residual));
        }
        let wall = start.elapsed().as_secs_f64();
        let (min_it, max_it) = (
            iterations.iter().min().unwrap(),
            iterations.iter().max().unwrap(),
        );
        let mean_it = iterations.iter().sum::<u32>() as f64 / 101.0;
        println!(
            "101 instants, p = 3, 9 muscles: wall {:.3} ms per instant (Clarabel solve_time {:.3} ms), \
             iterations {min_it}-{max_it} (mean {mean_it:.1}), worst primal/dual residual {worst_residual:.1e}",
            1e3 * wall / 101.0,
            1e3 * clarabel_time / 101.0
        );
    }
}
