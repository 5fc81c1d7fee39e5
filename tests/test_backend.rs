//! A back-end that is not shipped goes through `run`, `bench`, `compare`
//! and `plot` as they are: `Replay`, defined here, returns a given node
//! trajectory (an Ipopt solution's states and stimulations, solved in the
//! test) as solved. Nothing in those modules names it (docs/architecture.md,
//! "Where a new back-end plugs in").

mod common;

use std::path::Path;

use colloc::backend::{
    Backend, BackendError, BackendKind, IterationRecord, Observer, Outcome, Produced, Report,
    Silent, Status, WarmStart,
};
use colloc::interop::osim::OsimModel;
use colloc::ocp::{Grid, Ocp, Trajectory};
use colloc::report::bench::{self, Case};
use colloc::report::compare;
use colloc::run::{run_backend_to_solution, run_to_solution, RunSettings};
use colloc::solution::{writers, Solver};
use colloc_ipopt::OptionValue;
use serde_json::{json, Value};

/// Replays `trajectory`: one iteration, scored by the trapezoidal objective
/// on the nodes, status solved; its report says where the trajectory came
/// from.
struct Replay {
    trajectory: Trajectory,
    source: &'static str,
}

impl Backend for Replay {
    fn name(&self) -> &str {
        "replay"
    }

    fn solve(
        &self,
        ocp: &Ocp,
        grid: &Grid,
        _start: Option<&WarmStart>,
        observer: &mut dyn Observer,
    ) -> Result<Outcome, BackendError> {
        assert_eq!(
            grid.nodes,
            self.trajectory.len(),
            "replayed on its own grid"
        );
        let objective = ocp.objective_on_nodes(&self.trajectory);
        let record = IterationRecord {
            iter: 0,
            objective: objective.total,
            ..IterationRecord::default()
        };
        let go_on = observer.iteration(self.name(), &record);
        Ok(Outcome {
            backend: self.name().to_string(),
            status: if go_on {
                Status::Solved
            } else {
                Status::Interrupted
            },
            message: "replayed".into(),
            scheme: None,
            produced: Produced::Trajectory(self.trajectory.clone()),
            objective: Some(objective),
            iterations: 0,
            solve_time_s: 0.0,
            history: vec![record],
            report: Report::Other {
                name: self.name().to_string(),
                section: json!({ "status": "replayed", "evaluations": 1, "source": self.source }),
            },
        })
    }
}

fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn a_replay_back_end_goes_through_run_bench_compare_and_plot_untouched() {
    let p = common::small();
    let mut s = RunSettings::from_problem(&p);
    s.set_ipopt("print_level", OptionValue::Int(0));
    let tmp = tempfile::tempdir().unwrap();
    let model = OsimModel::from_problem(&p);

    // An Ipopt run, the trajectory to replay.
    let ipopt = run_to_solution(&p, &s, &mut Silent).expect("the ipopt run starts");
    assert_eq!(ipopt.solution.status, Status::Solved);
    let trajectory = ipopt.outcome.trajectory().expect("a trajectory").clone();
    let replay = Replay {
        trajectory,
        source: "ipopt",
    };

    // run: the replay's solution, with the findings and static optimization
    // beside it; the observer sees the back-end by its name.
    let mut seen = Vec::new();
    let mut watch = |name: &str, r: &IterationRecord| {
        seen.push((name.to_string(), r.iter));
        true
    };
    let products = run_backend_to_solution(&p, &s, &replay, &mut watch).expect("it runs");
    assert_eq!(seen, [("replay".to_string(), 0)]);
    assert_eq!(products.static_solves, 1);
    assert!(products.statics.is_some());
    let sol = &products.solution;
    assert_eq!(sol.solver, Solver::Other("replay".into()));
    assert_eq!(sol.status, Status::Solved);
    assert_eq!(sol.backend_status(), Some("replayed"));
    assert_eq!(sol.evaluations(), Some(1));
    assert!(sol.findings.is_some(), "the findings are computed");
    assert!(sol.energy.is_some());
    assert_eq!(sol.time.len(), s.grid.nodes);

    // Its files: solution.json names the solver, its section is under its
    // name, and it reads back as it was written.
    let ipopt_dir = tmp.path().join("ipopt");
    let replay_dir = tmp.path().join("replay");
    writers::write_all(&ipopt.solution, &model, &ipopt_dir).unwrap();
    let files = writers::write_all(sol, &model, &replay_dir).unwrap();
    assert!(files.len() > 1, "{files:?}");
    let doc = read_json(&replay_dir.join("solution.json"));
    assert_eq!(doc["solver"], "replay");
    assert_eq!(doc["replay"]["source"], "ipopt");
    assert_eq!(doc["replay"]["status"], "replayed");
    assert!(doc.get("ipopt").is_none() && doc.get("cg").is_none());
    assert!(doc["findings"].is_object());
    let back = compare::read_solution(&replay_dir.join("solution.json")).unwrap();
    assert_eq!(back.report, sol.report);
    assert_eq!(back.solver, sol.solver);

    // compare: with the Ipopt solution it replays, the same forces and
    // moments on the same grid.
    let c = compare::run(
        &ipopt_dir.join("solution.json"),
        &replay_dir.join("solution.json"),
        None,
    )
    .expect("they compare");
    assert_eq!(c.grid, compare::GridMatch::Same);
    assert_eq!(c.muscles.len(), p.ocp.muscle_names().len());
    for m in &c.muscles {
        assert!(m.rms_diff.abs() < 1e-9, "{}: {}", m.name, m.rms_diff);
        assert!(m.peak_b > 0.0, "{}", m.name);
    }
    for j in &c.joints {
        assert!(
            j.rms_moment_diff.abs() < 1e-9,
            "{}: {}",
            j.name,
            j.rms_moment_diff
        );
    }

    // bench: the library's runs and table, the replay beside Ipopt.
    let bar = indicatif::ProgressBar::hidden();
    let ipopt_case = Case {
        backend: Solver::Backend(BackendKind::Ipopt),
        scheme: Some(s.solver.collocation.scheme),
        nodes: s.grid.nodes,
    };
    let replay_case = Case {
        backend: Solver::from("replay"),
        scheme: None,
        nodes: s.grid.nodes,
    };
    let mut results = vec![
        bench::solve_case(&p, &s, &s.settings(), &ipopt_case, 1, &bar)
            .unwrap()
            .unwrap(),
        bench::solve_case(&p, &s, &replay, &replay_case, 2, &bar)
            .unwrap()
            .unwrap(),
    ];
    assert_eq!(results[1].walls.len(), 2);
    assert_eq!(results[1].sol.solver, Solver::Other("replay".into()));
    let cg_limit = s.solver.shooting.time_limit_s;
    let table = bench::tabulate(&mut results, &p, cg_limit, 2, bench::DEFAULT_JUMP_TOL);
    let row = |who: &str| {
        table
            .lines()
            .find(|l| l.starts_with(&format!("| {who} ")))
            .unwrap_or_else(|| panic!("no {who} row in\n{table}"))
            .to_string()
    };
    assert!(row("replay").contains("solved"), "{table}");
    assert!(row("ipopt").contains("solved"), "{table}");
    let d = results[1].distance.as_ref().expect("a force distance");
    assert_eq!(d.reference, ipopt_case.id());
    assert!(d.overall < 1e-9, "{}", d.overall);
    let csv = bench::csv(&results, &p.name, cg_limit);
    assert!(
        csv.lines().any(|l| l.contains(&format!(
            ",{},replay,,{},solved,replayed,",
            replay_case.id(),
            s.grid.nodes
        ))),
        "{csv}"
    );

    // plot: the four figures from the replay's solution, and beside Ipopt's.
    let figs = tmp.path().join("figs");
    let drawn = colloc::plot::plot(&[ipopt_dir.clone(), replay_dir.clone()], &figs, &[]).unwrap();
    for stem in ["angles", "moments", "stimulations", "forces"] {
        let svg = figs.join(format!("{stem}.svg"));
        assert!(drawn.contains(&svg), "{stem}: {drawn:?}");
        assert!(
            std::fs::read_to_string(&svg).unwrap().contains("replay"),
            "{stem}: no replay legend"
        );
    }
    let run_figs = tmp.path().join("run_figs");
    let drawn = colloc::plot::run_figures(sol, products.statics.as_ref(), &run_figs).unwrap();
    for stem in ["angles", "moments", "stimulations", "forces"] {
        assert!(
            drawn.contains(&run_figs.join(format!("{stem}.svg"))),
            "{stem}: {drawn:?}"
        );
    }
}

/// A back-end that only has a name: its solve says it was reached.
struct Named(&'static str);

impl Backend for Named {
    fn name(&self) -> &str {
        self.0
    }

    fn solve(
        &self,
        _: &Ocp,
        _: &Grid,
        _: Option<&WarmStart>,
        _: &mut dyn Observer,
    ) -> Result<Outcome, BackendError> {
        Err(BackendError::Integration(format!("{} solved", self.0)))
    }
}

/// A name that would clash in solution.json (one of its own keys, a
/// shipped back-end's, not a plain identifier) is refused before the
/// back-end solves anything; `replay` is not.
#[test]
fn a_back_end_named_like_a_solution_key_or_a_shipped_back_end_is_refused() {
    use colloc::run::run_backend;
    let p = common::small();
    let s = RunSettings::from_problem(&p);
    for (name, why) in [
        ("time", "it is one of solution.json's own keys"),
        ("status", "it is one of solution.json's own keys"),
        ("ipopt", "it is a shipped back-end's name"),
        ("cg", "it is a shipped back-end's name"),
        ("", "expected a plain identifier"),
        ("re play", "expected a plain identifier"),
    ] {
        let e = run_backend(&p, &s, &Named(name), &mut Silent).unwrap_err();
        assert!(
            matches!(&e, BackendError::Name(n, _) if n == name),
            "{name:?}: {e:?}"
        );
        let message = e.to_string();
        assert!(
            message.starts_with(&format!("back-end name `{name}`: {why}")),
            "{name:?}: {message}"
        );
        let e = run_backend_to_solution(&p, &s, &Named(name), &mut Silent).unwrap_err();
        assert_eq!(e.to_string(), message);
    }
    let e = run_backend(&p, &s, &Named("replay"), &mut Silent).unwrap_err();
    assert_eq!(e, BackendError::Integration("replay solved".into()));
    let e = run_backend_to_solution(&p, &s, &Named("replay"), &mut Silent).unwrap_err();
    assert_eq!(e, BackendError::Integration("replay solved".into()));
}
