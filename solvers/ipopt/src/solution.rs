//! What a solve hands back.

use colloc_nlp::{EvalTimes, Iterate};

use crate::status::SolveStatus;

/// The outcome of an Ipopt run that got as far as iterating (or trying to).
/// Also returned for a failed run: check [`SolveStatus::is_success`].
///
/// A run stopped on request (the observer returned false, or the stop flag
/// of [`crate::Solver::stop_flag`] was set) has status `User_Requested_Stop`
/// and is `finalized`: `x` and the multipliers are the iterate it stopped at,
/// so it can be kept as an interrupted result or used as a [`crate::Start`].
#[derive(Debug, Clone)]
pub struct IpoptSolution {
    pub status: SolveStatus,
    /// Final (or last) primal point.
    pub x: Vec<f64>,
    /// Constraint multipliers.
    pub lambda: Vec<f64>,
    /// Lower-bound multipliers.
    pub z_lower: Vec<f64>,
    /// Upper-bound multipliers.
    pub z_upper: Vec<f64>,
    /// Constraint values at `x`.
    pub g: Vec<f64>,
    /// Objective at `x` (unscaled).
    pub objective: f64,
    /// Iteration count of the last iterate Ipopt reported (0 if none).
    pub iterations: usize,
    /// Every iterate Ipopt reported, in order (restoration-phase ones included).
    pub history: Vec<Iterate>,
    /// Wall time of the Ipopt run (lock wait and set-up excluded).
    pub solve_time_s: f64,
    /// Time and calls in each evaluation callback.
    pub eval_times: EvalTimes,
    /// Primal infeasibility of the last reported iterate (NaN if none).
    pub final_inf_pr: f64,
    /// Dual infeasibility of the last reported iterate (NaN if none).
    pub final_inf_du: f64,
    /// The message of a panic in the NLP's code or the observer, which stopped
    /// the solve (the status is then a failure, usually `User_Requested_Stop`).
    pub callback_panic: Option<String>,
    /// True if Ipopt handed back a final point. When false (a run that ended
    /// in an exception), `x` is the last point Ipopt evaluated, `objective`
    /// and `g` the last values computed, and the multipliers are zero.
    pub finalized: bool,
}
