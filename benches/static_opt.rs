//! Static optimization on the flagship (problems/davy_audu_1987.json):
//! the whole pipeline (NERD filter, inverse dynamics, 101 force-sharing
//! solves), the filter stage alone, and one force-sharing instant.
//!
//! `cargo bench --bench static_opt`; the pipeline group reports throughput
//! in instants per second (101 per run).

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

use colloc::backend::static_opt::{self, smoothed_kinematics};
use colloc::model::frames::MAX_JOINTS as JOINTS;
use colloc::problem::Problem;
use colloc_force_sharing::{Matrix, Settings, Solver, WeightedPNorm};

fn flagship() -> Problem {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/davy_audu_1987.json");
    Problem::load(&path).expect("flagship problem loads")
}

fn bench(c: &mut Criterion) {
    let problem = flagship();
    let nodes = problem.grid_times().len() as u64;

    let mut g = c.benchmark_group("static_pipeline");
    g.throughput(Throughput::Elements(nodes));
    g.bench_function("flagship_101_instants", |b| {
        b.iter(|| {
            static_opt::solve(
                black_box(&problem.ocp),
                &problem.grid,
                &problem.solver.static_opt,
            )
            .unwrap()
        })
    });
    g.finish();

    let spec = &problem.solver.static_opt;
    let filter = spec.design_filter().unwrap();
    c.bench_function("nerd_kinematics_flagship", |b| {
        b.iter(|| smoothed_kinematics(black_box(&problem.ocp), &problem.grid, &filter).unwrap())
    });

    // One instant: mid-swing (node 50), moments from the pipeline's kinematics.
    let kin = smoothed_kinematics(&problem.ocp, &problem.grid, &filter).unwrap();
    let i = 50;
    let t = problem.grid_times()[i];
    let model = &problem.ocp.model;
    let tau = model.inverse_dynamics(&kin.angles[i], &kin.velocities[i], &kin.accelerations[i], t);
    let arms: Vec<[f64; JOINTS]> = model
        .moment_arms(&kin.angles[i])
        .into_iter()
        .map(|r| [r[0], r[1], r[2]])
        .collect();
    let areas = model
        .muscles
        .iter()
        .map(|m| m.params.cross_section_area)
        .collect();
    let sharing = Solver::new(
        WeightedPNorm::new(spec.exponent, areas).unwrap(),
        Settings::default(),
    )
    .unwrap();
    c.bench_function("force_sharing_one_instant", |b| {
        b.iter(|| {
            sharing
                .solve(
                    black_box(&Matrix::from_columns(&arms)),
                    black_box(&[tau[0], tau[1], tau[2]]),
                )
                .unwrap()
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
