//! Muscle lengths given as polynomials of joint angles: the problem file's
//! `path_polynomial` (its errors name the JSON path), and `colloc import` of
//! OpenSim FunctionBasedPaths fitted by OpenSim's own PolynomialPathFitter
//! (data/opensim/subject01_fbp.osim, made by tools/fit_polynomial_paths.py),
//! solved and checked against OpenSim's getLength and computeMomentArm.

mod common;

use serde_json::{json, Value};

use common::cli::{colloc, import_check, read_json, solve, stdout_and_stderr};

const MODEL: &str = "data/opensim/subject01_fbp.osim";

fn flagship() -> Value {
    serde_json::from_str(&std::fs::read_to_string(common::flagship_path()).unwrap()).unwrap()
}

/// The flagship with its first muscle's length a polynomial of the hip and
/// knee angles of order 2 (6 coefficients), changed by `f`.
fn with_polynomial(f: impl FnOnce(&mut Value)) -> Result<colloc::problem::Problem, String> {
    let mut p = flagship();
    let m = &mut p["muscles"][0];
    m["path"] = json!([]);
    m["path_polynomial"] = json!({
        "joints": ["hip", "knee"],
        "order": 2,
        "coefficients": [0.3, 0.01, 0.002, -0.02, 0.001, 0.003]
    });
    f(&mut p);
    colloc::problem::Problem::from_json(&p.to_string()).map_err(|e| e.to_string())
}

#[test]
fn a_path_polynomial_is_the_muscles_length() {
    let p = with_polynomial(|_| {}).unwrap();
    let path = &p.ocp.model.muscles[0].path;
    let poly = path.polynomial.as_ref().unwrap();
    assert_eq!(poly.joints, vec![0, 1]);
    assert!(path.crosses(0) && path.crosses(1) && !path.crosses(2));
    // OpenSim's order: 1, K, K^2, H, HK, H^2.
    let (h, k) = (0.3_f64, -0.7_f64);
    let kin = p.ocp.model.linkage.kinematics(&[h, k, 0.1]);
    let s = path.evaluate(&kin);
    let want = 0.3 + 0.01 * k + 0.002 * k * k - 0.02 * h + 0.001 * h * k + 0.003 * h * h;
    assert!((s.length - want).abs() < 1e-15, "{} vs {want}", s.length);
    assert!((s.dlength[0] - (-0.02 + 0.001 * k + 0.006 * h)).abs() < 1e-15);
    assert!((s.dlength[1] - (0.01 + 0.004 * k + 0.001 * h)).abs() < 1e-15);
    assert_eq!(s.dlength[2], 0.0);
    assert!((s.d2length[0][1] - 0.001).abs() < 1e-15);
    assert!((s.d2length[1][1] - 0.004).abs() < 1e-15);
}

/// A change to the problem file.
type Mutation = Box<dyn FnOnce(&mut Value)>;

#[test]
fn bad_path_polynomials_are_refused_with_their_json_path() {
    let cases: Vec<(Mutation, &str)> = vec![
        (
            Box::new(|p| p["muscles"][0]["path_polynomial"]["coefficients"] = json!([0.3, 0.01])),
            "muscles[0].path_polynomial.coefficients: expected 6 coefficients",
        ),
        (
            Box::new(|p| p["muscles"][0]["path_polynomial"]["joints"][1] = json!("elbow")),
            "muscles[0].path_polynomial.joints[1]: unknown joint `elbow`",
        ),
        (
            Box::new(|p| p["muscles"][0]["path_polynomial"]["joints"][1] = json!("hip")),
            "muscles[0].path_polynomial.joints[1]: joint `hip` named twice",
        ),
        (
            Box::new(|p| p["muscles"][0]["path_polynomial"]["coefficients"][3] = json!(null)),
            "muscles[0].path_polynomial.coefficients",
        ),
        (
            Box::new(|p| p["muscles"][0]["path"] = flagship()["muscles"][0]["path"].clone()),
            "muscles[0].path: expected no path points with path_polynomial",
        ),
        (
            Box::new(|p| {
                p["muscles"][0]["path_polynomial"]["coefficients"] =
                    json!([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])
            }),
            "muscles[0].path_polynomial: the polynomial depends on no joint angle",
        ),
        (
            Box::new(|p| {
                p["muscles"][0]
                    .as_object_mut()
                    .unwrap()
                    .remove("path_polynomial");
            }),
            "muscles[0].path: expected at least 2 path points",
        ),
    ];
    for (f, want) in cases {
        let e = with_polynomial(f).expect_err(want);
        assert!(e.contains(want), "expected `{want}` in: {e}");
    }
}

#[test]
fn imported_function_based_paths_solve_and_opensim_agrees_within_1e_9_m() {
    let dir = tempfile::tempdir().unwrap();
    let problem = dir.path().join("p.json");
    let r = colloc(
        &[
            "import",
            common::path(MODEL).to_str().unwrap(),
            "--motion",
            common::path("data/opensim/subject01_walk_IK.mot")
                .to_str()
                .unwrap(),
            "--grf",
            common::path("data/opensim/subject01_walk_grf.mot")
                .to_str()
                .unwrap(),
            "--out",
            problem.to_str().unwrap(),
        ],
        dir.path(),
    );
    let log = stdout_and_stderr(&r);
    assert!(r.status.success(), "{log}");
    assert!(log.contains("9 muscles"), "{log}");
    let p = read_json(&problem);
    for m in p["muscles"].as_array().unwrap() {
        assert!(m.get("path").is_none(), "{}", m["name"]);
        assert!(
            m["path_polynomial"]["order"].as_u64().is_some(),
            "{}",
            m["name"]
        );
        assert!(
            m["source"]
                .as_str()
                .unwrap()
                .contains("FunctionBasedPath, a MultivariatePolynomialFunction"),
            "{}",
            m["source"]
        );
    }
    let out = dir.path().join("run");
    let sol = solve(&problem, &out, &[], dir.path());
    assert_eq!(sol["nodes"], 101);
    // OpenSim's model cannot be written for a polynomial path: the run
    // skips it, and export-osim refuses it.
    assert!(!out.join("model.osim").exists());
    let r = colloc(
        &[
            "export-osim",
            problem.to_str().unwrap(),
            "--out",
            dir.path().join("m.osim").to_str().unwrap(),
        ],
        dir.path(),
    );
    assert_eq!(r.status.code(), Some(2), "{}", stdout_and_stderr(&r));
    assert!(
        stdout_and_stderr(&r).contains("a polynomial of joint angles"),
        "{}",
        stdout_and_stderr(&r)
    );
    let Some(py) = common::opensim_python() else {
        return;
    };
    let osim = common::path(MODEL);
    let log = import_check(&py, &osim, &problem, &out, &["--tol", "1e-9"], dir.path());
    assert!(log.contains("poses: 50 of 101 nodes"), "{log}");
}
