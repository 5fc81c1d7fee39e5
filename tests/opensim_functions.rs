//! colloc's OpenSim functions (`model::function::Curve`) against OpenSim
//! itself: tests/opensim/functions.py, with the `opensim` package from PyPI,
//! evaluates every CustomJoint function and every MovingPathPoint function of
//! data/opensim/subject01.osim (the knee's MultiplierFunctions of SimmSpline
//! among them), random SimmSplines of
//! 2 to 15 points, MultiplierFunctions (nested too), PolynomialFunctions of
//! degree 0 to 6, a LinearFunction, a Constant and a `NaturalCubicSpline`
//! element, inside and outside the knots, at the knots and around SimmSpline's
//! round-off distance of the end knots. colloc's value and first and second
//! derivatives (and the third, where OpenSim has it) must equal OpenSim's to
//! 1e-12 relative; and colloc's reader (`interop::opensim::read_osim`) must
//! read the model's functions as OpenSim read them.
//!
//! The Python is `$COLLOC_OPENSIM_PYTHON`, else `.venv-opensim/bin/python`
//! in the repository. Without it the test is skipped, except under
//! `CI=true`, where it fails.

use std::process::Command;

use colloc::interop::opensim::{read_osim, OsimPath, OsimPathPoint};
use colloc::model::function::Curve;
use serde_json::Value;

mod common;

use common::path as repo;

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

/// The curve of a definition written by functions.py.
fn curve(d: &Value) -> Curve {
    let f = |k: &str| d[k].as_f64().unwrap_or_else(|| panic!("{k} in {d}"));
    match d["class"].as_str().unwrap() {
        "Constant" => Curve::constant(f("value")),
        "LinearFunction" => Curve::linear(f("slope"), f("intercept")),
        "PolynomialFunction" => Curve::polynomial(&numbers(&d["coefficients"])).unwrap(),
        "SimmSpline" => Curve::simm_spline(&numbers(&d["x"]), &numbers(&d["y"])).unwrap(),
        "NaturalCubicSpline" => {
            Curve::natural_cubic_spline(&numbers(&d["x"]), &numbers(&d["y"])).unwrap()
        }
        "MultiplierFunction" => Curve::multiplier(f("scale"), curve(&d["function"])),
        other => panic!("unknown class {other}"),
    }
}

fn relative(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / a.abs().max(b.abs())
    }
}

#[test]
fn curves_agree_with_opensim() {
    let Some(py) = common::opensim_python() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("functions.json");
    let r = Command::new(&py)
        .arg(repo("tests/opensim/functions.py"))
        .arg("--model")
        .arg(repo("data/opensim/subject01.osim"))
        .arg("--out")
        .arg(&out)
        .current_dir(dir.path())
        .output()
        .expect("run tests/opensim/functions.py");
    let log = format!(
        "{}{}",
        String::from_utf8_lossy(&r.stdout),
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(r.status.success(), "functions.py failed:\n{log}");
    // OpenSim would write its log (with this machine's paths) beside the
    // model; functions.py sends it to a temporary directory.
    assert!(
        !repo("data/opensim/opensim.log").exists(),
        "data/opensim/opensim.log: OpenSim's log beside the model; delete it"
    );
    let json: Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let cases = json["cases"].as_array().unwrap();

    // The model's functions as colloc's reader reads them from the file are
    // the ones OpenSim read (same class, same numbers to the last bit).
    let model = read_osim(&repo("data/opensim/subject01.osim")).unwrap();
    let mut from_file = 0;
    for case in cases {
        let label = case["label"].as_str().unwrap();
        let parts: Vec<&str> = label.split('/').collect();
        let ours = match parts.as_slice() {
            [joint, axis] => model
                .joints
                .iter()
                .find(|j| j.name == *joint)
                .and_then(|j| j.transform.as_ref())
                .and_then(|t| t.iter().find(|a| a.name == *axis))
                .map(|a| a.function.clone()),
            [muscle, point, axis] => {
                let OsimPath::Geometry { points, .. } = &model.muscle(muscle).unwrap().path else {
                    panic!("{label}")
                };
                points.iter().find_map(|p| match p {
                    OsimPathPoint::Moving { name, x, y, z, .. } if name == point => {
                        Some(match *axis {
                            "x_location" => x.function.clone(),
                            "y_location" => y.function.clone(),
                            _ => z.function.clone(),
                        })
                    }
                    _ => None,
                })
            }
            _ => continue,
        };
        let ours = ours.unwrap_or_else(|| panic!("{label}: not in colloc's reading of the model"));
        assert_eq!(ours.curve().unwrap(), curve(&case["definition"]), "{label}");
        from_file += 1;
    }
    // 3 custom joints x 6 axes, 4 moving points x 3 components.
    assert_eq!(from_file, 30);

    let mut worst = [0.0f64; 4];
    let mut worst_at = [String::new(), String::new(), String::new(), String::new()];
    let mut compared = [0usize; 4];
    let mut labels = Vec::new();
    for case in cases {
        let label = case["label"].as_str().unwrap();
        labels.push(label.to_string());
        let class = case["definition"]["class"].as_str().unwrap();
        let concrete = case["concrete_class"].as_str().unwrap();
        if class == "NaturalCubicSpline" {
            // OpenSim 4 reads the element as a SimmSpline.
            assert_eq!(concrete, "SimmSpline", "{label}");
        } else {
            assert_eq!(concrete, class, "{label}");
        }
        let f = curve(&case["definition"]);
        for row in case["rows"].as_array().unwrap() {
            let x = row[0].as_f64().unwrap();
            let ours = f.eval(x);
            for k in 0..4 {
                // OpenSim has no third derivative of a SimmSpline (null).
                let Some(theirs) = row[k + 1].as_f64() else {
                    assert!(k == 3, "{label} at {x}: OpenSim gave no derivative {k}");
                    continue;
                };
                let e = relative(ours[k], theirs);
                compared[k] += 1;
                if e > worst[k] {
                    worst[k] = e;
                    worst_at[k] =
                        format!("{label} at x = {x}: colloc {} OpenSim {theirs}", ours[k]);
                }
            }
        }
    }
    for k in 0..4 {
        println!(
            "derivative {k}: {} points, largest relative difference {:.3e} ({})",
            compared[k], worst[k], worst_at[k]
        );
    }
    // The cases the script must have produced.
    for want in [
        "knee_r/translation1",
        "knee_r/translation2",
        "knee_l/translation1",
        "rect_fem_r/rect_fem_r-P3/x_location",
        "vasti_r/vas_int_r-P4/y_location",
        "SimmSpline n=2",
        "SimmSpline n=3",
        "SimmSpline n=15",
        "MultiplierFunction of MultiplierFunction",
        "PolynomialFunction degree 6",
    ] {
        assert!(
            labels.iter().any(|l| l == want),
            "no case {want}: {labels:?}"
        );
    }
    assert!(labels.iter().any(|l| l.starts_with("NaturalCubicSpline")));
    assert!(
        compared[0] > 5000 && compared[2] > 5000 && compared[3] > 1000,
        "{compared:?}"
    );
    for k in 0..4 {
        assert!(
            worst[k] <= 1e-12,
            "derivative {k}: {}: relative {:e}",
            worst_at[k],
            worst[k]
        );
    }
}
