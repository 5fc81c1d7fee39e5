//! The result of one solve: status, solution, Clarabel's statistics.

/// Outcome of one solve.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Status {
    /// Optimal to the solver tolerances (or polished, see the crate
    /// documentation).
    Solved,
    /// No `x` satisfies `R x = t`, `0 <= x <= u`. The solution and objective
    /// are NaN.
    Infeasible,
    /// Clarabel stopped otherwise; the payload is its status name (e.g.
    /// `"AlmostSolved"`, `"MaxIterations"`, `"NumericalError"`). The solution
    /// and objective hold the last iterate (clamped to `x >= 0`).
    Failed(String),
}

/// Result of [`Solver::solve`](crate::Solver::solve).
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The minimiser `x` (in the caller's units), `>= 0`.
    pub x: Vec<f64>,
    /// `||x ./ a||_p` of the returned `x`.
    pub objective: f64,
    /// Solve outcome.
    pub status: Status,
    /// Clarabel interior-point iterations (0 if Clarabel was not needed).
    pub iterations: u32,
    /// Clarabel's solve time (s).
    pub solve_time_s: f64,
    /// Clarabel's primal residual (of the scaled problem).
    pub primal_residual: f64,
    /// Clarabel's dual residual (of the scaled problem).
    pub dual_residual: f64,
    /// `max_j |(R x - t)_j|` of the returned `x`, in the units of `t`.
    pub equality_residual: f64,
    /// Whether the dual-Newton polish was applied; `false` means `x` is
    /// Clarabel's own (or trivially zero).
    pub polished: bool,
}

/// Clarabel's statistics of one solve.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct ConeStats {
    pub iterations: u32,
    pub solve_time_s: f64,
    pub primal_residual: f64,
    pub dual_residual: f64,
}

impl Solution {
    /// The infeasible result for `n` variables.
    pub(crate) fn infeasible(n: usize, iterations: u32, solve_time_s: f64) -> Self {
        Self {
            x: vec![f64::NAN; n],
            objective: f64::NAN,
            status: Status::Infeasible,
            iterations,
            solve_time_s,
            primal_residual: f64::NAN,
            dual_residual: f64::NAN,
            equality_residual: f64::NAN,
            polished: false,
        }
    }
}
