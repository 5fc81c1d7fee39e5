//! The iteration: Fletcher-Reeves directions on the projected gradient, one
//! line search per step, the restarts and the stopping tests (see the crate
//! documentation, "Method" and "Stopping").

use crate::bounds::{breakpoints, project_gradient};
use crate::line_search::{self, LineSearch, Outcome};
use crate::{
    evaluate, BoundStrategy, CgError, CgSolution, Problem, Progress, Restart, Settings, Status,
};
use std::mem::swap;
use std::time::{Duration, Instant};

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
    let bounds = checked_bounds(problem, x0)?;
    let x: Vec<f64> = x0
        .iter()
        .zip(bounds.lo.iter().zip(&bounds.hi))
        .map(|(v, (l, h))| v.clamp(*l, *h))
        .collect();
    let mut g = vec![0.0; x.len()];
    let Some(f) = evaluate(problem, &x, &mut g) else {
        g.fill(f64::NAN);
        return Ok(CgSolution {
            status: Status::EvaluationFailed,
            x,
            objective: f64::NAN,
            gradient: g,
            pg_norm: f64::NAN,
            iterations: 0,
            evaluations: 1,
            seconds: start.elapsed().as_secs_f64(),
            history: Vec::new(),
        });
    };
    let mut run = Run::new(problem, settings, start, bounds, x, g, f);
    let status = loop {
        run.history.push(run.progress);
        let keep_going = observer(&run.progress);
        if let Some(status) = run.stop_test(keep_going) {
            break status;
        }
        let evals_before = run.evaluations;
        let (alpha, phi, in_best) = match run.line_search() {
            Ok(step) => step,
            Err(status) => break status,
        };
        let (pg_sq_old, changed) = run.step_to(alpha, phi, in_best, evals_before);
        run.next_direction(pg_sq_old, changed);
    };
    Ok(run.finish(status))
}

/// The box `lo <= x <= hi` of a run.
struct Bounds {
    lo: Vec<f64>,
    hi: Vec<f64>,
}

/// The problem's bounds, after checking that the start point has the
/// problem's dimension, that every bound is usable and that the start point
/// is finite (in that order).
fn checked_bounds<P: Problem + ?Sized>(problem: &P, x0: &[f64]) -> Result<Bounds, CgError> {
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
    Ok(Bounds { lo, hi })
}

/// The instant `time_limit` seconds after `start`, if finite and
/// representable.
fn deadline(start: Instant, time_limit: f64) -> Option<Instant> {
    if time_limit.is_finite() {
        Duration::try_from_secs_f64(time_limit)
            .ok()
            .and_then(|d| start.checked_add(d))
    } else {
        None
    }
}

/// Whether the deadline (if any) has passed.
fn past(deadline: Option<Instant>) -> bool {
    deadline.is_some_and(|t| Instant::now() >= t)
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

/// One run after its start point was evaluated: the current iterate with
/// its projected gradient, the search direction and why it restarted, the
/// line search's work vectors (allocated once) and the history.
struct Run<'a, P: ?Sized> {
    problem: &'a mut P,
    settings: &'a Settings,
    start: Instant,
    deadline: Option<Instant>,
    bounds: Bounds,
    /// Search along the projected path (else the straight line).
    path: bool,
    restart_every: usize,
    restart_on_active_set: bool,
    /// The projected-gradient tolerance, absolute or relative to the start.
    gtol: f64,

    /// The current point, its gradient and objective.
    x: Vec<f64>,
    g: Vec<f64>,
    f: f64,
    /// The projected gradient, its infinity norm and squared 2-norm.
    pg: Vec<f64>,
    pg_norm: f64,
    pg_sq: f64,
    /// Which bounds bind, and how many.
    binding: Vec<bool>,
    active: usize,

    /// The search direction; `Some(reason)` when it is steepest descent.
    d: Vec<f64>,
    reason: Option<Restart>,
    since_restart: usize,
    /// The accepted step and `phi'(0)` of the last line search.
    previous: Option<(f64, f64)>,

    /// Breakpoints along `d`, the trial and best points and gradients of
    /// the line search, the binding flags at the next point.
    t: Vec<f64>,
    xt: Vec<f64>,
    gt: Vec<f64>,
    xb: Vec<f64>,
    gb: Vec<f64>,
    binding_new: Vec<bool>,

    /// Accepted steps and cost evaluations so far.
    k: usize,
    evaluations: usize,
    /// The current iteration as reported, and all before it.
    progress: Progress,
    history: Vec<Progress>,
}

impl<'a, P: Problem + ?Sized> Run<'a, P> {
    /// The run at its start point `x` (with gradient `g` and objective `f`):
    /// iteration 0, searching along steepest descent.
    fn new(
        problem: &'a mut P,
        settings: &'a Settings,
        start: Instant,
        bounds: Bounds,
        x: Vec<f64>,
        g: Vec<f64>,
        f: f64,
    ) -> Self {
        let n = x.len();
        let mut pg = vec![0.0; n];
        let mut binding = vec![false; n];
        let (pg_norm, pg_sq, active) =
            project_gradient(&x, &g, &bounds.lo, &bounds.hi, &mut pg, &mut binding);
        let gtol = settings
            .gradient_tol
            .max(settings.gradient_tol_rel * pg_norm);
        let evaluations = 1;
        let progress = Progress {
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
        let mut d = vec![0.0; n];
        steepest(&pg, &mut d);
        Run {
            problem,
            settings,
            start,
            deadline: deadline(start, settings.time_limit),
            bounds,
            path: settings.bound_strategy == BoundStrategy::ProjectedPath,
            restart_every: settings.restart_every.unwrap_or(n.max(1)),
            restart_on_active_set: settings.restart_on_active_set,
            gtol,
            x,
            g,
            f,
            pg,
            pg_norm,
            pg_sq,
            binding,
            active,
            d,
            reason: Some(Restart::Initial),
            since_restart: 0,
            previous: None,
            t: vec![f64::INFINITY; n],
            xt: vec![0.0; n],
            gt: vec![0.0; n],
            xb: vec![0.0; n],
            gb: vec![0.0; n],
            binding_new: vec![false; n],
            k: 0,
            evaluations,
            progress,
            history: Vec::with_capacity(settings.max_iter.min(4096) + 1),
        }
    }

    /// The status that ends the run at the current iterate, if any: the
    /// convergence tests first, then the observer's wish (`keep_going`), the
    /// iteration limit and the time limit.
    fn stop_test(&self, keep_going: bool) -> Option<Status> {
        let s = self.settings;
        if self.pg_norm <= self.gtol {
            return Some(Status::ConvergedGradient);
        }
        if s.objective_tol > 0.0 && self.k >= s.objective_window {
            let (f_old, f) = (self.history[self.k - s.objective_window].objective, self.f);
            if f_old - f <= s.objective_tol * f_old.abs().max(f.abs()) {
                return Some(Status::ConvergedObjective);
            }
        }
        if !keep_going {
            return Some(Status::StoppedByObserver);
        }
        if self.k >= s.max_iter {
            return Some(Status::IterationLimit);
        }
        if past(self.deadline) {
            return Some(Status::TimeLimit);
        }
        None
    }

    /// The first trial step of a line search whose `phi'(0)` is `dphi0`:
    /// the previous accepted step scaled by the ratio of the previous to the
    /// current `phi'(0)` (at most `max_growth` times the previous step), or
    /// `initial_step / ||d||_inf` when that is not a positive number.
    fn first_trial_step(&self, dphi0: f64) -> f64 {
        let alpha0 = match self.previous {
            Some((a, s)) => (a * (s / dphi0)).min(self.settings.max_growth * a),
            None => f64::NAN,
        };
        if alpha0.is_finite() && alpha0 > 0.0 {
            alpha0
        } else {
            self.settings.initial_step / inf_norm(&self.d)
        }
    }

    /// One line search along `d`, retried once along `-P g` if `d` is a
    /// conjugate direction that does not descend or along which the search
    /// fails. Returns the accepted step `(alpha, phi, in_best)` (the point
    /// is in the best buffers if `in_best`, else in the trial buffers), or
    /// the status that ends the run.
    fn line_search(&mut self) -> Result<(f64, f64, bool), Status> {
        loop {
            let (lo, hi) = (&self.bounds.lo, &self.bounds.hi);
            let (cap, moves) = breakpoints(&self.x, &self.d, lo, hi, &mut self.t, self.path);
            let dphi0 = if moves {
                line_search::slopes(&self.g, &self.d, &self.t, 0.0).1
            } else {
                0.0
            };
            if dphi0.is_nan() || dphi0 >= 0.0 {
                if self.reason.is_some() {
                    // -P g != 0 is always a feasible descent direction, so
                    // only an underflow of |P g|^2 gets here.
                    return Err(Status::LineSearchFailed);
                }
                steepest(&self.pg, &mut self.d);
                self.reason = Some(Restart::NotDescent);
                continue;
            }
            let alpha0 = self.first_trial_step(dphi0);
            let search = LineSearch {
                x: &self.x,
                g: &self.g,
                d: &self.d,
                t: &self.t,
                lo,
                hi,
                path: self.path,
                cap,
                phi0: self.f,
                dphi0,
                settings: self.settings,
            };
            let deadline = self.deadline;
            let time_up = move || past(deadline);
            let buffers = [&mut self.xt, &mut self.gt, &mut self.xb, &mut self.gb];
            let evaluations = &mut self.evaluations;
            match search.run(&mut *self.problem, alpha0, &time_up, evaluations, buffers) {
                Outcome::Accepted {
                    alpha,
                    phi,
                    in_best,
                } => {
                    self.previous = Some((alpha, dphi0));
                    return Ok((alpha, phi, in_best));
                }
                Outcome::Failed { all_undefined } => {
                    if self.reason.is_none() {
                        steepest(&self.pg, &mut self.d);
                        self.reason = Some(Restart::LineSearch);
                        continue;
                    }
                    return Err(if all_undefined {
                        Status::EvaluationFailed
                    } else {
                        Status::LineSearchFailed
                    });
                }
                Outcome::TimeUp => return Err(Status::TimeLimit),
            }
        }
    }

    /// Moves to the point the line search accepted at step `alpha` with
    /// objective `phi`, projects its gradient and records the iteration.
    /// Returns the previous `|P g|^2` and whether the set of binding bounds
    /// changed.
    fn step_to(&mut self, alpha: f64, phi: f64, in_best: bool, evals_before: usize) -> (f64, bool) {
        let (xn, gn) = if in_best {
            (&mut self.xb, &mut self.gb)
        } else {
            (&mut self.xt, &mut self.gt)
        };
        let displacement = self
            .x
            .iter()
            .zip(xn.iter())
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        swap(&mut self.x, xn);
        swap(&mut self.g, gn);
        self.f = phi;
        self.k += 1;
        let pg_sq_old = self.pg_sq;
        let (lo, hi) = (&self.bounds.lo, &self.bounds.hi);
        (self.pg_norm, self.pg_sq, self.active) = project_gradient(
            &self.x,
            &self.g,
            lo,
            hi,
            &mut self.pg,
            &mut self.binding_new,
        );
        let changed = self.binding != self.binding_new;
        swap(&mut self.binding, &mut self.binding_new);
        self.progress = Progress {
            iteration: self.k,
            objective: self.f,
            pg_norm: self.pg_norm,
            step: alpha,
            displacement,
            line_search_evals: self.evaluations - evals_before,
            evaluations: self.evaluations,
            seconds: self.start.elapsed().as_secs_f64(),
            restart: self.reason,
            active_bounds: self.active,
        };
        (pg_sq_old, changed)
    }

    /// The next direction: steepest descent after a change of the binding
    /// set, every `restart_every` steps, or when the previous `|P g|^2`
    /// (`pg_sq_old`) is 0; else Fletcher-Reeves, `d = beta d - P g` with
    /// `beta = |P g|^2 / pg_sq_old`.
    fn next_direction(&mut self, pg_sq_old: f64, changed: bool) {
        self.since_restart = if self.reason.is_some() {
            1
        } else {
            self.since_restart + 1
        };
        self.reason = if changed && self.restart_on_active_set {
            Some(Restart::ActiveSet)
        } else if self.since_restart >= self.restart_every {
            Some(Restart::Periodic)
        } else {
            None
        };
        if self.reason.is_some() || pg_sq_old == 0.0 {
            self.reason = self.reason.or(Some(Restart::NotDescent));
            steepest(&self.pg, &mut self.d);
        } else {
            let beta = self.pg_sq / pg_sq_old;
            for i in 0..self.d.len() {
                self.d[i] = beta * self.d[i] - self.pg[i];
            }
        }
    }

    /// The run's solution, ended with `status`.
    fn finish(self, status: Status) -> CgSolution {
        CgSolution {
            status,
            x: self.x,
            objective: self.f,
            gradient: self.g,
            pg_norm: self.pg_norm,
            iterations: self.k,
            evaluations: self.evaluations,
            seconds: self.start.elapsed().as_secs_f64(),
            history: self.history,
        }
    }
}
