//! The `cg` section of `solution.json`: how the shooting back-end ran.

use serde::{Deserialize, Serialize};

use super::objective::ShootingObjective;
use super::{Integrator, ShootingSettings};
use crate::ocp::{Grid, ObjectiveParts};

/// The parts of an objective, or null where it could not be computed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Score {
    pub total: Option<f64>,
    pub tracking: Option<f64>,
    pub terminal: Option<f64>,
    pub energy: Option<f64>,
    pub stimulation_rate: Option<f64>,
    pub initial_state: Option<f64>,
}

impl From<Option<ObjectiveParts>> for Score {
    fn from(p: Option<ObjectiveParts>) -> Self {
        Score {
            total: p.map(|p| p.total),
            tracking: p.map(|p| p.tracking),
            terminal: p.map(|p| p.terminal),
            energy: p.map(|p| p.energy),
            stimulation_rate: p.map(|p| p.stimulation_rate),
            initial_state: p.map(|p| p.initial_state),
        }
    }
}

/// The optimizer's own status (`colloc_cg::Status`) as `solution.json`
/// names it (`colloc_cg::Status::name`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CgStatus {
    ConvergedGradient,
    ConvergedObjective,
    IterationLimit,
    TimeLimit,
    StoppedByObserver,
    LineSearchFailed,
    EvaluationFailed,
}

impl CgStatus {
    /// The name `solution.json` gives it (`colloc_cg::Status::name`).
    pub fn as_str(&self) -> &'static str {
        match self {
            CgStatus::ConvergedGradient => "converged_gradient",
            CgStatus::ConvergedObjective => "converged_objective",
            CgStatus::IterationLimit => "iteration_limit",
            CgStatus::TimeLimit => "time_limit",
            CgStatus::StoppedByObserver => "stopped_by_observer",
            CgStatus::LineSearchFailed => "line_search_failed",
            CgStatus::EvaluationFailed => "evaluation_failed",
        }
    }
}

impl From<colloc_cg::Status> for CgStatus {
    fn from(s: colloc_cg::Status) -> Self {
        use colloc_cg::Status as S;
        match s {
            S::ConvergedGradient => CgStatus::ConvergedGradient,
            S::ConvergedObjective => CgStatus::ConvergedObjective,
            S::IterationLimit => CgStatus::IterationLimit,
            S::TimeLimit => CgStatus::TimeLimit,
            S::StoppedByObserver => CgStatus::StoppedByObserver,
            S::LineSearchFailed => CgStatus::LineSearchFailed,
            S::EvaluationFailed => CgStatus::EvaluationFailed,
        }
    }
}

/// The `cg` section of `solution.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShootingReport {
    /// The optimizer's own status, `colloc_cg::Status::name`:
    /// `converged_gradient`, `converged_objective`, `iteration_limit`,
    /// `time_limit`, `stopped_by_observer`, `line_search_failed` or
    /// `evaluation_failed`.
    pub status: CgStatus,
    pub integrator: Integrator,
    pub substeps: usize,
    /// Integration step, s.
    pub step_s: f64,
    /// Objective-and-gradient evaluations of the optimizer.
    pub evaluations: usize,
    /// Model evaluations (integration and scoring, gradients included).
    pub model_evaluations: usize,
    /// Largest component of the projected gradient at the end (NaN, null,
    /// if the start could not be evaluated).
    #[serde(with = "crate::json::nullable::number")]
    pub projected_gradient: f64,
    /// Number of decision variables: node stimulations and free initial states.
    pub variables: usize,
    /// The objective as the shooting method scores it (Simpson's rule).
    pub objective_simpson: Score,
    /// The same trajectory scored by the trapezoidal rule on the nodes, as
    /// trapezoidal collocation scores its objective.
    pub objective_trapezoid: Score,
    pub seconds: f64,
}

pub(super) fn shooting_report(
    settings: &ShootingSettings,
    substeps: usize,
    grid: &Grid,
    result: &colloc_cg::CgSolution,
    obj: &ShootingObjective,
    simpson: Option<ObjectiveParts>,
    trapezoid: Option<ObjectiveParts>,
) -> ShootingReport {
    ShootingReport {
        status: result.status.into(),
        integrator: settings.integrator,
        substeps,
        step_s: grid.step() / substeps as f64,
        evaluations: result.evaluations,
        model_evaluations: obj.evaluations,
        projected_gradient: result.pg_norm,
        variables: obj.dimension(),
        objective_simpson: Score::from(simpson),
        objective_trapezoid: Score::from(trapezoid),
        seconds: result.seconds,
    }
}

#[cfg(test)]
mod tests {
    use super::CgStatus;
    use colloc_cg::Status as S;

    #[test]
    fn cg_status_names_are_the_optimizers() {
        for s in [
            S::ConvergedGradient,
            S::ConvergedObjective,
            S::IterationLimit,
            S::TimeLimit,
            S::StoppedByObserver,
            S::LineSearchFailed,
            S::EvaluationFailed,
        ] {
            let c = CgStatus::from(s);
            assert_eq!(c.as_str(), s.name());
            let json = serde_json::to_value(c).unwrap();
            assert_eq!(json, serde_json::json!(s.name()));
            assert_eq!(serde_json::from_value::<CgStatus>(json).unwrap(), c);
        }
    }
}
