//! The problem file's `initial_state`: each muscle's calcium and CE length
//! at t0 given, derived (the isometric equilibrium, or the state static
//! optimization's forces imply), or free at a cost.

use serde_json::Value;

use crate::backend::static_opt::{self, StaticSettings};
use crate::model::geometry::PathState;
use crate::ocp::{Bounds, Grid, InitialState, Ocp};

use super::checks::err;
use super::{InitialStateSpec, ProblemError, ProblemFile};

/// One value per muscle from null, a number (all muscles) or an array.
fn per_muscle(
    path: &str,
    v: &Value,
    nm: usize,
    lim: [f64; 2],
    bound: &str,
) -> Result<Option<Vec<f64>>, ProblemError> {
    let check = |p: String, x: f64| -> Result<f64, ProblemError> {
        if x.is_finite() && x >= lim[0] && x <= lim[1] {
            Ok(x)
        } else {
            Err(err(
                p,
                format!(
                    "expected a value within bounds.{bound} [{}, {}], got {x}",
                    lim[0], lim[1]
                ),
            ))
        }
    };
    match v {
        Value::Null => Ok(None),
        Value::Number(n) => Ok(Some(vec![
            check(
                path.to_string(),
                n.as_f64().unwrap_or(f64::NAN)
            )?;
            nm
        ])),
        Value::Array(items) => {
            if items.len() != nm {
                return Err(err(
                    path,
                    format!("expected {nm} values (one per muscle), got {}", items.len()),
                ));
            }
            items
                .iter()
                .enumerate()
                .map(|(i, x)| match x.as_f64() {
                    Some(x) => check(format!("{path}[{i}]"), x),
                    None => Err(err(
                        format!("{path}[{i}]"),
                        format!("invalid type: {x}, expected a number"),
                    )),
                })
                .collect::<Result<Vec<_>, _>>()
                .map(Some)
        }
        other => Err(err(
            path,
            format!("invalid type: {other}, expected null, a number or an array of {nm} numbers"),
        )),
    }
}

/// The initial state of `ocp` (whose own initial state is not read) as the
/// file asks; `grid` and `static_settings` for `from_static`.
pub(super) fn initial_state(
    file: &ProblemFile,
    ocp: &Ocp,
    grid: &Grid,
    static_settings: &StaticSettings,
    bounds: &Bounds,
) -> Result<InitialState, ProblemError> {
    let init = &file.initial_state;
    let model = &ocp.model;
    let nm = model.layout().muscles;
    let mut calcium = per_muscle(
        "initial_state.calcium",
        &init.calcium,
        nm,
        bounds.calcium,
        "calcium",
    )?;
    let (equilibrium, mut ce_length_norm) = given_ce_length(init, nm, bounds)?;
    if !(init.free_penalty.is_finite() && init.free_penalty >= 0.0) {
        return Err(err(
            "initial_state.free_penalty",
            format!("expected a non-negative weight, got {}", init.free_penalty),
        ));
    }
    let paths = paths_at_start(ocp);
    if init.from_static_subtract_passive && !init.from_static {
        return Err(err(
            "initial_state.from_static_subtract_passive",
            "expected initial_state.from_static true with from_static_subtract_passive true (it says which moments static optimization's initial forces share)",
        ));
    }
    if init.from_static {
        if calcium.is_some() || !init.ce_length_norm.is_null() {
            return Err(err(
                "initial_state.from_static",
                "expected initial_state.calcium and initial_state.ce_length_norm null with from_static true (static optimization gives both)",
            ));
        }
        let mut settings = static_settings.clone();
        settings.subtract_passive |= init.from_static_subtract_passive;
        let (g, e) = state_from_static(ocp, grid, &settings, &paths)?;
        calcium = Some(g);
        ce_length_norm = Some(e);
    } else if equilibrium {
        let Some(g) = &calcium else {
            return Err(err(
                "initial_state.ce_length_norm",
                "\"equilibrium\" needs the calcium it balances: give initial_state.calcium",
            ));
        };
        ce_length_norm = Some(
            (0..nm)
                .map(|k| {
                    model
                        .equilibrium_ce_length(k, paths[k].length, g[k])
                        .clamp(bounds.ce_length_norm[0], bounds.ce_length_norm[1])
                })
                .collect(),
        );
    }
    let free_calcium_cost = free_calcium_cost(ocp, init.free_penalty, calcium.is_some());
    Ok(InitialState {
        calcium,
        ce_length_norm,
        free_calcium_cost,
    })
}

/// The file's `initial_state.ce_length_norm`: whether it asks for the
/// isometric equilibrium (`"equilibrium"`, derived later), else the given
/// lengths (`None`: free).
fn given_ce_length(
    init: &InitialStateSpec,
    nm: usize,
    bounds: &Bounds,
) -> Result<(bool, Option<Vec<f64>>), ProblemError> {
    let equilibrium = init.ce_length_norm.as_str() == Some("equilibrium");
    let lengths = if equilibrium {
        None
    } else if let Some(s) = init.ce_length_norm.as_str() {
        return Err(err(
            "initial_state.ce_length_norm",
            format!("unknown value `{s}`; expected null, \"equilibrium\" or {nm} numbers"),
        ));
    } else {
        per_muscle(
            "initial_state.ce_length_norm",
            &init.ce_length_norm,
            nm,
            bounds.ce_length_norm,
            "ce_length_norm",
        )?
    };
    Ok((equilibrium, lengths))
}

/// Each muscle's path in the reference's pose at t0.
fn paths_at_start(ocp: &Ocp) -> Vec<PathState<f64>> {
    let model = &ocp.model;
    let l = model.layout();
    let mut x = vec![0.0; l.num_states()];
    ocp.reference.state_at(ocp.t0, &mut x);
    let kin = model.linkage.kinematics(&x[..l.joints]);
    model
        .muscles
        .iter()
        .map(|m| m.path.evaluate(&kin))
        .collect()
}

/// The calcium and CE lengths that carry the forces static optimization
/// gives at t0 (on the muscle `paths` there), clamped into the bounds of
/// `ocp` (the problem file's).
fn state_from_static(
    ocp: &Ocp,
    grid: &Grid,
    static_settings: &StaticSettings,
    paths: &[PathState<f64>],
) -> Result<(Vec<f64>, Vec<f64>), ProblemError> {
    let (velocities, forces) = static_opt::velocities_and_forces_at(ocp, grid, static_settings, 0)
        .map_err(|e| {
            err(
                "initial_state.from_static",
                format!("static optimization failed: {e}"),
            )
        })?;
    Ok(static_opt::start::state_carrying(
        ocp,
        paths,
        &velocities,
        &forces,
    ))
}

/// Each muscle's cost per unit of free initial calcium (0 when the calcium
/// is given): `penalty G W_m f_A / b9`, the weighted activation heat of
/// holding that calcium for one excitation time constant (see
/// `InitialState::free_calcium_cost`).
fn free_calcium_cost(ocp: &Ocp, free_penalty: f64, calcium_given: bool) -> Vec<f64> {
    (0..ocp.model.layout().muscles)
        .map(|k| {
            if calcium_given {
                return 0.0;
            }
            let m = &ocp.model.muscles[k].params;
            free_penalty * ocp.weights.energy * m.mass * m.activation_heat_rate / m.excitation_rate
        })
        .collect()
}

/// Gives `ocp`'s reference the accelerations the acceleration-tracking term
/// follows: the measured angles through static optimization's NERD filter
/// (`solver.static`), on the file's grid, the accelerations its inverse
/// dynamics balances (eq. (31)-(32)).
pub(super) fn filtered_acceleration(
    ocp: &mut Ocp,
    grid: &Grid,
    static_settings: &StaticSettings,
) -> Result<(), ProblemError> {
    let path = "objective.acceleration_weight";
    let filter = static_settings
        .design_filter()
        .map_err(|e| err(path, format!("the NERD filter of solver.static: {e}")))?;
    let kin = static_opt::smoothed_kinematics(ocp, grid, &filter)
        .map_err(|e| err(path, format!("filtering the measured angles: {e}")))?;
    let nj = ocp.model.linkage.num_joints();
    let per_joint: Vec<Vec<f64>> = (0..nj)
        .map(|j| kin.accelerations.iter().map(|a| a[j]).collect())
        .collect();
    if let Some((j, _)) = per_joint
        .iter()
        .enumerate()
        .find(|(_, a)| a.iter().any(|x| !x.is_finite()))
    {
        return Err(err(
            path,
            format!("the filtered acceleration of joint {j} is not finite"),
        ));
    }
    ocp.reference
        .set_filtered_acceleration(grid.times(), per_joint);
    Ok(())
}
