//! Export and import again (issue 21): `colloc export-osim` of the imported
//! subject01 problem, then `colloc import` of that model.osim with the
//! shipped trial (its IK motion with the leg's columns renamed to the
//! exported coordinates, `<joint>_angle`; the pelvis columns already carry
//! the exported names) and the same GRF, gives the same problem: every
//! number of the file equal, bit for bit (segments: mass, centre of mass,
//! inertia, distal joint, the knee's translation functions; the pelvis
//! polynomials and hip centre; the joints; every muscle parameter; every
//! path point with its lateral z, moving functions and conditional range;
//! the reference and the grid), and the same model built from it.
//!
//! What the export does not carry, and the round trip therefore changes:
//! the subject's whole-body mass and height (the exported model holds the
//! leg and a pelvis of 1 g: its mass is the leg's plus 1 g, the height the
//! import's estimate from it), and the problem's name (the export's model name gains the import's
//! `_r_swing` again). Colloc-only parameters (the paper's activation, Hill
//! and heat constants, the passive joints, the objective, the solver) are
//! not in the OpenSim model at all: the import takes them from Davy & Audu
//! (1987) again by muscle group and joint order, so they come back equal.

mod common;

use common::cli::{colloc, read_json, stdout_and_stderr};
use serde_json::Value;

const SHIPPED: &str = "problems/gait10dof18musc_subject01_right_swing.json";

/// Paths where the two files may differ: text that names files, and what
/// the export does not carry.
fn exempt(path: &str) -> bool {
    path == ".name"
        || path == ".description"
        || path == ".subject.mass_kg"
        || path == ".subject.height_m"
        || path.starts_with(".notes")
        || path.ends_with(".source")
}

/// Every difference between a and b outside the exempt paths.
fn differences(a: &Value, b: &Value, path: &str, out: &mut Vec<String>) {
    if exempt(path) {
        return;
    }
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for k in x.keys().chain(y.keys().filter(|k| !x.contains_key(*k))) {
                let p = format!("{path}.{k}");
                match (x.get(k), y.get(k)) {
                    (Some(u), Some(v)) => differences(u, v, &p, out),
                    _ if exempt(&p) => {}
                    _ => out.push(format!("{p}: in one file only")),
                }
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (i, (u, v)) in x.iter().zip(y).enumerate() {
                differences(u, v, &format!("{path}[{i}]"), out);
            }
        }
        (Value::Number(x), Value::Number(y)) => {
            let (u, v) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            if u.to_bits() != v.to_bits() {
                out.push(format!("{path}: {u:e} vs {v:e}"));
            }
        }
        _ if a == b => {}
        _ => out.push(format!("{path}: {a} vs {b}")),
    }
}

#[test]
fn export_then_import_gives_the_same_problem() {
    let dir = tempfile::tempdir().unwrap();
    let osim = dir.path().join("model.osim");
    let r = colloc(
        &[
            "export-osim",
            common::path(SHIPPED).to_str().unwrap(),
            "--out",
            osim.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert!(r.status.success(), "{}", stdout_and_stderr(&r));
    // The trial with the leg's columns named as the exported coordinates.
    let mot = std::fs::read_to_string(common::path("data/opensim/subject01_walk_IK.mot")).unwrap();
    let mut renamed = 0;
    let lines: Vec<String> = mot
        .lines()
        .map(|l| {
            if !l.starts_with("time\t") {
                return l.to_string();
            }
            l.split('\t')
                .map(|c| {
                    let new = match c {
                        "hip_flexion_r" => "hip_r_angle",
                        "knee_angle_r" => "knee_r_angle",
                        "ankle_angle_r" => "ankle_r_angle",
                        other => other,
                    };
                    renamed += usize::from(new != c);
                    new
                })
                .collect::<Vec<_>>()
                .join("\t")
        })
        .collect();
    assert_eq!(renamed, 3);
    let motion = dir.path().join("walk_IK.mot");
    std::fs::write(&motion, lines.join("\n") + "\n").unwrap();
    let again = dir.path().join("again.json");
    let r = colloc(
        &[
            "import",
            osim.to_str().unwrap(),
            "--motion",
            motion.to_str().unwrap(),
            "--grf",
            common::path("data/opensim/subject01_walk_grf.mot")
                .to_str()
                .unwrap(),
            "--out",
            again.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert!(r.status.success(), "{}", stdout_and_stderr(&r));

    let a = read_json(&common::path(SHIPPED));
    let b = read_json(&again);
    let mut diffs = Vec::new();
    differences(&a, &b, "", &mut diffs);
    assert!(
        diffs.is_empty(),
        "{} differences:\n{}",
        diffs.len(),
        diffs.join("\n")
    );
    // The comparison sees one bit: the knee spline's last knot, 1 ulp up.
    let mut c = b.clone();
    let y = &mut c["linkage"]["segments"][1]["joint_translation_m"]["y"]["function"]["y"][6];
    *y = Value::from(f64::from_bits(y.as_f64().unwrap().to_bits() + 1));
    let mut one = Vec::new();
    differences(&a, &c, "", &mut one);
    assert_eq!(one.len(), 1, "{one:?}");
    // What is compared: the whole file but the exempt paths, which include
    // the knee, the moving and conditional points and the pelvis.
    assert!(b["linkage"]["segments"][1]["joint_translation_m"]["x"]["kind"] == "multiplier");
    assert!(b["linkage"]["pelvis_motion"]["tilt_rad"]["kind"] == "polynomial");
    let paths: Vec<&Value> = b["muscles"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|m| m["path"].as_array().unwrap())
        .collect();
    assert_eq!(paths.iter().filter(|p| !p["moving"].is_null()).count(), 2);
    assert_eq!(
        paths.iter().filter(|p| !p["active_when"].is_null()).count(),
        4
    );
    assert!(paths
        .iter()
        .all(|p| p["lateral_m"].as_f64().unwrap() != 0.0));

    // What differs, and why: the export holds the leg only, and a pelvis
    // of 1 g (src/interop/osim.rs PELVIS_MASS: a massless pelvis makes
    // OpenSim's mass matrix singular), which the import sums with the
    // other bodies, in the model's order (pelvis first).
    let segments = a["linkage"]["segments"].as_array().unwrap();
    let leg: f64 = segments
        .iter()
        .map(|s| s["mass_kg"].as_f64().unwrap())
        .sum();
    let exported: f64 = std::iter::once(colloc::interop::osim::PELVIS_MASS)
        .chain(segments.iter().map(|s| s["mass_kg"].as_f64().unwrap()))
        .sum();
    assert_eq!(b["subject"]["mass_kg"].as_f64().unwrap(), exported);
    assert!(a["subject"]["mass_kg"].as_f64().unwrap() > 5.0 * leg);
    assert_eq!(
        b["name"].as_str().unwrap(),
        format!("{}_r_swing", a["name"].as_str().unwrap())
    );

    // The same model, built from either file.
    let pa = colloc::problem::Problem::load(&common::path(SHIPPED)).unwrap();
    let pb = colloc::problem::Problem::load(&again).unwrap();
    assert_eq!(pa.ocp.model, pb.ocp.model);
    assert_eq!(pa.grid_times(), pb.grid_times());
}

#[test]
fn a_translated_pelvis_parent_frame_shifts_the_imported_origin() {
    // The exported model with its pelvis joint's parent frame moved to
    // (0.5, 0.25) on ground: the imported origin polynomials' constant
    // terms move by exactly that, and nothing else changes.
    let dir = tempfile::tempdir().unwrap();
    let p = colloc::problem::Problem::load(&common::path(SHIPPED)).unwrap();
    let xml = colloc::interop::osim::OsimModel::from_problem(&p).xml();
    let shifted = xml
        .replacen(
            "<socket_parent_frame>/ground</socket_parent_frame>",
            "<socket_parent_frame>ground_offset</socket_parent_frame>",
            1,
        )
        .replacen(
            "<frames>",
            "<frames><PhysicalOffsetFrame name=\"ground_offset\"><socket_parent>/ground</socket_parent>\
             <translation>0.5 0.25 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame>",
            1,
        );
    assert_ne!(shifted, xml);
    let osim = dir.path().join("shifted.osim");
    std::fs::write(&osim, shifted).unwrap();
    let motion = dir.path().join("walk_IK.mot");
    let mot = std::fs::read_to_string(common::path("data/opensim/subject01_walk_IK.mot")).unwrap();
    std::fs::write(
        &motion,
        mot.replace("\thip_flexion_r\t", "\thip_r_angle\t")
            .replace("\tknee_angle_r\t", "\tknee_r_angle\t")
            .replace("\tankle_angle_r\t", "\tankle_r_angle\t"),
    )
    .unwrap();
    let out = dir.path().join("p.json");
    let r = colloc(
        &[
            "import",
            osim.to_str().unwrap(),
            "--motion",
            motion.to_str().unwrap(),
            "--window",
            "0.2:0.6",
            "--out",
            out.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert!(r.status.success(), "{}", stdout_and_stderr(&r));
    // The same import of the unshifted model.
    let plain = dir.path().join("plain.osim");
    std::fs::write(&plain, &xml).unwrap();
    let out0 = dir.path().join("p0.json");
    let r = colloc(
        &[
            "import",
            plain.to_str().unwrap(),
            "--motion",
            motion.to_str().unwrap(),
            "--window",
            "0.2:0.6",
            "--out",
            out0.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert!(r.status.success(), "{}", stdout_and_stderr(&r));
    let (a, mut b) = (read_json(&out0), read_json(&out));
    let pm = |v: &Value, k: &str| -> Vec<f64> {
        v["linkage"]["pelvis_motion"][k]["coefficients"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    for (k, shift) in [("origin_x_m", 0.5), ("origin_y_m", 0.25)] {
        let (ca, cb) = (pm(&a, k), pm(&b, k));
        let n = ca.len() - 1;
        assert_eq!(ca[..n], cb[..n], "{k}");
        assert_eq!(cb[n], ca[n] + shift, "{k}");
        b["linkage"]["pelvis_motion"][k] = a["linkage"]["pelvis_motion"][k].clone();
    }
    let mut diffs = Vec::new();
    differences(&a, &b, "", &mut diffs);
    assert!(diffs.is_empty(), "{diffs:?}");
}
