//! The implicit CE form's hand-derived derivatives (state equations with the
//! CE velocity as a control, the force-velocity residuals, the energy rate)
//! against central finite differences at 1000 random points.

mod common;

use colloc::model::system::CeDynamics;
use colloc::model::{Model, NodeEval};
use rand::Rng;

const POINTS: usize = 1000;

fn implicit_model() -> Model {
    let mut m = common::flagship().ocp.model;
    m.ce_dynamics = CeDynamics::Implicit;
    m
}

/// A random point with CE velocities within the bounds the NLP gives them.
fn point(model: &Model, rng: &mut rand_chacha::ChaCha8Rng) -> (Vec<f64>, Vec<f64>, f64) {
    let (x, s, t) = common::random_point(model, rng);
    let l = model.layout();
    let mut u = s[..l.muscles].to_vec();
    for m in &model.muscles {
        let vmax = m.params.shortening_rate / m.params.hill_a;
        u.push(rng.random_range(-0.95 * vmax..0.95 * vmax));
    }
    (x, u, t)
}

#[test]
fn implicit_form_jacobians_match_finite_differences() {
    let model = implicit_model();
    let l = model.layout();
    assert!(l.implicit && l.num_controls() == 2 * l.muscles);
    let nx = l.num_states();
    let nm = l.muscles;
    let f_structure = model.jacobian_structure();
    let p_structure = model.path_jacobian_structure();
    let e_structure: Vec<(usize, usize)> = (0..l.num_z()).map(|c| (0, c)).collect();
    let mut ev = NodeEval::<f64>::new(&model);
    let mut fd = NodeEval::<f64>::new(&model);
    let mut rng = common::rng(11);
    let (mut wf, mut wp, mut we) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..POINTS {
        let (x, u, t) = point(&model, &mut rng);
        model.eval(&x, &u, t, true, &mut ev).unwrap();
        let z: Vec<f64> = x.iter().chain(&u).cloned().collect();
        let mut run = |which: usize, out: &mut [f64], z: &[f64]| {
            model.eval(&z[..nx], &z[nx..], t, false, &mut fd).unwrap();
            match which {
                0 => out.copy_from_slice(&fd.f),
                1 => out.copy_from_slice(&fd.path),
                _ => out[0] = fd.energy,
            }
        };
        let (e, h) =
            common::compare_jacobian(&f_structure, &ev.jac, nx, &z, |z, o| run(0, o, z), 1e-7);
        assert!(h.is_empty(), "f: entries missing from the structure: {h:?}");
        wf = wf.max(e);
        let (e, h) = common::compare_jacobian(
            &p_structure,
            &ev.path_jac,
            nm,
            &z,
            |z, o| run(1, o, z),
            1e-7,
        );
        assert!(
            h.is_empty(),
            "force-velocity residuals: entries missing from the structure: {h:?}"
        );
        wp = wp.max(e);
        let (e, _) = common::compare_jacobian(
            &e_structure,
            &ev.energy_grad,
            1,
            &z,
            |z, o| run(2, o, z),
            1e-7,
        );
        we = we.max(e);
    }
    println!("implicit form, worst relative errors: f {wf:.2e}, residuals {wp:.2e}, E {we:.2e}");
    assert!(
        wf < 1e-6 && wp < 1e-6 && we < 1e-6,
        "f {wf:e}, residuals {wp:e}, E {we:e}"
    );
}

/// At a CE velocity the explicit relation gives, the implicit residual vanishes:
/// the two forms describe the same muscle.
#[test]
fn implicit_residual_vanishes_on_the_explicit_solution() {
    let mut explicit = common::flagship().ocp.model;
    explicit.ce_dynamics = CeDynamics::Explicit;
    let implicit = implicit_model();
    let l = implicit.layout();
    let mut ee = NodeEval::<f64>::new(&explicit);
    let mut ei = NodeEval::<f64>::new(&implicit);
    let mut rng = common::rng(12);
    let s = &explicit.smoothing;
    let mut checked = 0;
    for _ in 0..200 {
        let (x, u, t) = common::random_point(&explicit, &mut rng);
        explicit.eval(&x, &u, t, false, &mut ee).unwrap();
        let mut ui = u.clone();
        for k in 0..l.muscles {
            ui.push(ee.muscles[k].ce_velocity);
        }
        implicit.eval(&x, &ui, t, false, &mut ei).unwrap();
        for k in 0..l.muscles {
            let ms = &ee.muscles[k];
            let rho = ms.tendon_force / ms.isometric_force;
            // Away from the two blends and the yield continuation, where the
            // forms are exact inverses of each other.
            let m = &explicit.muscles[k].params;
            let wv = s.branch_blend * m.shortening_rate / (1.0 + m.hill_a);
            if (rho - 1.0).abs() > s.branch_blend
                && rho < m.yield_ratio - s.yield_margin
                && ms.ce_velocity.abs() > 1.5 * wv
                && rho > 1e-3
            {
                let scale = ms.tendon_force.abs().max(1.0) / m.max_isometric_force;
                assert!(
                    ei.path[k].abs() < 1e-9 * scale.max(1e-3),
                    "{}: residual {}",
                    m.name,
                    ei.path[k]
                );
                checked += 1;
            }
        }
        // The state equations agree too.
        for r in 0..l.num_states() {
            assert!((ei.f[r] - ee.f[r]).abs() <= 1e-12 * (1.0 + ee.f[r].abs()));
        }
    }
    assert!(
        checked > 100,
        "only {checked} muscle states were in the comparable range"
    );
}

/// With one force-velocity relation the two forms are one muscle everywhere,
/// the blend near isometric and the continuation past the yield ratio
/// included: at the CE velocity the explicit form computes, the implicit
/// residual vanishes to rounding, and for every flagship muscle
/// `ce_velocity` inverts `force_velocity_ratio` across the NLP's whole range.
#[test]
fn explicit_and_implicit_forms_agree_everywhere() {
    use colloc::model::muscle::{ce_velocity, ce_velocity_bounds, force_velocity_ratio};
    let mut explicit = common::flagship().ocp.model;
    explicit.ce_dynamics = CeDynamics::Explicit;
    let implicit = implicit_model();
    let l = implicit.layout();
    let s = explicit.smoothing;
    let mut ee = NodeEval::<f64>::new(&explicit);
    let mut ei = NodeEval::<f64>::new(&implicit);
    let mut rng = common::rng(13);
    let (mut blend, mut continued) = (0, 0);
    for _ in 0..POINTS {
        let (x, u, t) = common::random_point(&explicit, &mut rng);
        explicit.eval(&x, &u, t, false, &mut ee).unwrap();
        let mut ui = u.clone();
        ui.extend(ee.muscles.iter().map(|ms| ms.ce_velocity));
        implicit.eval(&x, &ui, t, false, &mut ei).unwrap();
        for k in 0..l.muscles {
            let ms = &ee.muscles[k];
            let m = &explicit.muscles[k].params;
            let rho = ms.tendon_force / ms.isometric_force;
            let v = ms.ce_velocity;
            if (rho - 1.0).abs() < s.branch_blend {
                blend += 1;
            }
            if rho > m.yield_ratio - s.yield_margin {
                continued += 1;
            }
            // F_I rho(v) carries v's rounding times F_I |v| rho'(v).
            let (_, drho) = force_velocity_ratio(m, &s, v);
            let scale = ms.tendon_force + v.abs() * drho * ms.isometric_force;
            let tol = 1e-13 * scale / m.max_isometric_force + 1e-16;
            assert!(
                ei.path[k].abs() < tol,
                "{}: residual {:e} at rho {rho}, v {v}",
                m.name,
                ei.path[k]
            );
        }
        for r in 0..l.num_states() {
            assert!((ei.f[r] - ee.f[r]).abs() <= 1e-12 * (1.0 + ee.f[r].abs()));
        }
    }
    assert!(
        blend > 20 && continued > 100,
        "{blend} points in the blend, {continued} past rho_c"
    );
    for mu in &explicit.muscles {
        let m = &mu.params;
        let (lo, hi) = ce_velocity_bounds(m);
        let mut worst: f64 = 0.0;
        for i in 0..=20000 {
            let v = lo + (hi - lo) * i as f64 / 20000.0;
            let rho = force_velocity_ratio(m, &s, v).0;
            worst = worst.max((ce_velocity(m, &s, rho).0 - v).abs());
        }
        assert!(worst < 1e-12, "{}: |v(rho(v)) - v| up to {worst:e}", m.name);
    }
}
