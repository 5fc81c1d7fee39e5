//! What the collocation back-end reports beside the solution: Ipopt's
//! status and statistics, the NLP's size, the time in each of colloc's
//! evaluations, the KKT residuals at the returned point, and the options.

use serde::{Deserialize, Serialize};

/// Unscaled KKT residuals at the returned point; NaN (null in
/// `solution.json`) where the model cannot be evaluated there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KktResiduals {
    #[serde(with = "crate::json::nullable::number")]
    pub stationarity: f64,
    #[serde(with = "crate::json::nullable::number")]
    pub complementarity: f64,
    #[serde(with = "crate::json::nullable::number")]
    pub primal: f64,
    pub note: String,
}

/// Seconds (or calls) per evaluation callback.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PerEvaluation<T> {
    pub objective: T,
    pub gradient: T,
    pub constraints: T,
    pub jacobian: T,
    pub hessian: T,
}

/// [`PerEvaluation`] seconds with their total.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EvaluationTimes {
    #[serde(flatten)]
    pub each: PerEvaluation<f64>,
    pub total: f64,
}

impl EvaluationTimes {
    /// Seconds of the evaluation named `kind` (`objective`, ..., `total`).
    pub fn get(&self, kind: &str) -> f64 {
        match kind {
            "objective" => self.each.objective,
            "gradient" => self.each.gradient,
            "constraints" => self.each.constraints,
            "jacobian" => self.each.jacobian,
            "hessian" => self.each.hessian,
            _ => self.total,
        }
    }
}

/// The `ipopt` section of `solution.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IpoptReport {
    /// Ipopt's status name, e.g. `Solve_Succeeded`.
    pub status: String,
    pub status_code: i32,
    /// Infeasibilities of Ipopt's last iterate (NaN, null, if there is none).
    #[serde(with = "crate::json::nullable::number")]
    pub final_inf_pr: f64,
    #[serde(with = "crate::json::nullable::number")]
    pub final_inf_du: f64,
    pub kkt: KktResiduals,
    /// NaN (null) where the constraints cannot be evaluated.
    #[serde(with = "crate::json::nullable::number")]
    pub max_defect: f64,
    pub max_defect_note: String,
    pub num_variables: usize,
    pub num_constraints: usize,
    pub jacobian_nonzeros: usize,
    pub hessian_nonzeros: usize,
    /// The whole run: transcription set-up, Ipopt, and scoring.
    pub wall_time_s: f64,
    /// Of it, the set-up before Ipopt starts: the transcription (sizes,
    /// sparsity structures, scaling, start point) and a warm start's
    /// mapping onto the grid.
    #[serde(default)]
    pub setup_time_s: f64,
    pub evaluation_time_s: EvaluationTimes,
    pub evaluation_calls: PerEvaluation<usize>,
    /// Share of Ipopt's solve time spent in colloc's evaluations.
    pub evaluation_share: f64,
    /// The options Ipopt ran with (wrapper defaults, colloc's, the file's,
    /// the command line's, a warm start's).
    pub options: serde_json::Map<String, serde_json::Value>,
    /// How the run was started from a previous solution, if it was:
    /// `primal` or `primal and multipliers`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warm_start: Option<String>,
    /// The solve this run started from (a Hermite-Simpson run's
    /// trapezoidal start), if there was one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_stage: Option<StartStage>,
    /// The NLP's final point and multipliers, for warm starts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<super::NlpPoint>,
}

/// The first solve of a staged run (`solver.start: trapezoidal`): the
/// trapezoidal NLP on the same grid whose point and multipliers start the
/// Hermite-Simpson solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartStage {
    pub scheme: String,
    /// Ipopt's status name.
    pub status: String,
    pub iterations: usize,
    /// Its objective (eq. 1 on its own grid), if it could be scored.
    pub objective: Option<f64>,
    /// The first solve's whole time, set-up and scoring included.
    pub wall_time_s: f64,
}
