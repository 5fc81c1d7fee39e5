//! What a run reports: each iteration's [`Progress`] (with the reason for a
//! steepest-descent [`Restart`]), how the run ended ([`Status`]), the final
//! [`CgSolution`], and the [`CgError`] that stops a run from starting.

use crate::SettingsError;
use std::fmt;

/// Why an iteration's direction was steepest descent rather than a
/// Fletcher-Reeves conjugate direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Restart {
    /// The first iteration.
    Initial,
    /// [`Settings::restart_every`](crate::Settings::restart_every) steps
    /// since the last restart.
    Periodic,
    /// The set of binding bounds changed at the last step.
    ActiveSet,
    /// The conjugate direction was not a descent direction (or, with
    /// [`BoundStrategy::FirstBound`](crate::BoundStrategy::FirstBound),
    /// pointed out of the box at once).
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
    /// Wall-clock seconds since the call to [`minimize`](crate::minimize).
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
    /// [`Settings::max_iter`](crate::Settings::max_iter) iterations.
    IterationLimit,
    /// [`Settings::time_limit`](crate::Settings::time_limit) seconds.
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

/// Why [`minimize`](crate::minimize) could not start.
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
