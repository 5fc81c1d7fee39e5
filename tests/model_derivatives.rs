//! Every hand-derived derivative of the model against central finite
//! differences, at 1000 random states and controls of the flagship model
//! (and of the imported subject01 model, whose knee translates, whose
//! quadriceps points move with the knee and whose pelvis is prescribed).

mod common;

use colloc::model::{HessianEvaluator, NodeEval};

const POINTS: usize = 1000;
const TOL: f64 = 1e-6;

#[test]
fn state_equation_jacobian_matches_finite_differences() {
    state_jacobian_check(&common::flagship());
}

#[test]
fn imported_state_equation_jacobian_matches_finite_differences() {
    state_jacobian_check(&common::imported());
}

fn state_jacobian_check(p: &colloc::problem::Problem) {
    let model = &p.ocp.model;
    let l = model.layout();
    let nx = l.num_states();
    let structure = model.jacobian_structure();
    let mut ev = NodeEval::<f64>::new(model);
    let mut fd_ev = NodeEval::<f64>::new(model);
    let mut rng = common::rng(1);
    let mut worst: f64 = 0.0;
    for _ in 0..POINTS {
        let (x, u, t) = common::random_point(model, &mut rng);
        model.eval(&x, &u, t, true, &mut ev).unwrap();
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
        assert!(
            holes.is_empty(),
            "entries missing from the structure: {holes:?}"
        );
        worst = worst.max(err);
    }
    println!("df/dz: worst relative error {worst:.2e} over {POINTS} points");
    assert!(worst < TOL, "worst relative error {worst:e}");
}

#[test]
fn energy_rate_gradient_matches_finite_differences() {
    let p = common::flagship();
    let model = &p.ocp.model;
    let l = model.layout();
    let nx = l.num_states();
    let nz = l.num_z();
    let structure: Vec<(usize, usize)> = (0..nz).map(|c| (0, c)).collect();
    let mut ev = NodeEval::<f64>::new(model);
    let mut fd_ev = NodeEval::<f64>::new(model);
    let mut rng = common::rng(2);
    let mut worst: f64 = 0.0;
    for _ in 0..POINTS {
        let (x, u, t) = common::random_point(model, &mut rng);
        model.eval(&x, &u, t, true, &mut ev).unwrap();
        let z: Vec<f64> = x.iter().chain(&u).cloned().collect();
        let (err, _) = common::compare_jacobian(
            &structure,
            &ev.energy_grad,
            1,
            &z,
            |z, out| {
                model
                    .eval(&z[..nx], &z[nx..], t, false, &mut fd_ev)
                    .unwrap();
                out[0] = fd_ev.energy;
            },
            1e-7,
        );
        worst = worst.max(err);
    }
    println!("dE/dz: worst relative error {worst:.2e} over {POINTS} points");
    assert!(worst < TOL, "worst relative error {worst:e}");
}

#[test]
fn objective_integrand_gradient_matches_finite_differences() {
    // The integrand of eq. (1): z' H z + G E, as the transcription assembles it.
    let p = common::flagship();
    let ocp = &p.ocp;
    let model = &p.ocp.model;
    let l = model.layout();
    let nx = l.num_states();
    let nz = l.num_z();
    let structure: Vec<(usize, usize)> = (0..nz).map(|c| (0, c)).collect();
    let mut ev = NodeEval::<f64>::new(model);
    let mut rng = common::rng(3);
    let mut worst: f64 = 0.0;
    let mut xr = vec![0.0; nx];
    let integrand = |z: &[f64], t: f64, ev: &mut NodeEval<f64>, xr: &mut [f64]| -> f64 {
        ocp.reference.state_at(t, xr);
        model.eval(&z[..nx], &z[nx..], t, false, ev).unwrap();
        ocp.weights.tracking(&z[..nx], xr, 0.0, None) + ocp.weights.energy * ev.energy
    };
    for _ in 0..POINTS {
        let (x, u, t) = common::random_point(model, &mut rng);
        let z: Vec<f64> = x.iter().chain(&u).cloned().collect();
        model.eval(&x, &u, t, true, &mut ev).unwrap();
        let mut grad: Vec<f64> = ev
            .energy_grad
            .iter()
            .map(|g| g * ocp.weights.energy)
            .collect();
        ocp.reference.state_at(t, &mut xr);
        ocp.weights.tracking(&x, &xr, 1.0, Some(&mut grad[..nx]));
        let mut fd_ev = NodeEval::<f64>::new(model);
        let mut xr2 = vec![0.0; nx];
        let (err, _) = common::compare_jacobian(
            &structure,
            &grad,
            1,
            &z,
            |z, out| {
                out[0] = integrand(z, t, &mut fd_ev, &mut xr2);
            },
            1e-7,
        );
        worst = worst.max(err);
    }
    println!("integrand gradient: worst relative error {worst:.2e} over {POINTS} points");
    assert!(worst < TOL, "worst relative error {worst:e}");
}

#[test]
fn a_deliberately_wrong_derivative_fails_the_check() {
    let p = common::flagship();
    let model = &p.ocp.model;
    let l = model.layout();
    let nx = l.num_states();
    let structure = model.jacobian_structure();
    let mut ev = NodeEval::<f64>::new(model);
    let mut fd_ev = NodeEval::<f64>::new(model);
    let mut rng = common::rng(4);
    let (x, u, t) = common::random_point(model, &mut rng);
    model.eval(&x, &u, t, true, &mut ev).unwrap();
    let z: Vec<f64> = x.iter().chain(&u).cloned().collect();
    // Every entry that is not near zero (common::FLOOR), wrong by one part
    // in 1e4, must be caught.
    let mut caught = 0;
    for k in 0..structure.len() {
        let row = structure[k].0;
        let row_max = structure
            .iter()
            .zip(&ev.jac)
            .filter(|((r, _), _)| *r == row)
            .fold(0.0f64, |a, (_, v)| a.max(v.abs()));
        if ev.jac[k].abs() < common::FLOOR * row_max.max(ev.f[row].abs()) {
            continue;
        }
        let mut wrong = ev.jac.clone();
        wrong[k] *= 1.0 + 1e-4;
        let (err, _) = common::compare_jacobian(
            &structure,
            &wrong,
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
        assert!(
            err > TOL,
            "a wrong entry {k} {:?} went unnoticed (error {err:e})",
            structure[k]
        );
        caught += 1;
    }
    assert!(
        caught > structure.len() / 2,
        "only {caught} entries were tried"
    );
    // And a missing entry is reported as a hole.
    let (_, holes) = common::compare_jacobian(
        &structure[1..],
        &ev.jac[1..],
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
    assert!(!holes.is_empty());
}

#[test]
fn exact_hessian_matches_finite_differences_of_the_exact_jacobian() {
    hessian_check(&common::flagship());
}

#[test]
fn imported_exact_hessian_matches_finite_differences_of_the_exact_jacobian() {
    hessian_check(&common::imported());
}

fn hessian_check(p: &colloc::problem::Problem) {
    let model = &p.ocp.model;
    let l = model.layout();
    let nx = l.num_states();
    let nz = l.num_z();
    let jac_structure = model.jacobian_structure();
    let mut hess = HessianEvaluator::new(model);
    let structure = hess.structure.clone();
    let mut ev = NodeEval::<f64>::new(model);
    let mut rng = common::rng(5);
    let mut worst: f64 = 0.0;
    use rand::Rng;
    for _ in 0..300 {
        let (x, u, t) = common::random_point(model, &mut rng);
        let mu: Vec<f64> = (0..nx).map(|_| rng.random_range(-1.0..1.0)).collect();
        let sigma = rng.random_range(0.0..2.0);
        let mut vals = vec![0.0; structure.len()];
        hess.hessian(model, &x, &u, t, &mu, &[], sigma, &mut vals)
            .unwrap();
        // Gradient of the Lagrangian mu' f + sigma E from the exact Jacobian.
        let z: Vec<f64> = x.iter().chain(&u).cloned().collect();
        let mut lower_structure = Vec::new();
        let mut lower_vals = Vec::new();
        for (k, &(r, c)) in structure.iter().enumerate() {
            lower_structure.push((r, c));
            lower_vals.push(vals[k]);
            if r != c {
                lower_structure.push((c, r));
                lower_vals.push(vals[k]);
            }
        }
        let (err, holes) = common::compare_jacobian(
            &lower_structure,
            &lower_vals,
            nz,
            &z,
            |z, out| {
                model.eval(&z[..nx], &z[nx..], t, true, &mut ev).unwrap();
                for (o, g) in out.iter_mut().zip(&ev.energy_grad) {
                    *o = sigma * g;
                }
                for (k, &(r, c)) in jac_structure.iter().enumerate() {
                    out[c] += mu[r] * ev.jac[k];
                }
            },
            1e-6,
        );
        assert!(
            holes.is_empty(),
            "Hessian entries missing from the structure: {holes:?}"
        );
        worst = worst.max(err);
    }
    println!("Hessian: worst relative error {worst:.2e}");
    assert!(worst < 1e-5, "worst relative error {worst:e}");
}

#[test]
fn optimized_hessian_equals_the_full_dual_pass_per_direction() {
    // `hessian` re-evaluates, per pass, only what its directions change (one
    // pass along the joint angles, one along the joint velocities, one per
    // muscle); `hessian_reference` runs the whole Jacobian on dual numbers
    // once per nonlinear variable. They must agree to rounding. The
    // flagship has three joints, knee_small.json one (two of each pass's
    // three derivative parts unused) and the segment reading of the damping.
    use rand::Rng;
    for (name, p, seed) in [
        ("flagship", common::flagship(), 21),
        ("knee_small", common::small(), 23),
        ("imported subject01", common::imported(), 25),
    ] {
        for implicit in [false, true] {
            let model = common::with_ce_dynamics(&p.ocp.model, implicit);
            let mut hess = HessianEvaluator::new(&model);
            let len = hess.structure.len();
            let mut rng = common::rng(seed + u64::from(implicit));
            let mut worst: f64 = 0.0;
            for i in 0..200 {
                let (x, u, t) = common::random_point_with_ce_velocities(&model, &mut rng);
                let (mu, nu) = common::random_multipliers(&model, &mut rng);
                let sigma = if i % 10 == 0 {
                    0.0
                } else {
                    rng.random_range(0.0..2.0)
                };
                // Both add into `values`: start from the same contents.
                let start: Vec<f64> = (0..len).map(|_| rng.random_range(-1.0..1.0)).collect();
                let mut fast = start.clone();
                let mut reference = start.clone();
                hess.hessian(&model, &x, &u, t, &mu, &nu, sigma, &mut fast)
                    .unwrap();
                hess.hessian_reference(&model, &x, &u, t, &mu, &nu, sigma, &mut reference)
                    .unwrap();
                let scale = reference.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                for (k, (a, b)) in fast.iter().zip(&reference).enumerate() {
                    let err = (a - b).abs()
                        / a.abs()
                            .max(b.abs())
                            .max(1e-9 * scale)
                            .max(f64::MIN_POSITIVE);
                    assert!(
                    err < 1e-12,
                    "{name}, implicit {implicit}, point {i}, entry {k} {:?}: {a:e} vs reference {b:e}",
                    hess.structure[k]
                );
                    worst = worst.max(err);
                }
            }
            println!("{name}, implicit {implicit}: optimized vs reference Hessian, worst relative difference {worst:.1e}");
        }
    }
}
