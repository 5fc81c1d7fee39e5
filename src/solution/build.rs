//! A [`Solution`] from what a back-end (or a simulation) produced: the
//! trajectory or the static result, with every derived series computed from
//! the model along it ([`crate::ocp::evaluate_along`]). Both builders take
//! a [`Subject`], what a solution records of the problem it solves (its
//! `Ocp`, name, file digest, and the subject's body mass for the energies
//! per kilogram), so a run and a simulation record the same things of it
//! and this layer needs nothing from the problem file's layer above.

use super::{EnergyRate, JointMoments, MuscleSeries, Named, Objective, Solution, Solver};
use crate::backend::static_opt::StaticResult;
use crate::backend::{Outcome, Produced};
use crate::model::Layout;
use crate::ocp::{NodeQuantities, Ocp, Trajectory};

fn rms_deg(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().max(1) as f64;
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / n)
        .sqrt()
        .to_degrees()
}

fn named<T>(names: &[String], values: impl IntoIterator<Item = T>) -> Named<T> {
    names.iter().cloned().zip(values).collect()
}

/// What a solution records of the problem it solves, handed down by the
/// layer that read the problem file (`run`, `main`): the continuous problem
/// it was solved on, the problem's name and the SHA-256 of its file, and the
/// subject's body mass (for the energies per kilogram).
#[derive(Debug, Clone, Copy)]
pub struct Subject<'a> {
    pub ocp: &'a Ocp,
    pub name: &'a str,
    pub file_sha256: Option<&'a str>,
    pub body_mass_kg: Option<f64>,
}

/// The solution of a back-end's outcome on `problem`.
pub fn from_outcome(problem: &Subject, outcome: &Outcome) -> Solution {
    let ocp = problem.ocp;
    let mut sol = Solution {
        status: outcome.status,
        message: outcome.message.clone(),
        solver: Solver::from(outcome.backend.as_str()),
        scheme: outcome.scheme,
        problem: Some(problem.name.to_string()),
        problem_sha256: problem.file_sha256.map(str::to_string),
        objective: Objective::from(outcome.objective),
        iterations: outcome.iterations,
        solve_time_s: outcome.solve_time_s,
        history: outcome.history.clone(),
        ..Solution::default()
    };
    match &outcome.produced {
        Produced::Trajectory(t) => fill_dynamic(&mut sol, ocp, t, problem.body_mass_kg),
        Produced::Static(r) => fill_static(&mut sol, ocp, r),
    }
    sol.report = Some(outcome.report.clone());
    sol.refuse_non_finite();
    sol
}

/// The solution of a forward simulation of `problem`, scored by the
/// trapezoidal rule.
pub fn simulated(
    problem: &Subject,
    traj: &Trajectory,
    status: crate::backend::Status,
    message: String,
    solve_time_s: f64,
) -> Solution {
    let ocp = problem.ocp;
    let mut sol = Solution {
        status,
        message,
        solver: Solver::Simulate,
        problem: Some(problem.name.to_string()),
        problem_sha256: problem.file_sha256.map(str::to_string),
        objective: Objective::from(Some(ocp.objective_on_nodes(traj))),
        solve_time_s,
        ..Solution::default()
    };
    fill_dynamic(&mut sol, ocp, traj, problem.body_mass_kg);
    sol.refuse_non_finite();
    sol
}

/// Time, angles, velocities, the reference and the tracking error.
fn fill_kinematics(
    sol: &mut Solution,
    ocp: &Ocp,
    time: &[f64],
    angles: &[Vec<f64>],
    velocities: &[Vec<f64>],
) {
    let joints = ocp.joint_names();
    let nj = joints.len();
    let mut reference = vec![vec![0.0; time.len()]; nj];
    let mut xr = vec![0.0; ocp.model.layout().num_states()];
    for (i, &t) in time.iter().enumerate() {
        ocp.reference.state_at(t, &mut xr);
        for j in 0..nj {
            reference[j][i] = xr[j];
        }
    }
    sol.nodes = time.len();
    sol.time = time.to_vec();
    sol.tracking_rms_deg = named(
        joints,
        (0..nj).map(|j| Some(rms_deg(&angles[j], &reference[j]))),
    );
    sol.angles = named(joints, angles.iter().cloned());
    sol.velocities = named(joints, velocities.iter().cloned());
    sol.reference = named(joints, reference);
}

/// Moment arms of muscle k at the joints it crosses, from per-joint series.
fn crossed_arms(ocp: &Ocp, k: usize, arms: &[Vec<f64>]) -> Named<Vec<f64>> {
    ocp.joint_names()
        .iter()
        .enumerate()
        .filter(|&(j, _)| ocp.model.muscles[k].path.crosses(j))
        .map(|(j, name)| (name.clone(), arms[j].clone()))
        .collect()
}

/// The trajectory with its calcium and stimulations clamped into their
/// bounds (Ipopt, which colloc asks not to push the returned point back onto
/// its bounds, returns values up to about 1e-8 outside them), and the largest
/// shift that made.
pub fn clamped(ocp: &Ocp, traj: &Trajectory) -> (Trajectory, f64) {
    let l = ocp.model.layout();
    let b = &ocp.bounds;
    let mut t = traj.clone();
    let mut shift: f64 = 0.0;
    let mut clamp = |v: &mut f64, lim: [f64; 2]| {
        if v.is_finite() {
            let c = v.clamp(lim[0], lim[1]);
            shift = shift.max((c - *v).abs());
            *v = c;
        }
    };
    for (x, u) in t.states.iter_mut().zip(t.controls.iter_mut()) {
        for k in 0..l.muscles {
            clamp(&mut x[l.calcium(k)], b.calcium);
            clamp(&mut u[k], b.stimulation);
        }
    }
    (t, shift)
}

/// Every derived series of a dynamic solution along its (clamped)
/// trajectory: kinematics, muscle series, joint moments and energy (per
/// kilogram of `body_mass_kg` too, where the problem gives it).
fn fill_dynamic(sol: &mut Solution, ocp: &Ocp, traj: &Trajectory, body_mass_kg: Option<f64>) {
    let l = ocp.model.layout();
    let (traj, _) = clamped(ocp, traj);
    let traj = &traj;
    let angles: Vec<Vec<f64>> = (0..l.joints)
        .map(|j| traj.state_series(l.angle(j)))
        .collect();
    let velocities: Vec<Vec<f64>> = (0..l.joints)
        .map(|j| traj.state_series(l.velocity(j)))
        .collect();
    fill_kinematics(sol, ocp, &traj.time, &angles, &velocities);
    let evals = ocp.evaluate(traj);
    let mut series = NodeSeries::zeroed(l, traj);
    for (i, q) in evals.iter().enumerate() {
        match q {
            Some(q) => series.record(i, q),
            // The model cannot be evaluated here: every derived value is unknown.
            None => series.unknown_at(i),
        }
    }
    let NodeSeries {
        mut muscles,
        arms,
        moments,
        energy,
    } = series;
    for (k, m) in muscles.iter_mut().enumerate() {
        m.moment_arm = crossed_arms(ocp, k, &arms[k]);
    }
    // q'' = f(x, u, t) at the nodes (NaN where the model cannot be evaluated).
    let qdd: Vec<Vec<f64>> = evals
        .iter()
        .map(|q| match q {
            Some(q) => (0..l.joints).map(|j| q.rates[l.velocity(j)]).collect(),
            None => vec![f64::NAN; l.joints],
        })
        .collect();
    fill_accelerations(sol, ocp, &qdd);
    let names = ocp.muscle_names();
    sol.controls = Some(named(
        &names,
        (0..l.muscles).map(|k| traj.control_series(k)),
    ));
    sol.muscles = named(&names, muscles);
    sol.joint_moments = named(ocp.joint_names(), moments);
    sol.energy_rate = Some(energy);
    sol.energy = Some(super::energy::energy_account(
        ocp,
        traj,
        &evals,
        body_mass_kg,
    ));
}

/// The series the model gives at each node of a trajectory, filled node by
/// node: per muscle (with its moment arms at every joint, `arms[k][j]`), per
/// joint, and the energy rate summed over the muscles.
struct NodeSeries {
    muscles: Vec<MuscleSeries>,
    arms: Vec<Vec<Vec<f64>>>,
    moments: Vec<JointMoments>,
    energy: EnergyRate,
}

impl NodeSeries {
    /// Zero series over the nodes of `traj`, with the calcium and
    /// contractile-element lengths of its states.
    fn zeroed(l: Layout, traj: &Trajectory) -> Self {
        let n = traj.len();
        let zeros = || vec![0.0; n];
        let muscles: Vec<MuscleSeries> = (0..l.muscles)
            .map(|k| MuscleSeries {
                calcium: Some(traj.state_series(l.calcium(k))),
                ce_length_norm: Some(traj.state_series(l.ce_length(k))),
                active_state: Some(zeros()),
                force: zeros(),
                tendon_force: Some(zeros()),
                parallel_force: Some(zeros()),
                damper_force: Some(zeros()),
                isometric_force: Some(zeros()),
                ce_velocity: Some(zeros()),
                length: zeros(),
                velocity: zeros(),
                moment_arm: Named::new(),
                energy_rate: Some(zeros()),
            })
            .collect();
        let arms = vec![vec![zeros(); l.joints]; l.muscles];
        let moments = vec![
            JointMoments {
                muscle: zeros(),
                passive: zeros(),
                total: zeros()
            };
            l.joints
        ];
        let energy = EnergyRate {
            total: zeros(),
            activation: zeros(),
            maintenance: zeros(),
            shortening: zeros(),
            work: zeros(),
            dissipation: zeros(),
        };
        NodeSeries {
            muscles,
            arms,
            moments,
            energy,
        }
    }

    /// Node `i` from the model's quantities there.
    fn record(&mut self, i: usize, q: &NodeQuantities) {
        let energy = &mut self.energy;
        for (k, ms) in q.muscles.iter().enumerate() {
            let m = &mut self.muscles[k];
            let set = |v: &mut Option<Vec<f64>>, x: f64| v.as_mut().unwrap()[i] = x;
            set(&mut m.active_state, ms.active_state);
            m.force[i] = ms.force;
            set(&mut m.tendon_force, ms.tendon_force);
            set(&mut m.parallel_force, ms.parallel_force);
            set(&mut m.damper_force, ms.damper_force);
            m.length[i] = ms.path.length;
            m.velocity[i] = ms.length_velocity;
            set(&mut m.isometric_force, ms.isometric_force);
            set(&mut m.ce_velocity, ms.ce_velocity);
            for (j, arm) in self.arms[k].iter_mut().enumerate() {
                arm[i] = ms.path.moment_arm(j);
            }
            let e = &q.energy_terms[k];
            energy.activation[i] += e.activation;
            energy.maintenance[i] += e.maintenance;
            energy.shortening[i] += e.shortening;
            energy.work[i] += e.work;
            energy.dissipation[i] += e.dissipation;
            energy.total[i] += e.total();
            set(&mut m.energy_rate, e.total());
        }
        for (j, jm) in self.moments.iter_mut().enumerate() {
            jm.muscle[i] = q.muscle_moment[j];
            jm.passive[i] = q.passive_moment[j] + q.damping_moment[j];
            jm.total[i] = jm.muscle[i] + jm.passive[i];
        }
    }

    /// Node `i` where the model cannot be evaluated: every derived value NaN.
    fn unknown_at(&mut self, i: usize) {
        let nan = f64::NAN;
        for (m, arms) in self.muscles.iter_mut().zip(self.arms.iter_mut()) {
            for v in [
                &mut m.active_state,
                &mut m.tendon_force,
                &mut m.parallel_force,
                &mut m.damper_force,
                &mut m.isometric_force,
                &mut m.ce_velocity,
                &mut m.energy_rate,
            ] {
                v.as_mut().unwrap()[i] = nan;
            }
            m.force[i] = nan;
            m.length[i] = nan;
            m.velocity[i] = nan;
            for arm in arms.iter_mut() {
                arm[i] = nan;
            }
        }
        for jm in self.moments.iter_mut() {
            jm.muscle[i] = nan;
            jm.passive[i] = nan;
            jm.total[i] = nan;
        }
        let e = &mut self.energy;
        for v in [
            &mut e.total,
            &mut e.activation,
            &mut e.maintenance,
            &mut e.shortening,
            &mut e.work,
            &mut e.dissipation,
        ] {
            v[i] = nan;
        }
    }
}

/// `accelerations` from q'' per node, and `inverse_dynamics`, the linkage's
/// A(q) q'' + b(q, q', t) at the solution's angles, velocities and times.
fn fill_accelerations(sol: &mut Solution, ocp: &Ocp, qdd: &[Vec<f64>]) {
    let joints = ocp.joint_names();
    let nj = joints.len();
    let n = sol.time.len();
    let mut acc = vec![vec![0.0; n]; nj];
    let mut id = vec![vec![0.0; n]; nj];
    let (mut q, mut qd) = (vec![0.0; nj], vec![0.0; nj]);
    for i in 0..n {
        for (j, name) in joints.iter().enumerate() {
            q[j] = sol.angles[name][i];
            qd[j] = sol.velocities[name][i];
            acc[j][i] = qdd[i][j];
        }
        let tau = ocp.model.inverse_dynamics(&q, &qd, &qdd[i], sol.time[i]);
        for j in 0..nj {
            id[j][i] = tau[j];
        }
    }
    sol.accelerations = named(joints, acc);
    sol.inverse_dynamics = named(joints, id);
}

fn fill_static(sol: &mut Solution, ocp: &Ocp, st: &StaticResult) {
    let model = &ocp.model;
    let l = model.layout();
    let n = st.angles.len();
    let col = |rows: &[Vec<f64>], j: usize| -> Vec<f64> { rows.iter().map(|r| r[j]).collect() };
    let angles: Vec<Vec<f64>> = (0..l.joints).map(|j| col(&st.angles, j)).collect();
    let velocities: Vec<Vec<f64>> = (0..l.joints).map(|j| col(&st.velocities, j)).collect();
    fill_kinematics(sol, ocp, &st.time, &angles, &velocities);
    let mut arms = vec![vec![vec![0.0; n]; l.joints]; l.muscles];
    let mut lengths = vec![vec![0.0; n]; l.muscles];
    let mut vel = vec![vec![0.0; n]; l.muscles];
    let mut moments = vec![
        JointMoments {
            muscle: vec![0.0; n],
            passive: vec![0.0; n],
            total: vec![0.0; n]
        };
        l.joints
    ];
    for i in 0..n {
        let kin = model.linkage.kinematics(&st.angles[i]);
        for k in 0..l.muscles {
            let p = model.muscles[k].path.evaluate(&kin);
            lengths[k][i] = p.length;
            vel[k][i] = p.velocity(&st.velocities[i], l.joints);
            for j in 0..l.joints {
                arms[k][j][i] = p.moment_arm(j);
                moments[j].muscle[i] += p.moment_arm(j) * st.forces[i][k];
            }
        }
        let passive = model.passive_moments(&st.angles[i], &st.velocities[i]);
        for (j, jm) in moments.iter_mut().enumerate() {
            jm.passive[i] = passive[j].0 + passive[j].1;
            jm.total[i] = st.moments[i][j];
        }
    }
    let muscles = (0..l.muscles).map(|k| MuscleSeries {
        force: col(&st.forces, k),
        length: lengths[k].clone(),
        velocity: vel[k].clone(),
        moment_arm: crossed_arms(ocp, k, &arms[k]),
        ..MuscleSeries::default()
    });
    sol.muscles = named(&ocp.muscle_names(), muscles);
    sol.joint_moments = named(ocp.joint_names(), moments);
    sol.static_solved = Some(st.solved.clone());
    fill_accelerations(sol, ocp, &st.accelerations);
}
