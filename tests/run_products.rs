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

/// The back-end's report is one value of `Solution` and still its own key
/// of `solution.json`, named after the back-end.
#[test]
fn the_back_end_s_report_is_its_own_key_of_the_solution_file() {
    use colloc::report::compare::solution_from_text;
    use colloc::solution::{Scheme, Solver};
    let p = common::small();
    let file = std::path::Path::new("solution.json");
    let mut s = quiet(&p);
    s.solver.collocation.start = Some(StartPoint::Constant);
    s.solver.collocation.scheme = Scheme::Trapezoidal;
    let ip = solution(&p, &run(&p, &s, &mut Silent).expect("the run starts"));
    s.solver.backend = BackendKind::Static;
    let st = solution(&p, &run(&p, &s, &mut Silent).expect("the run starts"));
    assert_eq!(ip.solver, Solver::Backend(BackendKind::Ipopt));
    assert_eq!(ip.scheme, Some(Scheme::Trapezoidal));
    assert_eq!(st.solver, Solver::Backend(BackendKind::Static));
    assert_eq!(
        ip.report.as_ref().and_then(|r| r.kind()),
        Some(BackendKind::Ipopt)
    );
    assert_eq!(ip.backend_status(), Some("Solve_Succeeded"));
    assert_eq!(
        ip.evaluations(),
        ip.ipopt().map(|r| r.evaluation_calls.objective)
    );
    assert_eq!(st.backend_status(), None);
    assert_eq!(st.evaluations(), None);

    let ip_doc = serde_json::to_value(&ip).unwrap();
    let st_doc = serde_json::to_value(&st).unwrap();
    assert_eq!(ip_doc["solver"], "ipopt");
    assert_eq!(ip_doc["scheme"], "trapezoidal");
    assert_eq!(st_doc["solver"], "static");
    assert!(ip_doc["ipopt"]["status"].is_string());
    assert!(st_doc["static"]["filter"].is_object());
    for (doc, absent) in [(&ip_doc, ["static", "cg"]), (&st_doc, ["ipopt", "cg"])] {
        for key in absent.iter().chain(&["report"]) {
            assert!(doc.get(key).is_none(), "key {key} in {doc:.200}");
        }
    }
    // Read back, the same solution, written the same.
    for doc in [&ip_doc, &st_doc] {
        let back = solution_from_text(file, &doc.to_string()).expect("it reads back");
        assert_eq!(&serde_json::to_value(&back).unwrap(), doc);
    }

    // A bad report names its key; two reports are refused.
    let mut bad = ip_doc.clone();
    bad["ipopt"]["status"] = serde_json::json!(3);
    let e = solution_from_text(file, &bad.to_string()).unwrap_err();
    assert!(
        e.to_string().contains("key `ipopt.status`: invalid type"),
        "{e}"
    );
    let mut bad = st_doc.clone();
    bad["static"].as_object_mut().unwrap().remove("filter");
    let e = solution_from_text(file, &bad.to_string()).unwrap_err();
    assert!(
        e.to_string().contains("key `static.filter`: missing"),
        "{e}"
    );
    let mut two = ip_doc.clone();
    two["static"] = st_doc["static"].clone();
    let e = solution_from_text(file, &two.to_string()).unwrap_err();
    assert!(
        e.to_string()
            .contains("expected one back-end report (ipopt, static or cg), got ipopt and static"),
        "{e}"
    );

    // A solver colloc does not know is read and written as it is; none is
    // shown as none.
    let mut other = st_doc.clone();
    other["solver"] = serde_json::json!("replay");
    let back = solution_from_text(file, &other.to_string()).unwrap();
    assert_eq!(back.solver, Solver::Other("replay".into()));
    assert_eq!(serde_json::to_value(&back).unwrap()["solver"], "replay");
    other.as_object_mut().unwrap().remove("solver");
    let back = solution_from_text(file, &other.to_string()).unwrap();
    assert_eq!(back.solver.name(), "");
}

/// The bench's cases on one node count share one static optimization
/// ([`colloc::run::Statics`]): solved once for a collocation's static start
/// over every repeat and for every case's findings, with the numbers of
/// each case solving it apart.
#[test]
fn bench_cases_on_one_grid_solve_static_optimization_once() {
    use colloc::report::bench::{self, Case};
    use colloc::run::Statics;
    use colloc::solution::{Scheme, Solver};
    let p = common::small();
    let bar = indicatif::ProgressBar::hidden();
    let mut from_static = quiet(&p);
    from_static.solver.collocation.start = Some(StartPoint::Static);
    from_static.solver.collocation.scheme = Scheme::Trapezoidal;
    let mut cold = quiet(&p);
    cold.solver.collocation.start = Some(StartPoint::Constant);
    cold.solver.collocation.scheme = Scheme::HermiteSimpson;
    let mut stat = quiet(&p);
    stat.solver.backend = BackendKind::Static;
    let case = |s: &RunSettings| Case {
        backend: Solver::Backend(s.backend()),
        scheme: (s.backend() == BackendKind::Ipopt).then_some(s.solver.collocation.scheme),
        nodes: s.grid.nodes,
    };

    let statics = Statics::of_run(&p, &from_static);
    let mut shared = Vec::new();
    for (s, repeats) in [(&from_static, 2), (&cold, 1), (&stat, 1)] {
        let r = bench::solve_case_with(&p, s, &s.settings(), &statics, &case(s), repeats, &bar)
            .expect("the case runs")
            .expect("it solved");
        assert_eq!(r.walls.len(), repeats);
        shared.push(r);
    }
    assert_eq!(statics.solves(), 1, "static optimization solved apart");

    for (s, r) in [&from_static, &cold, &stat].into_iter().zip(&shared) {
        let apart = bench::solve_case(&p, s, &s.settings(), &case(s), 1, &bar)
            .unwrap()
            .unwrap();
        assert_eq!(r.sol.status, Status::Solved, "{}", r.sol.message);
        assert_eq!(r.iterations[0], apart.iterations[0], "{}", r.case.id());
        assert_eq!(r.sol.objective, apart.sol.objective, "{}", r.case.id());
        assert_eq!(r.sol.findings, apart.sol.findings, "{}", r.case.id());
        assert_eq!(r.sol.muscles, apart.sol.muscles, "{}", r.case.id());
    }
    assert!(shared[0].sol.findings.is_some() && shared[1].sol.findings.is_some());
    assert_eq!(shared[0].iterations[0], shared[0].iterations[1]);
}
