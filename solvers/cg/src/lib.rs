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

mod line_search;
mod settings;

pub use settings::{BoundStrategy, Settings, SettingsBuilder, SettingsError};

use line_search::{LineSearch, Outcome};
use std::fmt;
use std::mem::swap;
use std::time::{Duration, Instant};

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

/// Why an iteration's direction was steepest descent rather than a
/// Fletcher-Reeves conjugate direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Restart {
    /// The first iteration.
    Initial,
    /// [`Settings::restart_every`] steps since the last restart.
    Periodic,
    /// The set of binding bounds changed at the last step.
    ActiveSet,
    /// The conjugate direction was not a descent direction (or, with
    /// [`BoundStrategy::FirstBound`], pointed out of the box at once).
    NotDescent,
    /// The line search along the conjugate direction failed.
    LineSearch,
}

impl Restart {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Restart::Initial => "initial",
            Restart::Periodic => "periodic",
            Restart::ActiveSet => "active_set",
            Restart::NotDescent => "not_descent",
            Restart::LineSearch => "line_search",
        }
    }
}

impl fmt::Display for Restart {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One iteration, as the observer receives it and the history keeps it.
/// Iteration 0 is the start point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Accepted steps so far.
    pub iteration: usize,
    /// The objective at the current point.
    pub objective: f64,
    /// Infinity norm of the projected gradient at the current point.
    pub pg_norm: f64,
    /// The accepted step length `alpha` along the search direction (0 at
    /// iteration 0).
    pub step: f64,
    /// `||x_k - x_{k-1}||_inf`, the largest change of any variable (0 at
    /// iteration 0).
    pub displacement: f64,
    /// Cost-and-gradient evaluations this iteration took (1 at iteration 0:
    /// the start point; failed line searches along a conjugate direction
    /// included).
    pub line_search_evals: usize,
    /// Cost-and-gradient evaluations so far, the start point's included.
    pub evaluations: usize,
    /// Wall-clock seconds since the call to [`minimize`].
    pub seconds: f64,
    /// `Some(reason)` when the step was taken along the steepest-descent
    /// direction, `None` along a conjugate direction.
    pub restart: Option<Restart>,
    /// Number of binding bounds at the current point.
    pub active_bounds: usize,
}

impl Progress {
    /// Whether the step was a steepest-descent restart.
    pub fn restarted(&self) -> bool {
        self.restart.is_some()
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Status {
    /// The projected gradient met the tolerance.
    ConvergedGradient,
    /// The objective stopped decreasing (relative change over the window).
    ConvergedObjective,
    /// [`Settings::max_iter`] iterations.
    IterationLimit,
    /// [`Settings::time_limit`] seconds.
    TimeLimit,
    /// The observer returned false.
    StoppedByObserver,
    /// No step along the steepest-descent direction decreased the
    /// objective within the evaluation limit (often: a gradient that does
    /// not match the cost, or a point already optimal to round-off).
    LineSearchFailed,
    /// The cost could not be evaluated: at the start point, or at every
    /// trial point of the line search that failed.
    EvaluationFailed,
}

impl Status {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Status::ConvergedGradient => "converged_gradient",
            Status::ConvergedObjective => "converged_objective",
            Status::IterationLimit => "iteration_limit",
            Status::TimeLimit => "time_limit",
            Status::StoppedByObserver => "stopped_by_observer",
            Status::LineSearchFailed => "line_search_failed",
            Status::EvaluationFailed => "evaluation_failed",
        }
    }

    /// Whether a convergence test stopped the run.
    pub fn is_converged(self) -> bool {
        matches!(self, Status::ConvergedGradient | Status::ConvergedObjective)
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The outcome of a run (of any [`Status`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CgSolution {
    pub status: Status,
    /// The final point (the start point, projected, if no step was taken).
    pub x: Vec<f64>,
    /// The objective at `x` (NaN if the start point could not be evaluated).
    pub objective: f64,
    /// The gradient at `x` (NaN if the start point could not be evaluated).
    pub gradient: Vec<f64>,
    /// Infinity norm of the projected gradient at `x`.
    pub pg_norm: f64,
    /// Accepted steps.
    pub iterations: usize,
    /// Cost-and-gradient evaluations, the start point's included.
    pub evaluations: usize,
    /// Wall-clock seconds of the run.
    pub seconds: f64,
    /// One entry per iteration, iteration 0 (the start point) first.
    pub history: Vec<Progress>,
}

/// Why [`minimize`] could not start.
#[derive(Debug, Clone, PartialEq)]
pub enum CgError {
    /// A setting out of range.
    Settings(SettingsError),
    /// The start point's length is not the problem's dimension.
    DimensionMismatch { expected: usize, found: usize },
    /// A bound is NaN, or `lo > hi`, or `lo = +inf`, or `hi = -inf`.
    InvalidBounds { index: usize, lo: f64, hi: f64 },
    /// A start value is not finite.
    NonFiniteStart { index: usize, value: f64 },
}

impl fmt::Display for CgError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CgError::Settings(e) => e.fmt(f),
            CgError::DimensionMismatch { expected, found } => write!(
                f,
                "the start point has {found} values but the problem has {expected} variables"
            ),
            CgError::InvalidBounds { index, lo, hi } => {
                write!(f, "variable {index} has invalid bounds [{lo}, {hi}]")
            }
            CgError::NonFiniteStart { index, value } => {
                write!(f, "start value {index} is not finite ({value})")
            }
        }
    }
}

impl std::error::Error for CgError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            CgError::Settings(e) => Some(e),
            _ => None,
        }
    }
}

impl From<SettingsError> for CgError {
    fn from(e: SettingsError) -> Self {
        CgError::Settings(e)
    }
}

/// Minimises `problem` from `x0` (projected onto the bounds first). See
/// [`minimize_with_observer`].
pub fn minimize<P: Problem + ?Sized>(
    problem: &mut P,
    x0: &[f64],
    settings: &Settings,
) -> Result<CgSolution, CgError> {
    minimize_with_observer(problem, x0, settings, &mut |_: &Progress| true)
}

/// Minimises `problem` from `x0` (projected onto the bounds first), calling
/// `observer` once per iteration, iteration 0 (the start point) included;
/// the run stops with [`Status::StoppedByObserver`] when it returns false
/// (unless a convergence test fired at the same iteration).
///
/// Every [`Status`] comes back as `Ok`; `Err` means the run could not start
/// (settings out of range, a start point of the wrong length or not finite,
/// invalid bounds).
pub fn minimize_with_observer<P: Problem + ?Sized>(
    problem: &mut P,
    x0: &[f64],
    settings: &Settings,
    observer: &mut dyn FnMut(&Progress) -> bool,
) -> Result<CgSolution, CgError> {
    let start = Instant::now();
    settings.validate()?;
    let n = problem.dimension();
    if x0.len() != n {
        return Err(CgError::DimensionMismatch {
            expected: n,
            found: x0.len(),
        });
    }
    let mut lo = vec![f64::NEG_INFINITY; n];
    let mut hi = vec![f64::INFINITY; n];
    problem.bounds(&mut lo, &mut hi);
    for i in 0..n {
        let (l, h) = (lo[i], hi[i]);
        if l.is_nan() || h.is_nan() || l > h || l == f64::INFINITY || h == f64::NEG_INFINITY {
            return Err(CgError::InvalidBounds {
                index: i,
                lo: l,
                hi: h,
            });
        }
    }
    if let Some(index) = x0.iter().position(|v| !v.is_finite()) {
        return Err(CgError::NonFiniteStart {
            index,
            value: x0[index],
        });
    }
    let deadline = if settings.time_limit.is_finite() {
        Duration::try_from_secs_f64(settings.time_limit)
            .ok()
            .and_then(|d| start.checked_add(d))
    } else {
        None
    };
    let time_up = || deadline.is_some_and(|t| Instant::now() >= t);
    let restart_every = settings.restart_every.unwrap_or(n.max(1));
    let path = settings.bound_strategy == BoundStrategy::ProjectedPath;

    // Work vectors, allocated once.
    let mut x: Vec<f64> = x0
        .iter()
        .zip(lo.iter().zip(&hi))
        .map(|(v, (l, h))| v.clamp(*l, *h))
        .collect();
    let mut g = vec![0.0; n];
    let mut pg = vec![0.0; n];
    let mut d = vec![0.0; n];
    let mut t = vec![f64::INFINITY; n];
    let mut xt = vec![0.0; n];
    let mut gt = vec![0.0; n];
    let mut xb = vec![0.0; n];
    let mut gb = vec![0.0; n];
    let mut binding = vec![false; n];
    let mut binding_new = vec![false; n];
    let mut history: Vec<Progress> = Vec::with_capacity(settings.max_iter.min(4096) + 1);

    let mut evaluations = 1;
    let Some(mut f) = evaluate(problem, &x, &mut g) else {
        g.fill(f64::NAN);
        return Ok(CgSolution {
            status: Status::EvaluationFailed,
            x,
            objective: f64::NAN,
            gradient: g,
            pg_norm: f64::NAN,
            iterations: 0,
            evaluations,
            seconds: start.elapsed().as_secs_f64(),
            history,
        });
    };
    let (mut pg_norm, mut pg_sq, mut active) =
        project_gradient(&x, &g, &lo, &hi, &mut pg, &mut binding);
    let gtol = settings
        .gradient_tol
        .max(settings.gradient_tol_rel * pg_norm);

    let mut k = 0;
    let mut progress = Progress {
        iteration: 0,
        objective: f,
        pg_norm,
        step: 0.0,
        displacement: 0.0,
        line_search_evals: 1,
        evaluations,
        seconds: start.elapsed().as_secs_f64(),
        restart: None,
        active_bounds: active,
    };
    let mut reason: Option<Restart> = Some(Restart::Initial);
    let mut since_restart = 0usize;
    let mut previous: Option<(f64, f64)> = None; // (accepted step, phi'(0)) of the last line search
    for i in 0..n {
        d[i] = -pg[i];
    }

    let status = loop {
        // Record and judge the current iterate.
        history.push(progress);
        let keep_going = observer(&progress);
        if pg_norm <= gtol {
            break Status::ConvergedGradient;
        }
        if settings.objective_tol > 0.0 && k >= settings.objective_window {
            let f_old = history[k - settings.objective_window].objective;
            if f_old - f <= settings.objective_tol * f_old.abs().max(f.abs()) {
                break Status::ConvergedObjective;
            }
        }
        if !keep_going {
            break Status::StoppedByObserver;
        }
        if k >= settings.max_iter {
            break Status::IterationLimit;
        }
        if time_up() {
            break Status::TimeLimit;
        }

        // One line search along d (retried once along -P g if it fails
        // along a conjugate direction).
        let evals_before = evaluations;
        let step = loop {
            let (cap, moves) = breakpoints(&x, &d, &lo, &hi, &mut t, path);
            let dphi0 = if moves {
                line_search::slopes(&g, &d, &t, 0.0).1
            } else {
                0.0
            };
            if dphi0.is_nan() || dphi0 >= 0.0 {
                if reason.is_some() {
                    // -P g != 0 is always a feasible descent direction, so
                    // only an underflow of |P g|^2 gets here.
                    break Err(Status::LineSearchFailed);
                }
                steepest(&pg, &mut d);
                reason = Some(Restart::NotDescent);
                continue;
            }
            let mut alpha0 = match previous {
                Some((a, s)) => (a * (s / dphi0)).min(settings.max_growth * a),
                None => f64::NAN,
            };
            if !(alpha0.is_finite() && alpha0 > 0.0) {
                alpha0 = settings.initial_step / inf_norm(&d);
            }
            let search = LineSearch {
                x: &x,
                g: &g,
                d: &d,
                t: &t,
                lo: &lo,
                hi: &hi,
                path,
                cap,
                phi0: f,
                dphi0,
                settings,
            };
            let buffers = [&mut xt, &mut gt, &mut xb, &mut gb];
            match search.run(problem, alpha0, &time_up, &mut evaluations, buffers) {
                Outcome::Accepted {
                    alpha,
                    phi,
                    in_best,
                } => {
                    previous = Some((alpha, dphi0));
                    break Ok((alpha, phi, in_best));
                }
                Outcome::Failed { all_undefined } => {
                    if reason.is_none() {
                        steepest(&pg, &mut d);
                        reason = Some(Restart::LineSearch);
                        continue;
                    }
                    break Err(if all_undefined {
                        Status::EvaluationFailed
                    } else {
                        Status::LineSearchFailed
                    });
                }
                Outcome::TimeUp => break Err(Status::TimeLimit),
            }
        };
        let (alpha, phi, in_best) = match step {
            Ok(step) => step,
            Err(status) => break status,
        };

        // Move to the accepted point.
        let (xn, gn) = if in_best {
            (&mut xb, &mut gb)
        } else {
            (&mut xt, &mut gt)
        };
        let displacement = x
            .iter()
            .zip(xn.iter())
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        swap(&mut x, xn);
        swap(&mut g, gn);
        f = phi;
        k += 1;
        let used = reason;
        let pg_sq_old = pg_sq;
        (pg_norm, pg_sq, active) = project_gradient(&x, &g, &lo, &hi, &mut pg, &mut binding_new);
        let changed = binding != binding_new;
        swap(&mut binding, &mut binding_new);
        progress = Progress {
            iteration: k,
            objective: f,
            pg_norm,
            step: alpha,
            displacement,
            line_search_evals: evaluations - evals_before,
            evaluations,
            seconds: start.elapsed().as_secs_f64(),
            restart: used,
            active_bounds: active,
        };

        // Next direction.
        since_restart = if used.is_some() { 1 } else { since_restart + 1 };
        reason = if changed {
            Some(Restart::ActiveSet)
        } else if since_restart >= restart_every {
            Some(Restart::Periodic)
        } else {
            None
        };
        if reason.is_some() || pg_sq_old == 0.0 {
            reason = reason.or(Some(Restart::NotDescent));
            steepest(&pg, &mut d);
        } else {
            let beta = pg_sq / pg_sq_old;
            for i in 0..n {
                d[i] = beta * d[i] - pg[i];
            }
        }
    };

    Ok(CgSolution {
        status,
        x,
        objective: f,
        gradient: g,
        pg_norm,
        iterations: k,
        evaluations,
        seconds: start.elapsed().as_secs_f64(),
        history,
    })
}

/// The cost and gradient at `x`, or `None` if either is not finite.
fn evaluate<P: Problem + ?Sized>(problem: &mut P, x: &[f64], g: &mut [f64]) -> Option<f64> {
    let f = problem.cost_gradient(x, g)?;
    (f.is_finite() && g.iter().all(|v| v.is_finite())).then_some(f)
}

/// Writes the projected gradient and the binding flags; returns the
/// projected gradient's infinity norm, its squared 2-norm and the number of
/// binding bounds.
fn project_gradient(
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

/// `d = -P g`.
fn steepest(pg: &[f64], d: &mut [f64]) {
    for (di, p) in d.iter_mut().zip(pg) {
        *di = -p;
    }
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, a| m.max(a.abs()))
}

/// Writes each variable's breakpoint `t_i`, the step at which `x_i + t d_i`
/// reaches its bound (infinity where `d_i = 0` or the bound is infinite).
/// Returns the largest useful step (the last breakpoint along the projected
/// path, beyond which nothing moves; or the first along the straight line)
/// and whether the direction can move at all (false if the straight line
/// leaves the box at once).
fn breakpoints(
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
