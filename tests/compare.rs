//! `colloc compare`: through the binary on real outputs of the flagship
//! (static and simulate), and through the library on synthetic solutions
//! with known answers.

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

use serde_json::{json, Value};

use colloc::report::compare::{self, GridMatch};
use common::cli::{colloc, read_json, text};

/// Static and simulate outputs of the flagship in a temporary directory.
struct Outputs {
    dir: tempfile::TempDir,
}

impl Outputs {
    fn new() -> Outputs {
        let dir = tempfile::tempdir().unwrap();
        let problem = common::flagship_path();
        let problem = problem.to_str().unwrap();
        let st = dir.path().join("static");
        let o = colloc(
            &[
                "run",
                problem,
                "--solver",
                "static",
                "--out",
                st.to_str().unwrap(),
            ],
            dir.path(),
        );
        assert!(o.status.success(), "static run: {}", text(&o.stderr));
        let sim = dir.path().join("sim");
        let o = colloc(
            &[
                "simulate",
                problem,
                "--stimulation",
                "0.05",
                "--out",
                sim.to_str().unwrap(),
            ],
            dir.path(),
        );
        assert!(o.status.success(), "simulate: {}", text(&o.stderr));
        Outputs { dir }
    }
    fn st(&self) -> PathBuf {
        self.dir.path().join("static/solution.json")
    }
    fn sim(&self) -> PathBuf {
        self.dir.path().join("sim/solution.json")
    }
    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// CSV rows as (kind, name, fields).
fn csv_rows(t: &str) -> Vec<(String, String, Vec<Option<f64>>)> {
    let mut lines = t.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "kind");
    assert_eq!(header.len(), 12, "{header:?}");
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), header.len(), "{l}");
            (
                f[0].to_string(),
                f[1].to_string(),
                f[2..]
                    .iter()
                    .map(|x| {
                        if x.is_empty() {
                            None
                        } else {
                            Some(x.parse::<f64>().unwrap())
                        }
                    })
                    .collect(),
            )
        })
        .collect()
}

#[test]
fn real_outputs_through_the_binary() {
    let out = Outputs::new();
    let muscles = common::flagship().muscle_names();

    // A solution with itself: zero differences, identical columns.
    let csv = out.path("self.csv");
    let o = colloc(
        &["compare", s(&out.st()), s(&out.st()), "--out", s(&csv)],
        out.dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("time grids identical"));
    let rows = csv_rows(&std::fs::read_to_string(&csv).unwrap());
    assert_eq!(
        rows.iter().filter(|r| r.0 == "muscle").count(),
        muscles.len()
    );
    assert_eq!(rows.iter().filter(|r| r.0 == "joint").count(), 3);
    for (kind, name, f) in &rows {
        if kind == "muscle" {
            assert_eq!(f[6], Some(0.0), "{name}: RMS force difference");
            assert_eq!(f[0], f[2], "{name}: peak");
            assert_eq!(f[4], f[5], "{name}: impulse");
        } else {
            assert_eq!(f[7], Some(0.0), "{name}: RMS moment difference");
            assert_eq!(f[8], f[9], "{name}: tracking");
        }
    }

    // Static against a forward simulation: runs, numbers match the inputs.
    let csv = out.path("static_vs_sim.csv");
    let o = colloc(
        &["compare", s(&out.st()), s(&out.sim()), "--out", s(&csv)],
        out.dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let stdout = text(&o.stdout);
    assert!(
        stdout.contains("solver static") && stdout.contains("solver simulate"),
        "{stdout}"
    );
    let (a, b) = (read_json(&out.st()), read_json(&out.sim()));
    let time: Vec<f64> = a["time"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let rows = csv_rows(&std::fs::read_to_string(&csv).unwrap());
    for (kind, name, f) in &rows {
        if kind != "muscle" {
            assert!(f[7].unwrap() > 0.0, "{name}: the simulated moments differ");
            assert!(
                f[8].is_some() && f[9].is_some(),
                "{name}: both have tracking_rms_deg"
            );
            continue;
        }
        let fa: Vec<f64> = a["muscles"][name]["force"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let fb: Vec<f64> = b["muscles"][name]["force"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let max = |v: &[f64]| v.iter().cloned().fold(f64::MIN, f64::max);
        let imp = |v: &[f64]| {
            (1..time.len())
                .map(|i| 0.5 * (time[i] - time[i - 1]) * (v[i] + v[i - 1]))
                .sum::<f64>()
        };
        let rms = ((0..time.len())
            .map(|i| (fa[i] - fb[i]).powi(2))
            .sum::<f64>()
            / time.len() as f64)
            .sqrt();
        let close = |x: Option<f64>, y: f64| (x.unwrap() - y).abs() <= 1e-9 * y.abs().max(1.0);
        assert!(
            close(f[0], max(&fa)) && close(f[2], max(&fb)),
            "{name}: peaks"
        );
        assert!(
            close(f[4], imp(&fa)) && close(f[5], imp(&fb)),
            "{name}: impulses"
        );
        assert!(
            close(f[6], rms),
            "{name}: RMS difference {:?} vs {rms}",
            f[6]
        );
        let ta = f[1].unwrap();
        assert!(
            time.iter().any(|t| (t - ta).abs() < 1e-12),
            "{name}: time of peak on the grid"
        );
    }

    // Without --out nothing is written, not even in the current directory.
    let cwd = tempfile::tempdir().unwrap();
    let o = colloc(&["compare", s(&out.st()), s(&out.sim())], cwd.path());
    assert!(o.status.success());
    assert_eq!(
        std::fs::read_dir(cwd.path()).unwrap().count(),
        0,
        "compare wrote a file without --out"
    );
}

fn assert_bad(o: &Output, needles: &[&str]) {
    let err = text(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(2),
        "expected exit 2, got {:?}; stderr: {err}",
        o.status.code()
    );
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "stderr lacks `{n}`: {err}");
    }
}

#[test]
fn bad_inputs_exit_2_naming_the_problem() {
    let out = Outputs::new();
    let st = out.st();
    let cwd = out.dir.path();
    let doc = read_json(&st);

    let missing = out.path("missing.json");
    assert_bad(
        &colloc(&["compare", s(&st), s(&missing)], cwd),
        &["missing.json", "cannot read"],
    );

    let garbage = out.path("garbage.json");
    std::fs::write(&garbage, "{\"time\": [0, 1").unwrap();
    assert_bad(
        &colloc(&["compare", s(&garbage), s(&st)], cwd),
        &["garbage.json", "not valid JSON"],
    );

    let mut d = doc.clone();
    d["muscles"]["vasti"]
        .as_object_mut()
        .unwrap()
        .remove("force");
    let no_force = out.path("no_force.json");
    std::fs::write(&no_force, d.to_string()).unwrap();
    assert_bad(
        &colloc(&["compare", s(&st), s(&no_force)], cwd),
        &["no_force.json", "muscles.vasti.force", "missing"],
    );

    let mut d = doc.clone();
    d.as_object_mut().unwrap().remove("joint_moments");
    let no_jm = out.path("no_jm.json");
    std::fs::write(&no_jm, d.to_string()).unwrap();
    assert_bad(
        &colloc(&["compare", s(&no_jm), s(&st)], cwd),
        &["no_jm.json", "joint_moments", "missing"],
    );

    let mut d = doc.clone();
    let m = d["muscles"].as_object_mut().unwrap();
    let v = m.remove("soleus").unwrap();
    m.insert("plantaris".into(), v);
    let renamed = out.path("renamed.json");
    std::fs::write(&renamed, d.to_string()).unwrap();
    assert_bad(
        &colloc(&["compare", s(&st), s(&renamed)], cwd),
        &["renamed.json", "muscles", "soleus", "plantaris"],
    );

    let mut d = doc.clone();
    d["muscles"]["hamstrings"]["force"] = json!([1.0, 2.0]);
    let short = out.path("short.json");
    std::fs::write(&short, d.to_string()).unwrap();
    assert_bad(
        &colloc(&["compare", s(&st), s(&short)], cwd),
        &["short.json", "muscles.hamstrings.force", "2 values"],
    );

    let mut d = doc.clone();
    d["muscles"]["hamstrings"]["force"][3] = Value::Null;
    let null = out.path("null.json");
    std::fs::write(&null, d.to_string()).unwrap();
    assert_bad(
        &colloc(&["compare", s(&st), s(&null)], cwd),
        &["null.json", "muscles.hamstrings.force[3]", "null"],
    );

    // --out may not replace an input.
    let before = std::fs::read_to_string(&st).unwrap();
    assert_bad(
        &colloc(&["compare", s(&out.sim()), s(&st), "--out", s(&st)], cwd),
        &["refusing to overwrite", "solution.json"],
    );
    assert_eq!(std::fs::read_to_string(&st).unwrap(), before);
}

/// A minimal solution.json with the given grid and series.
fn synthetic(
    time: &[f64],
    force: impl Fn(f64) -> f64,
    moment: impl Fn(f64) -> f64,
    tracking: Option<f64>,
) -> Value {
    let f: Vec<f64> = time.iter().map(|&t| force(t)).collect();
    let m: Vec<f64> = time.iter().map(|&t| moment(t)).collect();
    let mut d = json!({
        "status": "solved", "solver": "test", "time": time,
        "muscles": {"a": {"force": f}, "b": {"force": vec![0.0; time.len()]}},
        "joint_moments": {"knee": {"muscle": m}},
    });
    if let Some(t) = tracking {
        d["tracking_rms_deg"] = json!({"knee": t});
    }
    d
}

fn write_json(dir: &Path, name: &str, v: &Value) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, v.to_string()).unwrap();
    p
}

#[test]
fn different_grids_are_interpolated_linearly() {
    let dir = tempfile::tempdir().unwrap();
    let ta: Vec<f64> = (0..11).map(|i| i as f64 * 0.1).collect();
    // B: a finer, uneven grid over a shorter span [0.05, 0.85].
    let tb: Vec<f64> = (0..17).map(|i| 0.05 + 0.05 * i as f64).collect();
    let lin = |t: f64| 100.0 + 50.0 * t;
    let a = write_json(
        dir.path(),
        "a.json",
        &synthetic(&ta, lin, |t| 2.0 * t, Some(1.5)),
    );
    let b = write_json(
        dir.path(),
        "b.json",
        &synthetic(&tb, |t| lin(t) + 3.0, |t| 2.0 * t, None),
    );
    let c = compare::compare(compare::load(&a).unwrap(), compare::load(&b).unwrap()).unwrap();
    // A's nodes 0.1..0.8 lie inside B's range.
    assert_eq!(c.grid, GridMatch::Interpolated { used: 8, total: 11 });
    assert!(c.grid_note().contains("interpolated linearly"));
    let ra = &c.muscles[0];
    assert_eq!(ra.name, "a");
    assert!((ra.rms_diff - 3.0).abs() < 1e-12, "{}", ra.rms_diff);
    assert!((ra.peak_a - 150.0).abs() < 1e-12 && (ra.t_peak_a - 1.0).abs() < 1e-12);
    assert!((ra.peak_b - (lin(0.85) + 3.0)).abs() < 1e-9 && (ra.t_peak_b - 0.85).abs() < 1e-12);
    // Trapezoid is exact for a linear function.
    assert!((ra.impulse_a - 125.0).abs() < 1e-9, "{}", ra.impulse_a);
    let exact_b = 103.0 * 0.8 + 25.0 * (0.85f64.powi(2) - 0.05f64.powi(2));
    assert!(
        (ra.impulse_b - exact_b).abs() < 1e-9,
        "{} vs {exact_b}",
        ra.impulse_b
    );
    assert!(c.joints[0].rms_moment_diff < 1e-12);
    assert_eq!(c.joints[0].tracking_rms_a, Some(1.5));
    assert_eq!(c.joints[0].tracking_rms_b, None);
    assert!(c.table().contains('-'), "absent tracking shown as -");
    assert!(
        c.csv()
            .lines()
            .any(|l| l.starts_with("joint,knee,") && l.ends_with(",1.5,")),
        "{}",
        c.csv()
    );

    // Grids that do not overlap are refused.
    let late: Vec<f64> = (0..5).map(|i| 5.0 + i as f64).collect();
    let d = write_json(dir.path(), "late.json", &synthetic(&late, lin, |t| t, None));
    let e = compare::compare(compare::load(&a).unwrap(), compare::load(&d).unwrap()).unwrap_err();
    assert!(
        e.to_string().contains("do not overlap") && e.to_string().contains("late.json"),
        "{e}"
    );

    // A time grid that is not increasing is refused on load.
    let mut bad = synthetic(&ta, lin, |t| t, None);
    bad["time"][4] = json!(0.0);
    let p = write_json(dir.path(), "bad_time.json", &bad);
    let e = compare::load(&p).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("time"));
    assert!(
        e.to_string().contains("bad_time.json") && e.to_string().contains("not increasing"),
        "{e}"
    );
}

/// A run whose model cannot be evaluated (here at every node: a segment
/// inertia that makes the mass matrix indefinite) still writes its
/// solution.json, with null for every number it could not compute: in the
/// series (forces, moment arms, joint moments), the energy account, the
/// findings and Ipopt's report. `read_solution` (compare, plot,
/// `--warm-start`, `sweep collect`) must read it back, each null as NaN.
#[test]
fn a_solution_with_values_the_model_could_not_give_reads_back() {
    use colloc::backend::Silent;
    use colloc::interop::osim::OsimModel;
    use colloc::run::{run, solution, RunSettings};
    use colloc::solution::writers;

    let mut problem = common::small();
    problem.ocp.model.linkage.segments[0].inertia = -10.0;
    let mut settings = RunSettings::from_problem(&problem);
    settings.set_ipopt("print_level", colloc_ipopt::OptionValue::Int(0));
    let outcome =
        run(&problem, &settings, &mut Silent).expect("Ipopt runs and reports the failure");
    let mut sol = solution(&problem, &outcome);
    let energy = sol.energy.as_ref().expect("a dynamic solution");
    assert!(energy.muscles_J.total.is_nan(), "{:?}", energy.muscles_J);
    let m = &sol.muscles[0];
    assert!(m.force.iter().all(|f| f.is_nan()));
    assert!(m.moment_arm[0].iter().all(|r| r.is_nan()));
    assert!(sol.joint_moments[0].muscle.iter().all(|v| v.is_nan()));
    let findings = sol
        .findings
        .as_ref()
        .expect("findings of a dynamic solution");
    assert!(findings.muscles[0].peak_force_N.is_nan());
    let ipopt = sol.ipopt().expect("Ipopt's report");
    assert!(ipopt.max_defect.is_nan() && ipopt.final_inf_pr.is_nan());
    assert!(ipopt.kkt.stationarity.is_nan());

    // Written and read back, with nothing else changed: written again, it
    // is the same file.
    let round_trip = |sol: &colloc::solution::Solution| {
        let dir = tempfile::tempdir().unwrap();
        writers::write_all(sol, &OsimModel::from_problem(&problem), dir.path()).unwrap();
        let file = dir.path().join("solution.json");
        let written = std::fs::read_to_string(&file).unwrap();
        assert!(
            written.contains("null"),
            "non-finite values are written as null"
        );
        let back = compare::read_solution(&file)
            .unwrap_or_else(|e| panic!("read_solution of what colloc wrote: {e}"));
        assert_eq!(serde_json::to_string_pretty(&back).unwrap(), written);
        back
    };
    let back = round_trip(&sol);
    assert!(back.energy.as_ref().unwrap().muscles_J.total.is_nan());
    assert!(back.ipopt().unwrap().max_defect.is_nan());
    // The shooting back-end reports a NaN projected gradient when it cannot
    // evaluate its start.
    sol.report = Some(colloc::solution::Report::Shooting(Box::new(
        colloc::backend::shooting::ShootingReport {
            status: colloc::backend::shooting::CgStatus::EvaluationFailed,
            integrator: colloc::backend::shooting::Integrator::Hamming,
            substeps: 1,
            step_s: 0.0225,
            evaluations: 1,
            model_evaluations: 1,
            projected_gradient: f64::NAN,
            variables: 42,
            objective_simpson: colloc::backend::shooting::Score::from(None),
            objective_trapezoid: colloc::backend::shooting::Score::from(None),
            seconds: 0.0,
        },
    )));
    let back = round_trip(&sol);
    assert!(back.cg().unwrap().projected_gradient.is_nan());
    assert!(back.ipopt().is_none());
}
