//! The shooting back-end's integrator and gradient:
//!
//! - Hamming's predictor-corrector (and the Runge-Kutta it starts with) is
//!   fourth order: on a smooth system with a known solution the error falls
//!   about 16 times per halving of the step;
//! - the controls enter piecewise linearly between nodes (integrated exactly);
//! - the adjoint gradient of the shooting objective equals central finite
//!   differences of the same objective at random control histories, some
//!   stimulations on their bounds, with free initial muscle states.

mod common;

use colloc::backend::shooting::dynamics::Dynamics;
use colloc::backend::shooting::objective::{simpson_weights, ShootingObjective};
use colloc::backend::shooting::tape::{Integrator, Tape};
use colloc::model::system::EvalError;
use rand::Rng;
use sprs::CsMatView;

/// y1' = y2, y2' = -w^2 y1 + u (a driven oscillator), y3' = u: with u
/// linear in time between nodes.
struct Oscillator {
    w: f64,
    indptr: Vec<usize>,
    indices: Vec<usize>,
}

impl Oscillator {
    fn new(w: f64) -> Self {
        // Rows: y1' (col y2), y2' (cols y1, u), y3' (col u); z = (y1, y2, y3, u).
        Oscillator {
            w,
            indptr: vec![0, 1, 3, 4],
            indices: vec![1, 0, 3, 3],
        }
    }
}

impl Dynamics for Oscillator {
    fn states(&self) -> usize {
        3
    }
    fn controls(&self) -> usize {
        1
    }
    fn jacobian_len(&self) -> usize {
        4
    }
    fn rates(
        &mut self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        f: &mut [f64],
        jac: Option<&mut [f64]>,
    ) -> Result<(), EvalError> {
        f[0] = x[1];
        f[1] = -self.w * self.w * x[0] + u[0];
        f[2] = u[0];
        if let Some(j) = jac {
            j.copy_from_slice(&[1.0, -self.w * self.w, 1.0, 1.0]);
        }
        Ok(())
    }
    fn jacobian<'a>(&'a self, values: &'a [f64]) -> CsMatView<'a, f64> {
        CsMatView::try_new((3, 4), &self.indptr[..], &self.indices[..], values)
            .expect("a valid pattern")
    }
}

/// The error at t = 2 of y1 for an undriven oscillator (y1 = cos(w t)).
fn oscillator_error(method: Integrator, nodes: usize, substeps: usize) -> f64 {
    let w = 2.0;
    let time: Vec<f64> = (0..nodes)
        .map(|i| 2.0 * i as f64 / (nodes - 1) as f64)
        .collect();
    let mut tape = Tape::new();
    let mut sys = Oscillator::new(w);
    let controls = vec![vec![0.0]; nodes];
    tape.integrate(
        &mut sys,
        method,
        &time,
        substeps,
        &[1.0, 0.0, 0.0],
        &controls,
    )
    .expect("integrates");
    (tape.grid_state(nodes - 1)[0] - (2.0 * w).cos()).abs()
}

#[test]
fn hamming_and_runge_kutta_are_fourth_order() {
    for method in [Integrator::Hamming, Integrator::Rk4] {
        let errors: Vec<f64> = [1, 2, 4, 8]
            .iter()
            .map(|&m| oscillator_error(method, 21, 2 * m))
            .collect();
        let ratios: Vec<f64> = errors.windows(2).map(|e| e[0] / e[1]).collect();
        println!("{method}: errors {errors:?}, ratios {ratios:.2?}");
        // Fourth order: about 16 per halving. Hamming's final modifier
        // (the 9/121 mop-up of the corrector's error estimate) removes the
        // leading error term on this linear system, so it does better (about 36).
        let range = match method {
            Integrator::Rk4 => 13.0..20.0,
            Integrator::Hamming => 13.0..45.0,
        };
        for r in &ratios {
            assert!(
                range.contains(r),
                "{method}: error ratio per halving {r} (errors {errors:?})"
            );
        }
    }
}

/// Largest error of y3 = integral of u over the nodes, u linear between
/// nodes with kinks at the nodes.
fn control_integral_error(method: Integrator, substeps: usize) -> f64 {
    let nodes = 7;
    let time: Vec<f64> = (0..nodes).map(|i| 0.1 * i as f64).collect();
    let u: Vec<Vec<f64>> = (0..nodes)
        .map(|i| vec![((i * 7) % 5) as f64 * 0.2])
        .collect();
    let mut tape = Tape::new();
    tape.integrate(
        &mut Oscillator::new(1.0),
        method,
        &time,
        substeps,
        &[0.0, 0.0, 0.0],
        &u,
    )
    .unwrap();
    let mut exact = 0.0;
    let mut worst = 0.0f64;
    for i in 1..nodes {
        exact += 0.5 * 0.1 * (u[i - 1][0] + u[i][0]);
        worst = worst.max((tape.grid_state(i)[2] - exact).abs());
    }
    worst
}

#[test]
fn piecewise_linear_controls_enter_as_linear_between_nodes() {
    // Runge-Kutta steps stay inside an interval, where u is linear: exact.
    assert!(control_integral_error(Integrator::Rk4, 3) < 1e-13);
    // Hamming's history reaches across the kinks at the nodes: not exact,
    // but the error falls at least like h^2 as the steps shrink.
    let e: Vec<f64> = [3, 6, 12, 24]
        .iter()
        .map(|&m| control_integral_error(Integrator::Hamming, m))
        .collect();
    println!("Hamming, integral of a kinked u: errors {e:?}");
    for w in e.windows(2) {
        assert!(w[0] / w[1] > 3.5, "errors {e:?}");
    }
}

#[test]
fn simpson_weights_integrate_cubics_exactly() {
    for n in [3, 4, 5, 8, 101] {
        let h = 0.45 / (n - 1) as f64;
        let w = simpson_weights(n, h);
        let integral: f64 = (0..n)
            .map(|i| {
                let t = i as f64 * h;
                w[i] * (1.0 + t - 3.0 * t * t + 2.0 * t * t * t)
            })
            .sum();
        let tf: f64 = 0.45;
        let exact = tf + tf.powi(2) / 2.0 - tf.powi(3) + tf.powi(4) / 2.0;
        assert!(
            (integral - exact).abs() < 1e-14,
            "{n} nodes: {integral} vs {exact}"
        );
    }
}

/// The derivative of the objective in p[i] by central differences (the
/// objective is defined beyond the bounds) at steps 1e-4 to 3e-8: the
/// estimate of the step whose neighbour agrees with it best (the objective
/// curves sharply near the tendon's slack, where large steps are wrong and
/// small ones are rounding).
fn converged_difference(obj: &mut ShootingObjective, p: &[f64], i: usize) -> f64 {
    let mut f = |v: f64| {
        let mut q = p.to_vec();
        q[i] = v;
        obj.evaluate(&q, None).expect("evaluates").total
    };
    let steps = [1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8];
    let d: Vec<f64> = steps
        .iter()
        .map(|&h| (f(p[i] + h) - f(p[i] - h)) / (2.0 * h))
        .collect();
    let k = (0..d.len() - 1)
        .min_by(|&a, &b| (d[a] - d[a + 1]).abs().total_cmp(&(d[b] - d[b + 1]).abs()))
        .unwrap();
    d[k + 1]
}

/// Relative agreement of the adjoint gradient with central differences at
/// a random control history (a quarter of the stimulations on a bound, the
/// difference one-sided there).
fn gradient_error(
    problem: &colloc::problem::Problem,
    tf: f64,
    nodes: usize,
    substeps: usize,
    seed: u64,
) -> f64 {
    let ocp = &problem.ocp;
    let time = colloc::ocp::Grid::new(ocp.t0, tf, nodes).times();
    // Free initial muscle states at calcium 0.2 and their isometric
    // equilibrium: tendons taut (near slack the objective bends on a scale
    // of 1e-7 in the CE length, below what differences resolve).
    let mut obj = ShootingObjective::new(ocp, time, substeps, Integrator::Hamming, 0.2);
    let n = obj.dimension();
    let (mut lo, mut hi) = (vec![0.0; n], vec![0.0; n]);
    obj.bounds(&mut lo, &mut hi);
    let mut rng = common::rng(seed);
    let mut p = obj.constant_start(0.05);
    let nc = n - (n - p.len()).min(n);
    for (i, v) in p.iter_mut().enumerate() {
        if i < nodes * ocp.model.layout().muscles {
            *v = match rng.random_range(0..4) {
                0 => lo[i],
                _ => rng.random_range(0.0..0.3),
            };
        } else {
            *v = (*v + rng.random_range(-0.002..0.002)).clamp(lo[i], hi[i]);
        }
    }
    let _ = nc;
    let mut grad = vec![0.0; n];
    if obj.evaluate(&p, Some(&mut grad)).is_none() {
        panic!("the objective cannot be evaluated: {:?}", obj.last_error);
    }
    let scale = grad.iter().fold(0.0f64, |a, g| a.max(g.abs()));
    let mut worst = 0.0f64;
    for i in 0..n {
        let fd = converged_difference(&mut obj, &p, i);
        let err = (grad[i] - fd).abs() / grad[i].abs().max(fd.abs()).max(1e-3 * scale);
        if err > 1e-6 {
            eprintln!(
                "entry {i}: adjoint {:e}, fd {fd:e}, p {} [{}, {}]",
                grad[i], p[i], lo[i], hi[i]
            );
        }
        worst = worst.max(err);
    }
    worst
}

#[test]
fn adjoint_gradient_matches_finite_differences() {
    let small = common::small_free();
    let e = gradient_error(&small, 0.45, 11, 32, 1);
    println!("knee_small, 11 nodes, 32 substeps: worst relative error {e:.2e}");
    assert!(e < 1e-6, "knee_small: {e:e}");
    let flagship = common::flagship();
    // The first 50 ms (stiff CE dynamics need steps of about 0.1 ms).
    let e = gradient_error(&flagship, 0.05, 6, 100, 2);
    println!("flagship, first 50 ms, 6 nodes, 100 substeps: worst relative error {e:.2e}");
    assert!(e < 1e-6, "flagship: {e:e}");
}

/// Conjugate-gradient shooting on knee_small reaches Ipopt's objective
/// there (both scored by the trapezoidal rule on the nodes, as trapezoidal
/// collocation scores its objective) within 1 % in 40 iterations.
#[test]
fn cg_shooting_reaches_ipopt_on_knee_small() {
    use colloc::backend::{collocation, shooting, Silent, Status};
    let p = common::small();
    let mut ipopt = p.solver.collocation.clone();
    ipopt.set_ipopt("print_level", colloc_ipopt::OptionValue::Int(0));
    let ip = collocation::solve(&p.ocp, &p.grid, &ipopt, None, &mut Silent).expect("Ipopt runs");
    assert_eq!(ip.status, Status::Solved, "{}", ip.message);
    let j_ipopt = ip.objective.unwrap().total;
    let settings = shooting::ShootingSettings {
        max_iter: 40,
        ..p.solver.shooting.clone()
    };
    let cg = shooting::solve(&p.ocp, &p.grid, &settings, None, &mut Silent).expect("CG runs");
    let traj = cg.trajectory().expect("a trajectory");
    let j_cg = p.ocp.objective_on_nodes(traj).total;
    println!(
        "knee_small: Ipopt {j_ipopt:.6}, CG after {} iterations {j_cg:.6} (trapezoidal), {:.6} (Simpson); {}",
        cg.iterations,
        cg.objective.unwrap().total,
        cg.message
    );
    assert!(j_cg <= 1.01 * j_ipopt, "CG {j_cg} vs Ipopt {j_ipopt}");
}

/// The same check with the acceleration-tracking term on (weights per
/// joint 0.03, 0.01, 0.002 s^3/rad^2): its seeds on the node velocities go
/// through the adjoint like the tracking's.
#[test]
fn adjoint_gradient_with_acceleration_tracking_matches_finite_differences() {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(common::flagship_path()).unwrap()).unwrap();
    v["objective"]["acceleration_weight"] = serde_json::json!([0.03, 0.01, 0.002]);
    let problem = colloc::problem::Problem::from_json(&v.to_string()).unwrap();
    let e = gradient_error(&problem, 0.05, 6, 100, 3);
    println!("flagship with acceleration tracking, first 50 ms: worst relative error {e:.2e}");
    assert!(e < 1e-6, "flagship with acceleration tracking: {e:e}");
}
