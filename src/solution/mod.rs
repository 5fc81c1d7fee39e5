//! The one solution type every back-end returns, and its derived quantities
//! (forces, moments, energy terms) computed from the model, so every
//! back-end's `solution.json` carries the same keys (SOLUTION-FORMAT).

pub mod writers;

use serde_json::{json, Map, Value};

use colloc_nlp::Iterate;

use crate::model::{Model, NodeEval};
use crate::ocp::Ocp;
use crate::problem::Problem;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Solved,
    Failed,
    Interrupted,
    Simulated,
}

impl Status {
    pub fn as_str(&self) -> &'static str {
        match self {
            Status::Solved => "solved",
            Status::Failed => "failed",
            Status::Interrupted => "interrupted",
            Status::Simulated => "simulated",
        }
    }
}

/// Parts of the objective (1).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ObjectiveParts {
    pub total: f64,
    pub tracking: f64,
    pub terminal: f64,
    pub energy: f64,
    pub stimulation_rate: f64,
}

/// Inverse-dynamics-based result of static optimization, per node.
#[derive(Debug, Clone, Default)]
pub struct StaticResult {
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

/// What every back-end returns.
#[derive(Debug, Clone)]
pub struct Solution {
    pub status: Status,
    pub message: String,
    pub solver: String,
    pub scheme: Option<String>,
    pub time: Vec<f64>,
    /// Dynamic solutions: state and control at each node.
    pub states: Vec<Vec<f64>>,
    pub controls: Vec<Vec<f64>>,
    /// Static optimization: kinematics, forces and moments per node.
    pub static_result: Option<StaticResult>,
    pub objective: ObjectiveParts,
    pub iterations: usize,
    pub solve_time_s: f64,
    pub history: Vec<Iterate>,
    /// Back-end specific additions (Ipopt statistics, filter settings, findings...).
    pub extra: Map<String, Value>,
}

impl Solution {
    pub fn new(solver: &str, status: Status, message: impl Into<String>) -> Self {
        Solution {
            status,
            message: message.into(),
            solver: solver.into(),
            scheme: None,
            time: Vec::new(),
            states: Vec::new(),
            controls: Vec::new(),
            static_result: None,
            objective: ObjectiveParts::default(),
            iterations: 0,
            solve_time_s: 0.0,
            history: Vec::new(),
            extra: Map::new(),
        }
    }
}

/// Objective parts of a state-control trajectory on its nodes, by the
/// trapezoidal rule (used where no transcription gives them).
pub fn objective_on_nodes(
    ocp: &Ocp,
    time: &[f64],
    states: &[Vec<f64>],
    controls: &[Vec<f64>],
) -> ObjectiveParts {
    let model = ocp.model;
    let mut ev = NodeEval::<f64>::new(model);
    let l = model.layout();
    let mut xr = vec![0.0; l.num_states()];
    let mut run = Vec::with_capacity(time.len());
    for i in 0..time.len() {
        ocp.reference(time[i], &mut xr);
        let tr = ocp.tracking(&states[i], &xr, 0.0, None);
        let e = if model
            .eval(&states[i], &controls[i], time[i], false, &mut ev)
            .is_ok()
        {
            ev.energy
        } else {
            f64::NAN
        };
        run.push((tr, e));
    }
    let mut p = ObjectiveParts::default();
    for i in 0..time.len().saturating_sub(1) {
        let h = time[i + 1] - time[i];
        p.tracking += 0.5 * h * (run[i].0 + run[i + 1].0);
        p.energy += 0.5 * h * ocp.weights.energy * (run[i].1 + run[i + 1].1);
        for k in 0..l.muscles {
            let d = controls[i + 1][k] - controls[i][k];
            p.stimulation_rate += ocp.weights.stimulation_rate * d * d / h;
        }
    }
    if let Some(last) = states.last() {
        ocp.reference(*time.last().unwrap(), &mut xr);
        p.terminal = ocp.terminal(last, &xr, None);
    }
    p.total = p.tracking + p.energy + p.terminal + p.stimulation_rate;
    p
}

fn col(rows: &[Vec<f64>], j: usize) -> Vec<f64> {
    rows.iter().map(|r| r[j]).collect()
}

fn rms_deg(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().max(1) as f64;
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / n)
        .sqrt()
        .to_degrees()
}

/// Builds the `solution.json` document.
pub fn to_json(problem: &Problem, sol: &Solution) -> Value {
    let model: &Model = &problem.model;
    let l = model.layout();
    let joints = problem.joint_names();
    let muscles = problem.muscle_names();
    let ocp = Ocp::new(problem);
    let nodes = sol.time.len();
    // Reference on the solution's grid.
    let mut reference = vec![vec![0.0; nodes]; l.joints];
    let mut xr = vec![0.0; l.num_states()];
    for (i, &t) in sol.time.iter().enumerate() {
        ocp.reference(t, &mut xr);
        for j in 0..l.joints {
            reference[j][i] = xr[j];
        }
    }
    let mut doc = Map::new();
    doc.insert("status".into(), json!(sol.status.as_str()));
    doc.insert("message".into(), json!(sol.message));
    doc.insert("solver".into(), json!(sol.solver));
    doc.insert("scheme".into(), json!(sol.scheme));
    doc.insert("problem".into(), json!(problem.file.name));
    doc.insert("nodes".into(), json!(nodes));
    // Static optimization minimises a criterion per instant, not eq. (1):
    // its objective parts do not apply.
    let objective = if sol.static_result.is_some() {
        json!({"total": null, "tracking": null, "terminal": null, "energy": null, "stimulation_rate": null})
    } else {
        json!({
            "total": sol.objective.total, "tracking": sol.objective.tracking,
            "terminal": sol.objective.terminal, "energy": sol.objective.energy,
            "stimulation_rate": sol.objective.stimulation_rate,
        })
    };
    doc.insert("objective".into(), objective);
    doc.insert("iterations".into(), json!(sol.iterations));
    doc.insert("solve_time_s".into(), json!(sol.solve_time_s));
    doc.insert("time".into(), json!(sol.time));
    let (angles, velocities): (Vec<Vec<f64>>, Vec<Vec<f64>>) = if let Some(st) = &sol.static_result
    {
        (
            (0..l.joints).map(|j| col(&st.angles, j)).collect(),
            (0..l.joints).map(|j| col(&st.velocities, j)).collect(),
        )
    } else {
        (
            (0..l.joints)
                .map(|j| col(&sol.states, l.angle(j)))
                .collect(),
            (0..l.joints)
                .map(|j| col(&sol.states, l.velocity(j)))
                .collect(),
        )
    };
    let by_joint = |v: &[Vec<f64>]| -> Value {
        let mut m = Map::new();
        for (j, name) in joints.iter().enumerate() {
            m.insert(name.clone(), json!(v[j]));
        }
        Value::Object(m)
    };
    doc.insert("angles".into(), by_joint(&angles));
    doc.insert("velocities".into(), by_joint(&velocities));
    doc.insert("reference".into(), by_joint(&reference));
    let mut rms = Map::new();
    for (j, name) in joints.iter().enumerate() {
        rms.insert(name.clone(), json!(rms_deg(&angles[j], &reference[j])));
    }
    doc.insert("tracking_rms_deg".into(), Value::Object(rms));

    // Per-node model quantities.
    let mut mus: Vec<Map<String, Value>> = vec![Map::new(); l.muscles];
    let mut jm_muscle = vec![vec![0.0; nodes]; l.joints];
    let mut jm_passive = vec![vec![0.0; nodes]; l.joints];
    let mut jm_total = vec![vec![0.0; nodes]; l.joints];
    let terms = [
        "activation",
        "maintenance",
        "shortening",
        "work",
        "dissipation",
    ];
    let mut energy = vec![vec![0.0; nodes]; 6];
    let mut muscle_energy = vec![vec![0.0; nodes]; l.muscles];
    if let Some(st) = &sol.static_result {
        let mut arms = vec![vec![vec![0.0; nodes]; l.joints]; l.muscles];
        let mut lengths = vec![vec![0.0; nodes]; l.muscles];
        let mut vel = vec![vec![0.0; nodes]; l.muscles];
        for i in 0..nodes {
            let kin = model.linkage.kinematics(&st.angles[i]);
            for k in 0..l.muscles {
                let p = model.muscles[k].path.evaluate(&kin);
                lengths[k][i] = p.length;
                vel[k][i] = p.velocity(&st.velocities[i], l.joints);
                for j in 0..l.joints {
                    arms[k][j][i] = p.moment_arm(j);
                    jm_muscle[j][i] += p.moment_arm(j) * st.forces[i][k];
                }
            }
            for j in 0..l.joints {
                let pj = &model.joints[j];
                jm_passive[j][i] =
                    pj.elastic_moment(st.angles[i][j]).0 + pj.damping_moment(st.velocities[i][j]);
                jm_total[j][i] = st.moments[i][j];
            }
        }
        for k in 0..l.muscles {
            let m = &mut mus[k];
            m.insert("force".into(), json!(col(&st.forces, k)));
            m.insert("length".into(), json!(lengths[k]));
            m.insert("velocity".into(), json!(vel[k]));
            let mut ma = Map::new();
            for j in 0..l.joints {
                if model.muscles[k].path.crosses(j) {
                    ma.insert(joints[j].clone(), json!(arms[k][j]));
                }
            }
            m.insert("moment_arm".into(), Value::Object(ma));
        }
        doc.insert("static_solved".into(), json!(st.solved));
    } else {
        let mut ev = NodeEval::<f64>::new(model);
        let names = [
            "calcium",
            "ce_length_norm",
            "active_state",
            "force",
            "tendon_force",
            "parallel_force",
            "damper_force",
            "length",
            "velocity",
            "isometric_force",
            "ce_velocity",
        ];
        let mut series = vec![vec![vec![0.0; nodes]; names.len()]; l.muscles];
        let mut arms = vec![vec![vec![0.0; nodes]; l.joints]; l.muscles];
        for i in 0..nodes {
            let x = &sol.states[i];
            let u = &sol.controls[i];
            if model.eval(x, u, sol.time[i], false, &mut ev).is_err() {
                continue;
            }
            for k in 0..l.muscles {
                let ms = &ev.muscles[k];
                let vals = [
                    x[l.calcium(k)],
                    x[l.ce_length(k)],
                    ms.active_state,
                    ms.force,
                    ms.tendon_force,
                    ms.parallel_force,
                    ms.damper_force,
                    ms.path.length,
                    ms.length_velocity,
                    ms.isometric_force,
                    ms.ce_velocity,
                ];
                for (s, v) in vals.iter().enumerate() {
                    series[k][s][i] = *v;
                }
                for j in 0..l.joints {
                    arms[k][j][i] = ms.path.moment_arm(j);
                }
                let e = &ev.energy_terms[k];
                let parts = [
                    e.activation,
                    e.maintenance,
                    e.shortening,
                    e.work,
                    e.dissipation,
                ];
                for (s, v) in parts.iter().enumerate() {
                    energy[s + 1][i] += v;
                }
                energy[0][i] += e.total();
                muscle_energy[k][i] = e.total();
            }
            for j in 0..l.joints {
                jm_muscle[j][i] = ev.muscle_moment[j];
                jm_passive[j][i] = ev.passive_moment[j] + ev.damping_moment[j];
                jm_total[j][i] = jm_muscle[j][i] + jm_passive[j][i];
            }
        }
        for k in 0..l.muscles {
            let m = &mut mus[k];
            for (s, name) in names.iter().enumerate() {
                m.insert((*name).into(), json!(series[k][s]));
            }
            let mut ma = Map::new();
            for j in 0..l.joints {
                if model.muscles[k].path.crosses(j) {
                    ma.insert(joints[j].clone(), json!(arms[k][j]));
                }
            }
            m.insert("moment_arm".into(), Value::Object(ma));
            m.insert("energy_rate".into(), json!(muscle_energy[k]));
        }
        let mut controls = Map::new();
        for (k, name) in muscles.iter().enumerate() {
            controls.insert(name.clone(), json!(col(&sol.controls, k)));
        }
        doc.insert("controls".into(), Value::Object(controls));
        let mut er = Map::new();
        er.insert("total".into(), json!(energy[0]));
        for (s, name) in terms.iter().enumerate() {
            er.insert((*name).into(), json!(energy[s + 1]));
        }
        doc.insert("energy_rate".into(), Value::Object(er));
    }
    let mut mm = Map::new();
    for (k, name) in muscles.iter().enumerate() {
        mm.insert(name.clone(), Value::Object(mus[k].clone()));
    }
    doc.insert("muscles".into(), Value::Object(mm));
    let mut jm = Map::new();
    for (j, name) in joints.iter().enumerate() {
        jm.insert(
            name.clone(),
            json!({"muscle": jm_muscle[j], "passive": jm_passive[j], "total": jm_total[j]}),
        );
    }
    doc.insert("joint_moments".into(), Value::Object(jm));
    let hist: Vec<Value> = sol
        .history
        .iter()
        .map(|h| json!({"iter": h.iter, "objective": h.objective, "inf_pr": h.inf_pr, "inf_du": h.inf_du, "mu": h.mu, "step_norm": h.step_norm, "alpha_pr": h.alpha_pr, "time_s": h.time_s}))
        .collect();
    doc.insert("history".into(), json!(hist));
    for (k, v) in &sol.extra {
        doc.insert(k.clone(), v.clone());
    }
    Value::Object(doc)
}
