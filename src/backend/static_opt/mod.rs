//! Static optimization, the paper's comparison method (docs/model.md
//! section 7): NERD-differentiated measured angles, inverse dynamics
//! (31)-(32) with the model's own linkage, then Crowninshield-Brand force
//! sharing (34)-(35) at each instant, solved exactly as a cone program.

pub mod kinematics;
pub mod nerd;
mod report;
mod settings;
pub mod start;

use std::time::Instant;

use super::{BackendKind, Outcome, Produced, Report, Status};
use crate::model::frames::MAX_JOINTS;
use crate::model::Model;
use crate::ocp::{Grid, Ocp};
use colloc_force_sharing::{
    Error as SharingError, Matrix, Settings, Solution as SharingSolution, Solver,
    Status as SharingStatus, WeightedPNorm,
};
pub use kinematics::{
    end_affected_nodes, reintegration_deviation, smoothed_kinematics, Kinematics,
};
use nerd::{NerdError, NerdFilter};
pub use report::{FailedInstant, FilterReport, StaticReport, TimePerInstant};
pub use settings::{default_normalisation, StaticSettings};

/// Inverse-dynamics-based result of static optimization, per node.
#[derive(Debug, Clone, Default)]
pub struct StaticResult {
    /// Node times, s.
    pub time: Vec<f64>,
    pub angles: Vec<Vec<f64>>,
    pub velocities: Vec<Vec<f64>>,
    pub accelerations: Vec<Vec<f64>>,
    /// Muscle forces [node][muscle], N.
    pub forces: Vec<Vec<f64>>,
    /// Inverse-dynamics joint moments [node][joint], N m.
    pub moments: Vec<Vec<f64>>,
    /// Whether the force-sharing problem at each node was solved.
    pub solved: Vec<bool>,
}

/// Why static optimization could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StaticError {
    #[error("grid: static optimization needs at least 2 nodes")]
    TooFewNodes,
    #[error("solver.static: {0}")]
    Filter(#[from] NerdError),
    #[error("solver.static: {0}")]
    Sharing(#[from] SharingError),
    #[error("force sharing at t = {t:.4} s: {source}")]
    Instant { t: f64, source: SharingError },
    #[error("force sharing at t = {t:.4} s: {why}")]
    Unsolved { t: f64, why: String },
}

/// What the per-instant loop gathers besides the result.
#[derive(Debug, Default)]
struct Tally {
    infeasible: Vec<usize>,
    failed: Vec<(usize, String)>,
    instant_times: Vec<f64>,
    criterion: Vec<Option<f64>>,
    iterations: usize,
    polished: usize,
    worst_residual: f64,
    worst_relative: f64,
}

/// Static optimization of `ocp`'s reference on `grid`.
pub fn solve(ocp: &Ocp, grid: &Grid, spec: &StaticSettings) -> Result<Outcome, StaticError> {
    let started = Instant::now();
    let model = &ocp.model;
    let Prepared {
        filter,
        time,
        kin,
        sharing,
    } = prepare(ocp, grid, spec)?;
    let dt = time[1] - time[0];
    let (result, tally) = share_forces(model, &time, &kin, &sharing, spec)?;
    let deviation = reintegration_deviation(&time, &kin);
    let joints = ocp.joint_names();
    let all_ok = tally.infeasible.is_empty() && tally.failed.is_empty();
    let message = message(&time, &result, &tally, &filter, spec, joints, &deviation);
    let report =
        report::static_report(&tally, &filter, spec, joints, &deviation, &kin, dt, &result);
    Ok(Outcome {
        backend: BackendKind::Static.name().to_string(),
        status: if all_ok {
            Status::Solved
        } else {
            Status::Failed
        },
        message,
        scheme: None,
        produced: Produced::Static(result),
        objective: None,
        iterations: tally.iterations,
        solve_time_s: started.elapsed().as_secs_f64(),
        history: Vec::new(),
        report: Report::Static(Box::new(report)),
    })
}

/// The velocities (rad/s) and muscle forces (N) static optimization of
/// `ocp`'s reference on `grid` gives at node `i` alone, as [`solve`] gives
/// them there: the kinematics filtered over the whole grid, then inverse
/// dynamics and force sharing at that node only. An error if the sharing
/// there has no solution or does not converge ([`StaticError::Unsolved`]);
/// `i` must be a node of `grid` (it panics otherwise).
pub fn velocities_and_forces_at(
    ocp: &Ocp,
    grid: &Grid,
    spec: &StaticSettings,
    i: usize,
) -> Result<(Vec<f64>, Vec<f64>), StaticError> {
    let Prepared {
        time, kin, sharing, ..
    } = prepare(ocp, grid, spec)?;
    assert!(i < time.len(), "node {i} of a {}-node grid", time.len());
    let mut arms = Vec::new();
    let shared = share_at(&ocp.model, time[i], &kin, i, &sharing, spec, &mut arms)?;
    match &shared.solution.status {
        SharingStatus::Solved => {}
        SharingStatus::Infeasible => {
            return Err(StaticError::Unsolved {
                t: time[i],
                why: "the muscles cannot produce the inverse-dynamics moments with forces >= 0"
                    .into(),
            })
        }
        SharingStatus::Failed(name) => {
            return Err(StaticError::Unsolved {
                t: time[i],
                why: format!("Clarabel did not converge ({name})"),
            })
        }
    }
    Ok((kin.velocities[i].clone(), finite_forces(&shared.solution.x)))
}

/// What the force sharing at every instant starts from.
struct Prepared {
    filter: NerdFilter,
    /// Node times, s.
    time: Vec<f64>,
    /// The measured angles filtered and differentiated over the whole grid.
    kin: Kinematics,
    sharing: Solver,
}

/// The filter, the grid's times (at least 2), the filtered kinematics and
/// the force-sharing solver: minimise ||f ./ A||_p subject to R f = T,
/// f >= 0, with R the joints x muscles moment arms and T the joint moments.
fn prepare(ocp: &Ocp, grid: &Grid, spec: &StaticSettings) -> Result<Prepared, StaticError> {
    let filter = spec.design_filter()?;
    let time = grid.times();
    if time.len() < 2 {
        return Err(StaticError::TooFewNodes);
    }
    let kin = smoothed_kinematics(ocp, grid, &filter)?;
    let areas: Vec<f64> = ocp
        .model
        .muscles
        .iter()
        .map(|m| m.params.cross_section_area)
        .collect();
    let sharing = Solver::new(
        WeightedPNorm::new(spec.exponent, areas)?,
        Settings::default(),
    )?;
    Ok(Prepared {
        filter,
        time,
        kin,
        sharing,
    })
}

/// Inverse dynamics and force sharing at one node.
struct Shared {
    /// Inverse-dynamics joint moments tau, N m.
    tau: [f64; MAX_JOINTS],
    /// The moments the muscles share: tau, less the passive moments if
    /// `subtract_passive`.
    target: [f64; MAX_JOINTS],
    solution: SharingSolution,
}

/// Inverse dynamics and force sharing at node `i` (time `t`). `arms` is
/// scratch for R.
fn share_at(
    model: &Model,
    t: f64,
    kin: &Kinematics,
    i: usize,
    sharing: &Solver,
    spec: &StaticSettings,
    arms: &mut Vec<f64>,
) -> Result<Shared, StaticError> {
    let nj = model.linkage.num_joints();
    let muscles = model.muscles.len();
    arms.resize(nj * muscles, 0.0); // R, column-major: one column per muscle
    let (q, qd, qdd) = (&kin.angles[i], &kin.velocities[i], &kin.accelerations[i]);
    let tau = model.inverse_dynamics(q, qd, qdd, t);
    let mut target = [0.0; MAX_JOINTS];
    let passive = model.passive_moments(q, qd);
    for j in 0..nj {
        target[j] = tau[j];
        if spec.subtract_passive {
            target[j] -= passive[j].0 + passive[j].1;
        }
    }
    for (k, r) in model.moment_arms(q).iter().enumerate() {
        arms[k * nj..(k + 1) * nj].copy_from_slice(&r[..nj]);
    }
    let s = Matrix::col_major(nj, muscles, arms)
        .and_then(|r| sharing.solve(&r, &target[..nj]))
        .map_err(|source| StaticError::Instant { t, source })?;
    Ok(Shared {
        tau,
        target,
        solution: s,
    })
}

/// Forces with every non-finite entry set to 0.
fn finite_forces(x: &[f64]) -> Vec<f64> {
    x.iter()
        .map(|f| if f.is_finite() { *f } else { 0.0 })
        .collect()
}

/// Inverse dynamics and force sharing at every node.
fn share_forces(
    model: &Model,
    time: &[f64],
    kin: &Kinematics,
    sharing: &Solver,
    spec: &StaticSettings,
) -> Result<(StaticResult, Tally), StaticError> {
    let nj = model.linkage.num_joints();
    let mut arms = Vec::new();
    let mut result = StaticResult {
        time: time.to_vec(),
        ..StaticResult::default()
    };
    let mut tally = Tally {
        criterion: Vec::with_capacity(time.len()),
        ..Tally::default()
    };
    for (i, &t) in time.iter().enumerate() {
        let Shared {
            tau,
            target,
            solution: s,
        } = share_at(model, t, kin, i, sharing, spec, &mut arms)?;
        let (q, qd, qdd) = (&kin.angles[i], &kin.velocities[i], &kin.accelerations[i]);
        tally.instant_times.push(s.solve_time_s);
        tally.iterations += s.iterations as usize;
        tally.polished += s.polished as usize;
        let ok = s.status == SharingStatus::Solved;
        match &s.status {
            SharingStatus::Solved => {
                tally.worst_residual = tally.worst_residual.max(s.equality_residual);
                let scale = target.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                if scale > 0.0 {
                    tally.worst_relative = tally.worst_relative.max(s.equality_residual / scale);
                }
            }
            SharingStatus::Infeasible => tally.infeasible.push(i),
            SharingStatus::Failed(name) => tally.failed.push((i, name.clone())),
        }
        tally.criterion.push(if ok && s.objective.is_finite() {
            Some(s.objective)
        } else {
            None
        });
        result.angles.push(q.clone());
        result.velocities.push(qd.clone());
        result.accelerations.push(qdd.clone());
        result.forces.push(finite_forces(&s.x));
        result.moments.push(tau[..nj].to_vec());
        result.solved.push(ok);
    }
    Ok((result, tally))
}

/// The run's summary: instants solved, residual, filter, re-integration
/// deviation, and where the sharing failed.
fn message(
    time: &[f64],
    result: &StaticResult,
    tally: &Tally,
    filter: &NerdFilter,
    spec: &StaticSettings,
    joints: &[String],
    deviation: &[(f64, f64)],
) -> String {
    let mut message = format!(
        "static optimization: {} of {} instants solved by Clarabel; largest moment residual {:.2e} N m",
        result.solved.iter().filter(|&&b| b).count(),
        time.len(),
        tally.worst_residual
    );
    message.push_str(&format!(
        "; NERD N = {}, B = {}, delta = {} ({} normalisation), re-integration deviation RMS/max (deg): {}",
        filter.half_length(),
        filter.passband(),
        spec.nerd_ripple,
        filter.normalisation().name(),
        joints
            .iter()
            .zip(deviation)
            .map(|(n, (r, m))| format!("{n} {r:.2}/{m:.2}"))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    if !tally.infeasible.is_empty() {
        message.push_str(&format!(
            "; the moments cannot be produced by the muscles (f >= 0) at {} instants, first at t = {:.4} s (forces set to 0 there)",
            tally.infeasible.len(),
            time[tally.infeasible[0]]
        ));
    }
    if let Some((i, name)) = tally.failed.first() {
        message.push_str(&format!(
            "; Clarabel failed at {} instants, first at t = {:.4} s ({name})",
            tally.failed.len(),
            time[*i]
        ));
    }
    message
}
