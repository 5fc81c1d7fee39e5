//! One evaluation of each NLP callback on the flagship
//! (problems/davy_audu_1987.json, its settings: trapezoidal, 101 nodes,
//! implicit CE dynamics) at the transcription's start point, and one
//! objective-and-gradient evaluation of the shooting back-end.
//!
//! - `nlp_flagship/{objective,gradient,constraints,jacobian,hessian}`: each
//!   call at a fresh point (the iterations alternate between the start
//!   point and a copy with one variable moved by 1e-9), so the per-point
//!   model evaluations the transcription caches per x are redone every
//!   time, as Ipopt's calls at a new iterate do; `gradient` and `jacobian`
//!   include the model's Jacobians, `hessian` one exact Hessian of the
//!   Lagrangian (seeded random multipliers);
//! - `shooting_flagship/objective_and_gradient`: one integration of the
//!   state equations (Hamming, the default substeps) and its discrete
//!   adjoint, from the cg back-end's constant start.
//!
//! `cargo bench --bench nlp`.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use rand::Rng;

use colloc::backend::shooting::{self, objective::ShootingObjective};
use colloc::transcription::Transcription;
use colloc_nlp::Nlp;

/// The start point and a copy one variable away from it.
fn two_points(x0: &[f64]) -> [Vec<f64>; 2] {
    let mut x1 = x0.to_vec();
    x1[0] += 1e-9;
    [x0.to_vec(), x1]
}

fn bench(c: &mut Criterion) {
    let p = common::flagship();
    let col = &p.solver.collocation;
    let mut nlp = Transcription::new(
        &p.ocp,
        col.scheme,
        &p.grid,
        col.start_stimulation,
        col.muscle_dynamics,
    );
    let n = nlp.num_variables();
    let m = nlp.num_constraints();
    let mut x0 = vec![0.0; n];
    nlp.initial_point(&mut x0);
    let xs = two_points(&x0);
    let mut rng = common::rng(11);
    let lambda: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut grad = vec![0.0; n];
    let mut g = vec![0.0; m];
    let mut jac = vec![0.0; nlp.jacobian_structure().len()];
    let mut hess = vec![0.0; nlp.hessian_structure().len()];

    let mut group = c.benchmark_group("nlp_flagship");
    let mut k = 0usize;
    let mut next = || {
        k += 1;
        &xs[k % 2]
    };
    group.bench_function("objective", |b| {
        b.iter(|| nlp.objective(black_box(next())).unwrap())
    });
    group.bench_function("gradient", |b| {
        b.iter(|| assert!(nlp.gradient(black_box(next()), &mut grad)))
    });
    group.bench_function("constraints", |b| {
        b.iter(|| assert!(nlp.constraints(black_box(next()), &mut g)))
    });
    group.bench_function("jacobian", |b| {
        b.iter(|| assert!(nlp.jacobian_values(black_box(next()), &mut jac)))
    });
    group.bench_function("hessian", |b| {
        b.iter(|| assert!(nlp.hessian_values(black_box(next()), 1.0, &lambda, &mut hess)))
    });
    group.finish();

    let settings = &p.solver.shooting;
    let substeps = shooting::substeps(&p.ocp, &p.grid, settings);
    let mut obj = ShootingObjective::new(
        &p.ocp,
        p.grid.times(),
        substeps,
        settings.integrator,
        settings.start_stimulation,
    );
    let u0 = obj.constant_start(settings.start_stimulation);
    let mut grad = vec![0.0; obj.dimension()];
    let mut group = c.benchmark_group("shooting_flagship");
    group.sample_size(20);
    group.bench_function("objective_and_gradient", |b| {
        b.iter(|| obj.evaluate(black_box(&u0), Some(&mut grad)).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
