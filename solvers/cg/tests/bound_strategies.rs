//! The measurement behind the default [`BoundStrategy`]: iterations and
//! evaluations of the projected path and of the straight line up to the first
//! bound on the same problems. Run with `--nocapture` to see the table.

mod common;

use colloc_cg::{minimize, BoundStrategy, CgSolution, Problem, Settings, Status};
use common::*;

struct Case {
    name: &'static str,
    /// Bounds active at the solution.
    active: usize,
    path: CgSolution,
    first: CgSolution,
}

fn run(make: &dyn Fn() -> (Box<dyn Problem>, Vec<f64>), strategy: BoundStrategy) -> CgSolution {
    let s = Settings::builder()
        .bound_strategy(strategy)
        .gradient_tol(1e-6)
        .gradient_tol_rel(0.0)
        .objective_tol(0.0)
        .max_iter(20_000)
        .build()
        .unwrap();
    let (mut p, x0) = make();
    minimize(&mut *p, &x0, &s).unwrap()
}

fn case(name: &'static str, make: &dyn Fn() -> (Box<dyn Problem>, Vec<f64>)) -> Case {
    let path = run(make, BoundStrategy::ProjectedPath);
    let first = run(make, BoundStrategy::FirstBound);
    assert_eq!(
        path.status,
        Status::ConvergedGradient,
        "{name}, projected path"
    );
    assert_eq!(
        first.status,
        Status::ConvergedGradient,
        "{name}, first bound"
    );
    let active = path.history.last().unwrap().active_bounds;
    assert_eq!(
        active,
        first.history.last().unwrap().active_bounds,
        "{name}"
    );
    Case {
        name,
        active,
        path,
        first,
    }
}

#[test]
fn projected_path_against_first_bound() {
    let cases = [
        case("quadratic n=50, no bounds", &|| {
            let (q, _) = quadratic_50(1e2);
            (Box::new(q), vec![0.0; 50])
        }),
        case(
            "quadratic n=50 in a box, interior minimiser, start at a corner",
            &|| {
                let (mut q, _) = quadratic_50(1e2);
                q.lo.fill(-2.5);
                q.hi.fill(2.5);
                (Box::new(q), vec![2.5; 50])
            },
        ),
        case("bound quadratic n=50, cond 1e2", &|| {
            let (q, _, _) = bound_quadratic(50, 1e2, 7);
            (Box::new(q), vec![0.0; 50])
        }),
        case("bound quadratic n=50, cond 1e4", &|| {
            let (q, _, _) = bound_quadratic(50, 1e4, 7);
            (Box::new(q), vec![0.0; 50])
        }),
        case("bound quadratic n=300, cond 1e3", &|| {
            let (q, _, _) = bound_quadratic(300, 1e3, 9);
            (Box::new(q), vec![0.0; 300])
        }),
        case("tracking n=200 in [0,1], from 0.5", &|| {
            (Box::new(Tracking::new(200)), vec![0.5; 200])
        }),
        case("tracking n=200 in [0,1], from 0", &|| {
            (Box::new(Tracking::new(200)), vec![0.0; 200])
        }),
        case("extended Rosenbrock n=10 in a box", &|| {
            let mut p = Rosenbrock::new(10);
            p.lo.fill(-2.0);
            for i in 0..10 {
                p.hi[i] = if i % 4 == 0 { 0.5 } else { 2.0 };
            }
            let x0 = p.start();
            (Box::new(p), x0)
        }),
    ];
    eprintln!("| problem | active at solution | projected path: iterations / evaluations | first bound: iterations / evaluations |");
    eprintln!("|---|---|---|---|");
    for c in &cases {
        eprintln!(
            "| {} | {} | {} / {} | {} / {} |",
            c.name,
            c.active,
            c.path.iterations,
            c.path.evaluations,
            c.first.iterations,
            c.first.evaluations
        );
    }
    // Without bounds on the way the two are the same method.
    assert_eq!(cases[0].path.x, cases[0].first.x);
    assert_eq!(cases[0].path.evaluations, cases[0].first.evaluations);
    // With many bounds active at the solution, the projected path needs
    // fewer evaluations.
    for c in cases.iter().filter(|c| c.active >= 10) {
        assert!(c.path.evaluations < c.first.evaluations, "{}", c.name);
    }
}
