//! The rest of a problem file, checked and turned into the continuous
//! problem's weights, bounds and initial state, and the typed settings of
//! the back-ends and of `simulate`.

use colloc_ipopt::OptionValue;
use serde_json::Value;

use crate::backend::collocation::{check_ipopt_option, CollocationSettings};
use crate::backend::SolverSettings;
use crate::choice::SettingError;
use crate::ocp::{Bounds, Weights};
use crate::simulate::SimulationSettings;

use super::checks::{err, nonnegative};
use super::{ProblemError, ProblemFile, MAX_SUBSTEPS};

/// Largest number of RK4 steps of `colloc simulate` (about a minute).
pub const MAX_SIMULATION_STEPS: usize = 10_000_000;

/// The objective's weights (one per joint where per joint).
pub(super) fn weights(file: &ProblemFile, nj: usize) -> Result<Weights, ProblemError> {
    let o = &file.objective;
    let check = |path: &str, w: &Option<Vec<f64>>| -> Result<Vec<f64>, ProblemError> {
        match w {
            Some(w) => {
                if w.len() != nj {
                    return Err(err(
                        path,
                        format!("expected {nj} weights (one per joint), got {}", w.len()),
                    ));
                }
                for (i, v) in w.iter().enumerate() {
                    nonnegative(&format!("{path}[{i}]"), *v, "weight")?;
                }
                Ok(w.clone())
            }
            None => Ok(vec![0.0; nj]),
        }
    };
    let angle = check("objective.angle_weight", &Some(o.angle_weight.clone()))?;
    let velocity = check("objective.velocity_weight", &o.velocity_weight)?;
    let terminal_angle = check("objective.terminal_angle_weight", &o.terminal_angle_weight)?;
    let terminal_velocity = check(
        "objective.terminal_velocity_weight",
        &o.terminal_velocity_weight,
    )?;
    Ok(Weights {
        angle,
        velocity,
        terminal_angle,
        terminal_velocity,
        energy: nonnegative("objective.energy_weight", o.energy_weight, "weight")?,
        stimulation_rate: nonnegative(
            "objective.stimulation_rate_weight",
            o.stimulation_rate_weight,
            "weight",
        )?,
        acceleration: check("objective.acceleration_weight", &o.acceleration_weight)?,
    })
}

/// The bounds, each [lower, upper] with lower < upper, in their physical domains.
pub(super) fn bounds(file: &ProblemFile) -> Result<Bounds, ProblemError> {
    let b = &file.bounds;
    for (name, v) in [
        ("calcium", b.calcium),
        ("ce_length_norm", b.ce_length_norm),
        ("stimulation", b.stimulation),
        ("velocity_rad_per_s", b.velocity_rad_per_s),
    ] {
        if !(v[0].is_finite() && v[1].is_finite() && v[0] < v[1]) {
            return Err(err(
                format!("bounds.{name}"),
                format!(
                    "expected [lower, upper] with lower < upper, got [{}, {}]",
                    v[0], v[1]
                ),
            ));
        }
    }
    if b.calcium[0] < 0.0 || b.calcium[1] > 1.0 {
        return Err(err(
            "bounds.calcium",
            format!(
                "expected bounds within [0, 1] (calcium is a fraction of its maximum), got [{}, {}]",
                b.calcium[0], b.calcium[1]
            ),
        ));
    }
    if b.stimulation[0] < 0.0 || b.stimulation[1] > 1.0 {
        return Err(err(
            "bounds.stimulation",
            format!(
                "expected bounds within [0, 1], got [{}, {}]",
                b.stimulation[0], b.stimulation[1]
            ),
        ));
    }
    if b.ce_length_norm[0] <= 0.0 {
        return Err(err(
            "bounds.ce_length_norm",
            format!(
                "expected a positive lower bound on the normalized CE length, got {}",
                b.ce_length_norm[0]
            ),
        ));
    }
    Ok(Bounds {
        calcium: b.calcium,
        ce_length_norm: b.ce_length_norm,
        stimulation: b.stimulation,
        velocity: b.velocity_rad_per_s,
    })
}

/// A back-end section's range error at its JSON path.
fn in_section(section: &str, e: SettingError) -> ProblemError {
    err(format!("{section}.{}", e.field), e.message)
}

/// The `solver` section: the chosen back-end and every back-end's settings.
pub(super) fn solver(file: &ProblemFile, bounds: &Bounds) -> Result<SolverSettings, ProblemError> {
    let s = &file.solver;
    let mut ipopt = Vec::new();
    for (k, v) in &s.ipopt {
        let value = match v {
            Value::String(text) => OptionValue::Str(text.clone()),
            Value::Number(n) => OptionValue::from_number(k, n.as_f64().unwrap_or(f64::NAN)),
            _ => {
                return Err(err(
                    format!("solver.ipopt.{k}"),
                    format!("expected a string or a number, got {v}"),
                ))
            }
        };
        check_ipopt_option(k, &value, crate::solution::writers::OUTPUT_FILES)
            .map_err(|m| err(format!("solver.ipopt.{k}"), m.to_string()))?;
        ipopt.push((k.clone(), value));
    }
    if !(s.start_stimulation >= bounds.stimulation[0]
        && s.start_stimulation <= bounds.stimulation[1])
    {
        return Err(err(
            "solver.start_stimulation",
            format!(
                "expected a value within bounds.stimulation, got {}",
                s.start_stimulation
            ),
        ));
    }
    s.static_opt
        .validate()
        .map_err(|e| in_section("solver.static", e))?;
    s.cg.validate().map_err(|e| in_section("solver.cg", e))?;
    Ok(SolverSettings {
        backend: s.name,
        collocation: CollocationSettings {
            scheme: s.scheme,
            muscle_dynamics: s.muscle_dynamics,
            nlp_scaling: s.nlp_scaling,
            start_stimulation: s.start_stimulation,
            start: s.start,
            ipopt,
            ipopt_output_dir: None,
        },
        static_opt: s.static_opt.clone(),
        shooting: s.cg.clone(),
        warm_start_file: s.warm_start.clone(),
    })
}

/// The `simulation` section.
pub(super) fn simulation(
    file: &ProblemFile,
    bounds: &Bounds,
) -> Result<SimulationSettings, ProblemError> {
    let sim = &file.simulation;
    if sim.substeps == 0 || sim.substeps > MAX_SUBSTEPS {
        return Err(err(
            "simulation.substeps",
            format!(
                "expected 1 to {MAX_SUBSTEPS} substeps, got {}",
                sim.substeps
            ),
        ));
    }
    let steps = (file.grid.nodes.saturating_sub(1) as u128) * sim.substeps as u128;
    if steps > MAX_SIMULATION_STEPS as u128 {
        return Err(err(
            "simulation.substeps",
            format!(
                "expected at most {MAX_SIMULATION_STEPS} RK4 steps in all ((grid.nodes - 1) x substeps), got {steps}"
            ),
        ));
    }
    if !(sim.calcium >= bounds.calcium[0] && sim.calcium <= bounds.calcium[1]) {
        return Err(err(
            "simulation.calcium",
            format!(
                "expected a value within bounds.calcium, got {}",
                sim.calcium
            ),
        ));
    }
    Ok(sim.clone())
}
