//! The energy account of a dynamic solution: the metabolic energy of eq.
//! (19) over the swing, per term and per muscle, in J and per kilogram of
//! body mass, with the energy the joints' passive dampers (16) dissipate
//! beside it (the muscles must replace it, but it is not metabolic).

use serde::{Deserialize, Serialize};

use super::Named;
use crate::json::nullable;
use crate::model::energy::EnergyTerms;
use crate::ocp::{NodeQuantities, Ocp, Trajectory};

/// Energy of the five terms of eq. (19) over the swing, J.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct TermEnergy {
    /// Activation heat A.
    #[serde(with = "nullable::number")]
    pub activation: f64,
    /// Maintenance heat M.
    #[serde(with = "nullable::number")]
    pub maintenance: f64,
    /// Shortening heat S (negative while lengthening).
    #[serde(with = "nullable::number")]
    pub shortening: f64,
    /// Mechanical work W (negative while lengthening).
    #[serde(with = "nullable::number")]
    pub work: f64,
    /// S + W as the energy rate counts it (its positive part by default).
    #[serde(with = "nullable::number")]
    pub net_shortening_work: f64,
    /// Dissipation D in the muscle's damper.
    #[serde(with = "nullable::number")]
    pub dissipation: f64,
    /// The metabolic energy E = A + M + (S + W as counted) + D.
    #[serde(with = "nullable::number")]
    pub total: f64,
}

impl TermEnergy {
    fn add(&mut self, e: &EnergyTerms<f64>, w: f64) {
        self.activation += w * e.activation;
        self.maintenance += w * e.maintenance;
        self.shortening += w * e.shortening;
        self.work += w * e.work;
        self.net_shortening_work += w * e.net_shortening_work;
        self.dissipation += w * e.dissipation;
        self.total += w * e.total();
    }
}

/// The `energy` section of `solution.json`.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnergyAccount {
    /// Duration of the solution, s.
    pub duration_s: f64,
    /// All muscles, J (trapezoidal rule on the nodes).
    pub muscles_J: TermEnergy,
    /// Each muscle, J.
    pub per_muscle_J: Named<TermEnergy>,
    /// The metabolic energy per kilogram of body mass, J/kg, and its mean
    /// rate over the swing, W/kg (null without a body mass in the problem).
    pub total_J_per_kg: Option<f64>,
    pub mean_W_per_kg: Option<f64>,
    /// Body mass the per-kilogram figures use, kg.
    pub body_mass_kg: Option<f64>,
    /// Mass of each muscle in the heat rates (W_m of eq. (25)), kg.
    pub muscle_mass_kg: Named<f64>,
    /// Energy dissipated by each joint's passive damper (16), J (not in E).
    pub joint_damping_J: Named<f64>,
}

/// The energy account of `traj` (evaluated as `evals`) on `ocp`.
pub fn energy_account(
    ocp: &Ocp,
    traj: &Trajectory,
    evals: &[Option<NodeQuantities>],
    body_mass_kg: Option<f64>,
) -> EnergyAccount {
    let model = &ocp.model;
    let l = model.layout();
    let n = traj.len();
    let weights: Vec<f64> = (0..n)
        .map(|i| {
            let mut w = 0.0;
            if i > 0 {
                w += 0.5 * (traj.time[i] - traj.time[i - 1]);
            }
            if i + 1 < n {
                w += 0.5 * (traj.time[i + 1] - traj.time[i]);
            }
            w
        })
        .collect();
    let mut all = TermEnergy::default();
    let mut each = vec![TermEnergy::default(); l.muscles];
    let mut damping = vec![0.0; l.joints];
    for (i, q) in evals.iter().enumerate() {
        let w = weights[i];
        let Some(q) = q else {
            all.total = f64::NAN;
            continue;
        };
        for (k, e) in q.energy_terms.iter().enumerate() {
            all.add(e, w);
            each[k].add(e, w);
        }
        let qd = &traj.states[i][l.joints..2 * l.joints];
        for (j, d) in damping.iter_mut().enumerate() {
            let v = model.damping_velocity.of(qd, j);
            *d += w * model.joints[j].damping * v * v;
        }
    }
    let names = model.muscle_names();
    let duration =
        traj.time.last().copied().unwrap_or(0.0) - traj.time.first().copied().unwrap_or(0.0);
    EnergyAccount {
        duration_s: duration,
        muscles_J: all,
        per_muscle_J: names.iter().cloned().zip(each).collect(),
        total_J_per_kg: body_mass_kg.map(|m| all.total / m),
        mean_W_per_kg: body_mass_kg.map(|m| all.total / m / duration),
        body_mass_kg,
        muscle_mass_kg: names
            .iter()
            .cloned()
            .zip(model.muscles.iter().map(|m| m.params.mass))
            .collect(),
        joint_damping_J: ocp.joint_names().iter().cloned().zip(damping).collect(),
    }
}
