//! The measured kinematics as static optimization sees them: angles,
//! velocities and accelerations by the NERD filter (docs/model.md section 7),
//! and the re-integration check of Figs. 7-8.

use super::nerd::{NerdError, NerdFilter};
use crate::ocp::{Grid, Ocp};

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
pub fn smoothed_kinematics(
    ocp: &Ocp,
    grid: &Grid,
    filter: &NerdFilter,
) -> Result<Kinematics, NerdError> {
    let time = grid.times();
    let n = time.len();
    let dt = time[1] - time[0];
    let (t_lo, t_hi) = ocp.reference.table_range();
    let want = 2 * filter.half_length();
    let before = (0..=want)
        .take_while(|&k| time[0] - k as f64 * dt >= t_lo - 1e-12)
        .last()
        .unwrap_or(0);
    let after = (0..=want)
        .take_while(|&k| time[n - 1] + k as f64 * dt <= t_hi + 1e-12)
        .last()
        .unwrap_or(0);
    let nj = ocp.model.linkage.num_joints();
    let mut out = Kinematics {
        angles: vec![vec![0.0; nj]; n],
        velocities: vec![vec![0.0; nj]; n],
        accelerations: vec![vec![0.0; nj]; n],
        padding: (before, after),
    };
    for j in 0..nj {
        let samples: Vec<f64> = (0..before + n + after)
            .map(|i| {
                ocp.reference
                    .at(j, time[0] + (i as f64 - before as f64) * dt)
                    .0
            })
            .collect();
        let d1 = filter.derivative(&samples, dt)?;
        let d2 = filter.derivative(&d1, dt)?;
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
