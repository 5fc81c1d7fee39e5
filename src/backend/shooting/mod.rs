//! The paper's method (docs/model.md section 8): conjugate-gradient
//! shooting. The stimulation at each node (linear in between) and the free
//! initial muscle states are the variables; the state equations are
//! integrated by Hamming's predictor-corrector ([`tape`]); the objective (1)
//! is Simpson's rule on the grid ([`objective`]); its exact gradient is the
//! discrete adjoint of the integration; Fletcher-Reeves conjugate gradients
//! with projection onto the bounds (`colloc-cg`) improve the controls.

pub mod dynamics;
pub mod objective;
mod report;
pub mod tape;

use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::{
    BackendError, BackendKind, IterationRecord, Observer, Outcome, Produced, Report, Status,
};
use crate::choice::SettingError;
use crate::ocp::{Grid, Ocp};
use objective::ShootingObjective;
pub use report::{CgStatus, Score, ShootingReport};
pub use tape::Integrator;

/// Conjugate-gradient shooting settings (the problem file's `solver.cg`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShootingSettings {
    /// Largest number of conjugate-gradient iterations.
    pub max_iter: usize,
    /// Converged when the projected gradient's largest component is below this.
    pub tol: f64,
    /// Converged when the objective falls by less than this (relative) over
    /// five iterations; 0 disables the test. The default 1e-5 ends the
    /// flagship within 0.4 % of what 1800 s reach (README).
    pub objective_tol: f64,
    /// Wall-clock limit, s.
    pub time_limit_s: f64,
    /// Integration steps per grid interval; null (the default): enough for
    /// the integrator to be stable on the stiffest CE dynamics the model
    /// has ([`dynamics::stiffness_bound`]; see problems/README.md).
    pub substeps: Option<usize>,
    pub integrator: Integrator,
    /// Constant stimulation of the start; the free initial calcium starts
    /// there too, the free CE lengths at the isometric equilibrium.
    pub start_stimulation: f64,
    /// Steepest-descent restart period (default: the number of variables).
    pub restart_every: Option<usize>,
    /// Restart along the steepest descent whenever the set of stimulations
    /// held at a bound changes. Off by default: on the flagship most
    /// muscles sit at zero stimulation somewhere and the set changes at
    /// almost every iteration (1266 restarts in 1530 iterations), which
    /// turns conjugate gradients into steepest descent (0.613 after 300
    /// iterations against 0.401 without these restarts; see README).
    pub restart_on_active_set: bool,
}

impl Default for ShootingSettings {
    fn default() -> Self {
        ShootingSettings {
            max_iter: 3000,
            tol: 1e-6,
            objective_tol: 1e-5,
            time_limit_s: 1800.0,
            substeps: None,
            integrator: Integrator::Hamming,
            start_stimulation: 0.02,
            restart_every: None,
            restart_on_active_set: false,
        }
    }
}

impl ShootingSettings {
    /// Checks the ranges; the error names the field.
    pub fn validate(&self) -> Result<(), SettingError> {
        if self.max_iter == 0 {
            return Err(SettingError::new(
                "max_iter",
                "expected at least 1 iteration",
            ));
        }
        if !(self.tol.is_finite() && self.tol > 0.0) {
            return Err(SettingError::new(
                "tol",
                format!("expected a positive tolerance, got {}", self.tol),
            ));
        }
        if !(self.objective_tol.is_finite() && self.objective_tol >= 0.0) {
            return Err(SettingError::new(
                "objective_tol",
                format!(
                    "expected a non-negative tolerance, got {}",
                    self.objective_tol
                ),
            ));
        }
        if self.time_limit_s.is_nan() || self.time_limit_s <= 0.0 {
            return Err(SettingError::new(
                "time_limit_s",
                format!("expected a positive time in s, got {}", self.time_limit_s),
            ));
        }
        if let Some(m) = self.substeps {
            if m == 0 || m > 100_000 {
                return Err(SettingError::new(
                    "substeps",
                    format!("expected 1 to 100000 steps per interval, got {m}"),
                ));
            }
        }
        if !(0.0..=1.0).contains(&self.start_stimulation) {
            return Err(SettingError::new(
                "start_stimulation",
                format!("expected a value in [0, 1], got {}", self.start_stimulation),
            ));
        }
        if self.restart_every == Some(0) {
            return Err(SettingError::new(
                "restart_every",
                "expected at least 1 iteration",
            ));
        }
        Ok(())
    }

    fn cg_settings(&self) -> Result<colloc_cg::Settings, BackendError> {
        let mut b = colloc_cg::Settings::builder()
            .max_iter(self.max_iter)
            .gradient_tol(self.tol)
            .gradient_tol_rel(0.0)
            .objective_tol(self.objective_tol)
            .time_limit(self.time_limit_s)
            .restart_on_active_set(self.restart_on_active_set);
        b = match self.restart_every {
            Some(n) => b.restart_every(n),
            None => b.restart_every_dimension(),
        };
        b.build().map_err(BackendError::CgSettings)
    }
}

/// Largest |h lambda| each integrator is run at on the stiffest decay rate:
/// Hamming's method is stable on the negative real axis to about 0.85,
/// classical Runge-Kutta to 2.78 (both measured on y' = lambda y); half of
/// that leaves a margin for the coupling the diagonal bound leaves out.
fn stable_h_lambda(method: Integrator) -> f64 {
    match method {
        Integrator::Hamming => 0.45,
        Integrator::Rk4 => 1.4,
    }
}

/// The substeps of a run: the settings', or enough for stability.
pub fn substeps(ocp: &Ocp, grid: &Grid, settings: &ShootingSettings) -> usize {
    settings.substeps.unwrap_or_else(|| {
        let lambda = dynamics::stiffness_bound(ocp, &grid.times());
        let m = (grid.step() * lambda / stable_h_lambda(settings.integrator)).ceil();
        (m as usize).clamp(1, 100_000)
    })
}

/// Where a shooting run starts: node stimulations and the initial state.
#[derive(Debug, Clone)]
pub struct ShootingStart {
    pub controls: Vec<Vec<f64>>,
    pub initial_state: Vec<f64>,
}

impl ShootingStart {
    /// The node stimulations and initial state of a previous dynamic
    /// solution (any back-end's), interpolated onto `grid`; the problem's
    /// own values where it has none (or the problem fixes them).
    pub fn from_warm(ocp: &Ocp, grid: &Grid, w: &super::WarmStart) -> Self {
        use crate::ocp::trajectory::interpolate;
        let l = ocp.model.layout();
        let time = grid.times();
        let tr = &w.trajectory;
        let ok = tr.len() >= 2;
        let controls = time
            .iter()
            .map(|&t| {
                (0..l.muscles)
                    .map(|k| {
                        let v = if ok {
                            interpolate(&tr.time, &tr.control_series(k), t)
                        } else {
                            f64::NAN
                        };
                        if v.is_finite() {
                            v.clamp(ocp.bounds.stimulation[0], ocp.bounds.stimulation[1])
                        } else {
                            0.0
                        }
                    })
                    .collect()
            })
            .collect();
        let mut initial_state = ocp.initial_state(0.0);
        if ok {
            for k in 0..l.muscles {
                let free = [
                    (l.calcium(k), ocp.initial.fixed_calcium(k).is_none()),
                    (l.ce_length(k), ocp.initial.fixed_ce_length(k).is_none()),
                ];
                for (i, is_free) in free {
                    let v = interpolate(&tr.time, &tr.state_series(i), time[0]);
                    if is_free && v.is_finite() {
                        initial_state[i] = v;
                    }
                }
            }
        }
        ShootingStart {
            controls,
            initial_state,
        }
    }
}

/// The cost-and-gradient interface the optimizer sees.
struct Adapter<'o, 'a>(&'o mut ShootingObjective<'a>);

impl colloc_cg::Problem for Adapter<'_, '_> {
    fn dimension(&self) -> usize {
        self.0.dimension()
    }
    fn bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
        self.0.bounds(lo, hi)
    }
    fn cost_gradient(&mut self, x: &[f64], grad: &mut [f64]) -> Option<f64> {
        self.0.evaluate(x, Some(grad)).map(|p| p.total)
    }
}

/// Conjugate-gradient shooting of `ocp` on `grid`, from a constant
/// stimulation or from `start`.
pub fn solve(
    ocp: &Ocp,
    grid: &Grid,
    settings: &ShootingSettings,
    start: Option<&ShootingStart>,
    observer: &mut dyn Observer,
) -> Result<Outcome, BackendError> {
    if grid.nodes < 3 {
        return Err(BackendError::TooFewNodes(grid.nodes));
    }
    let started = Instant::now();
    let cg = settings.cg_settings()?;
    let substeps = substeps(ocp, grid, settings);
    let mut obj = ShootingObjective::new(
        ocp,
        grid.times(),
        substeps,
        settings.integrator,
        settings.start_stimulation,
    );
    let p0 = match start {
        Some(s) => obj.pack(&s.controls, &s.initial_state),
        None => obj.constant_start(settings.start_stimulation),
    };
    let mut watch =
        |p: &colloc_cg::Progress| observer.iteration(BackendKind::Cg.name(), &record_of(p));
    let result = colloc_cg::minimize_with_observer(&mut Adapter(&mut obj), &p0, &cg, &mut watch)
        .map_err(BackendError::Cg)?;
    // CG only returns points it could evaluate; this fails only when the
    // start itself cannot be integrated (too few substeps, a start the
    // model cannot follow): nothing to report but why.
    let traj = obj.trajectory(&result.x).map_err(|e| {
        BackendError::Integration(format!(
            "solver.cg: the state equations cannot be integrated from the start ({e}) with {substeps} {} steps per interval; give more solver.cg.substeps (null chooses them for stability) or another start",
            settings.integrator.name()
        ))
    })?;
    let simpson = obj.evaluate(&result.x, None);
    let trapezoid = Some(ocp.objective_on_nodes(&traj));
    let status = match result.status {
        s if s.is_converged() => Status::Solved,
        colloc_cg::Status::StoppedByObserver => Status::Interrupted,
        _ => Status::Failed,
    };
    let message = format!(
        "conjugate gradients (Fletcher-Reeves): {} after {} iterations, {} objective-and-gradient evaluations; \
         largest projected gradient {:.3e}; {} with {} steps per interval",
        result.status,
        result.iterations,
        result.evaluations,
        result.pg_norm,
        settings.integrator,
        substeps
    );
    let report =
        report::shooting_report(settings, substeps, grid, &result, &obj, simpson, trapezoid);
    let history = result.history.iter().map(record_of).collect();
    Ok(Outcome {
        backend: BackendKind::Cg.name().to_string(),
        status,
        message,
        scheme: None,
        produced: Produced::Trajectory(traj),
        objective: simpson,
        iterations: result.iterations,
        solve_time_s: started.elapsed().as_secs_f64(),
        history,
        report: Report::Shooting(Box::new(report)),
    })
}

fn record_of(p: &colloc_cg::Progress) -> IterationRecord {
    IterationRecord {
        iter: p.iteration,
        objective: p.objective,
        inf_pr: 0.0,
        inf_du: p.pg_norm,
        time_s: p.seconds,
        mu: None,
        step_norm: Some(p.step),
        alpha_pr: None,
        evaluations: Some(p.evaluations),
        restart: Some(p.restarted()),
    }
}
