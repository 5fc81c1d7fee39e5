//! `colloc bench` end to end on the small problem: a matrix of back-ends,
//! schemes and meshes writes its table, CSVs and every run's solution; a
//! cg run stopped by its time limit says so; a failing solve exits 1; bad
//! flags exit 2.

mod common;

use std::collections::HashMap;
use std::path::Path;
use std::process::Output;

use common::cli::{colloc, read_json, stdout_and_stderr as text};

/// `colloc bench PROBLEM args...`, from the repository root.
fn bench(problem: &Path, args: &[&str]) -> Output {
    let mut all = vec!["bench", problem.to_str().unwrap()];
    all.extend_from_slice(args);
    colloc(&all, &common::path(""))
}

/// A CSV file as a header and rows of named fields.
fn read_csv(path: &Path) -> (Vec<String>, Vec<HashMap<String, String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(
                f.len(),
                header.len(),
                "ragged row in {}: {l}",
                path.display()
            );
            header
                .iter()
                .cloned()
                .zip(f.iter().map(|s| s.to_string()))
                .collect()
        })
        .collect();
    (header, rows)
}

fn num(row: &HashMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("`{key}` = `{}` is not a number", row[key]))
}

/// Linear interpolation of (t, v) at x (x inside t's range).
fn lerp(t: &[f64], v: &[f64], x: f64) -> f64 {
    let i = t.partition_point(|&s| s <= x).clamp(1, t.len() - 1);
    let w = (x - t[i - 1]) / (t[i] - t[i - 1]);
    v[i - 1] + w * (v[i] - v[i - 1])
}

fn series(doc: &serde_json::Value, key: &[&str]) -> Vec<f64> {
    let mut v = doc;
    for k in key {
        v = &v[*k];
    }
    v.as_array()
        .unwrap_or_else(|| panic!("{key:?} is not an array"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// The RMS over every muscle and node of `run`'s forces against `refr`'s,
/// `run` interpolated onto `refr`'s grid: computed here, independently of
/// colloc compare.
fn force_distance(refr: &serde_json::Value, run: &serde_json::Value) -> f64 {
    let ta = series(refr, &["time"]);
    let tb = series(run, &["time"]);
    let mut sum = 0.0;
    let mut n = 0;
    for m in common::MUSCLES
        .iter()
        .filter(|m| refr["muscles"].get(**m).is_some())
    {
        let fa = series(refr, &["muscles", m, "force"]);
        let fb = series(run, &["muscles", m, "force"]);
        for (i, &t) in ta.iter().enumerate() {
            sum += (fa[i] - lerp(&tb, &fb, t)).powi(2);
            n += 1;
        }
    }
    (sum / n as f64).sqrt()
}

#[test]
fn a_matrix_writes_its_table_csvs_and_solutions() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bench");
    let o = bench(
        &common::small_path(),
        &[
            "--solvers",
            "ipopt,static,cg",
            "--schemes",
            "trapezoidal,hermite-simpson",
            "--nodes",
            "21,11",
            "--repeats",
            "2",
            "--cg-max-iter",
            "2",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    let t = text(&o);
    // cg stops at its iteration cap: not solved, so exit 1, outputs written.
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("machine: nproc"), "{t}");
    assert!(
        t.contains("| back-end | scheme | nodes | status | iterations | evaluations |"),
        "{t}"
    );
    assert!(t.contains("wall time, median [min, max] of 2"), "{t}");

    let (header, rows) = read_csv(&out.join("bench.csv"));
    for col in [
        "problem",
        "run",
        "solver",
        "scheme",
        "nodes",
        "status",
        "iterations",
        "evaluations",
        "wall_median_s",
        "wall_min_s",
        "wall_max_s",
        "evaluation_share",
        "objective",
        "tracking",
        "terminal",
        "energy",
        "stimulation_rate",
        "max_defect",
        "tracking_rms_knee_deg",
        "force_distance_N",
        "force_distance_vasti_N",
        "force_distance_biceps_femoris_sh_N",
        "reference_run",
    ] {
        assert!(header.iter().any(|h| h == col), "no column `{col}`");
    }
    let ids: Vec<&str> = rows.iter().map(|r| r["run"].as_str()).collect();
    assert_eq!(
        ids,
        [
            "ipopt-trapezoidal-11",
            "ipopt-trapezoidal-21",
            "ipopt-hermite-simpson-11",
            "ipopt-hermite-simpson-21",
            "static-11",
            "static-21",
            "cg-11",
            "cg-21"
        ]
    );
    let reference = "ipopt-hermite-simpson-21";
    let ref_doc = read_json(&out.join("runs").join(reference).join("solution.json"));
    let (_, history) = read_csv(&out.join("history.csv"));
    for r in &rows {
        let id = r["run"].as_str();
        let doc = read_json(&out.join("runs").join(id).join("solution.json"));
        assert_eq!(r["problem"], "knee_small");
        assert_eq!(
            num(r, "nodes") as usize,
            doc["time"].as_array().unwrap().len()
        );
        assert_eq!(num(r, "repeats"), 2.0);
        let (lo, med, hi) = (
            num(r, "wall_min_s"),
            num(r, "wall_median_s"),
            num(r, "wall_max_s"),
        );
        assert!(0.0 < lo && lo <= med && med <= hi, "{id}: {lo} {med} {hi}");
        assert_eq!(r["reference_run"], reference, "{id}");
        // Hermite-Simpson starts from the trapezoidal solution: the CSV
        // keeps that solve's iterations, as solution.json does.
        let stage = &doc["ipopt"]["start_stage"]["iterations"];
        if id.starts_with("ipopt-hermite-simpson") {
            assert_eq!(r["start_stage_iterations"], stage.to_string(), "{id}");
            assert!(stage.as_u64().is_some_and(|n| n > 0), "{id}");
        } else {
            assert_eq!(r["start_stage_iterations"], "", "{id}");
        }
        let d = num(r, "force_distance_N");
        if id == reference {
            assert_eq!(d, 0.0);
        } else {
            let mine = force_distance(&ref_doc, &doc);
            assert!(
                (d - mine).abs() <= 1e-9 * mine.max(1.0),
                "{id}: force distance {d}, recomputed {mine}"
            );
        }
        let runs_history = history.iter().filter(|h| h["run"] == id).count();
        match r["solver"].as_str() {
            "ipopt" => {
                assert_eq!(r["status"], "solved", "{id}");
                assert_eq!(r["solver_status"], "Solve_Succeeded");
                assert!(num(r, "max_defect") < 1e-6, "{id}");
                let share = num(r, "evaluation_share");
                assert!(share > 0.0 && share < 1.0, "{id}: {share}");
                let parts: f64 = [
                    "tracking",
                    "terminal",
                    "energy",
                    "stimulation_rate",
                    "initial_state",
                ]
                .iter()
                .map(|k| num(r, k))
                .sum();
                assert!((parts - num(r, "objective")).abs() < 1e-9 * parts, "{id}");
                let rms = doc["tracking_rms_deg"]["knee"].as_f64().unwrap();
                assert_eq!(num(r, "tracking_rms_knee_deg"), rms);
                assert_eq!(
                    num(r, "objective"),
                    doc["objective"]["total"].as_f64().unwrap()
                );
                // Iterations 0..=n, each in the history in order, and no
                // other: Ipopt reports an iteration twice where it enters
                // its restoration phase (knee_small with Hermite-Simpson
                // at 21 nodes, iteration 64), so rows may repeat an iter.
                let iters: Vec<usize> = history
                    .iter()
                    .filter(|h| h["run"] == id)
                    .map(|h| h["iter"].parse().unwrap())
                    .collect();
                let n = num(r, "iterations") as usize;
                let mut distinct = iters.clone();
                distinct.dedup();
                assert_eq!(distinct, (0..=n).collect::<Vec<_>>(), "{id}");
                assert!(runs_history <= 2 * (n + 1), "{id}");
                assert_eq!(r["evaluations"], r["objective_evaluations"]);
            }
            "static" => {
                assert_eq!(r["status"], "solved", "{id}");
                assert_eq!(r["scheme"], "");
                for k in ["objective", "max_defect", "evaluations", "evaluation_share"] {
                    assert_eq!(r[k], "", "{id}: {k}");
                }
                assert!(num(r, "static_passband_hz") > 0.0);
                assert_eq!(runs_history, 0);
            }
            "cg" => {
                assert_eq!(r["status"], "failed", "{id}");
                assert_eq!(r["solver_status"], "iteration_limit");
                assert_eq!(r["stopped_on_time_limit"], "false");
                assert_eq!(num(r, "iterations"), 2.0);
                assert!(num(r, "evaluations") >= 2.0);
                assert!(num(r, "model_evaluations") > num(r, "evaluations"));
                assert!(num(r, "objective") > 0.0 && num(r, "objective_trapezoid") > 0.0);
                assert!(runs_history >= 2, "{id}");
            }
            other => panic!("solver {other}"),
        }
    }
    let md = std::fs::read_to_string(out.join("bench.md")).unwrap();
    assert!(
        md.contains("0 (reference)") && md.contains("failed (iteration_limit)"),
        "{md}"
    );
}

#[test]
fn a_cg_run_stopped_by_its_time_limit_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bench");
    let o = bench(
        &common::small_path(),
        &[
            "--solvers",
            "cg",
            "--nodes",
            "11",
            "--cg-time-limit",
            "0.001",
            "-q",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("time limit (0.001 s)"), "{t}");
    let (_, rows) = read_csv(&out.join("bench.csv"));
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0]["stopped_on_time_limit"], "true");
    assert_eq!(rows[0]["cg_time_limit_s"], "0.001");
    // No Ipopt run: no reference for the force distance.
    assert_eq!(rows[0]["force_distance_N"], "");
}

#[test]
fn a_failed_solve_exits_1_and_bad_flags_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let out = out.to_str().unwrap();
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(common::small_path()).unwrap()).unwrap();
    doc["solver"]["ipopt"]["max_iter"] = serde_json::json!(2);
    let failing = dir.path().join("fails.json");
    std::fs::write(&failing, serde_json::to_string(&doc).unwrap()).unwrap();
    let o = bench(&failing, &["--out", out]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("failed (Maximum_Iterations_Exceeded)"), "{t}");
    for args in [
        &["--nodes", "2,11"][..],
        &["--solvers", "ipopt,euler"],
        &["--schemes", "euler"],
        &["--repeats", "0"],
        &["--cg-time-limit", "0"],
        &["--cg-max-iter", "0"],
        &["--ipopt", "max_iter"],
    ] {
        let mut a = args.to_vec();
        a.extend(["--out", out]);
        let o = bench(&common::small_path(), &a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
    }
    // The old single-mesh flags still read: --mesh is --nodes, --solver is --solvers.
    let o = bench(
        &common::small_path(),
        &["--solver", "static", "--mesh", "11", "-q", "--out", out],
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
}
