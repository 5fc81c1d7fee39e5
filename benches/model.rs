//! The model at one node of the flagship (problems/davy_audu_1987.json), in
//! the explicit and the implicit form of the CE dynamics:
//! - `f`: the state derivative f(x, u, t) alone (`Model::eval` without the
//!   Jacobian, as a simulation step uses it);
//! - `f_and_jacobian`: f with its sparse Jacobian and the energy gradient
//!   (what the transcription asks at every point);
//! - `hessian`: one exact Hessian of the node's Lagrangian terms
//!   (`HessianEvaluator::hessian`, forward-mode dual numbers with three
//!   derivative parts: one pass along the joint angles, one along the joint
//!   velocities, one per muscle);
//! - `hessian_reference`: the straightforward full dual pass per direction
//!   that tests/model_derivatives.rs checks `hessian` against.
//!
//! The point is a random state, control and time of the physiological range
//! (seeded, as the derivative tests draw them) with random multipliers.
//! `cargo bench --bench model`.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};

use colloc::model::{HessianEvaluator, NodeEval};

fn bench(c: &mut Criterion) {
    let p = common::flagship();
    for implicit in [false, true] {
        let model = common::with_ce_dynamics(&p.ocp.model, implicit);
        let mut rng = common::rng(7);
        let (x, u, t) = common::random_point_with_ce_velocities(&model, &mut rng);
        let (mu, nu) = common::random_multipliers(&model, &mut rng);
        let sigma = 0.7;
        let form = if implicit { "implicit" } else { "explicit" };
        let mut g = c.benchmark_group(format!("model_one_node_{form}"));

        let mut ev = NodeEval::<f64>::new(&model);
        g.bench_function("f", |b| {
            b.iter(|| {
                model
                    .eval(black_box(&x), black_box(&u), t, false, &mut ev)
                    .unwrap()
            })
        });
        g.bench_function("f_and_jacobian", |b| {
            b.iter(|| {
                model
                    .eval(black_box(&x), black_box(&u), t, true, &mut ev)
                    .unwrap()
            })
        });

        let mut hess = HessianEvaluator::new(&model);
        let mut vals = vec![0.0; hess.structure.len()];
        g.bench_function("hessian", |b| {
            b.iter(|| {
                vals.fill(0.0);
                hess.hessian(
                    &model,
                    black_box(&x),
                    black_box(&u),
                    t,
                    &mu,
                    &nu,
                    sigma,
                    &mut vals,
                )
                .unwrap()
            })
        });
        g.bench_function("hessian_reference", |b| {
            b.iter(|| {
                vals.fill(0.0);
                hess.hessian_reference(
                    &model,
                    black_box(&x),
                    black_box(&u),
                    t,
                    &mu,
                    &nu,
                    sigma,
                    &mut vals,
                )
                .unwrap()
            })
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
