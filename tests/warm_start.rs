//! Warm starts (issue 9): a re-solve from the problem's own solution takes
//! a handful of iterations, and one of the flagship from its 51-node
//! solution at 101 nodes fewer than a cold start, for both schemes; a
//! Hermite-Simpson run starts by default from the trapezoidal solution on
//! its grid and reaches the cold start's optimum in a fraction of its
//! iterations; a solution without the NLP's multipliers (another
//! back-end's) still starts a run from its series.

mod common;

use colloc::backend::collocation::StartPoint;
use colloc::backend::{Silent, Status};
use colloc::run::{run, solution, RunSettings};
use colloc::solution::Solution;
use colloc::transcription::Scheme;
use colloc_ipopt::OptionValue;

fn solve(scheme: Scheme, nodes: usize, start: Option<Solution>) -> (usize, f64, Solution) {
    solve_problem(&common::small(), scheme, nodes, start)
}

/// A solve from `start`, or else cold from the constant start.
fn solve_problem(
    p: &colloc::problem::Problem,
    scheme: Scheme,
    nodes: usize,
    start: Option<Solution>,
) -> (usize, f64, Solution) {
    let mut s = RunSettings::from_problem(p);
    s.solver.collocation.scheme = scheme;
    s.solver.collocation.start = Some(StartPoint::Constant);
    s.set_ipopt("print_level", OptionValue::Int(0));
    s.grid = s.grid.with_nodes(nodes);
    s.warm_start = start.map(|sol| sol.warm_start(&p.ocp));
    let o = run(p, &s, &mut Silent).expect("the run starts");
    assert_eq!(o.status, Status::Solved, "{}", o.message);
    let sol = solution(p, &o);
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
        // Mesh refinement on the flagship: from its 51-node solution at 101
        // nodes (24 and 15 iterations against 56 and 69 cold). On coarser
        // meshes a coarse solution is no better a start than the cold one
        // (the knee problem from 11 to 21 nodes: 32 against 21).
        let flagship = common::flagship();
        let (fine_cold, fine_j, _) = solve_problem(&flagship, scheme, 101, None);
        let (_, _, coarse) = solve_problem(&flagship, scheme, 51, None);
        let (finer, _, _) = solve_problem(&flagship, scheme, 101, Some(coarse));
        println!(
            "{}: flagship from the 51-node solution to 101 nodes {finer}, cold {fine_cold}",
            scheme.name()
        );
        assert!(
            finer < fine_cold,
            "{}: {finer} vs cold {fine_cold}",
            scheme.name()
        );
        if scheme == Scheme::HermiteSimpson {
            // The default start of a Hermite-Simpson run: the trapezoidal
            // solution on the same grid (56 + 12 iterations against 69 to
            // 73 from the constant start on the flagship at 101 nodes,
            // each trapezoidal one a third of a Hermite-Simpson one), to
            // the same optimum.
            let mut s = RunSettings::from_problem(&flagship);
            s.solver.collocation.scheme = scheme;
            s.set_ipopt("print_level", OptionValue::Int(0));
            assert_eq!(s.solver.collocation.start_point(), StartPoint::Trapezoidal);
            assert!(s.solver.collocation.starts_from_trapezoidal(s.grid.nodes));
            let o = run(&flagship, &s, &mut Silent).expect("the run starts");
            assert_eq!(o.status, Status::Solved, "{}", o.message);
            let stage = o
                .ipopt()
                .unwrap()
                .start_stage
                .clone()
                .expect("a start stage");
            assert_eq!(stage.scheme, "trapezoidal");
            assert_eq!(stage.status, "Solve_Succeeded");
            let staged = o.objective.unwrap().total;
            println!(
                "hermite-simpson: from the trapezoidal solution {} + {} iterations, objective {staged} against {fine_j} cold",
                stage.iterations, o.iterations
            );
            assert!(
                o.iterations <= 20 && 3 * o.iterations < fine_cold,
                "{} + {} iterations against {fine_cold} cold",
                stage.iterations,
                o.iterations
            );
            assert!(
                (staged - fine_j).abs() <= 1e-6 * fine_j,
                "{staged} vs {fine_j}"
            );
            // Its history's times follow the first solve's.
            let first = o.history.first().expect("a history").time_s;
            assert!(
                first >= 0.9 * stage.wall_time_s,
                "{first} vs {}",
                stage.wall_time_s
            );
        }
        // The other scheme's solution: its point and multipliers, the
        // defects' mapped by kind.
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

/// `solver.start: static` (issue 9): the start carries static
/// optimization's forces with the CE isometric (F_SE = F_I) and its
/// stimulations drive the calcium dynamics g' = b9 (s - g) along it; a
/// collocation solve from it converges.
#[test]
fn the_static_start_carries_the_static_forces_and_solves() {
    use colloc::backend::static_opt::{self, start::start_from_static};
    use colloc::ocp::evaluate_along;

    let p = common::flagship();
    let o = static_opt::solve(&p.ocp, &p.grid, &p.solver.static_opt).unwrap();
    let r = o.static_result().unwrap();
    let start = start_from_static(&p.ocp, r);
    let tr = &start.trajectory;
    let l = p.ocp.model.layout();
    let nodes = evaluate_along(&p.ocp.model, tr);
    let mut carried = 0;
    for (i, q) in nodes.iter().enumerate() {
        let q = q
            .as_ref()
            .expect("the model evaluates along the static start");
        for k in 0..l.muscles {
            let g = tr.states[i][l.calcium(k)];
            let m = &q.muscles[k];
            if g > 1e-9 && g < 1.0 - 1e-9 {
                // Calcium strictly inside its bounds: the state carries the
                // static force exactly, with the CE isometric.
                let f = m.force;
                assert!(
                    (f - r.forces[i][k]).abs() <= 1e-6 * r.forces[i][k].abs().max(1.0),
                    "node {i} muscle {k}: {f} vs {}",
                    r.forces[i][k]
                );
                assert!(
                    (m.tendon_force - m.isometric_force).abs()
                        <= 1e-6 * m.isometric_force.abs().max(1.0)
                );
                carried += 1;
            }
        }
    }
    assert!(carried > 100, "{carried} muscle-nodes carry a force");
    let b9: Vec<f64> = p
        .ocp
        .model
        .muscles
        .iter()
        .map(|m| m.params.excitation_rate)
        .collect();
    for i in 1..tr.len() - 1 {
        for k in 0..l.muscles {
            let s = tr.controls[i][k];
            if s > 1e-12 && s < 1.0 - 1e-12 {
                let gdot = (tr.states[i + 1][l.calcium(k)] - tr.states[i - 1][l.calcium(k)])
                    / (tr.time[i + 1] - tr.time[i - 1]);
                let g = tr.states[i][l.calcium(k)];
                assert!((gdot - b9[k] * (s - g)).abs() < 1e-9, "node {i} muscle {k}");
            }
        }
    }
    let mut s = RunSettings::from_problem(&p);
    s.solver.collocation.start = Some(StartPoint::Static);
    s.set_ipopt("print_level", OptionValue::Int(0));
    let o = run(&p, &s, &mut Silent).unwrap();
    assert_eq!(o.status, Status::Solved, "{}", o.message);
    // The flagship's optimum, from either start.
    let cold = {
        let mut c = RunSettings::from_problem(&p);
        c.set_ipopt("print_level", OptionValue::Int(0));
        run(&p, &c, &mut Silent).unwrap()
    };
    let (a, b) = (o.objective.unwrap().total, cold.objective.unwrap().total);
    assert!((a - b).abs() < 1e-6 * b, "{a} vs {b}");
}

/// A Hermite-Simpson run whose trapezoidal start fails (here: Ipopt's
/// iteration limit) starts from the constant start instead, and says so.
#[test]
fn a_failed_trapezoidal_start_falls_back_to_the_constant_start() {
    let p = common::small();
    let mut s = RunSettings::from_problem(&p);
    s.solver.collocation.scheme = Scheme::HermiteSimpson;
    s.set_ipopt("print_level", OptionValue::Int(0));
    s.set_ipopt("max_iter", OptionValue::Int(3));
    let o = run(&p, &s, &mut Silent).expect("the run starts");
    let r = o.ipopt().unwrap();
    let stage = r.start_stage.clone().expect("a start stage");
    assert_eq!(stage.status, "Maximum_Iterations_Exceeded");
    assert_eq!(stage.iterations, 3);
    assert_eq!(r.warm_start, None);
    assert_eq!(o.scheme, Some(Scheme::HermiteSimpson));
    assert_eq!(o.status, Status::Failed);
    assert!(
        o.message
            .contains("the trapezoidal start gave no usable point")
            && o.message.contains("constant start"),
        "{}",
        o.message
    );
    // The same run with the constant start asked for: no first stage, the
    // same Hermite-Simpson iterate.
    s.solver.collocation.start = Some(StartPoint::Constant);
    let c = run(&p, &s, &mut Silent).expect("the run starts");
    assert!(c.ipopt().unwrap().start_stage.is_none());
    assert_eq!(c.objective.map(|j| j.total), o.objective.map(|j| j.total));
}
