//! Minimum weighted p-norm subject to linear equalities and bounds, solved
//! exactly as a convex cone program with Clarabel.
//!
//! # Problem
//!
//! Given an `m x n` matrix `R`, a right-hand side `t` (m), weights `a_i > 0`
//! (n), an exponent `p > 1` and optional upper bounds `u_i >= 0` (n, `+inf`
//! for none), find `x` (n) that
//!
//! ```text
//! minimise   ||x ./ a||_p = ( Σ_i (x_i / a_i)^p )^(1/p)
//! subject to R x = t,   0 <= x <= u.
//! ```
//!
//! Minimising the p-norm and minimising `Σ (x_i/a_i)^p` have the same
//! minimiser. The problem is small and dense (a handful of rows, tens of
//! variables) and solved once per call; the crate knows nothing of where it
//! comes from.
//!
//! # Method
//!
//! 1. **Rows** ([`Settings::zero_entry`], [`Settings::zero_rhs`]): entries
//!    with `|R_ji| <= 1e-9 max|R|` are treated as zero. A row left without
//!    entries can only hold `t_j = 0`: if `|t_j| <= 1e-9 max(max_j |t_j|, 1)`
//!    (zero up to rounding in the units of `t`) it is dropped, otherwise the
//!    problem is reported [`Status::Infeasible`] without calling Clarabel. If
//!    every kept `t_j` is 0, `x = 0`.
//! 2. **Scaling**: with `ρ = max|R_ji|`, `M = max_j |t_j|` and
//!    `a_ref = max_i a_i`, Clarabel sees `R/ρ`, `t/M`, `a/a_ref` and
//!    `x ρ/M`, so a single variable meeting the largest right-hand side with
//!    the largest coefficient has a scaled value of 1 whatever the units.
//!    Results are returned in the caller's units.
//! 3. **Cone program** (Clarabel, gap, feasibility and infeasibility
//!    tolerances 1e-10, at most 200 iterations): variables `[x, r, s]`,
//!    minimise `s` subject to `R x = t`, `Σ r_i = s`, `x >= 0`, `u - x >= 0`
//!    and `(r_i, s, x_i/a_i)` in the power cone with `α = 1/p`
//!    (`|x_i/a_i|^p <= r_i s^(p-1)`), so that at the optimum
//!    `s = ||x ./ a||_p`. Right-hand sides that `0 <= x <= u` cannot meet are
//!    detected by Clarabel's infeasibility certificate and reported
//!    [`Status::Infeasible`] (not as an error).
//! 4. **Polish** ([`PolishSettings`]): with the nonsymmetric power cone,
//!    Clarabel's 1e-10 gap leaves `x` accurate to only about 1e-5 relative for
//!    p = 3 (the objective is flat to second order at the optimum; measured
//!    up to 1.1e-5 on random 3 x 9 instances), and worse for large p (3e-3 of
//!    the largest entry at p = 8, where an entry that should be 0 can stay
//!    visibly positive). The solution is therefore polished by Newton's method on the
//!    dual of the equivalent smooth problem `min Σ (x_i/a_i)^p`: for
//!    multipliers `mu`, with `c_i = Σ_j R_ji mu_j`, the minimising variables
//!    are `x_i = min(u_i, (max(c_i, 0) a_i^p / p)^(1/(p-1)))` (exactly 0
//!    where `c_i <= 0`), and `mu` solves `R x(mu) = t`, a smooth convex
//!    problem in `m` unknowns. It starts from Clarabel's own equality
//!    multipliers (`mu = -p s^(p-1) z`), so it takes a few iterations. The
//!    polish is accepted if the scaled residual `|R x(mu) - t| / max|t|`
//!    falls below 1e-8 (it normally reaches 1e-14; an entry whose optimal
//!    `c_i` is nearly 0 can stall it near 1e-10); `x` is then projected back
//!    onto `R x = t` by the `x`-weighted least change, and kept if its
//!    objective agrees with Clarabel's to 1e-7 (and it stays within its
//!    bounds). Otherwise Clarabel's `x` is returned unchanged
//!    ([`Solution::polished`] tells which). A Clarabel `AlmostSolved` result
//!    that polishes is reported [`Status::Solved`]: the polished point meets
//!    the optimality conditions by construction. The polish solves dense
//!    `m x m` systems: its rows should be linearly independent (otherwise it
//!    is rejected and Clarabel's `x` returned).
//!
//! # Layout
//!
//! As in Clarabel: problem data ([`Matrix`], [`WeightedPNorm`]), settings
//! with defaults ([`Settings`], [`PolishSettings`]), the [`Solver`], and the
//! [`Solution`] (status, iterations, timing, residuals). Each call of
//! [`Solver::solve`] builds one Clarabel problem; apart from Clarabel's own
//! allocations it allocates a few vectors of `n` or `m x n` entries, none
//! per iteration.
//!
//! # Example: sharing a joint moment among muscles
//!
//! Three muscles with moment arms 0.05, 0.03 and -0.02 m at one joint
//! (the third an antagonist), cross-sectional areas 10, 5 and 8 cm²; the
//! muscle forces `x` (N) that produce a moment of 20 N m with the least sum
//! of cubed stresses (Crowninshield & Brand):
//!
//! ```
//! use colloc_force_sharing::{Matrix, Settings, Solver, Status, WeightedPNorm};
//!
//! let arms = [[0.05, 0.03, -0.02]]; // one row per joint, one column per muscle
//! let norm = WeightedPNorm::new(3.0, vec![10e-4, 5e-4, 8e-4])?;
//! let solver = Solver::new(norm, Settings::default())?;
//! let sol = solver.solve(&Matrix::from_rows(&arms), &[20.0])?;
//! assert_eq!(sol.status, Status::Solved);
//! assert_eq!(sol.x[2], 0.0); // the antagonist stays silent
//! assert!(sol.equality_residual < 1e-12);
//! // Stationarity: 3 (x_i/a_i)^2 / a_i is proportional to the moment arm.
//! let g = |i: usize, a: f64| (sol.x[i] / a).powi(2) / a;
//! assert!((g(0, 10e-4) / 0.05 - g(1, 5e-4) / 0.03).abs() < 1e-9 * g(0, 10e-4) / 0.05);
//! # Ok::<(), colloc_force_sharing::Error>(())
//! ```

mod cone;
mod dense;
mod error;
mod matrix;
mod polish;
mod problem;
mod scaling;
mod settings;
mod solution;
mod solver;

pub use error::Error;
pub use matrix::{Layout, Matrix};
pub use problem::WeightedPNorm;
pub use settings::{PolishSettings, Settings};
pub use solution::{Solution, Status};
pub use solver::Solver;
