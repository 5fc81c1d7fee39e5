//! A MovingPathPoint beyond its coordinate's range (issue 21): OpenSim
//! evaluates the point at the coordinate clamped to the coordinate's range
//! (`range_rad` of the problem's moving point, which `colloc import`
//! writes), so the point stands still outside it.
//!
//! On the shipped subject01 problem, OpenSim 4.6 on the original
//! subject01.osim (tests/opensim/lengths.py) gives the same muscle-tendon
//! lengths as colloc to 1e-9 m for the two muscles with moving points
//! (rect_fem_r, vasti_r) at knee angles inside the range (-120..10 deg) and
//! beyond both ends; without the clamp colloc's would differ by more than
//! 0.1 mm there. The clamp's derivatives are checked against finite
//! differences in tests/linkage_general.rs.

mod common;

use std::process::Command;

use colloc::problem::Problem;

const PROBLEM: &str = "problems/gait10dof18musc_subject01_right_swing.json";
const MUSCLES: [&str; 2] = ["rect_fem_r", "vasti_r"];

/// Knee angles (rad) inside the range [-2.0944, 0.1745] and beyond it.
const KNEES: [f64; 7] = [-2.6, -2.2, -1.0, -0.2, 0.1, 0.3, 0.6];

fn colloc_lengths(p: &Problem) -> Vec<Vec<f64>> {
    let m = &p.ocp.model;
    MUSCLES
        .iter()
        .map(|name| {
            let k = m
                .muscles
                .iter()
                .position(|x| x.params.name == *name)
                .unwrap();
            KNEES
                .iter()
                .map(|&knee| {
                    let kin = m.linkage.kinematics(&[0.3, knee, 0.1]);
                    m.muscles[k].path.evaluate(&kin).length
                })
                .collect()
        })
        .collect()
}

#[test]
fn moving_points_clamp_their_angle_to_the_range_as_opensim() {
    let p = Problem::load(&common::path(PROBLEM)).unwrap();
    let moving: Vec<_> = p
        .ocp
        .model
        .muscles
        .iter()
        .flat_map(|m| m.path.points.iter().filter_map(|pt| pt.moving.as_ref()))
        .collect();
    assert_eq!(moving.len(), 2);
    for mv in &moving {
        assert_eq!(mv.range, Some([-2.0943951, 0.17453293]));
    }
    let ours = colloc_lengths(&p);
    // The same problem without the clamp.
    let mut file = p.file.clone();
    for m in &mut file.muscles {
        for pt in &mut m.path {
            if let Some(mv) = &mut pt.moving {
                mv.range_rad = None;
            }
        }
    }
    let unclamped = colloc_lengths(&Problem::from_file(file).unwrap());
    let Some(py) = common::opensim_python() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let request = dir.path().join("request.json");
    let poses: Vec<[f64; 3]> = KNEES.iter().map(|&k| [0.3, k, 0.1]).collect();
    std::fs::write(
        &request,
        serde_json::json!({
            "coordinates": ["hip_flexion_r", "knee_angle_r", "ankle_angle_r"],
            "poses": poses,
            "muscles": MUSCLES,
        })
        .to_string(),
    )
    .unwrap();
    let r = Command::new(&py)
        .arg(common::path("tests/opensim/lengths.py"))
        .args([
            "--osim",
            common::path("data/opensim/subject01.osim")
                .to_str()
                .unwrap(),
        ])
        .args(["--request", request.to_str().unwrap()])
        .current_dir(dir.path())
        .output()
        .expect("run OpenSim");
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let out: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    for (k, name) in MUSCLES.iter().enumerate() {
        for (i, knee) in KNEES.iter().enumerate() {
            let os = out["length"][name][i].as_f64().unwrap();
            let d = (ours[k][i] - os).abs();
            println!(
                "{name} knee {knee:5.2} rad: OpenSim {os:.9} m, colloc {:.9} m (|d| {d:.1e}), unclamped {:.9} m",
                ours[k][i], unclamped[k][i]
            );
            assert!(
                d < 1e-9,
                "{name} at knee {knee}: {} vs OpenSim {os}",
                ours[k][i]
            );
            let outside = !(-2.0943951..=0.17453293).contains(knee);
            let du = (unclamped[k][i] - os).abs();
            if outside {
                assert!(
                    du > 1e-4,
                    "{name} at knee {knee}: unclamped only {du:e} off"
                );
            } else {
                assert!(du < 1e-9, "{name} at knee {knee}");
            }
        }
    }
}

#[test]
fn a_bad_moving_range_is_refused_with_its_json_path() {
    let p = Problem::load(&common::path(PROBLEM)).unwrap();
    for (range, expect) in [
        ([0.2, 0.1], "expected [lo, hi] with lo < hi"),
        ([0.1, 0.1], "expected [lo, hi] with lo < hi"),
        ([f64::NAN, 0.1], "range_rad[0]"),
    ] {
        let mut file = p.file.clone();
        let (mi, pi) = file
            .muscles
            .iter()
            .enumerate()
            .find_map(|(mi, m)| {
                m.path
                    .iter()
                    .position(|pt| pt.moving.is_some())
                    .map(|pi| (mi, pi))
            })
            .unwrap();
        file.muscles[mi].path[pi].moving.as_mut().unwrap().range_rad = Some(range);
        let e = Problem::from_file(file).unwrap_err().to_string();
        assert!(
            e.contains(&format!("muscles[{mi}].path[{pi}].moving.range_rad")) && e.contains(expect),
            "{range:?}: {e}"
        );
    }
}
