//! The solver: validation, row reduction and scaling, Clarabel, polish,
//! and the result in the caller's units.

use clarabel::solver::SolverStatus;

use crate::cone;
use crate::error::Error;
use crate::matrix::Matrix;
use crate::polish::SmoothProblem;
use crate::problem::{validate, WeightedPNorm};
use crate::scaling::{reduce, Reduction};
use crate::settings::Settings;
use crate::solution::{ConeStats, Solution, Status};

/// Minimises `||x ./ a||_p` subject to `R x = t`, `0 <= x (<= u)` for a
/// fixed norm and settings, one problem per call (see the crate
/// documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Solver {
    norm: WeightedPNorm,
    settings: Settings,
}

impl Solver {
    /// A solver for `norm`; checks the settings.
    pub fn new(norm: WeightedPNorm, settings: Settings) -> Result<Self, Error> {
        settings.validate()?;
        Ok(Self { norm, settings })
    }

    /// The objective's norm.
    pub fn norm(&self) -> &WeightedPNorm {
        &self.norm
    }

    /// The settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Minimises `||x ./ a||_p` subject to `R x = t`, `x >= 0`. `r` is
    /// `m x n` (`n` = the number of weights), `t` has `m` entries.
    pub fn solve(&self, r: &Matrix<'_>, t: &[f64]) -> Result<Solution, Error> {
        self.solve_inner(r, t, None)
    }

    /// [`solve`](Self::solve) with upper bounds `x <= upper` (`+inf` for a
    /// variable without one).
    pub fn solve_bounded(
        &self,
        r: &Matrix<'_>,
        t: &[f64],
        upper: &[f64],
    ) -> Result<Solution, Error> {
        self.solve_inner(r, t, Some(upper))
    }

    fn solve_inner(
        &self,
        r: &Matrix<'_>,
        t: &[f64],
        upper: Option<&[f64]>,
    ) -> Result<Solution, Error> {
        let n = self.norm.len();
        let weights = self.norm.weights();
        let p = self.norm.exponent();
        validate(n, r, t, upper)?;
        let scaled = match reduce(r, t, weights, upper, &self.settings) {
            Reduction::Infeasible => return Ok(Solution::infeasible(n, 0, 0.0)),
            Reduction::Zero => {
                return Ok(self.finish(r, t, vec![0.0; n], Status::Solved, None, false));
            }
            Reduction::Scaled(s) => s,
        };
        let sol = cone::solve(&scaled, weights, p, &self.settings)?;
        let mut status = match sol.status {
            SolverStatus::Solved => Status::Solved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                return Ok(Solution::infeasible(
                    n,
                    sol.stats.iterations,
                    sol.stats.solve_time_s,
                ));
            }
            other => Status::Failed(other.to_string()),
        };
        let mut x: Vec<f64> = sol.primal[..n].iter().map(|f| f.max(0.0)).collect();
        if let Some(u) = &scaled.upper {
            for (xi, ui) in x.iter_mut().zip(u) {
                *xi = xi.min(*ui);
            }
        }
        let mut polished = false;
        let almost = sol.status == SolverStatus::AlmostSolved;
        if self.settings.polish.enabled && (status == Status::Solved || almost) {
            let smooth = SmoothProblem::new(&scaled, weights, p);
            // Clarabel's equality duals z give the sensitivity of its optimal
            // value s to the right-hand side, -z; the smooth problem's
            // objective is s^p, so its multipliers are mu = -p s^(p-1) z.
            let factor = -p * sol.norm().powf(p - 1.0);
            let mu0: Vec<f64> = sol.dual[..scaled.rows()]
                .iter()
                .map(|z| factor * z)
                .collect();
            if let Some(polished_x) =
                smooth.polish(&mu0, smooth.objective(&x), &self.settings.polish)
            {
                x = polished_x;
                polished = true;
                // The polished point satisfies the optimality conditions by
                // construction (x = x(mu), R x = t): an AlmostSolved iterate
                // that polishes is solved.
                status = Status::Solved;
            }
        }
        for xi in x.iter_mut() {
            *xi *= scaled.x_scale;
        }
        if let Some(u) = upper {
            // Undo the rounding of the scaling: a variable on its bound is
            // returned exactly at it.
            for (xi, ui) in x.iter_mut().zip(u) {
                *xi = xi.min(*ui);
            }
        }
        Ok(self.finish(r, t, x, status, Some(sol.stats), polished))
    }

    /// The solution with its objective and equality residual.
    fn finish(
        &self,
        r: &Matrix<'_>,
        t: &[f64],
        x: Vec<f64>,
        status: Status,
        stats: Option<ConeStats>,
        polished: bool,
    ) -> Solution {
        let equality_residual = t
            .iter()
            .enumerate()
            .map(|(j, tj)| {
                let produced: f64 = x.iter().enumerate().map(|(i, xi)| r.get(j, i) * xi).sum();
                (produced - tj).abs()
            })
            .fold(0.0, f64::max);
        let stats = stats.unwrap_or_default();
        Solution {
            objective: self.norm.value(&x),
            x,
            status,
            iterations: stats.iterations,
            solve_time_s: stats.solve_time_s,
            primal_residual: stats.primal_residual,
            dual_residual: stats.dual_residual,
            equality_residual,
            polished,
        }
    }
}
