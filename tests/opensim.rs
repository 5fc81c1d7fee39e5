//! OpenSim as an independent check (issue 13): tests/opensim/check.py, run
//! with the `opensim` package from PyPI on the exported flagship model and a
//! flagship solution (Ipopt, and static optimization; the one-joint
//! knee_small problem; and the imported subject01 swing, whose exported
//! model has the trial's polynomial pelvis, a CustomJoint knee and moving,
//! conditional and lateral path points), must find OpenSim's
//! muscle-tendon lengths and moment arms equal to colloc's to 1e-9 m, its
//! inverse dynamics equal to colloc's A q'' + b to 1e-6 N m, the masses and
//! inertias the problem's, OpenSim's tendon force at states.sto colloc's
//! F_SE, and states.sto accepted by `StatesTrajectory.createFromStatesTable`.
//! Issue 26 (the second test): forward integration, Moco and the
//! inverse-dynamics tool on the files of one flagship run.
//!
//! The Python is `$COLLOC_OPENSIM_PYTHON`, else `.venv-opensim/bin/python`
//! in the repository (`.ci/run` creates it: `python3 -m venv .venv-opensim`,
//! `.venv-opensim/bin/pip install opensim==4.6`). Without it the test is
//! skipped, except under `CI=true`, where it fails.

mod common;

use common::cli::{colloc, opensim_script, read_json, solve, stdout_and_stderr};

#[test]
fn opensim_agrees_with_colloc() {
    let Some(py) = common::opensim_python() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    // OpenSim writes opensim.log into the working directory when it loads a
    // model and its file sink is on: the check runs in the temporary
    // directory (and check.py removes the sink), never in the repository.
    let stray_log = common::path("opensim.log");
    let log_before = stray_log.exists();
    // The flagship with both kinds of solution, the one-joint problem, and
    // the imported problem (OpenSim's inverse dynamics of its planar model,
    // translating knee and prescribed pelvis, against colloc's A q'' + b).
    let cases = [
        ("davy_audu_1987", "ipopt"),
        ("davy_audu_1987", "static"),
        ("knee_small", "ipopt"),
        ("gait10dof18musc_subject01_right_swing", "ipopt"),
    ];
    for (name, solver) in cases {
        let case = format!("{name}-{solver}");
        let problem = common::path(&format!("problems/{name}.json"));
        let model = dir.path().join(format!("{name}.osim"));
        let r = colloc(
            &[
                "export-osim",
                problem.to_str().unwrap(),
                "--out",
                model.to_str().unwrap(),
            ],
            dir.path(),
        );
        assert!(r.status.success(), "{}", stdout_and_stderr(&r));
        let out = dir.path().join(&case);
        let r = colloc(
            &[
                "run",
                problem.to_str().unwrap(),
                "--solver",
                solver,
                "-q",
                "--out",
                out.to_str().unwrap(),
            ],
            dir.path(),
        );
        assert!(r.status.success(), "{case}: {}", stdout_and_stderr(&r));
        assert_eq!(
            std::fs::read(&model).unwrap(),
            std::fs::read(out.join("model.osim")).unwrap(),
            "{case}: model.osim beside the solution differs from export-osim's"
        );
        let summary = dir.path().join(format!("{case}-check.json"));
        println!("{case}:");
        let log = opensim_script(
            &py,
            "check.py",
            &[
                "--problem",
                problem.to_str().unwrap(),
                "--model",
                model.to_str().unwrap(),
                "--solution",
                out.to_str().unwrap(),
                "--json",
                summary.to_str().unwrap(),
            ],
            dir.path(),
        );
        // The script's own verdict, and its numbers against the tolerances.
        assert!(log.contains("OpenSim check: passed"), "{log}");
        let s = read_json(&summary);
        let largest = |k: &str| s["largest"][k].as_f64().unwrap_or(f64::NAN);
        let nodes = read_json(&out.join("solution.json"))["nodes"].clone();
        assert!(nodes.as_u64().unwrap() >= 21, "{case}: {nodes} nodes");
        assert_eq!(s["nodes"], nodes);
        assert!(largest("length_m") <= 1e-9, "{s}");
        assert!(largest("moment_arm_m") <= 1e-9, "{s}");
        assert!(largest("moment_N_m") <= 1e-6, "{s}");
    }
    assert!(
        log_before || !stray_log.exists(),
        "the OpenSim check left {} in the repository",
        stray_log.display()
    );
}

/// Issue 26: one flagship Ipopt run, then OpenSim as a user of its files
/// would: (1) forward integration of the exported model.osim from
/// states.sto's first row with controls.sto as prescribed controls runs to
/// the end of swing with finite states (tests/opensim/forward.py: the pelvis
/// has a mass, so the mass matrix is regular; the open-loop drift is
/// printed, not judged: the exported DeGrooteFregly2016Muscles are not
/// colloc's muscle), and again with rigid tendons (`--rigid-tendon`, the
/// work-around docs/opensim.md gives for the solutions on which the
/// compliant-tendon integration fails); (2) `MocoTrajectory("moco_trajectory.sto")` loads and
/// `isCompatible` holds with a MocoStudy of model.osim
/// (tests/opensim/moco_check.py); (3) the inverse-dynamics tool on
/// coordinates.mot (coordinates matched by name, none "assumed") agrees
/// with colloc's inverse dynamics within 1 N m away from the first and last
/// five nodes (tests/opensim/id_tool.py; the tool differentiates the
/// coordinates by splines, docs/opensim.md has the numbers).
#[test]
fn opensim_integrates_moco_loads_and_the_id_tool_matches_by_name() {
    let Some(py) = common::opensim_python() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let problem = common::path("problems/davy_audu_1987.json");
    let out = dir.path().join("flagship");
    let nodes = solve(&problem, &out, &[], dir.path())["nodes"]
        .as_u64()
        .unwrap();
    let script = |name: &str, extra: &[&str]| {
        let summary = dir.path().join(format!("{name}.json"));
        let mut args = vec![
            "--solution",
            out.to_str().unwrap(),
            "--json",
            summary.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let log = opensim_script(&py, &format!("{name}.py"), &args, dir.path());
        (log, read_json(&summary))
    };

    let (log, s) = script("forward", &[]);
    assert!(log.contains("forward integration: passed"), "{log}");
    assert_eq!(s["finite"], true, "{s}");
    let end = s["end_time"].as_f64().unwrap();
    let tf = read_json(&out.join("solution.json"))["time"][nodes as usize - 1]
        .as_f64()
        .unwrap();
    assert!(
        (end - tf).abs() <= 1e-12,
        "integrated to {end}, swing ends at {tf}"
    );
    assert!(s["steps"].as_u64().unwrap() >= 2, "{s}");
    // The work-around docs/opensim.md gives for the solutions whose
    // compliant-tendon integration fails: rigid tendons, Runge-Kutta-Merson.
    let (log, s) = script("forward", &["--rigid-tendon"]);
    assert!(log.contains("forward integration: passed"), "{log}");
    assert_eq!(s["finite"], true, "{s}");
    assert!((s["end_time"].as_f64().unwrap() - tf).abs() <= 1e-12, "{s}");

    let (log, s) = script("moco_check", &[]);
    assert!(log.contains("Moco check: passed"), "{log}");
    assert_eq!(s["compatible"], true, "{s}");
    assert_eq!(s["states"], s["moco_states"], "{s}");
    assert_eq!(s["states"], 30, "{s}");
    assert_eq!(s["controls"], 9, "{s}");
    assert_eq!(s["largest_difference"], 0.0, "{s}");

    let id_out = dir.path().join("id");
    let (log, s) = script("id_tool", &["--out", id_out.to_str().unwrap()]);
    assert!(log.contains("inverse-dynamics tool: passed"), "{log}");
    assert!(
        !log.contains("Assuming default value"),
        "the ID tool did not find a coordinate by name:\n{log}"
    );
    assert_eq!(s["nodes"].as_u64(), Some(nodes));
    for j in ["hip", "knee", "ankle"] {
        let d = s["joints"][j]["max_inner_N_m"].as_f64().unwrap();
        assert!(d <= 1.0, "{j}: {d} N m");
    }
}
