//! `colloc import --hold motion` (issue 21) on the shipped Gait2354
//! subject01 (left swing of its walk1 IK): the hip's adduction and rotation
//! held at their means over the window (-8.287 and -11.139 deg), turning
//! the thigh points of the muscles between the pelvis and the thigh.
//!
//! - OpenSim 4.6 on the original model with those two coordinates at the
//!   values the notes give ("held" poses) agrees with colloc's lengths and
//!   moment arms to 1e-6 m for the 13 muscles between the pelvis and the
//!   thigh (the rotation order, axes and signs are OpenSim's), and at the
//!   trial's own coordinates ("trial" poses) gives, muscle by muscle, the
//!   errors of tests/opensim/gait2354_subject01_left_swing_hold_motion_errors.json
//!   (10 %), smaller than `--hold zero`'s (tests/opensim/
//!   gait2354_subject01_left_swing_errors.json) for each of those 13.
//! - Without a held hip coordinate in the motion it exits 2 naming the flag
//!   and the column.

mod common;

use common::cli::{colloc, import_check, read_json, solve, stdout_and_stderr};

const MODEL: &str = "data/opensim/gait2354_subject01_simbody.osim";
const MOTION: &str = "data/opensim/gait2354_subject01_walk1_ik.mot";
const ERRORS: &str = "tests/opensim/gait2354_subject01_left_swing_hold_motion_errors.json";
const ERRORS_ZERO: &str = "tests/opensim/gait2354_subject01_left_swing_errors.json";
/// The muscles with points on the pelvis and the thigh only.
const HIP_ONLY: [&str; 12] = [
    "glut_med1_l",
    "glut_med2_l",
    "glut_med3_l",
    "add_mag2_l",
    "pect_l",
    "glut_max1_l",
    "glut_max2_l",
    "glut_max3_l",
    "iliacus_l",
    "psoas_l",
    "quad_fem_l",
    "gem_l",
];

fn import(motion: &str, out: &std::path::Path) -> std::process::Output {
    colloc(
        &[
            "import",
            MODEL,
            "--motion",
            motion,
            "--grf",
            "data/opensim/subject01_walk_grf.mot",
            "--side",
            "l",
            "--hold",
            "motion",
            "--oblique-as-z",
            "--out",
            out.to_str().unwrap(),
        ],
        &common::path("."),
    )
}

#[test]
fn hold_motion_is_exact_at_the_mean_and_closer_to_opensim_over_the_trial() {
    let dir = tempfile::tempdir().unwrap();
    let problem = dir.path().join("hold.json");
    let r = import(MOTION, &problem);
    let log = stdout_and_stderr(&r);
    assert!(r.status.success(), "{log}");
    assert!(
        log.contains("hip_adduction_l held at -0.144629 rad (-8.287 deg; --hold motion"),
        "{log}"
    );
    assert!(
        log.contains("hip_rotation_l held at -0.194410 rad (-11.139 deg; --hold motion"),
        "{log}"
    );
    let p = read_json(&problem);
    let turned = p["muscles"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| {
            m["path"]
                .as_array()
                .unwrap()
                .iter()
                .any(|pt| pt["source"].as_str().unwrap().contains("--hold motion"))
        })
        .map(|m| m["name"].as_str().unwrap().to_string())
        .collect::<Vec<_>>();
    // peri_l too: its points are on the pelvis and the thigh.
    let mut want: Vec<String> = HIP_ONLY.iter().map(|s| s.to_string()).collect();
    want.push("peri_l".into());
    let mut got = turned.clone();
    got.sort();
    want.sort();
    assert_eq!(got, want);
    let out = dir.path().join("run");
    solve(&problem, &out, &["--nodes", "51"], dir.path());
    let Some(py) = common::opensim_python() else {
        return;
    };
    let [osim, motion, expect] = [MODEL, MOTION, ERRORS].map(common::path);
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
    assert!(log.contains("poses: 50 of 51 nodes"), "{log}");
    let e = read_json(&common::path(ERRORS));
    let z = read_json(&common::path(ERRORS_ZERO));
    for m in HIP_ONLY.iter().chain(&["peri_l"]) {
        for q in ["length_m", "moment_arm_m"] {
            let held = e["held"][m][q].as_f64().unwrap();
            assert!(held <= 1e-6, "{m} {q}: held {held}");
            let (motion, zero) = (
                e["trial"][m][q].as_f64().unwrap(),
                z["trial"][m][q].as_f64().unwrap(),
            );
            assert!(
                motion < zero,
                "{m} {q}: {motion} (--hold motion) >= {zero} (--hold zero)"
            );
        }
    }
}

#[test]
fn hold_motion_without_the_held_column_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(common::path(MOTION)).unwrap();
    let motion = dir.path().join("ik.mot");
    std::fs::write(&motion, text.replace("hip_adduction_l", "hip_adduction_x")).unwrap();
    let out = dir.path().join("p.json");
    let r = import(motion.to_str().unwrap(), &out);
    let log = stdout_and_stderr(&r);
    assert_eq!(r.status.code(), Some(2), "{log}");
    assert!(
        log.contains("--hold motion: ") && log.contains("no column `hip_adduction_l`"),
        "{log}"
    );
    assert!(!out.exists());
}
