//! The extrapolation / regula-falsi line search on the directional
//! derivative (see the crate documentation, "Line search").

use crate::driver::evaluate;
use crate::{Problem, Settings};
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
        // Near end: the last step that decreased phi with phi' < 0 there.
        let (mut lo, mut dlo, mut philo) = (0.0, self.dphi0, self.phi0);
        let (mut prev_lo, mut prev_dlo) = (0.0, self.dphi0);
        let mut far: Option<End> = None;
        // Derivatives at the ends as regula falsi uses them (Illinois-scaled).
        let (mut flo, mut fhi) = (self.dphi0, 0.0);
        let mut side = Side::None;
        let (mut best_alpha, mut best_phi) = (f64::NAN, f64::INFINITY);
        let mut all_undefined = true;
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
            if !(alpha.is_finite() && alpha > lo) {
                break;
            }
            let predicted = self.point(alpha, xt);
            used += 1;
            *evaluations += 1;
            let replaced = match evaluate(problem, xt, gt) {
                None => {
                    far = Some(End {
                        alpha,
                        slope: f64::NAN,
                        phi: f64::NAN,
                        kind: Far::Undefined,
                    });
                    // Not a regula-falsi end: restarts the Illinois count.
                    Side::None
                }
                Some(phi) => {
                    all_undefined = false;
                    let (left, mut right) = slopes(gt, self.d, self.t, alpha);
                    if !self.path && alpha >= self.cap {
                        // The straight line stops at the first bound: a wall.
                        right = f64::INFINITY;
                    }
                    // Armijo along the projection arc (Bertsekas 1982): the
                    // decrease is measured against the first-order change
                    // towards the point actually reached (alpha phi'(0) on
                    // the straight line).
                    let decrease =
                        phi < self.phi0 && phi <= self.phi0 + s.armijo * predicted.min(0.0);
                    if decrease {
                        let in_best = phi < best_phi;
                        if in_best {
                            swap(xt, xb);
                            swap(gt, gb);
                            best_alpha = alpha;
                            best_phi = phi;
                        }
                        if left <= tol && right >= -tol {
                            return Outcome::Accepted {
                                alpha,
                                phi,
                                in_best,
                            };
                        }
                        if right < 0.0 {
                            (prev_lo, prev_dlo) = (lo, dlo);
                            (lo, dlo, philo) = (alpha, right, phi);
                            Side::Lo
                        } else {
                            far = Some(End {
                                alpha,
                                slope: left,
                                phi,
                                kind: Far::Slope,
                            });
                            Side::Hi
                        }
                    } else {
                        far = Some(End {
                            alpha,
                            slope: left,
                            phi,
                            kind: Far::NoDecrease,
                        });
                        Side::Hi
                    }
                }
            };
            // Illinois: when the same end is replaced twice running, halve
            // the other end's value so regula falsi cannot stall.
            match replaced {
                Side::Lo => {
                    flo = dlo;
                    if side == Side::Lo {
                        fhi *= 0.5;
                    }
                }
                Side::Hi => {
                    fhi = far.map_or(f64::NAN, |e| e.slope);
                    if side == Side::Hi {
                        flo *= 0.5;
                    }
                }
                Side::None => {}
            }
            side = replaced;

            alpha = match far {
                None => {
                    // Extrapolate: secant root of phi' through the last two
                    // near ends, grown by 1.5 to max_growth.
                    let grown = lo * s.max_growth;
                    let least = lo * s.max_growth.min(1.5);
                    let mut next = grown;
                    if lo > prev_lo && dlo > prev_dlo {
                        let root = lo - dlo * (lo - prev_lo) / (dlo - prev_dlo);
                        if root.is_finite() {
                            next = root.clamp(least, grown);
                        }
                    }
                    next.min(self.cap)
                }
                Some(end) => {
                    let w = end.alpha - lo;
                    if w <= 4.0 * f64::EPSILON * end.alpha {
                        break;
                    }
                    let mut next = match end.kind {
                        Far::Undefined => lo + UNDEFINED_BACKOFF * w,
                        _ if end.slope > 0.0 && flo < 0.0 && fhi > 0.0 => {
                            lo + w * (-flo / (fhi - flo))
                        }
                        Far::NoDecrease => {
                            // Minimiser of the quadratic through phi(lo),
                            // phi'(lo) and phi(far), in the first half.
                            let q = -dlo * w * w / (2.0 * (end.phi - philo - dlo * w));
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
                        if let Some(b) = self.nearest_breakpoint(lo, end.alpha, next) {
                            if (b - next).abs() <= 0.1 * w {
                                next = b;
                            }
                        }
                    }
                    next
                }
            };
        }
        if best_phi < f64::INFINITY {
            Outcome::Accepted {
                alpha: best_alpha,
                phi: best_phi,
                in_best: true,
            }
        } else if timed_out {
            Outcome::TimeUp
        } else {
            Outcome::Failed { all_undefined }
        }
    }
}
