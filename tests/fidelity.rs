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
