//! One owner for a run's products (issue 24): static optimization on the
//! run's grid is solved at most once per run and handed to the
//! collocation's start (`solver.start: static`), the findings and the
//! figures (`colloc run --plot`), with the numbers of solving it apart for
//! each.

mod common;

use colloc::backend::collocation::StartPoint;
use colloc::backend::{BackendKind, Silent, Status};
use colloc::run::{run, run_to_solution, solution, RunSettings};
use colloc_ipopt::OptionValue;

fn quiet(p: &colloc::problem::Problem) -> RunSettings {
    let mut s = RunSettings::from_problem(p);
    s.set_ipopt("print_level", OptionValue::Int(0));
    s
}

#[test]
fn static_optimization_is_solved_once_for_the_start_the_findings_and_the_figures() {
    let p = common::small();
    let mut s = quiet(&p);
    s.solver.collocation.start = Some(StartPoint::Static);
    let products = run_to_solution(&p, &s, &mut Silent).expect("the run starts");
    assert_eq!(
        products.outcome.status,
        Status::Solved,
        "{}",
        products.outcome.message
    );
    assert_eq!(products.static_solves, 1);
    let statics = products
        .statics
        .as_ref()
        .expect("the run's static optimization");
    assert_eq!(statics.time, products.solution.time);
    assert!(products.solution.findings.is_some());

    // The same numbers as each solving it apart: the start (run) ...
    let apart = run(&p, &s, &mut Silent).expect("the run starts");
    assert_eq!(apart.iterations, products.outcome.iterations);
    assert_eq!(
        apart.objective.map(|o| o.total),
        products.outcome.objective.map(|o| o.total)
    );
    // ... and the findings (run::solution solves it on the grid itself).
    assert_eq!(
        solution(&p, &apart).findings,
        products.solution.findings,
        "the findings differ from those with static optimization solved apart"
    );

    // The figures draw the moments against the run's static optimization.
    let dir = tempfile::tempdir().unwrap();
    let files =
        colloc::plot::run_figures(&products.solution, products.statics.as_ref(), dir.path())
            .expect("the figures are drawn");
    assert_eq!(files.len(), 8, "{files:?}");
    let moments = std::fs::read_to_string(dir.path().join("moments.svg")).unwrap();
    assert!(moments.contains("inverse dynamics"));
    // Without it they are drawn without that line.
    let bare = tempfile::tempdir().unwrap();
    colloc::plot::run_figures(&products.solution, None, bare.path()).unwrap();
    let moments = std::fs::read_to_string(bare.path().join("moments.svg")).unwrap();
    assert!(!moments.contains("inverse dynamics"));
}

#[test]
fn a_cold_run_solves_static_optimization_once_for_its_findings() {
    let p = common::small();
    let mut s = quiet(&p);
    s.solver.collocation.start = Some(StartPoint::Constant);
    let products = run_to_solution(&p, &s, &mut Silent).expect("the run starts");
    assert_eq!(products.static_solves, 1);
    assert!(products.statics.is_some());
    assert_eq!(
        solution(&p, &products.outcome).findings,
        products.solution.findings
    );
}

#[test]
fn the_static_back_end_is_the_run_s_static_optimization() {
    let p = common::small();
    let mut s = quiet(&p);
    s.solver.backend = BackendKind::Static;
    let products = run_to_solution(&p, &s, &mut Silent).expect("the run starts");
    assert_eq!(products.static_solves, 1);
    assert!(products.statics.is_none());
    let json = |s: &colloc::solution::Solution| serde_json::to_value(s).unwrap();
    assert_eq!(
        json(&products.solution),
        json(&solution(&p, &products.outcome))
    );
}
