//! Warm starts (issue 9): a re-solve from the problem's own solution takes
//! a handful of iterations, one from a coarser mesh fewer than a cold start,
//! for both schemes; a solution without the NLP's multipliers (another
//! back-end's) still starts a run from its series.

mod common;

use colloc::backend::{Silent, Status};
use colloc::run::{run, solution, RunSettings};
use colloc::solution::Solution;
use colloc::transcription::Scheme;
use colloc_ipopt::OptionValue;

fn solve(scheme: Scheme, nodes: usize, start: Option<Solution>) -> (usize, f64, Solution) {
    let p = common::small();
    let mut s = RunSettings::from_problem(&p);
    s.solver.collocation.scheme = scheme;
    s.set_ipopt("print_level", OptionValue::Int(0));
    s.grid = s.grid.with_nodes(nodes);
    s.warm_start = start.map(|sol| sol.warm_start(&p.ocp));
    let o = run(&p, &s, &mut Silent).expect("the run starts");
    assert_eq!(o.status, Status::Solved, "{}", o.message);
    let sol = solution(&p, &o);
    (o.iterations, o.objective.unwrap().total, sol)
}

#[test]
fn warm_starts_take_few_iterations() {
    for scheme in [Scheme::Trapezoidal, Scheme::HermiteSimpson] {
        let (cold, j, own) = solve(scheme, 21, None);
        let (warm, jw, _) = solve(scheme, 21, Some(own.clone()));
        println!(
            "{}: cold {cold} iterations, from its own solution {warm}",
            scheme.name()
        );
        assert!(
            warm <= 5,
            "{}: {warm} iterations from its own solution",
            scheme.name()
        );
        assert!(
            (jw - j).abs() <= 1e-6 * j.abs(),
            "{}: {jw} vs {j}",
            scheme.name()
        );
        let (_, _, coarse) = solve(scheme, 11, None);
        let (finer, _, _) = solve(scheme, 21, Some(coarse));
        println!(
            "{}: from the 11-node solution to 21 nodes {finer}",
            scheme.name()
        );
        assert!(finer < cold, "{}: {finer} vs cold {cold}", scheme.name());
        // The other scheme's solution has no usable multipliers: primal start.
        let other = if scheme == Scheme::Trapezoidal {
            Scheme::HermiteSimpson
        } else {
            Scheme::Trapezoidal
        };
        let (_, _, o) = solve(other, 21, None);
        let (from_other, _, _) = solve(scheme, 21, Some(o));
        println!(
            "{}: from the other scheme's solution {from_other}",
            scheme.name()
        );
    }
}
