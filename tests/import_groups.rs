//! `colloc import --muscles GROUP=A+B+...` (issue 21): several OpenSim
//! muscles lumped into one colloc muscle, on the shipped Gait2354 subject01
//! (its 24 left-leg muscles into the paper's nine groups and gluteus medius).
//!
//! - The groups' forces are summed, their other parameters force-weighted,
//!   their path is the strongest member's (the same points as that muscle
//!   imported alone), and the problem checks and solves.
//! - OpenSim 4.6 on the original model (tests/opensim/group_check.py)
//!   gives the same summed force and mean optimal CE length, the same
//!   tendon slack length (the members' mean plus the mean length offset
//!   of the path over the motion) and the same remaining length and
//!   moment-arm differences the import reports; a tendon slack length
//!   moved by 1 mm fails that check.
//! - A plain list still imports the muscles as they are; bad groups exit 2
//!   naming `--muscles` and the name, and write nothing.

mod common;

use std::process::Command;

use common::cli::{colloc, read_json, stdout_and_stderr};
use serde_json::Value;

const MODEL: &str = "data/opensim/gait2354_subject01_simbody.osim";
const MOTION: &str = "data/opensim/gait2354_subject01_walk1_ik.mot";
const GROUPS: &str = "iliopsoas=iliacus_l+psoas_l,hamstrings=bifemlh_l,bifemsh_l,\
    glut_max=glut_max1_l+glut_max2_l+glut_max3_l,rect_fem_l,vasti=vas_int_l,\
    gastroc=med_gas_l,soleus_l,tib_ant_l,glut_med=glut_med1_l+glut_med2_l+glut_med3_l";

fn import(muscles: &str, out: &std::path::Path) -> std::process::Output {
    colloc(
        &[
            "import",
            MODEL,
            "--motion",
            MOTION,
            "--grf",
            "data/opensim/subject01_walk_grf.mot",
            "--side",
            "l",
            "--hold",
            "zero",
            "--oblique-as-z",
            "--muscles",
            muscles,
            "--out",
            out.to_str().unwrap(),
        ],
        &common::path("."),
    )
}

fn muscle<'a>(p: &'a Value, name: &str) -> &'a Value {
    p["muscles"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["name"] == name)
        .unwrap_or_else(|| panic!("no muscle {name}"))
}

#[test]
fn groups_sum_the_forces_keep_the_strongest_path_and_agree_with_opensim() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("groups.json");
    let r = import(GROUPS, &out);
    let log = stdout_and_stderr(&r);
    assert!(r.status.success(), "{log}");
    assert!(
        log.contains("10 muscles (glut_med, hamstrings, bifemsh_l, glut_max, iliopsoas, rect_fem_l, vasti, gastroc, soleus_l, tib_ant_l)"),
        "{log}"
    );
    let p = read_json(&out);
    // The same members imported as they are.
    let plain = dir.path().join("plain.json");
    let members = GROUPS
        .split(',')
        .map(|e| e.split_once('=').map_or(e, |(_, m)| m))
        .collect::<Vec<_>>()
        .join(",")
        .replace('+', ",");
    let r = import(&members, &plain);
    assert!(r.status.success(), "{}", stdout_and_stderr(&r));
    let q = read_json(&plain);
    assert_eq!(q["muscles"].as_array().unwrap().len(), 15);
    let f = |v: &Value, m: &str, k: &str| muscle(v, m)[k].as_f64().unwrap();
    assert_eq!(
        f(&p, "iliopsoas", "max_isometric_force_N"),
        f(&q, "iliacus_l", "max_isometric_force_N") + f(&q, "psoas_l", "max_isometric_force_N")
    );
    // The path: psoas_l's (1113 N against iliacus' 1073 N), point for point.
    assert_eq!(
        muscle(&p, "iliopsoas")["path"],
        muscle(&q, "psoas_l")["path"]
    );
    assert_eq!(
        muscle(&p, "glut_max")["path"],
        muscle(&q, "glut_max2_l")["path"]
    );
    // A group of one is that muscle renamed: every number equal.
    for k in [
        "max_isometric_force_N",
        "optimal_ce_length_m",
        "tendon_slack_length_m",
        "rest_length_m",
    ] {
        assert_eq!(f(&p, "hamstrings", k), f(&q, "bifemlh_l", k), "{k}");
    }
    // The paper's constants by the group's name (Table 1, iliopsoas) and
    // sources naming every member.
    let src = muscle(&p, "glut_max")["source"].as_str().unwrap();
    for m in [
        "/forceset/glut_max1_l",
        "/forceset/glut_max2_l",
        "/forceset/glut_max3_l",
        "gluteus maximus",
        "Lumping: over the window's 27 motion samples",
    ] {
        assert!(src.contains(m), "{m} not in {src}");
    }
    // glut_med matches no Table 1 group: the constants of its path's member
    // (glut_med1_l, which matches none either: the mean of the nine).
    assert_eq!(
        f(&p, "glut_med", "active_state_rate"),
        f(&q, "glut_med1_l", "active_state_rate")
    );
    let r = colloc(&["check", out.to_str().unwrap()], dir.path());
    assert!(r.status.success(), "{}", stdout_and_stderr(&r));
    let Some(py) = common::opensim_python() else {
        return;
    };
    let check = |problem: &std::path::Path| {
        let r = Command::new(&py)
            .arg(common::path("tests/opensim/group_check.py"))
            .args(["--osim", common::path(MODEL).to_str().unwrap()])
            .args(["--problem", problem.to_str().unwrap()])
            .current_dir(dir.path())
            .output()
            .expect("run the OpenSim group check");
        (r.status.success(), stdout_and_stderr(&r))
    };
    let (ok, log) = check(&out);
    println!("{log}");
    assert!(ok, "the OpenSim group check failed:\n{log}");
    assert!(log.contains("6 groups, 27 reference samples"), "{log}");
    // It can fail: the iliopsoas' tendon slack length 1 mm longer.
    let mut bad = p.clone();
    let m = bad["muscles"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|m| m["name"] == "iliopsoas")
        .unwrap();
    m["tendon_slack_length_m"] = (m["tendon_slack_length_m"].as_f64().unwrap() + 1e-3).into();
    let bad_path = dir.path().join("bad.json");
    std::fs::write(&bad_path, serde_json::to_string(&bad).unwrap()).unwrap();
    let (ok, log) = check(&bad_path);
    assert!(!ok, "a tendon slack length moved by 1 mm passed:\n{log}");
    assert!(
        log.contains("FAIL: iliopsoas: tendon_slack_length_m"),
        "{log}"
    );
}

#[test]
fn the_lumped_problem_solves() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("groups.json");
    let r = import(GROUPS, &out);
    assert!(r.status.success(), "{}", stdout_and_stderr(&r));
    let run = dir.path().join("run");
    let r = colloc(
        &[
            "run",
            out.to_str().unwrap(),
            "-q",
            "--nodes",
            "51",
            "--out",
            run.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert!(r.status.success(), "{}", stdout_and_stderr(&r));
    let sol = read_json(&run.join("solution.json"));
    assert_eq!(sol["status"], "solved", "{}", sol["message"]);
    assert!(sol["muscles"]["iliopsoas"]["force"].is_array());
}

#[test]
fn bad_groups_exit_2_naming_the_flag_and_the_name() {
    let cases = [
        ("g=", "--muscles: group `g` has no members"),
        ("=psoas_l", "--muscles: `=psoas_l`: a group without a name"),
        (
            "g=psoas_l++iliacus_l",
            "--muscles: group `g`: `psoas_l++iliacus_l` is not a list",
        ),
        ("g=psoas_l+nope", "--muscles: group `g`: no muscle `nope`"),
        ("nope", "--muscles: no muscle `nope`"),
        (
            "g=psoas_l,psoas_l",
            "--muscles: `psoas_l` is named more than once (in `g` and `psoas_l`)",
        ),
        (
            "g=psoas_l+psoas_l",
            "--muscles: `psoas_l` is named more than once",
        ),
        (
            "g=psoas_l,g=iliacus_l",
            "--muscles: two entries are named `g`",
        ),
        (
            "psoas_l=iliacus_l,psoas_l",
            "--muscles: two entries are named `psoas_l`",
        ),
        (
            "iliacus_l=psoas_l,g=iliacus_l",
            "--muscles: group `iliacus_l` has the name of a muscle of entry `g`",
        ),
        ("g=psoas_l,,h=iliacus_l", "--muscles: an empty entry"),
    ];
    for (sel, expect) in cases {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("p.json");
        let r = import(sel, &out);
        let log = stdout_and_stderr(&r);
        assert_eq!(r.status.code(), Some(2), "{sel}: {log}");
        assert!(log.contains(expect), "{sel}: expected `{expect}` in {log}");
        assert!(!log.contains("panicked"), "{sel}: {log}");
        assert!(!out.exists(), "{sel}: wrote {}", out.display());
    }
}
