//! Fletcher-Reeves conjugate gradients with box bounds and a regula-falsi
//! line search: the optimizer of colloc's shooting back-end.
//!
//! This is the method Davy & Audu (1987) used for the swing phase of gait,
//! the conjugate-gradient method in control space of Lasdon, Mitter & Waren
//! (1967), written for any smooth cost with box bounds
//!
//! ```text
//!     minimise f(x)   subject to   lo <= x <= hi   (bounds may be infinite)
//! ```
//!
//! It knows nothing of models or integrators: a [`Problem`] gives the
//! dimension, the bounds and, at a point, the cost and its gradient (or
//! `None` where the cost cannot be evaluated).
//!
//! # Method
//!
//! * **Projected gradient.** With `g = grad f(x)`, a bound is *binding* when
//!   the variable sits on it and `-g` points out of the box (`x_i = lo_i`,
//!   `g_i > 0`, or `x_i = hi_i`, `g_i < 0`). The projected gradient `P g` is
//!   `g` with the binding components set to zero; `P g = 0` is the
//!   first-order (KKT) condition of the bounded problem.
//! * **Directions** (Fletcher & Reeves 1964): `d_0 = -P g_0`, then `d_k =
//!   -P g_k + beta_k d_{k-1}` with `beta_k = |P g_k|^2 / |P g_{k-1}|^2`. The
//!   direction restarts as steepest descent, `d_k = -P g_k`, every
//!   [`Settings::restart_every`] steps (default n, as Lasdon et al.), whenever
//!   the set of binding bounds changes (the conjugacy of earlier directions
//!   belongs to a different subspace), whenever `d_k` is not a descent
//!   direction, and after a line search along a conjugate direction fails.
//!   The reason is reported per iteration ([`Restart`]).
//! * **Line search** on `phi(alpha) = f(x(alpha))` and its directional
//!   derivative `phi'(alpha)`, which the gradient gives at no extra cost:
//!   1. *Extrapolation*: while `phi' < 0` and `phi` decreases, the trial step
//!      grows, to the secant root of `phi'` through the last two points,
//!      kept between 1.5 and [`Settings::max_growth`] times the current step
//!      (the factor alone when the secant is not usable).
//!   2. *Interpolation*: once a step brackets a sign change of `phi'` (or
//!      fails to decrease `phi`), regula falsi (false position) on `phi'`
//!      between the two ends, with the Illinois modification (Dowell &
//!      Jarratt 1971) against one-sided stagnation, and bisection whenever
//!      the interpolated step is not strictly inside the bracket. A step that
//!      did not decrease `phi` although `phi'` was still negative there
//!      (non-convexity) is interpolated by the minimiser of the quadratic
//!      through `phi(lo)`, `phi'(lo)`, `phi(hi)` instead, kept between a tenth
//!      and a half of the bracket.
//!   3. *Acceptance*: a step is accepted when it decreases the objective
//!      strictly and sufficiently, `phi(alpha) <= phi(0) + c1 g'(x(alpha) -
//!      x)` (`c1 =` [`Settings::armijo`]; the first-order change is measured
//!      to the point actually reached, as in Bertsekas' Armijo rule along the
//!      projection arc; on the straight line it is `alpha phi'(0)`), and
//!      `|phi'(alpha)| <= sigma |phi'(0)|` (`sigma =` [`Settings::sigma`]):
//!      the strong Wolfe conditions, under which Fletcher-Reeves directions
//!      are descent directions for `sigma < 1/2` (Al-Baali 1985). After
//!      [`Settings::max_line_search_evals`] evaluations the best decrease
//!      found is accepted; with none, the line search fails.
//!   4. *Undefined points*: where the cost returns `None` (or a non-finite
//!      value or gradient) the step is too long: it becomes the far end of
//!      the bracket and the next trial lies a fifth of the way from the last
//!      good step (or 0) to it.
//!   5. *First trial step*: the previous accepted step times the ratio of the
//!      previous to the current `phi'(0)` (the first-order change is assumed
//!      equal, Nocedal & Wright 2006, eq. 3.60), but at most
//!      [`Settings::max_growth`] times the previous step (the ratio can be
//!      huge after a long first step); in the first line search
//!      `initial_step / ||d_0||_inf` ([`Settings::initial_step`]).
//!
//!   On a quadratic `phi'` is linear, so the secant or the first regula-falsi
//!   step lands on the exact minimiser and conjugate gradients keep their
//!   finite termination (loosely, in floating point).
//!
//! # Bounds
//!
//! Bounds are honoured by projection; every point evaluated lies in the box,
//! and a variable stopped by a bound lies exactly on it. Two ways of
//! searching are implemented ([`BoundStrategy`]):
//!
//! * [`BoundStrategy::ProjectedPath`] (default) searches along `P(x + alpha
//!   d)`, which bends at each bound it meets. `phi` is then piecewise smooth;
//!   at a breakpoint the one-sided derivatives are both known, a trial step is
//!   moved onto a breakpoint when the interpolated step falls within a tenth of
//!   the bracket of one, and a breakpoint where `phi'` changes sign (a kink
//!   minimum: the path runs into a bound the minimiser lies on) is accepted.
//! * [`BoundStrategy::FirstBound`] searches along the straight line `x + alpha
//!   d` up to the first bound it meets.
//!
//! The projected path is the default because it binds many bounds in one
//! line search where the straight line binds those of one breakpoint at a
//! time. Measured by `tests/bound_strategies.rs` (iterations / evaluations
//! to a projected gradient of 1e-6, default settings otherwise):
//!
//! | problem | bounds active at the solution | projected path | first bound |
//! |---|---|---|---|
//! | quadratic n = 50, no bounds | 0 | 79 / 152 | 79 / 152 |
//! | the same in a box, interior minimiser, start at a corner | 0 | 86 / 170 | 86 / 168 |
//! | bound quadratic n = 50, condition 1e2 | 34 | 57 / 128 | 97 / 182 |
//! | bound quadratic n = 50, condition 1e4 | 34 | 889 / 1932 | 988 / 1968 |
//! | bound quadratic n = 300, condition 1e3 | 201 | 326 / 673 | 600 / 1113 |
//! | tracking, 200 controls in [0, 1], from 0.5 | 160 | 30 / 62 | 172 / 288 |
//! | the same from 0 | 160 | 30 / 61 | 64 / 105 |
//! | extended Rosenbrock n = 10 in a box | 3 | 50 / 139 | 63 / 168 |
//!
//! The tracking problem is the closest to colloc's (stimulations in [0, 1],
//! most of them on a bound): there the straight line spends one iteration,
//! and one restart, per bound.
//!
//! # Stopping
//!
//! On the projected gradient's infinity norm (absolute, or relative to the
//! start), on the relative objective decrease over a window of iterations,
//! on an iteration or wall-time limit, or when the observer asks to stop; see
//! [`Settings`] and [`Status`]. Because only strict decreases are accepted,
//! the gradient norm reachable is limited by the objective's round-off: once
//! the decrease left (about `|P g|^2 / curvature`) is below `eps |f|` no step
//! can be seen to decrease `f`, and the run ends with
//! [`Status::LineSearchFailed`] at a point that is optimal to that accuracy.
//! A gradient tolerance above that floor avoids it.
//!
//! # Determinism and allocation
//!
//! The arithmetic does not depend on time or on any hash order, so two runs
//! with the same problem, start and settings give bit-identical iterates
//! (only the reported seconds differ, and a time limit may stop one run
//! earlier than another). All work vectors are allocated once per call to
//! [`minimize`]; an iteration allocates nothing beyond the push onto the
//! history.
//!
//! # References
//!
//! * L. S. Lasdon, S. K. Mitter, A. D. Waren, "The conjugate gradient method
//!   for optimal control problems", *IEEE Transactions on Automatic Control*
//!   12(2):132-138, 1967.
//! * R. Fletcher, C. M. Reeves, "Function minimization by conjugate
//!   gradients", *The Computer Journal* 7(2):149-154, 1964.
//! * M. Al-Baali, "Descent property and global convergence of the
//!   Fletcher-Reeves method with inexact line search", *IMA Journal of
//!   Numerical Analysis* 5(1):121-124, 1985.
//! * M. Dowell, P. Jarratt, "A modified regula falsi method for computing the
//!   root of an equation", *BIT* 11:168-174, 1971.
//! * D. P. Bertsekas, "Projected Newton methods for optimization problems
//!   with simple constraints", *SIAM J. Control and Optimization*
//!   20(2):221-246, 1982.
//! * J. J. Moré, G. Toraldo, "On the solution of large quadratic programming
//!   problems with bound constraints", *SIAM J. Optimization* 1(1):93-113,
//!   1991.
//! * J. Nocedal, S. J. Wright, *Numerical Optimization*, 2nd ed., Springer,
//!   2006, ch. 3 and 5.
//! * R. L. Davy, M. L. Audu, "A dynamic optimization technique for predicting
//!   muscle forces in the swing phase of gait", *Journal of Biomechanics*
//!   20(2):187-201, 1987.
//!
//! # Example
//!
//! ```
//! use colloc_cg::{minimize, Problem, Settings, Status};
//!
//! /// f(x) = sum (x_i - 2)^2 with 0 <= x_i <= 1: the minimiser is x = 1.
//! struct Shifted;
//! impl Problem for Shifted {
//!     fn dimension(&self) -> usize { 3 }
//!     fn bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
//!         lo.fill(0.0);
//!         hi.fill(1.0);
//!     }
//!     fn cost_gradient(&mut self, x: &[f64], g: &mut [f64]) -> Option<f64> {
//!         let mut f = 0.0;
//!         for (gi, xi) in g.iter_mut().zip(x) {
//!             f += (xi - 2.0) * (xi - 2.0);
//!             *gi = 2.0 * (xi - 2.0);
//!         }
//!         Some(f)
//!     }
//! }
//!
//! let settings = Settings::builder().max_iter(100).build().unwrap();
//! let result = minimize(&mut Shifted, &[0.5, 0.0, 0.2], &settings).unwrap();
//! assert_eq!(result.status, Status::ConvergedGradient);
//! assert_eq!(result.x, vec![1.0, 1.0, 1.0]);
//! ```

mod bounds;
mod driver;
mod line_search;
mod report;
mod settings;

pub use driver::{minimize, minimize_with_observer};
pub use report::{CgError, CgSolution, Progress, Restart, Status};
pub use settings::{BoundStrategy, Settings, SettingsBuilder, SettingsError};

/// A smooth cost with box bounds: all the optimizer knows of a problem.
pub trait Problem {
    /// Number of variables n.
    fn dimension(&self) -> usize;

    /// Fills the bounds `lo <= x <= hi` (length n each); an infinite value
    /// is no bound. The default is no bounds at all.
    fn bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
        lo.fill(f64::NEG_INFINITY);
        hi.fill(f64::INFINITY);
    }

    /// The cost at `x`, with its gradient written into `grad` (length n).
    /// `None` means the cost cannot be evaluated at `x` (a non-finite value
    /// or gradient is treated the same): the line search then shortens the
    /// step. `x` always lies within the bounds.
    fn cost_gradient(&mut self, x: &[f64], grad: &mut [f64]) -> Option<f64>;
}

/// The cost and gradient at `x`, or `None` if either is not finite (the
/// driver and the line search both evaluate through this).
pub(crate) fn evaluate<P: Problem + ?Sized>(
    problem: &mut P,
    x: &[f64],
    g: &mut [f64],
) -> Option<f64> {
    let f = problem.cost_gradient(x, g)?;
    (f.is_finite() && g.iter().all(|v| v.is_finite())).then_some(f)
}

impl<P: Problem + ?Sized> Problem for &mut P {
    fn dimension(&self) -> usize {
        (**self).dimension()
    }
    fn bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
        (**self).bounds(lo, hi)
    }
    fn cost_gradient(&mut self, x: &[f64], grad: &mut [f64]) -> Option<f64> {
        (**self).cost_gradient(x, grad)
    }
}
