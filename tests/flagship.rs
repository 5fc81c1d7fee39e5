//! The flagship converges with both schemes from the default start, tracks
//! the reference within 3 degrees RMS per joint, and reports its findings.

mod common;

use colloc::backend::{Silent, Status};
use colloc::run::{run, solution, RunSettings};
use colloc::transcription::Scheme;
use colloc_ipopt::OptionValue;

fn solve(scheme: Scheme) -> (colloc::problem::Problem, colloc::solution::Solution) {
    let p = common::flagship();
    let mut s = RunSettings::from_problem(&p);
    s.solver.collocation.scheme = scheme;
    s.set_ipopt("print_level", OptionValue::Int(0));
    let outcome = run(&p, &s, &mut Silent).expect("the run starts");
    let sol = solution(&p, &outcome);
    (p, sol)
}

#[test]
fn flagship_converges_and_tracks_with_both_schemes() {
    for scheme in [Scheme::Trapezoidal, Scheme::HermiteSimpson] {
        let (_, sol) = solve(scheme);
        let doc = serde_json::to_value(&sol).expect("the solution serializes");
        assert_eq!(
            sol.status,
            Status::Solved,
            "{}: {}",
            scheme.name(),
            sol.message
        );
        let ip = &doc["ipopt"];
        assert_eq!(ip["status"], "Solve_Succeeded");
        assert!(
            ip["max_defect"].as_f64().unwrap() < 1e-8,
            "{}: defects {}",
            scheme.name(),
            ip["max_defect"]
        );
        let f = doc["findings"].clone();
        for joint in ["hip", "knee", "ankle"] {
            let rms = doc["tracking_rms_deg"][joint].as_f64().unwrap();
            assert!(
                rms < 3.0,
                "{}: {joint} tracking RMS {rms} deg",
                scheme.name()
            );
            let t = &f["tracking"][joint];
            assert!(t["rms_first_20pct_deg"].is_number() && t["rms_rest_deg"].is_number());
        }
        assert!(f["claims"].as_array().unwrap().len() >= 10);
        // The torques against inverse dynamics, per joint, and the energy
        // against the published swing: 0.29 x 2.8 W/kg x 80 kg x 1.245 s / 2
        // = 40.4 J (the hip path's stride frequency 0.803213 Hz); the
        // flagship's 160-odd J is four times that.
        let claim = |start: &str| {
            f["claims"]
                .as_array()
                .unwrap()
                .iter()
                .find(|c| c["paper"].as_str().unwrap().starts_with(start))
                .unwrap_or_else(|| panic!("{}: no claim {start:?}", scheme.name()))
                .clone()
        };
        let torques = claim("joint torques follow the inverse dynamics");
        for joint in ["hip", "knee", "ankle"] {
            assert!(torques["measured"].as_str().unwrap().contains(joint));
        }
        let energy = claim("plausibility (not the paper's): metabolic energy");
        let measured = energy["measured"].as_str().unwrap();
        assert!(measured.contains("times 40.4 J"), "{measured}");
        assert_eq!(energy["holds"], false, "{measured}");
        println!(
            "{}: {} iterations, {:.2} s, objective {:.6}",
            scheme.name(),
            sol.iterations,
            sol.solve_time_s,
            sol.objective.total.unwrap()
        );
    }
}

#[test]
fn lag_by_correlation_recovers_a_known_shift() {
    let time: Vec<f64> = (0..101).map(|i| i as f64 * 0.0045).collect();
    let s: Vec<f64> = time
        .iter()
        .map(|t| (-((t - 0.15) / 0.03f64).powi(2)).exp())
        .collect();
    let f: Vec<f64> = time
        .iter()
        .map(|t| (-((t - 0.15 - 0.036) / 0.03f64).powi(2)).exp())
        .collect();
    let lag = colloc::report::lag_by_correlation(&time, &s, &f);
    assert!((lag - 0.036).abs() < 0.0046, "lag {lag}");
    let lead = colloc::report::lag_by_correlation(&time, &f, &s);
    assert!((lead + 0.036).abs() < 0.0046, "lead {lead}");
}

/// colloc's cap on Ipopt's adaptive barrier parameter (`mu_max` 1e-3,
/// issue 9): on the low-damping variant at 51 nodes, where Ipopt's own cap
/// lets the barrier pull the muscles to half activation and the limb off
/// the reference, the capped solve converges in far fewer iterations, to
/// the same optimum. `mu_max` 1e5 (with one refinement step) is Ipopt's
/// own behaviour on this problem.
#[test]
fn the_barrier_cap_shortens_the_low_damping_solve() {
    let p = colloc::problem::Problem::load(&common::path(
        "problems/davy_audu_1987_low_knee_damping.json",
    ))
    .unwrap();
    let solve = |ipopts: &[(&str, OptionValue)]| {
        let mut s = RunSettings::from_problem(&p);
        s.grid = s.grid.with_nodes(51);
        s.set_ipopt("print_level", OptionValue::Int(0));
        for (k, v) in ipopts {
            s.set_ipopt(k, v.clone());
        }
        let o = run(&p, &s, &mut Silent).unwrap();
        assert_eq!(o.status, Status::Solved, "{}", o.message);
        (o.iterations, o.objective.unwrap().total)
    };
    let (capped, j) = solve(&[]);
    let (own, j_own) = solve(&[
        ("mu_max", OptionValue::Num(1e5)),
        ("min_refinement_steps", OptionValue::Int(1)),
    ]);
    println!("low damping, 51 nodes: {capped} iterations capped, {own} with Ipopt's own cap");
    assert!(capped < 80, "{capped} iterations with colloc's cap");
    assert!(own > capped + 40, "{own} with Ipopt's cap against {capped}");
    assert!((j - j_own).abs() <= 1e-6 * j_own, "{j} vs {j_own}");
}
