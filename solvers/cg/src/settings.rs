//! Solver settings and their builder.

use std::fmt;

/// How the box bounds shape the line search (see the crate documentation,
/// "Bounds", for the measurement behind the default).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum BoundStrategy {
    /// Search along the projected path `alpha -> P(x + alpha d)`: every
    /// variable that reaches a bound stops there while the others go on, so
    /// one line search can bind many bounds at once (Bertsekas 1982; Moré &
    /// Toraldo 1991). The default.
    #[default]
    ProjectedPath,
    /// Search along the straight line `x + alpha d` up to the first bound it
    /// meets (the classical active-set way): a line search binds at most the
    /// bounds hit at that first breakpoint.
    FirstBound,
}

impl BoundStrategy {
    /// Lower-case name, as a settings file spells it.
    pub fn name(self) -> &'static str {
        match self {
            BoundStrategy::ProjectedPath => "projected_path",
            BoundStrategy::FirstBound => "first_bound",
        }
    }
}

impl fmt::Display for BoundStrategy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Settings of [`minimize`](crate::minimize). Build them with
/// [`Settings::builder`] (which checks them) or start from
/// [`Settings::default`]; [`minimize`](crate::minimize) checks them again with
/// [`Settings::validate`].
///
/// | field | default | meaning |
/// |---|---|---|
/// | `max_iter` | 1000 | accepted steps before [`Status::IterationLimit`](crate::Status::IterationLimit) |
/// | `gradient_tol` | 1e-6 | absolute tolerance on the projected gradient's infinity norm |
/// | `gradient_tol_rel` | 1e-8 | the same, relative to its value at the start point |
/// | `objective_tol` | 1e-10 | relative objective decrease over `objective_window` iterations (0 disables) |
/// | `objective_window` | 5 | iterations the objective test looks back |
/// | `time_limit` | infinity | wall-clock seconds |
/// | `max_line_search_evals` | 20 | cost-and-gradient evaluations per line search |
/// | `restart_every` | `None` = the dimension n | steepest-descent restart period |
/// | `sigma` | 0.1 | line-search acceptance: `\|phi'(alpha)\| <= sigma \|phi'(0)\|` |
/// | `armijo` | 1e-4 | sufficient decrease: `phi(alpha) <= phi(0) + armijo alpha phi'(0)` |
/// | `initial_step` | 1.0 | largest change of any variable in the first trial step |
/// | `max_growth` | 4.0 | largest factor one extrapolation grows the trial step by |
/// | `bound_strategy` | [`BoundStrategy::ProjectedPath`] | how bounds shape the search |
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Largest number of iterations (accepted steps). Default 1000: a budget,
    /// not a convergence test; raise it for long runs.
    pub max_iter: usize,
    /// Converged when `||P g||_inf <= max(gradient_tol, gradient_tol_rel *
    /// ||P g(x0)||_inf)`, `P g` the projected gradient. The infinity norm
    /// does not grow with the number of variables, so the same tolerance
    /// means the same thing on a finer grid. Default 1e-6.
    pub gradient_tol: f64,
    /// Relative part of the gradient test (see `gradient_tol`); 0 disables it.
    /// Default 1e-8: a gradient reduced by eight orders of magnitude is as far
    /// as first-order methods usually get in double precision.
    pub gradient_tol_rel: f64,
    /// Converged when the objective fell by at most `objective_tol *
    /// max(|f_{k-w}|, |f_k|)` over the last `w = objective_window`
    /// iterations; 0 disables the test. Default 1e-10: about a millionth of
    /// a per-cent per iteration, well past the accuracy any comparison of
    /// objectives needs yet above round-off. Being relative, it never fires on
    /// an objective that tends to zero; the gradient test stops those.
    pub objective_tol: f64,
    /// Window (iterations) of the objective test, at least 1. Default 5, so
    /// one poor conjugate-gradient step does not stop the run.
    pub objective_window: usize,
    /// Wall-clock limit in seconds (infinity for none, the default). Checked
    /// between evaluations, so a run overshoots it by at most one
    /// evaluation.
    pub time_limit: f64,
    /// Largest number of cost-and-gradient evaluations in one line search,
    /// at least 1. Default 20; a line search usually needs two or three.
    /// Reaching it accepts the best decrease found, or fails the line search
    /// if there is none.
    pub max_line_search_evals: usize,
    /// Restart with the steepest-descent direction after this many steps
    /// since the last restart. `None` (the default) means the dimension n,
    /// the period of Fletcher & Reeves (1964) and Lasdon, Mitter & Waren
    /// (1967): conjugate gradients span at most n directions. `Some(0)` is
    /// invalid; `Some(usize::MAX)` never restarts periodically.
    pub restart_every: Option<usize>,
    /// Curvature condition of the line search, `|phi'(alpha)| <= sigma
    /// |phi'(0)|` (strong Wolfe), in `(armijo, 1)`. Below 1/2 the
    /// Fletcher-Reeves direction is a descent direction (Al-Baali 1985).
    /// Default 0.1. Measured on this crate's test problems (evaluations to a
    /// projected gradient of 1e-7, sigma 0.01 against 0.1): 23-45 % fewer on
    /// the unconstrained quadratics (the regula-falsi step is exact there,
    /// so the tighter test costs little and keeps conjugacy), from 10 %
    /// fewer to 15 % more on the bound-constrained ones, 14-22 % fewer on the
    /// tracking problem, from 6 % fewer to 27 % more on Rosenbrock's. 0.1 is
    /// the middle for a problem of unknown type; try 0.01 on one that is
    /// nearly quadratic.
    pub sigma: f64,
    /// Sufficient-decrease constant `c1` of the Armijo test, in `(0, sigma)`.
    /// Default 1e-4. A step is accepted only if it also decreases the
    /// objective strictly.
    pub armijo: f64,
    /// The first trial step of the first line search moves the variable with
    /// the largest search-direction component by this much (so `alpha_0 =
    /// initial_step / ||d_0||_inf`); later line searches start from the
    /// previous accepted step scaled by the ratio of directional derivatives
    /// (Nocedal & Wright 2006, eq. 3.60). Default 1.0, i.e. `alpha_0 =
    /// 1 / ||P g(x0)||_inf`.
    pub initial_step: f64,
    /// Largest factor by which one extrapolation step grows the trial step
    /// while the directional derivative is still negative, greater than 1.
    /// Default 4.
    pub max_growth: f64,
    /// How the box bounds shape the line search. Default
    /// [`BoundStrategy::ProjectedPath`].
    pub bound_strategy: BoundStrategy,
    /// Restart along the steepest descent whenever the set of variables
    /// held at a bound changes (the classical rule: a conjugate direction
    /// built on another face is not conjugate on this one). Default true.
    /// False keeps the conjugate direction across changes (its components
    /// that would leave the box are held by the projected path), which on
    /// problems whose active set churns for many iterations turns the
    /// method back from steepest descent into conjugate gradients.
    pub restart_on_active_set: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            max_iter: 1000,
            gradient_tol: 1e-6,
            gradient_tol_rel: 1e-8,
            objective_tol: 1e-10,
            objective_window: 5,
            time_limit: f64::INFINITY,
            max_line_search_evals: 20,
            restart_every: None,
            sigma: 0.1,
            armijo: 1e-4,
            initial_step: 1.0,
            max_growth: 4.0,
            bound_strategy: BoundStrategy::ProjectedPath,
            restart_on_active_set: true,
        }
    }
}

/// A setting out of its range.
#[derive(Debug, Clone, PartialEq)]
pub struct SettingsError {
    /// The field's name.
    pub name: &'static str,
    /// Its value, printed.
    pub value: String,
    /// The range it must lie in.
    pub requirement: &'static str,
}

impl fmt::Display for SettingsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "cg setting {} = {} is invalid: it must be {}",
            self.name, self.value, self.requirement
        )
    }
}

impl std::error::Error for SettingsError {}

fn bad(name: &'static str, value: impl fmt::Display, requirement: &'static str) -> SettingsError {
    SettingsError {
        name,
        value: value.to_string(),
        requirement,
    }
}

impl Settings {
    /// A builder starting from the defaults.
    pub fn builder() -> SettingsBuilder {
        SettingsBuilder::default()
    }

    /// Checks every setting's range.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        if !nonneg(self.gradient_tol) {
            return Err(bad("gradient_tol", self.gradient_tol, "finite and >= 0"));
        }
        if !nonneg(self.gradient_tol_rel) {
            return Err(bad(
                "gradient_tol_rel",
                self.gradient_tol_rel,
                "finite and >= 0",
            ));
        }
        if !nonneg(self.objective_tol) {
            return Err(bad("objective_tol", self.objective_tol, "finite and >= 0"));
        }
        if self.objective_window == 0 {
            return Err(bad("objective_window", self.objective_window, "at least 1"));
        }
        if self.time_limit.is_nan() || self.time_limit < 0.0 {
            return Err(bad(
                "time_limit",
                self.time_limit,
                ">= 0 seconds (infinity for none)",
            ));
        }
        if self.max_line_search_evals == 0 {
            return Err(bad(
                "max_line_search_evals",
                self.max_line_search_evals,
                "at least 1",
            ));
        }
        if self.restart_every == Some(0) {
            return Err(bad(
                "restart_every",
                0,
                "at least 1 (or unset for the dimension)",
            ));
        }
        if !(self.armijo > 0.0 && self.armijo < 1.0) {
            return Err(bad("armijo", self.armijo, "in (0, 1)"));
        }
        if !(self.sigma > self.armijo && self.sigma < 1.0) {
            return Err(bad("sigma", self.sigma, "in (armijo, 1)"));
        }
        if !(self.initial_step.is_finite() && self.initial_step > 0.0) {
            return Err(bad("initial_step", self.initial_step, "finite and > 0"));
        }
        if !(self.max_growth.is_finite() && self.max_growth > 1.0) {
            return Err(bad("max_growth", self.max_growth, "finite and > 1"));
        }
        Ok(())
    }
}

/// Builder of [`Settings`]: `Settings::builder().max_iter(500).sigma(0.05).build()?`.
/// Unset fields keep their defaults; [`SettingsBuilder::build`] checks ranges.
#[derive(Debug, Clone, Default)]
pub struct SettingsBuilder {
    settings: Settings,
}

macro_rules! setter {
    ($(#[$doc:meta])* $name:ident: $ty:ty) => {
        $(#[$doc])*
        pub fn $name(mut self, value: $ty) -> Self {
            self.settings.$name = value;
            self
        }
    };
}

impl SettingsBuilder {
    setter!(
        /// See [`Settings::max_iter`].
        max_iter: usize
    );
    setter!(
        /// See [`Settings::gradient_tol`].
        gradient_tol: f64
    );
    setter!(
        /// See [`Settings::gradient_tol_rel`].
        gradient_tol_rel: f64
    );
    setter!(
        /// See [`Settings::objective_tol`].
        objective_tol: f64
    );
    setter!(
        /// See [`Settings::objective_window`].
        objective_window: usize
    );
    setter!(
        /// See [`Settings::time_limit`] (seconds).
        time_limit: f64
    );
    setter!(
        /// See [`Settings::max_line_search_evals`].
        max_line_search_evals: usize
    );
    setter!(
        /// See [`Settings::sigma`].
        sigma: f64
    );
    setter!(
        /// See [`Settings::armijo`].
        armijo: f64
    );
    setter!(
        /// See [`Settings::initial_step`].
        initial_step: f64
    );
    setter!(
        /// See [`Settings::max_growth`].
        max_growth: f64
    );
    setter!(
        /// See [`Settings::bound_strategy`].
        bound_strategy: BoundStrategy
    );
    setter!(
        /// See [`Settings::restart_on_active_set`].
        restart_on_active_set: bool
    );

    /// See [`Settings::restart_every`]: restart every `period` steps.
    pub fn restart_every(mut self, period: usize) -> Self {
        self.settings.restart_every = Some(period);
        self
    }

    /// Restart every n steps, n the problem's dimension (the default).
    pub fn restart_every_dimension(mut self) -> Self {
        self.settings.restart_every = None;
        self
    }

    /// The settings, if every one is in range.
    pub fn build(self) -> Result<Settings, SettingsError> {
        self.settings.validate()?;
        Ok(self.settings)
    }
}
