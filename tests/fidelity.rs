//! The choices that bring the model closer to the paper and to physiology
//! (issue 12): the segment reading of the joint damping (16), the muscle
//! mass from the fibre, the specified initial state.

mod common;

use colloc::model::passive::DampingVelocity;
use colloc::model::{HessianEvaluator, NodeEval};
use colloc::problem::Problem;

fn with(f: impl FnOnce(&mut serde_json::Value)) -> Problem {
    let text = std::fs::read_to_string(common::path("problems/davy_audu_1987.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    f(&mut v);
    Problem::from_json(&v.to_string()).expect("the variant loads")
}

#[test]
fn segment_damping_acts_on_absolute_velocities_with_exact_derivatives() {
    let p = with(|v| v["joint_damping_velocity"] = "segment".into());
    let model = &p.ocp.model;
    assert_eq!(model.damping_velocity, DampingVelocity::Segment);
    let l = model.layout();
    let nx = l.num_states();
    let structure = model.jacobian_structure();
    let mut ev = NodeEval::<f64>::new(model);
    let mut fd_ev = NodeEval::<f64>::new(model);
    let mut hess = HessianEvaluator::new(model);
    let mut rng = common::rng(12);
    let mut worst: f64 = 0.0;
    for _ in 0..300 {
        let (x, u, t) = common::random_point(model, &mut rng);
        model.eval(&x, &u, t, true, &mut ev).unwrap();
        // M_d,j = -c1_j (qd_0 + ... + qd_j).
        let qd = &x[l.joints..2 * l.joints];
        for j in 0..l.joints {
            let v: f64 = qd[..=j].iter().sum();
            let want = -model.joints[j].damping * v;
            assert!((ev.damping_moment[j] - want).abs() <= 1e-12 * (1.0 + want.abs()));
        }
        let z: Vec<f64> = x.iter().chain(&u).cloned().collect();
        let (err, holes) = common::compare_jacobian(
            &structure,
            &ev.jac,
            nx,
            &z,
            |z, out| {
                model
                    .eval(&z[..nx], &z[nx..], t, false, &mut fd_ev)
                    .unwrap();
                out.copy_from_slice(&fd_ev.f);
            },
            1e-7,
        );
        assert!(holes.is_empty(), "entries missing: {holes:?}");
        worst = worst.max(err);
        // The fast Hessian equals the reference one bit for bit.
        let mu: Vec<f64> = (0..nx).map(|r| ((r * 7 % 5) as f64 - 2.0) * 0.3).collect();
        let (mut a, mut b) = (
            vec![0.0; hess.structure.len()],
            vec![0.0; hess.structure.len()],
        );
        hess.hessian(model, &x, &u, t, &mu, &[], 0.7, &mut a)
            .unwrap();
        hess.hessian_reference(model, &x, &u, t, &mu, &[], 0.7, &mut b)
            .unwrap();
        assert_eq!(a, b);
    }
    println!("segment damping: df/dz worst relative error {worst:.2e} over 300 points");
    assert!(worst < 1e-6, "{worst:e}");
}

#[test]
fn muscle_mass_from_the_fibre_scales_activation_and_maintenance_heat_by_the_length_ratio() {
    let fibre = with(|v| v["objective"]["muscle_mass_length"] = "optimal-fibre".into());
    let rest = with(|v| v["objective"]["muscle_mass_length"] = "rest-length".into());
    let (mf, mr) = (&fibre.ocp.model, &rest.ocp.model);
    let mut rng = common::rng(13);
    let mut ef = NodeEval::<f64>::new(mf);
    let mut er = NodeEval::<f64>::new(mr);
    for _ in 0..50 {
        let (x, u, t) = common::random_point(mf, &mut rng);
        mf.eval(&x, &u, t, false, &mut ef).unwrap();
        mr.eval(&x, &u, t, false, &mut er).unwrap();
        for k in 0..mf.muscles.len() {
            let p = &mf.muscles[k].params;
            let ratio = p.optimal_ce_length / p.rest_length;
            let (a, b) = (&ef.energy_terms[k], &er.energy_terms[k]);
            assert!(
                (a.activation - ratio * b.activation).abs()
                    <= 1e-12 * b.activation.abs().max(1e-12)
            );
            assert!(
                (a.maintenance - ratio * b.maintenance).abs()
                    <= 1e-12 * b.maintenance.abs().max(1e-12)
            );
            // The other terms do not depend on the mass.
            assert_eq!(a.shortening, b.shortening);
            assert_eq!(a.work, b.work);
            assert_eq!(a.dissipation, b.dissipation);
        }
    }
    let total = |p: &Problem| {
        p.ocp
            .model
            .muscles
            .iter()
            .map(|m| m.params.mass)
            .sum::<f64>()
    };
    println!(
        "muscle mass of the nine groups: {:.1} kg from the fibre, {:.1} kg from the rest length",
        total(&fibre),
        total(&rest)
    );
}

fn small_with(f: impl FnOnce(&mut serde_json::Value)) -> Problem {
    let text = std::fs::read_to_string(common::path("problems/knee_small.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    f(&mut v);
    Problem::from_json(&v.to_string()).expect("the variant loads")
}

#[test]
fn a_specified_initial_state_is_met_exactly_at_t0_by_every_back_end() {
    use colloc::backend::{collocation, shooting, Silent};
    use colloc::transcription::Scheme;
    for init in [
        serde_json::json!({"calcium": 0.05, "ce_length_norm": "equilibrium"}),
        serde_json::json!({"from_static": true}),
    ] {
        let p = small_with(|v| v["initial_state"] = init.clone());
        let l = p.ocp.model.layout();
        let g0 = p.ocp.initial.calcium.clone().expect("calcium fixed");
        let e0 = p
            .ocp
            .initial
            .ce_length_norm
            .clone()
            .expect("CE length fixed");
        let check = |x: &[f64], who: &str| {
            for k in 0..l.muscles {
                assert_eq!(
                    x[l.calcium(k)],
                    g0[k],
                    "{who} {init}: calcium of muscle {k}"
                );
                assert_eq!(
                    x[l.ce_length(k)],
                    e0[k],
                    "{who} {init}: CE length of muscle {k}"
                );
            }
        };
        for scheme in [Scheme::Trapezoidal, Scheme::HermiteSimpson] {
            let mut s = p.solver.collocation.clone();
            s.scheme = scheme;
            s.set_ipopt("print_level", colloc_ipopt::OptionValue::Int(0));
            let o = collocation::solve(&p.ocp, &p.grid, &s, None, &mut Silent).unwrap();
            check(&o.trajectory().unwrap().states[0], scheme.name());
        }
        let s = shooting::ShootingSettings {
            max_iter: 2,
            ..p.solver.shooting.clone()
        };
        let o = shooting::solve(&p.ocp, &p.grid, &s, None, &mut Silent).unwrap();
        check(&o.trajectory().unwrap().states[0], "cg");
    }
}

#[test]
fn the_state_from_static_optimization_carries_its_forces_at_toe_off() {
    use colloc::backend::static_opt;
    use colloc::model::NodeEval;
    let p = common::flagship();
    let m = &p.ocp.model;
    let l = m.layout();
    let st = static_opt::solve(&p.ocp, &p.grid, &p.solver.static_opt).unwrap();
    let r = st.static_result().unwrap();
    let x0 = p.ocp.initial_state(0.0);
    let mut ev = NodeEval::<f64>::new(m);
    // The measured (not the filtered) velocities at t0 differ a little from
    // the static kinematics; evaluate at the static kinematics.
    let mut x = x0.clone();
    x[..l.joints].copy_from_slice(&r.angles[0]);
    x[l.joints..2 * l.joints].copy_from_slice(&r.velocities[0]);
    m.eval(&x, &vec![0.0; l.muscles], 0.0, false, &mut ev)
        .unwrap();
    for k in 0..l.muscles {
        let (g, target) = (x0[l.calcium(k)], r.forces[0][k]);
        let ms = &ev.muscles[k];
        if g > 0.0 && g < 1.0 {
            // Carries the static force, CE isometric (F_SE = F_I).
            assert!(
                (ms.force - target).abs() < 1e-6 * target.max(1.0),
                "{k}: {} vs {target}",
                ms.force
            );
            assert!((ms.tendon_force - ms.isometric_force).abs() < 1e-6 * target.max(1.0));
        } else {
            // No force needed, or more than the CE gives: the bound's equilibrium.
            let e = m.equilibrium_ce_length(k, ms.path.length, g);
            assert_eq!(x0[l.ce_length(k)], e.clamp(0.3, 2.0));
        }
        println!(
            "{}: static force {target:.1} N, calcium {g:.4}, force {:.1} N",
            m.muscles[k].params.name, ms.force
        );
    }
}
