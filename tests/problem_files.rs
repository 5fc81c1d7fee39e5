//! The shipped problem files (problems/*.json, written by
//! tools/make_problems.py) load, have the paper's structure, and have sane
//! geometry. Run with `--nocapture` to see the neutral-pose tables.

mod common;

use colloc::problem::Problem;
use common::MUSCLES as PAPER_ORDER;

fn load(name: &str) -> Problem {
    let path = common::path("problems").join(name);
    Problem::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Moment arms (hip, knee, ankle), m, at the neutral pose of the unscaled 3-D
/// OpenSim model: data/gait10dof18musc_mtu_geometry_derived.csv, pose
/// `neutral` (copied here: colloc does not read data/ at run time).
const OPENSIM_NEUTRAL_MOMENT_ARMS: [(&str, [f64; 3]); 9] = [
    ("iliopsoas", [0.03853, 0.0, 0.0]),
    ("hamstrings", [-0.05675, -0.02753, 0.0]),
    ("rectus_femoris", [0.04252, 0.04971, 0.0]),
    ("gastrocnemius", [0.0, -0.02143, -0.04801]),
    ("biceps_femoris_sh", [0.0, -0.02037, 0.0]),
    ("vasti", [0.0, 0.04871, 0.0]),
    ("tibialis_anterior", [0.0, 0.0, 0.04597]),
    ("soleus", [0.0, 0.0, -0.0464]),
    ("gluteus_maximus", [-0.05565, 0.0, 0.0]),
];

/// Muscles whose tendon is slack at the neutral pose even at the optimal CE
/// length, already in OpenSim's 3-D model ((L - L_CE0)/L_SR - 1 = -27 % for
/// vasti, -51 % for gluteus maximus at q = 0); the planar paths are a little
/// shorter still. See problems/README.md.
const SLACK_AT_NEUTRAL: [&str; 2] = ["vasti", "gluteus_maximus"];

#[test]
fn flagship_has_the_papers_structure() {
    let p = load("davy_audu_1987.json");
    assert_eq!(p.ocp.model.linkage.num_joints(), 3);
    assert_eq!(p.joint_names(), vec!["hip", "knee", "ankle"]);
    assert_eq!(p.muscle_names(), PAPER_ORDER.to_vec());
    assert_eq!(p.file.grid.nodes, 101);
    assert_eq!(p.grid_times().len(), 101);
    assert!((p.file.grid.tf_s - 0.45).abs() < 1e-12 && p.file.grid.t0_s == 0.0);
    // The reference extends beyond the grid on both sides (end velocities).
    let t = &p.file.reference.time_s;
    assert!(
        t[0] <= -0.1 && t[t.len() - 1] >= 0.55,
        "reference covers {}..{}",
        t[0],
        t[t.len() - 1]
    );
    // Toe-off: hip extended, knee flexed about 44 deg (knee angle negative in flexion).
    let (hip0, _, _) = p.reference_at(0, 0.0);
    let (knee0, _, _) = p.reference_at(1, 0.0);
    assert!(
        hip0.to_degrees() < -10.0 && knee0.to_degrees() < -40.0,
        "toe-off hip {hip0}, knee {knee0}"
    );
    // Winter's masses for 80 kg.
    let m: Vec<f64> = p
        .ocp
        .model
        .linkage
        .segments
        .iter()
        .map(|s| s.mass)
        .collect();
    assert!((m[0] - 8.0).abs() < 1e-9 && (m[1] - 3.72).abs() < 1e-9 && (m[2] - 1.16).abs() < 1e-9);
    for (k, mm) in p.ocp.model.muscles.iter().enumerate() {
        let q = &mm.params;
        // b12 = 0.33 b11 / (1 + b13): the C1 join of the branches.
        let b12 = 0.33 * q.shortening_rate / (1.0 + q.hill_a);
        assert!(
            (q.lengthening_rate - b12).abs() < 1e-5 * b12,
            "muscle {k}: b12"
        );
        // Rest length L0 = L_CE0 + L_SR.
        assert!((q.rest_length - q.optimal_ce_length - q.tendon_slack_length).abs() < 2e-6);
    }
}

#[test]
fn neutral_pose_tendons_and_moment_arms() {
    let p = load("davy_audu_1987.json");
    let kin = p.ocp.model.linkage.kinematics(&[0.0f64; 3]);
    println!(
        "\nneutral pose (q = 0), scaled planar model vs unscaled 3-D OpenSim (moment arms in mm)"
    );
    println!(
        "{:18} {:>8} {:>8} {:>8} {:>9} | {:>7} {:>7} {:>7} | {:>7} {:>7} {:>7}",
        "muscle",
        "L_MTU",
        "L_CE0",
        "L_SR",
        "strain",
        "r_hip",
        "r_knee",
        "r_ank",
        "os_hip",
        "os_knee",
        "os_ank"
    );
    let mut failures = Vec::new();
    for (k, mm) in p.ocp.model.muscles.iter().enumerate() {
        let name = &mm.params.name;
        let st = mm.path.evaluate(&kin);
        let (lce0, lsr) = (mm.params.optimal_ce_length, mm.params.tendon_slack_length);
        // Tendon strain if the CE sat at its optimum length.
        let strain = (st.length - lce0) / lsr - 1.0;
        let (os_name, os) = OPENSIM_NEUTRAL_MOMENT_ARMS[k];
        assert_eq!(os_name, name);
        let r: Vec<f64> = (0..3).map(|j| st.moment_arm(j)).collect();
        println!(
            "{:18} {:8.4} {:8.4} {:8.4} {:8.1}% | {:7.1} {:7.1} {:7.1} | {:7.1} {:7.1} {:7.1}",
            name,
            st.length,
            lce0,
            lsr,
            100.0 * strain,
            1e3 * r[0],
            1e3 * r[1],
            1e3 * r[2],
            1e3 * os[0],
            1e3 * os[1],
            1e3 * os[2]
        );
        let band = if SLACK_AT_NEUTRAL.contains(&name.as_str()) {
            (-0.65, 0.15)
        } else {
            (-0.15, 0.15)
        };
        if !(strain >= band.0 && strain <= band.1) {
            failures.push(format!(
                "{name}: neutral tendon strain {:.1} % outside [{}, {}] %",
                100.0 * strain,
                100.0 * band.0,
                100.0 * band.1
            ));
        }
        for j in 0..3 {
            let crosses = mm.path.crosses(j);
            if os[j].abs() > 0.005 {
                // Same sign, rough size (the planar pin knee and the fixed
                // point set change knee moment arms by up to a factor ~1.5).
                let ratio = r[j] / os[j];
                if !(crosses && ratio > 0.4 && ratio < 2.5) {
                    failures.push(format!(
                        "{name}: moment arm about joint {j} {:.1} mm vs OpenSim {:.1} mm",
                        1e3 * r[j],
                        1e3 * os[j]
                    ));
                }
            } else if crosses || r[j].abs() > 1e-9 {
                failures.push(format!(
                    "{name}: crosses joint {j}, which OpenSim's path does not"
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn tendons_can_take_up_slack_during_swing() {
    // Over the measured swing, the CE length at which each tendon just takes
    // up slack, eps = (L - L_SR) / L_CE0, must be within the CE bounds, so
    // every muscle can produce force somewhere in the swing.
    let p = load("davy_audu_1987.json");
    let lo = p.file.bounds.ce_length_norm[0];
    println!(
        "\nswing (0..0.45 s): eps = (L_MTU - L_SR) / L_CE0 at which the tendon takes up slack"
    );
    for mm in &p.ocp.model.muscles {
        let (mut emin, mut emax) = (f64::INFINITY, f64::NEG_INFINITY);
        for t in p.grid_times() {
            let q: Vec<f64> = (0..3).map(|j| p.reference_at(j, t).0).collect();
            let kin = p.ocp.model.linkage.kinematics(&q);
            let l = mm.path.evaluate(&kin).length;
            let e = (l - mm.params.tendon_slack_length) / mm.params.optimal_ce_length;
            emin = emin.min(e);
            emax = emax.max(e);
        }
        println!("{:18} eps {:6.3} .. {:6.3}", mm.params.name, emin, emax);
        assert!(
            emax > lo,
            "{}: tendon slack throughout the swing for every CE length within bounds",
            mm.params.name
        );
    }
}

#[test]
fn knee_small_is_the_flagships_knee() {
    let s = load("knee_small.json");
    let f = load("davy_audu_1987.json");
    assert_eq!(s.ocp.model.linkage.num_joints(), 1);
    assert_eq!(s.joint_names(), vec!["knee"]);
    assert_eq!(s.muscle_names(), vec!["biceps_femoris_sh", "vasti"]);
    assert_eq!(s.file.grid.nodes, 21);
    assert_eq!(s.ocp.model.linkage.hip.amplitude, 0.0);
    // The lumped segment: shank + foot.
    let seg = &s.ocp.model.linkage.segments[0];
    let fs = &f.ocp.model.linkage.segments;
    assert!((seg.mass - fs[1].mass - fs[2].mass).abs() < 1e-9);
    // The thigh is vertical: the knee-to-hip line, rotated by the tilt, points up.
    let d = fs[0].distal_joint;
    let tilt = s.ocp.model.linkage.pelvis_tilt;
    let x = tilt.cos() * (-d[0]) - tilt.sin() * (-d[1]);
    assert!(x.abs() < 1e-6, "thigh not vertical: {x}");
    // Same muscle lengths and knee moment arms as the flagship's at the same knee angle.
    for &knee in &[0.05f64, -0.3, -0.7, -1.2] {
        let ks = s.ocp.model.linkage.kinematics(&[knee]);
        let kf = f.ocp.model.linkage.kinematics(&[0.0, knee, 0.0]);
        for (k, name) in s.muscle_names().iter().enumerate() {
            let kf_idx = f.muscle_names().iter().position(|n| n == name).unwrap();
            let a = s.ocp.model.muscles[k].path.evaluate(&ks);
            let b = f.ocp.model.muscles[kf_idx].path.evaluate(&kf);
            assert!(
                (a.length - b.length).abs() < 2e-6,
                "{name} at knee {knee}: {} vs {}",
                a.length,
                b.length
            );
            assert!(
                (a.moment_arm(0) - b.moment_arm(1)).abs() < 2e-6,
                "{name}: moment arm"
            );
        }
        // Vasti extend (positive moment arm: knee angle negative in flexion), the short head flexes.
        let arms = s.ocp.model.moment_arms(&[knee]);
        let v = s.muscle_names().iter().position(|n| n == "vasti").unwrap();
        let b = s
            .muscle_names()
            .iter()
            .position(|n| n == "biceps_femoris_sh")
            .unwrap();
        assert!(
            arms[v][0] > 0.0 && arms[b][0] < 0.0,
            "knee {knee}: vasti {}, biceps sh {}",
            arms[v][0],
            arms[b][0]
        );
    }
}

/// The plausible variant is the low-knee-damping variant with only the
/// fields its notes name changed: the initial forces, the energy weight,
/// the acceleration weights (and the words that say so).
#[test]
fn plausible_variant_changes_only_what_it_says() {
    let read = |name: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(common::path(name)).unwrap()).unwrap()
    };
    let mut low = read("problems/davy_audu_1987_low_knee_damping.json");
    let mut plausible = read("problems/davy_audu_1987_plausible.json");
    let o = &plausible["objective"];
    assert_eq!(
        o["acceleration_weight"],
        serde_json::json!([0.01, 0.01, 0.01])
    );
    assert_eq!(o["energy_weight"], serde_json::json!(0.01));
    assert_eq!(
        plausible["initial_state"]["from_static_subtract_passive"],
        serde_json::json!(true)
    );
    for v in [&mut low, &mut plausible] {
        for key in ["name", "notes"] {
            v.as_object_mut().unwrap().remove(key);
        }
        let o = v["objective"].as_object_mut().unwrap();
        for key in ["acceleration_weight", "energy_weight", "source"] {
            o.remove(key);
        }
        v["initial_state"]
            .as_object_mut()
            .unwrap()
            .remove("from_static_subtract_passive");
    }
    assert_eq!(low, plausible);
    let p = load("davy_audu_1987_plausible.json");
    assert!(p.ocp.weights.tracks_acceleration());
}
