//! `colloc import` (issue 21): an OpenSim model and trial become a problem
//! file that `check` accepts and `run` solves, with the model's own geometry.
//!
//! - The shipped problems/gait10dof18musc_subject01_right_swing.json is what
//!   `colloc import` writes from the public subject01 files in data/opensim/
//!   (byte for byte: the import is deterministic and the file is not edited).
//! - It solves with Ipopt at 101 nodes, and OpenSim itself, on the original
//!   subject01.osim at the solution's angles (50 poses), gives the same
//!   muscle-tendon lengths and moment arms to 1e-6 m (translating knee,
//!   moving and conditional points, 3-D lateral offsets included) and the
//!   same leg mass (tests/opensim/import_check.py; skipped without the
//!   OpenSim virtual environment except under CI=true, as tests/opensim.rs).
//! - The second model, Gait2354's scaled subject01 (3-D), planarised with
//!   `--hold zero --oblique-as-z` on its own walk1 IK (left swing: the only
//!   complete swing inside that trial): problems/gait2354_subject01_left_swing.json
//!   is what the import writes, it solves at 101 nodes, and OpenSim on the
//!   original model gives the same lengths and moment arms to 1e-6 m for
//!   the 20 muscles that do not cross the ankle, and, muscle by muscle, the
//!   errors documented in docs/import.md (tests/opensim/
//!   gait2354_subject01_left_swing_errors.json, 10 %) for the four that do
//!   (the oblique ankle axis taken as z) and at the trial's own hip
//!   adduction, rotation and subtalar angles.
//! - Bad input exits 2 naming the element, column or window, and writes nothing.

mod common;

use std::process::Command;

use common::cli::{colloc, import_check, read_json, solve, stdout_and_stderr};

const SHIPPED: &str = "problems/gait10dof18musc_subject01_right_swing.json";

fn import_args(out: &str) -> Vec<String> {
    [
        "import",
        "data/opensim/subject01.osim",
        "--motion",
        "data/opensim/subject01_walk_IK.mot",
        "--grf",
        "data/opensim/subject01_walk_grf.mot",
        "--out",
        out,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

const SHIPPED_3D: &str = "problems/gait2354_subject01_left_swing.json";
const MODEL_3D: &str = "data/opensim/gait2354_subject01_simbody.osim";
const MOTION_3D: &str = "data/opensim/gait2354_subject01_walk1_ik.mot";
const ERRORS_3D: &str = "tests/opensim/gait2354_subject01_left_swing_errors.json";

/// The command of docs/import.md for the planarised Gait2354 subject01.
fn import_args_3d(out: &str) -> Vec<String> {
    [
        "import",
        MODEL_3D,
        "--motion",
        MOTION_3D,
        "--grf",
        "data/opensim/subject01_walk_grf.mot",
        "--side",
        "l",
        "--hold",
        "zero",
        "--oblique-as-z",
        "--out",
        out,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

fn run_import(args: &[String]) -> std::process::Output {
    let a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    colloc(&a, &common::path("."))
}

#[test]
fn import_writes_the_shipped_problem_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.json");
    let r = run_import(&import_args(out.to_str().unwrap()));
    assert!(r.status.success(), "{}", stdout_and_stderr(&r));
    let log = stdout_and_stderr(&r);
    assert!(log.contains("9 muscles"), "{log}");
    assert!(log.contains("lumped into it: calcn_r, toes_r"), "{log}");
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        std::fs::read_to_string(common::path(SHIPPED)).unwrap(),
        "{SHIPPED} is not what `colloc import` writes now; regenerate it with the command in docs/import.md"
    );
    // The window the GRF gives: right toe-off near 0.165 s to heel strike near 0.618 s.
    let p = read_json(&out);
    let tf = p["grid"]["tf_s"].as_f64().unwrap();
    assert!((tf - 0.453).abs() < 0.002, "{tf}");
    // The subject's own numbers, with their sources.
    let vasti = p["muscles"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["name"] == "vasti_r")
        .unwrap();
    assert!(vasti["source"]
        .as_str()
        .unwrap()
        .contains("/forceset/vasti_r"));
    assert!(p["linkage"]["segments"][1]["joint_translation_m"]["y"]["kind"] == "multiplier");
    let r = colloc(
        &["check", common::path(SHIPPED).to_str().unwrap()],
        dir.path(),
    );
    assert!(r.status.success(), "{}", stdout_and_stderr(&r));
}

#[test]
fn the_imported_problem_solves_and_opensim_agrees_on_its_geometry() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let problem = common::path(SHIPPED);
    let sol = solve(&problem, &out, &[], dir.path());
    assert_eq!(sol["nodes"], 101);
    // The run writes the imported model as OpenSim's beside its solution
    // (tests/opensim.rs runs OpenSim on it).
    let p = colloc::problem::Problem::load(&problem).unwrap();
    assert_eq!(
        std::fs::read_to_string(out.join("model.osim")).unwrap(),
        colloc::interop::osim::OsimModel::from_problem(&p).xml()
    );
    let Some(py) = common::opensim_python() else {
        return;
    };
    let osim = common::path("data/opensim/subject01.osim");
    let log = import_check(&py, &osim, &problem, &out, &[], dir.path());
    assert!(log.contains("poses: 50 of 101 nodes"), "{log}");
}

#[test]
fn the_planarised_3d_model_imports_to_the_shipped_problem_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.json");
    let r = run_import(&import_args_3d(out.to_str().unwrap()));
    let log = stdout_and_stderr(&r);
    assert!(r.status.success(), "{log}");
    assert!(log.contains("24 muscles"), "{log}");
    for held in [
        "hip_adduction_l held at 0",
        "hip_rotation_l held at 0",
        "pelvis_list held at 0",
        "pelvis_rotation held at 0",
        "pelvis_tz held at 0",
        "ankle_angle_l is 11.73 deg from z, taken as z",
        "not imported: ercspn_l (a point on torso)",
        // The muscles each approximation touches, named in the notes.
        "for the muscles crossing it (4): med_gas_l, soleus_l, tib_post_l, tib_ant_l",
        "for the muscles crossing it (18): glut_med1_l",
        "subtalar_angle_l held at its default value",
    ] {
        assert!(log.contains(held), "expected `{held}` in: {log}");
    }
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        std::fs::read_to_string(common::path(SHIPPED_3D)).unwrap(),
        "{SHIPPED_3D} is not what `colloc import` writes now; regenerate it with the command in docs/import.md"
    );
    let p = read_json(&out);
    let tf = p["grid"]["tf_s"].as_f64().unwrap();
    assert!((tf - 0.457).abs() < 0.002, "{tf}");
    // Each planarisation is asked for: without the flags, refused by name.
    refused(
        &[
            MODEL_3D,
            "--motion",
            MOTION_3D,
            "--window",
            "0.8:1.2",
            "--side",
            "l",
        ],
        "/jointset/hip_l/SpatialTransform/rotation2: a rotation about [-1.0, 0.0, 0.0] driven by hip_adduction_l: 3-D joints are not planarised by default (the sagittal import reads rotations about z); --hold zero",
    );
    refused(
        &[
            MODEL_3D,
            "--motion",
            MOTION_3D,
            "--window",
            "0.8:1.2",
            "--side",
            "l",
            "--hold",
            "zero",
        ],
        "/jointset/ankle_l/SpatialTransform/rotation1: the sagittal rotation of ankle_angle_l is about the oblique axis [0.10501355, 0.17402245, 0.97912632], 11.73 deg from z: not planar; --oblique-as-z",
    );
    // Leg6Dof9Musc's constant hip rotations are not held: refused.
    refused(
        &[
            "data/opensim/leg6dof9musc.osim",
            "--motion",
            "data/opensim/subject01_walk_IK.mot",
            "--window",
            "0.2:0.6",
            "--hold",
            "zero",
            "--oblique-as-z",
        ],
        "/jointset/hip_r/SpatialTransform/rotation2: a constant rotation of -0.01555646 rad",
    );
}

#[test]
fn the_planarised_3d_problem_solves_and_opensim_gives_the_documented_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let problem = common::path(SHIPPED_3D);
    let sol = solve(&problem, &out, &[], dir.path());
    assert_eq!(sol["nodes"], 101);
    let Some(py) = common::opensim_python() else {
        return;
    };
    let [osim, motion, expect] = [MODEL_3D, MOTION_3D, ERRORS_3D].map(common::path);
    let log = import_check(
        &py,
        &osim,
        &problem,
        &out,
        &[
            "--motion",
            motion.to_str().unwrap(),
            "--expect",
            expect.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert!(log.contains("poses: 50 of 101 nodes"), "{log}");
    assert!(log.contains("per-muscle errors checked against"), "{log}");
    // The exact muscles are documented as exact: at most 1e-6 m.
    let errors = read_json(&common::path(ERRORS_3D));
    let exact = errors["held"]
        .as_object()
        .unwrap()
        .values()
        .filter(|e| {
            e["length_m"].as_f64().unwrap() <= 1e-6 && e["moment_arm_m"].as_f64().unwrap() <= 1e-6
        })
        .count();
    assert_eq!(exact, 20, "{errors}");
}

/// `colloc import` with `args` (relative to the repository) exits 2 with a
/// message containing `expect`, and writes nothing.
fn refused(args: &[&str], expect: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.json");
    let mut a: Vec<String> = vec!["import".into()];
    a.extend(args.iter().map(|s| s.to_string()));
    a.extend(["--out".into(), out.to_str().unwrap().to_string()]);
    let r = run_import(&a);
    let log = stdout_and_stderr(&r);
    assert_eq!(r.status.code(), Some(2), "{args:?}: {log}");
    assert!(
        log.contains(expect),
        "{args:?}: expected `{expect}` in: {log}"
    );
    assert!(!out.exists(), "{args:?}: wrote {}", out.display());
}

/// A copy of a data file with `edit` applied, in `dir`.
fn edited(dir: &std::path::Path, name: &str, edit: impl Fn(&str) -> String) -> String {
    let text = std::fs::read_to_string(common::path(&format!("data/opensim/{name}"))).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, edit(&text)).unwrap();
    p.to_str().unwrap().to_string()
}

#[test]
fn bad_models_and_trials_exit_2_naming_what_is_wrong() {
    let model = "data/opensim/subject01.osim";
    let motion = "data/opensim/subject01_walk_IK.mot";
    let grf = "data/opensim/subject01_walk_grf.mot";
    // A window outside the motion.
    refused(
        &[model, "--motion", motion, "--window", "2.0:3.0"],
        "lies outside",
    );
    // A 3-D model: its hip rotates about other axes too.
    refused(
        &[
            "data/opensim/gait2354_simbody.osim",
            "--motion",
            motion,
            "--window",
            "0.2:0.6",
        ],
        "/jointset/hip_r/SpatialTransform/rotation2",
    );
    // No window at all.
    refused(&[model, "--motion", motion], "--grf GRF.mot or --window");
    // A swing that is not there.
    refused(
        &[model, "--motion", motion, "--grf", grf, "--swing", "7"],
        "complete swing(s)",
    );
    let dir = tempfile::tempdir().unwrap();
    // A coordinate missing from the motion.
    let no_knee = edited(dir.path(), "subject01_walk_IK.mot", |t| {
        t.replace("knee_angle_r", "knee_angle_x")
    });
    refused(
        &[model, "--motion", &no_knee, "--window", "0.2:0.6"],
        "no column `knee_angle_r`",
    );
    // NaN in a column.
    let nan = edited(dir.path(), "subject01_walk_IK.mot", |t| {
        let mut lines: Vec<String> = t.lines().map(String::from).collect();
        let k = lines.iter().position(|l| l.starts_with("time")).unwrap() + 5;
        let mut cells: Vec<String> = lines[k].split('\t').map(String::from).collect();
        cells[5] = "NaN".into();
        lines[k] = cells.join("\t");
        lines.join("\n")
    });
    refused(
        &[model, "--motion", &nan, "--window", "0.2:0.6"],
        "knee_angle_r",
    );
    // A GRF with no swing: the right foot always loaded.
    let loaded = edited(dir.path(), "subject01_walk_grf.mot", |t| {
        let mut out = Vec::new();
        let mut body = false;
        for l in t.lines() {
            if body {
                let mut c: Vec<String> = l.split('\t').map(String::from).collect();
                c[2] = "700".into();
                out.push(c.join("\t"));
            } else {
                out.push(l.to_string());
                body = l.starts_with("time");
            }
        }
        out.join("\n")
    });
    refused(
        &[model, "--motion", motion, "--grf", &loaded],
        "no complete swing",
    );
    // An unsupported joint in the leg.
    let ball = edited(dir.path(), "subject01.osim", |t| {
        t.replacen(
            "<PinJoint name=\"ankle_r\">",
            "<BallJoint name=\"ankle_r\">",
            1,
        )
        .replacen(
            "</PinJoint>\n\t\t\t\t<WeldJoint name=\"subtalar_r\">",
            "</BallJoint>\n\t\t\t\t<WeldJoint name=\"subtalar_r\">",
            1,
        )
    });
    refused(
        &[&ball, "--motion", motion, "--window", "0.2:0.6"],
        "ankle_r",
    );
    // An unsupported muscle class.
    let muscle = edited(dir.path(), "subject01.osim", |t| {
        t.replacen("<Millard2012EquilibriumMuscle name=\"vasti_r\">", "<RigidTendonMuscle name=\"vasti_r\">", 1)
            .replacen("</Millard2012EquilibriumMuscle>\n\t\t\t\t<Millard2012EquilibriumMuscle name=\"gastroc_r\">", "</RigidTendonMuscle>\n\t\t\t\t<Millard2012EquilibriumMuscle name=\"gastroc_r\">", 1)
    });
    refused(
        &[&muscle, "--motion", motion, "--window", "0.2:0.6"],
        "vasti_r",
    );
    // A FIFO as the model: refused at once, not waited on.
    let fifo = dir.path().join("model.osim");
    let made = Command::new("mkfifo").arg(&fifo).status().expect("mkfifo");
    assert!(made.success());
    refused(
        &[
            fifo.to_str().unwrap(),
            "--motion",
            motion,
            "--window",
            "0.2:0.6",
        ],
        "FIFO",
    );
    // --out naming an input (a copy, so a failure cannot touch data/).
    let copy = edited(dir.path(), "subject01_walk_IK.mot", |t| t.to_string());
    let before = std::fs::read(&copy).unwrap();
    let r = run_import(&[
        "import".into(),
        model.into(),
        "--motion".into(),
        copy.clone(),
        "--window".into(),
        "0.2:0.6".into(),
        "--out".into(),
        copy.clone(),
    ]);
    assert_eq!(r.status.code(), Some(2), "{}", stdout_and_stderr(&r));
    assert!(stdout_and_stderr(&r).contains("it is an input"));
    assert_eq!(std::fs::read(&copy).unwrap(), before);
}
