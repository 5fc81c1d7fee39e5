//! A start for the dynamic back-ends from static optimization (issue 9): at
//! every node the filtered measured kinematics, each muscle's calcium and
//! CE length that carry its static force with the CE isometric (CE
//! velocity 0, so F_SE = F_I and the force-velocity relation holds), and
//! the stimulation the calcium dynamics g' = b9 (s - g) (8) need for that
//! calcium history, clamped into the stimulation bounds.

use super::StaticResult;
use crate::backend::WarmStart;
use crate::model::geometry::PathState;
use crate::ocp::{Ocp, Trajectory};

/// Each muscle's calcium and CE length that carry `forces` (N) with the CE
/// isometric, on the muscle `paths` at joint `velocities`, clamped into the
/// bounds: the muscle state that static optimization's forces imply.
pub fn state_carrying(
    ocp: &Ocp,
    paths: &[PathState<f64>],
    velocities: &[f64],
    forces: &[f64],
) -> (Vec<f64>, Vec<f64>) {
    let model = &ocp.model;
    let b = &ocp.bounds;
    paths
        .iter()
        .zip(forces)
        .enumerate()
        .map(|(k, (path, &f))| {
            let lv = path.velocity(velocities, model.linkage.num_joints());
            let (g, e) = model.isometric_state_carrying(k, path.length, lv, f);
            (
                g.clamp(b.calcium[0], b.calcium[1]),
                e.clamp(b.ce_length_norm[0], b.ce_length_norm[1]),
            )
        })
        .unzip()
}

/// The start from a static solution `r` of `ocp` (on any grid: the
/// collocation interpolates it onto its points).
pub fn start_from_static(ocp: &Ocp, r: &StaticResult) -> WarmStart {
    let model = &ocp.model;
    let l = model.layout();
    let (nj, nm, n) = (l.joints, l.muscles, r.time.len());
    let mut states = vec![vec![0.0; l.num_states()]; n];
    for i in 0..n {
        let x = &mut states[i];
        x[..nj].copy_from_slice(&r.angles[i]);
        x[nj..2 * nj].copy_from_slice(&r.velocities[i]);
        let kin = model.linkage.kinematics(&r.angles[i]);
        let paths: Vec<_> = model
            .muscles
            .iter()
            .map(|m| m.path.evaluate(&kin))
            .collect();
        let (g, e) = state_carrying(ocp, &paths, &r.velocities[i], &r.forces[i]);
        for k in 0..nm {
            x[l.calcium(k)] = g[k];
            x[l.ce_length(k)] = e[k];
        }
    }
    let mut controls = vec![vec![0.0; nm]; n];
    for k in 0..nm {
        let b9 = model.muscles[k].params.excitation_rate;
        for i in 0..n {
            // dg/dt by central differences (one-sided at the ends).
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            let dt = r.time[b] - r.time[a];
            let gdot = if dt > 0.0 {
                (states[b][l.calcium(k)] - states[a][l.calcium(k)]) / dt
            } else {
                0.0
            };
            let s = states[i][l.calcium(k)] + gdot / b9;
            controls[i][k] = s.clamp(ocp.bounds.stimulation[0], ocp.bounds.stimulation[1]);
        }
    }
    WarmStart {
        trajectory: Trajectory {
            time: r.time.clone(),
            states,
            controls,
        },
        ce_velocity: Some(vec![vec![0.0; nm]; n]),
        point: None,
    }
}
