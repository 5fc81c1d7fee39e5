//! The extrapolation / regula-falsi line search on the directional
//! derivative (see the crate documentation, "Line search").

use crate::{evaluate, Problem, Settings};
use std::mem::swap;

/// One line search from `x` along `d`, over the projected path or the
/// straight line up to `cap`.
pub(crate) struct LineSearch<'a> {
    pub x: &'a [f64],
    /// The gradient at `x`.
    pub g: &'a [f64],
    pub d: &'a [f64],
    /// Breakpoints: `t_i` is the step at which variable i reaches its bound.
    pub t: &'a [f64],
    pub lo: &'a [f64],
    pub hi: &'a [f64],
    /// Projected path (true) or straight line up to the first bound.
    pub path: bool,
    /// Largest step worth trying.
    pub cap: f64,
    pub phi0: f64,
    /// `phi'(0) < 0`.
    pub dphi0: f64,
    pub settings: &'a Settings,
}

pub(crate) enum Outcome {
    /// The accepted step: its point and gradient are in the best buffers
    /// (`in_best`) or the trial buffers.
    Accepted { alpha: f64, phi: f64, in_best: bool },
    /// No step decreased the objective (`all_undefined`: no trial point could
    /// be evaluated).
    Failed { all_undefined: bool },
    /// The time limit passed before any step decreased the objective.
    TimeUp,
}

/// After a trial point where the cost is undefined, the next trial lies this
/// fraction of the way from the near end to it.
const UNDEFINED_BACKOFF: f64 = 0.2;

/// The far end of the bracket, and what is known there.
#[derive(Clone, Copy, PartialEq)]
enum Far {
    /// `phi` decreased and `phi' > 0`.
    Slope,
    /// `phi` did not decrease enough.
    NoDecrease,
    /// The cost could not be evaluated.
    Undefined,
}

#[derive(Clone, Copy)]
struct End {
    alpha: f64,
    slope: f64,
    phi: f64,
    kind: Far,
}

/// Which end of the bracket the last trial replaced (for Illinois).
#[derive(Clone, Copy, PartialEq)]
enum Side {
    None,
    Lo,
    Hi,
}

/// What a line search knows so far: the near end of the bracket (the last
/// step that decreased `phi` with `phi' < 0` there) and the near end before
/// it, the far end (none while extrapolating), the derivatives at the ends
/// as regula falsi uses them (Illinois-scaled), and the best decrease.
struct Bracket {
    lo: f64,
    dlo: f64,
    philo: f64,
    prev_lo: f64,
    prev_dlo: f64,
    far: Option<End>,
    flo: f64,
    fhi: f64,
    /// The end the previous trial replaced.
    side: Side,
    best_alpha: f64,
    best_phi: f64,
    /// No trial point could be evaluated yet.
    all_undefined: bool,
}

impl Bracket {
    /// The bracket before the first trial: the near end at step 0.
    fn new(phi0: f64, dphi0: f64) -> Self {
        Bracket {
            lo: 0.0,
            dlo: dphi0,
            philo: phi0,
            prev_lo: 0.0,
            prev_dlo: dphi0,
            far: None,
            flo: dphi0,
            fhi: 0.0,
            side: Side::None,
            best_alpha: f64::NAN,
            best_phi: f64::INFINITY,
            all_undefined: true,
        }
    }

    /// The cost is undefined at `alpha`: it becomes the far end (not a
    /// regula-falsi end, so it restarts the Illinois count).
    fn undefined_at(&mut self, alpha: f64) -> Side {
        self.far = Some(End {
            alpha,
            slope: f64::NAN,
            phi: f64::NAN,
            kind: Far::Undefined,
        });
        Side::None
    }

    /// `phi` decreased at `alpha` without meeting the slope test: the near
    /// end while `phi'(alpha+) = right` is negative, else the far end.
    fn decreased_at(&mut self, alpha: f64, left: f64, right: f64, phi: f64) -> Side {
        if right < 0.0 {
            (self.prev_lo, self.prev_dlo) = (self.lo, self.dlo);
            (self.lo, self.dlo, self.philo) = (alpha, right, phi);
            Side::Lo
        } else {
            self.far = Some(End {
                alpha,
                slope: left,
                phi,
                kind: Far::Slope,
            });
            Side::Hi
        }
    }

    /// `phi` did not decrease enough at `alpha`: the far end.
    fn not_decreased_at(&mut self, alpha: f64, left: f64, phi: f64) -> Side {
        self.far = Some(End {
            alpha,
            slope: left,
            phi,
            kind: Far::NoDecrease,
        });
        Side::Hi
    }

    /// Illinois: updates the end the last trial `replaced`; when the same
    /// end is replaced twice running, halves the other end's value so regula
    /// falsi cannot stall.
    fn illinois(&mut self, replaced: Side) {
        match replaced {
            Side::Lo => {
                self.flo = self.dlo;
                if self.side == Side::Lo {
                    self.fhi *= 0.5;
                }
            }
            Side::Hi => {
                self.fhi = self.far.map_or(f64::NAN, |e| e.slope);
                if self.side == Side::Hi {
                    self.flo *= 0.5;
                }
            }
            Side::None => {}
        }
        self.side = replaced;
    }

    /// The line search's outcome once the trials stop: the best decrease
    /// found, else a time-out or a failure.
    fn outcome(&self, timed_out: bool) -> Outcome {
        if self.best_phi < f64::INFINITY {
            Outcome::Accepted {
                alpha: self.best_alpha,
                phi: self.best_phi,
                in_best: true,
            }
        } else if timed_out {
            Outcome::TimeUp
        } else {
            Outcome::Failed {
                all_undefined: self.all_undefined,
            }
        }
    }
}

/// The one-sided directional derivatives `(phi'(alpha-), phi'(alpha+))` of
/// `f` along the path at `alpha`, given the gradient `g` there: a variable
/// moves (contributes `g_i d_i`) just before `alpha` if `t_i >= alpha` and
/// just after it if `t_i > alpha`. They differ only at a breakpoint.
pub(crate) fn slopes(g: &[f64], d: &[f64], t: &[f64], alpha: f64) -> (f64, f64) {
    let (mut left, mut right) = (0.0, 0.0);
    for i in 0..g.len() {
        if d[i] == 0.0 {
            continue;
        }
        let s = g[i] * d[i];
        if t[i] > alpha {
            left += s;
            right += s;
        } else if t[i] >= alpha {
            left += s;
        }
    }
    (left, right)
}

impl LineSearch<'_> {
    /// Writes the point at step `alpha` (variables past their breakpoint sit
    /// exactly on their bound) and returns the first-order change of the
    /// objective towards it, `g(x)'(x(alpha) - x)`.
    fn point(&self, alpha: f64, out: &mut [f64]) -> f64 {
        let mut change = 0.0;
        for (i, o) in out.iter_mut().enumerate() {
            let di = self.d[i];
            *o = if alpha >= self.t[i] {
                if di > 0.0 {
                    self.hi[i]
                } else {
                    self.lo[i]
                }
            } else {
                (self.x[i] + alpha * di).clamp(self.lo[i], self.hi[i])
            };
            change += self.g[i] * (*o - self.x[i]);
        }
        change
    }

    /// The breakpoint strictly inside `(a, b)` nearest `target`, if any.
    fn nearest_breakpoint(&self, a: f64, b: f64, target: f64) -> Option<f64> {
        let mut best: Option<f64> = None;
        for &ti in self.t {
            if ti > a && ti < b && best.is_none_or(|p| (ti - target).abs() < (p - target).abs()) {
                best = Some(ti);
            }
        }
        best
    }

    /// Runs the line search from the trial step `alpha0`. `buffers` are the
    /// trial point and gradient, then the best point and gradient.
    pub(crate) fn run<P: Problem + ?Sized>(
        &self,
        problem: &mut P,
        alpha0: f64,
        time_up: &dyn Fn() -> bool,
        evaluations: &mut usize,
        buffers: [&mut Vec<f64>; 4],
    ) -> Outcome {
        let [xt, gt, xb, gb] = buffers;
        let s = self.settings;
        let tol = s.sigma * -self.dphi0;
        let mut b = Bracket::new(self.phi0, self.dphi0);
        let mut timed_out = false;
        let mut used = 0;
        let mut alpha = alpha0.min(self.cap);
        loop {
            if used >= s.max_line_search_evals {
                break;
            }
            if time_up() {
                timed_out = true;
                break;
            }
            if !(alpha.is_finite() && alpha > b.lo) {
                break;
            }
            let predicted = self.point(alpha, xt);
            used += 1;
            *evaluations += 1;
            let replaced = match evaluate(problem, xt, gt) {
                None => b.undefined_at(alpha),
                Some(phi) => {
                    b.all_undefined = false;
                    let (left, right) = self.slopes_at(gt, alpha);
                    if self.decreases(phi, predicted) {
                        let in_best = phi < b.best_phi;
                        if in_best {
                            swap(xt, xb);
                            swap(gt, gb);
                            b.best_alpha = alpha;
                            b.best_phi = phi;
                        }
                        if left <= tol && right >= -tol {
                            return Outcome::Accepted {
                                alpha,
                                phi,
                                in_best,
                            };
                        }
                        b.decreased_at(alpha, left, right, phi)
                    } else {
                        b.not_decreased_at(alpha, left, phi)
                    }
                }
            };
            b.illinois(replaced);
            alpha = match b.far {
                None => self.extrapolate(&b),
                Some(end) => match self.interpolate(&b, end) {
                    Some(next) => next,
                    None => break,
                },
            };
        }
        b.outcome(timed_out)
    }

    /// The one-sided slopes at `alpha` given the gradient `g` there; with
    /// the straight line, a wall (`phi'(alpha+) = inf`) at the first bound.
    fn slopes_at(&self, g: &[f64], alpha: f64) -> (f64, f64) {
        let (left, mut right) = slopes(g, self.d, self.t, alpha);
        if !self.path && alpha >= self.cap {
            // The straight line stops at the first bound: a wall.
            right = f64::INFINITY;
        }
        (left, right)
    }

    /// Whether `phi` is a strict and sufficient decrease. Armijo along the
    /// projection arc (Bertsekas 1982): the decrease is measured against the
    /// first-order change `predicted` towards the point actually reached
    /// (alpha phi'(0) on the straight line).
    fn decreases(&self, phi: f64, predicted: f64) -> bool {
        phi < self.phi0 && phi <= self.phi0 + self.settings.armijo * predicted.min(0.0)
    }

    /// The next trial while no far end is known: the secant root of `phi'`
    /// through the last two near ends, grown by 1.5 to `max_growth` (the
    /// factor alone when the secant is not usable), at most the cap.
    fn extrapolate(&self, b: &Bracket) -> f64 {
        let s = self.settings;
        let lo = b.lo;
        let grown = lo * s.max_growth;
        let least = lo * s.max_growth.min(1.5);
        let mut next = grown;
        if lo > b.prev_lo && b.dlo > b.prev_dlo {
            let root = lo - b.dlo * (lo - b.prev_lo) / (b.dlo - b.prev_dlo);
            if root.is_finite() {
                next = root.clamp(least, grown);
            }
        }
        next.min(self.cap)
    }

    /// The next trial inside the bracket `(lo, end)`: a backoff towards an
    /// undefined end, regula falsi on `phi'` across a sign change, the
    /// quadratic's minimiser after a non-convex miss, else bisection; moved
    /// onto a nearby breakpoint along the projected path. `None` when the
    /// bracket has shrunk to round-off.
    fn interpolate(&self, b: &Bracket, end: End) -> Option<f64> {
        let lo = b.lo;
        let w = end.alpha - lo;
        if w <= 4.0 * f64::EPSILON * end.alpha {
            return None;
        }
        let mut next = match end.kind {
            Far::Undefined => lo + UNDEFINED_BACKOFF * w,
            _ if end.slope > 0.0 && b.flo < 0.0 && b.fhi > 0.0 => {
                lo + w * (-b.flo / (b.fhi - b.flo))
            }
            Far::NoDecrease => {
                // Minimiser of the quadratic through phi(lo), phi'(lo) and
                // phi(far), in the first half.
                let q = -b.dlo * w * w / (2.0 * (end.phi - b.philo - b.dlo * w));
                lo + if q.is_nan() {
                    0.5 * w
                } else {
                    q.clamp(0.1 * w, 0.5 * w)
                }
            }
            Far::Slope => lo + 0.5 * w,
        };
        if !(next > lo && next < end.alpha) {
            next = lo + 0.5 * w;
        }
        if self.path {
            if let Some(bp) = self.nearest_breakpoint(lo, end.alpha, next) {
                if (bp - next).abs() <= 0.1 * w {
                    next = bp;
                }
            }
        }
        Some(next)
    }
}
