//! Static optimization, the paper's comparison method (MODEL.md section 7):
//! NERD-differentiated measured angles, inverse dynamics (31)-(32) with the
//! model's own linkage, then Crowninshield-Brand force sharing (34)-(35) at
//! each instant, solved exactly as a cone program with Clarabel.

pub mod nerd;

use std::time::Instant;

use serde_json::json;

use crate::model::linkage::MAX_JOINTS;
use crate::problem::schema::StaticSpec;
use crate::problem::Problem;
use crate::solution::{Solution, StaticResult, Status};
use colloc_force_sharing::{Matrix, Settings, Solver, Status as SharingStatus, WeightedPNorm};
use nerd::{DcNormalisation, NerdDesign, NerdFilter};

/// Smoothed angles, velocities and accelerations of every joint on the
/// grid, from the reference sampled at the grid's interval. Samples beyond
/// the grid (as far as the reference table reaches) are included so the
/// filter's end handling falls outside the window where the data allow.
pub struct Kinematics {
    pub angles: Vec<Vec<f64>>,
    pub velocities: Vec<Vec<f64>>,
    pub accelerations: Vec<Vec<f64>>,
    /// Samples added before and after the grid.
    pub padding: (usize, usize),
}

/// Differentiates the measured angles with the NERD filter.
pub fn smoothed_kinematics(problem: &Problem, filter: &NerdFilter) -> Result<Kinematics, String> {
    let time = problem.grid();
    let n = time.len();
    let dt = time[1] - time[0];
    let tab = &problem.file.reference.time_s;
    let (t_lo, t_hi) = (tab[0], tab[tab.len() - 1]);
    let want = 2 * filter.half_length();
    let before = (0..=want)
        .take_while(|&k| time[0] - k as f64 * dt >= t_lo - 1e-12)
        .last()
        .unwrap_or(0);
    let after = (0..=want)
        .take_while(|&k| time[n - 1] + k as f64 * dt <= t_hi + 1e-12)
        .last()
        .unwrap_or(0);
    let nj = problem.model.linkage.num_joints();
    let mut out = Kinematics {
        angles: vec![vec![0.0; nj]; n],
        velocities: vec![vec![0.0; nj]; n],
        accelerations: vec![vec![0.0; nj]; n],
        padding: (before, after),
    };
    for j in 0..nj {
        let samples: Vec<f64> = (0..before + n + after)
            .map(|i| {
                problem
                    .reference_at(j, time[0] + (i as f64 - before as f64) * dt)
                    .0
            })
            .collect();
        let d1 = filter.derivative(&samples, dt).map_err(|e| e.to_string())?;
        let d2 = filter.derivative(&d1, dt).map_err(|e| e.to_string())?;
        for i in 0..n {
            out.angles[i][j] = samples[before + i];
            out.velocities[i][j] = d1[before + i];
            out.accelerations[i][j] = d2[before + i];
        }
    }
    Ok(out)
}

/// Integrates the smoothed accelerations twice (trapezoidal rule, from the
/// first node's angle and smoothed velocity) and returns, per joint, the RMS
/// and largest deviation from the measured angles, degrees (Figs. 7-8).
pub fn reintegration_deviation(time: &[f64], kin: &Kinematics) -> Vec<(f64, f64)> {
    let nj = kin.angles[0].len();
    (0..nj)
        .map(|j| {
            let mut q = kin.angles[0][j];
            let mut v = kin.velocities[0][j];
            let mut sum = 0.0;
            let mut worst: f64 = 0.0;
            for i in 1..time.len() {
                let h = time[i] - time[i - 1];
                let v_new = v + 0.5 * h * (kin.accelerations[i - 1][j] + kin.accelerations[i][j]);
                q += 0.5 * h * (v + v_new);
                v = v_new;
                let d = (q - kin.angles[i][j]).to_degrees();
                sum += d * d;
                worst = worst.max(d.abs());
            }
            ((sum / (time.len() - 1) as f64).sqrt(), worst)
        })
        .collect()
}

/// The DC normalisation the static back-end uses unless the problem file
/// says otherwise (`solver.static.nerd_normalisation`).
///
/// Measured on the flagship (`problems/davy_audu_1987.json`, N = 30,
/// delta = 0.01), re-integration deviation RMS (deg) hip / knee / ankle:
/// B = 0.08: linear 0.32 / 1.48 / 1.67, cubic 0.43 / 0.41 / 0.14;
/// B = 0.1: linear 0.62 / 1.11 / 0.10, cubic 0.34 / 0.13 / 0.81;
/// B = 0.05: linear 0.34 / 2.06 / 1.13, cubic 0.65 / 0.31 / 3.02.
/// Cubic is the better at the paper's B = 0.08 (worst joint 0.43 vs 1.67 deg
/// RMS, 0.82 vs 3.03 deg max) and at B = 0.1; at B = 0.05 neither dominates.
pub fn default_normalisation() -> DcNormalisation {
    DcNormalisation::Cubic
}

/// The NERD filter of a problem's `solver.static` section.
pub fn design_filter(spec: &StaticSpec) -> Result<NerdFilter, String> {
    NerdFilter::design_with(
        &NerdDesign {
            half_length: spec.nerd_half_length,
            passband: spec.nerd_passband,
            ripple: spec.nerd_ripple,
            transition: None,
        },
        spec.nerd_normalisation,
    )
    .map_err(|e| format!("solver.static: {e}"))
}

/// Grid nodes at the start and at the end whose smoothed acceleration (the
/// filter applied twice) depends on the odd-reflection end handling, because
/// the reference table does not reach `2N` samples beyond the grid.
pub fn end_affected_nodes(
    half_length: usize,
    padding: (usize, usize),
    nodes: usize,
) -> (usize, usize) {
    let need = 2 * half_length;
    (
        need.saturating_sub(padding.0).min(nodes),
        need.saturating_sub(padding.1).min(nodes),
    )
}

/// The static back-end.
pub fn run_static(problem: &Problem) -> Result<Solution, String> {
    let spec = &problem.file.solver.static_opt;
    let started = Instant::now();
    let filter = design_filter(spec)?;
    let model = &problem.model;
    let nj = model.linkage.num_joints();
    let time = problem.grid();
    if time.len() < 2 {
        return Err("grid: static optimization needs at least 2 nodes".into());
    }
    let dt = time[1] - time[0];
    let kin = smoothed_kinematics(problem, &filter)?;
    let areas: Vec<f64> = model
        .muscles
        .iter()
        .map(|m| m.params.cross_section_area)
        .collect();
    let muscles = areas.len();
    // Force sharing: minimise ||f ./ A||_p subject to R f = T, f >= 0, with
    // R the joints x muscles moment arms and T the joint moments.
    let sharing = WeightedPNorm::new(spec.exponent, areas)
        .and_then(|norm| Solver::new(norm, Settings::default()))
        .map_err(|e| format!("solver.static: {e}"))?;
    let mut arms = vec![0.0; nj * muscles]; // R, column-major: one column per muscle
    let mut result = StaticResult::default();
    let mut infeasible = Vec::new();
    let mut failed = Vec::new();
    let mut instant_times = Vec::new();
    let mut criterion = Vec::with_capacity(time.len());
    let mut iterations = 0usize;
    let mut polished = 0usize;
    let mut worst_residual: f64 = 0.0;
    let mut worst_relative: f64 = 0.0;
    for (i, &t) in time.iter().enumerate() {
        let (q, qd, qdd) = (&kin.angles[i], &kin.velocities[i], &kin.accelerations[i]);
        let tau = model.inverse_dynamics(q, qd, qdd, t);
        let mut target = [0.0; MAX_JOINTS];
        for j in 0..nj {
            target[j] = tau[j];
            if spec.subtract_passive {
                let pj = &model.joints[j];
                target[j] -= pj.elastic_moment(q[j]).0 + pj.damping_moment(qd[j]);
            }
        }
        for (k, r) in model.moment_arms(q).iter().enumerate() {
            arms[k * nj..(k + 1) * nj].copy_from_slice(&r[..nj]);
        }
        let s = Matrix::col_major(nj, muscles, &arms)
            .and_then(|r| sharing.solve(&r, &target[..nj]))
            .map_err(|e| format!("force sharing at t = {t:.4} s: {e}"))?;
        instant_times.push(s.solve_time_s);
        iterations += s.iterations as usize;
        polished += s.polished as usize;
        let ok = s.status == SharingStatus::Solved;
        match &s.status {
            SharingStatus::Solved => {
                worst_residual = worst_residual.max(s.equality_residual);
                let scale = target.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                if scale > 0.0 {
                    worst_relative = worst_relative.max(s.equality_residual / scale);
                }
            }
            SharingStatus::Infeasible => infeasible.push(i),
            SharingStatus::Failed(name) => failed.push((i, name.clone())),
        }
        criterion.push(if ok && s.objective.is_finite() {
            Some(s.objective)
        } else {
            None
        });
        result.angles.push(q.clone());
        result.velocities.push(qd.clone());
        result.accelerations.push(qdd.clone());
        result.forces.push(
            s.x.iter()
                .map(|f| if f.is_finite() { *f } else { 0.0 })
                .collect(),
        );
        result.moments.push(tau[..nj].to_vec());
        result.solved.push(ok);
    }
    let deviation = reintegration_deviation(&time, &kin);
    let joints = problem.joint_names();
    let all_ok = infeasible.is_empty() && failed.is_empty();
    let mut message = format!(
        "static optimization: {} of {} instants solved by Clarabel; largest moment residual {:.2e} N m",
        result.solved.iter().filter(|&&b| b).count(),
        time.len(),
        worst_residual
    );
    message.push_str(&format!(
        "; NERD N = {}, B = {}, delta = {} ({} normalisation), re-integration deviation RMS/max (deg): {}",
        filter.half_length(),
        filter.passband(),
        spec.nerd_ripple,
        filter.normalisation().name(),
        joints
            .iter()
            .zip(&deviation)
            .map(|(n, (r, m))| format!("{n} {r:.2}/{m:.2}"))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    if !infeasible.is_empty() {
        message.push_str(&format!(
            "; the moments cannot be produced by the muscles (f >= 0) at {} instants, first at t = {:.4} s (forces set to 0 there)",
            infeasible.len(),
            time[infeasible[0]]
        ));
    }
    if let Some((i, name)) = failed.first() {
        message.push_str(&format!(
            "; Clarabel failed at {} instants, first at t = {:.4} s ({name})",
            failed.len(),
            time[*i]
        ));
    }
    let mut sol = Solution::new(
        "static",
        if all_ok {
            Status::Solved
        } else {
            Status::Failed
        },
        message,
    );
    sol.time = time.clone();
    sol.iterations = iterations;
    sol.solve_time_s = started.elapsed().as_secs_f64();
    let mut sorted = instant_times.clone();
    sorted.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    let median = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
    let dev: serde_json::Map<String, serde_json::Value> = joints
        .iter()
        .zip(&deviation)
        .map(|(n, (rms, max))| (n.clone(), json!({"rms_deg": rms, "max_deg": max})))
        .collect();
    let affected = end_affected_nodes(filter.half_length(), kin.padding, time.len());
    sol.extra.insert(
        "static".into(),
        json!({
            "filter": {
                "name": "NERD (Kaiser & Reed 1977)",
                "half_length": filter.half_length(),
                "passband": filter.passband(),
                "ripple": spec.nerd_ripple,
                "transition": filter.transition(),
                "normalisation": filter.normalisation().name(),
                "raw_dc_gain": filter.raw_dc_gain(),
                "passband_hz": filter.passband_hz(dt),
                "stopband_hz": filter.stopband_hz(dt),
                "sampling_interval_s": dt,
                "padding_samples": [kin.padding.0, kin.padding.1],
                "end_affected_nodes": [affected.0, affected.1],
                "end_handling": "odd reflection about the end samples of the padded window, at each of the two passes; \
                                 accelerations at end_affected_nodes depend on it (the reference does not reach 2N samples beyond the grid)",
            },
            "exponent": spec.exponent,
            "subtract_passive": spec.subtract_passive,
            "reintegration_deviation": dev,
            "infeasible_nodes": infeasible,
            "failed_nodes": failed.iter().map(|(i, n)| json!({"node": i, "status": n})).collect::<Vec<_>>(),
            "largest_moment_residual_N_m": worst_residual,
            "largest_relative_moment_residual": worst_relative,
            "polished_instants": polished,
            "criterion": criterion,
            "time_per_instant_s": {"median": median, "max": sorted.last().copied().unwrap_or(0.0)},
            "accelerations": joints.iter().enumerate().map(|(j, n)| (n.clone(), json!(result.accelerations.iter().map(|a| a[j]).collect::<Vec<_>>()))).collect::<serde_json::Map<_, _>>(),
        }),
    );
    sol.static_result = Some(result);
    Ok(sol)
}
