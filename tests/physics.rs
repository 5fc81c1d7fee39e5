//! Physics checks of the model.

mod common;

use colloc::model::muscle::{ce_velocity, isometric_force, tendon_force};
use colloc::model::{Model, NodeEval};
use colloc::simulate::{simulate, Stimulation};

/// Free swing of the linkage: muscles off, damping zero, hip fixed. Total
/// mechanical energy (kinetic, gravitational, passive elastic) is conserved.
#[test]
fn free_swing_conserves_mechanical_energy() {
    let p = common::flagship();
    let mut model: Model = p.ocp.model.clone();
    model.muscles.clear();
    model.linkage.hip.amplitude = 0.0;
    for j in &mut model.joints {
        j.damping = 0.0;
    }
    let l = model.layout();
    let x0 = p.ocp.initial_state(0.0)[..2 * l.joints].to_vec();
    let energy = |x: &[f64]| -> (f64, f64) {
        let q = &x[..l.joints];
        let qd = &x[l.joints..];
        let mech = model.linkage.mechanical_energy(q, qd);
        let elastic: f64 = model
            .joints
            .iter()
            .zip(q)
            .map(|(j, &a)| j.elastic_energy(a))
            .sum();
        let scale = mech.abs() + elastic.abs();
        (mech + elastic, scale)
    };
    let time: Vec<f64> = (0..=450).map(|i| i as f64 * 1e-3).collect();
    let traj =
        simulate(&model, &time, &x0, &Stimulation::Constant(0.0), 100).expect("simulation runs");
    let (e0, scale) = energy(&traj.states[0]);
    let worst = traj
        .states
        .iter()
        .map(|x| (energy(x).0 - e0).abs())
        .fold(0.0f64, f64::max)
        / scale;
    println!("free swing: energy drift {worst:.2e} (relative) over 0.45 s, dt = 1e-5 s");
    assert!(worst < 1e-6, "energy drift {worst:e}");
    // The swing really moves.
    let moved = (traj.states.last().unwrap()[1] - x0[1]).abs();
    assert!(moved > 0.1, "knee moved only {moved} rad");
}

/// Inverse dynamics (32) of a forward-simulated motion returns the moments
/// that drove it.
#[test]
fn inverse_dynamics_returns_the_driving_moments() {
    let p = common::flagship();
    let model = &p.ocp.model;
    let l = model.layout();
    let x0 = p.ocp.initial_state(0.05);
    let traj = simulate(model, &p.grid_times(), &x0, &Stimulation::Constant(0.05), 8)
        .expect("simulation runs");
    let mut ev = NodeEval::<f64>::new(model);
    let mut worst: f64 = 0.0;
    for (i, x) in traj.states.iter().enumerate() {
        let t = traj.time[i];
        model.eval(x, &traj.controls[i], t, false, &mut ev).unwrap();
        let qdd: Vec<f64> = (0..l.joints).map(|j| ev.f[l.velocity(j)]).collect();
        let tau = model.inverse_dynamics(&x[..l.joints], &x[l.joints..2 * l.joints], &qdd, t);
        for j in 0..l.joints {
            let driving = ev.muscle_moment[j] + ev.passive_moment[j] + ev.damping_moment[j];
            worst = worst.max((tau[j] - driving).abs() / (1.0 + driving.abs()));
        }
    }
    println!("inverse dynamics: worst relative mismatch {worst:.2e}");
    assert!(worst < 1e-8, "mismatch {worst:e}");
}

/// A muscle held at the length where its CE is optimal and its SE carries
/// P, fully stimulated, settles at its maximum isometric force P.
#[test]
fn isometric_muscle_under_full_stimulation_settles_at_p() {
    let p = common::flagship();
    let model = &p.ocp.model;
    for mus in &model.muscles {
        let m = &mus.params;
        let s = &model.smoothing;
        let length = m.optimal_ce_length + m.tendon_slack_length + m.tendon_stretch_at_max_force;
        let (mut g, mut e) = (0.0f64, 1.05f64);
        let dt = 1e-4;
        for _ in 0..30000 {
            let f_se = tendon_force(m, s, length, e).0;
            let f_i = isometric_force(m, g, e).0;
            let de = ce_velocity(m, s, f_se / f_i).0;
            g += dt * m.excitation_rate * (1.0 - g);
            e += dt * de;
        }
        let f = tendon_force(m, s, length, e).0;
        let rel = (f - m.max_isometric_force).abs() / m.max_isometric_force;
        println!(
            "{}: settles at {:.1} N (P = {:.1} N), eps = {e:.5}",
            m.name, f, m.max_isometric_force
        );
        // Full stimulation drives the calcium to 1, where the active state
        // q(1) = 1 - 0.995 exp(-b1) falls short of 1 by 0.1 % (b1 = 6.9) or less.
        let q1 = colloc::model::muscle::active_state(m, 1.0f64).0;
        assert!(
            rel < (1.0 - q1) + 1e-4,
            "{} settles at {f}, P = {}",
            m.name,
            m.max_isometric_force
        );
    }
}

/// Moment arms equal -dL/dq (central differences of the path length).
#[test]
fn moment_arms_equal_minus_dl_dq() {
    let p = common::flagship();
    let model = &p.ocp.model;
    let l = model.layout();
    let mut rng = common::rng(7);
    for _ in 0..200 {
        let (x, _, _) = common::random_point(model, &mut rng);
        let q = &x[..l.joints];
        let arms = model.moment_arms(q);
        for j in 0..l.joints {
            let h = 1e-6;
            let mut qp = q.to_vec();
            let mut qm = q.to_vec();
            qp[j] += h;
            qm[j] -= h;
            let (kp, km) = (model.linkage.kinematics(&qp), model.linkage.kinematics(&qm));
            for (k, mus) in model.muscles.iter().enumerate() {
                let dl =
                    (mus.path.evaluate(&kp).length - mus.path.evaluate(&km).length) / (2.0 * h);
                assert!(
                    (arms[k][j] + dl).abs() < 1e-8,
                    "{} at joint {j}: r = {}, -dL/dq = {}",
                    mus.params.name,
                    arms[k][j],
                    -dl
                );
                if !mus.path.crosses(j) {
                    assert!(
                        arms[k][j].abs() < 1e-12,
                        "{} has a moment arm {} about a joint it does not cross",
                        mus.params.name,
                        arms[k][j]
                    );
                }
            }
        }
    }
}
