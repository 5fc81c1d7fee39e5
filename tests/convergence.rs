//! Robustness of convergence over a small corpus on fast meshes, through
//! the binary's mesh study (`colloc bench --study mesh --cold`): every
//! cell (problem, scheme, mesh; warm-started from the coarser mesh and
//! cold) is `solved`, and the objectives converge, their changes between
//! successive meshes falling (no jump to another local optimum). A
//! regression in robustness (a default, a start, the problem files) fails
//! here. The full matrix, 26 to 401 nodes on every shipped problem, is in
//! docs/convergence.md with the command that regenerates it.

mod common;

use std::collections::HashMap;
use std::path::Path;

use common::cli::{colloc, stdout_and_stderr as text};

fn read_csv(path: &Path) -> Vec<HashMap<String, String>> {
    let t = std::fs::read_to_string(path).unwrap();
    let mut lines = t.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), header.len(), "ragged row: {l}");
            header
                .iter()
                .map(|h| h.to_string())
                .zip(f.iter().map(|s| s.to_string()))
                .collect()
        })
        .collect()
}

/// Runs the study and checks every cell; returns its rows.
fn study(problem: &str, args: &[&str]) -> Vec<HashMap<String, String>> {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    let path = common::path(&format!("problems/{problem}"));
    let mut all = vec![
        "bench",
        path.to_str().unwrap(),
        "--study",
        "mesh",
        "--cold",
        "-q",
        "--out",
        out.to_str().unwrap(),
    ];
    all.extend_from_slice(args);
    let o = colloc(&all, &common::path(""));
    let log = text(&o);
    println!("{problem}:\n{log}");
    assert_eq!(o.status.code(), Some(0), "{problem}: {log}");
    for f in [
        "mesh_study.csv",
        "mesh_study.md",
        "mesh_study.svg",
        "mesh_study.png",
    ] {
        assert!(out.join(f).is_file(), "{problem}: no {f}");
    }
    let rows = read_csv(&out.join("mesh_study.csv"));
    for r in &rows {
        let cell = format!("{problem} {} {} nodes", r["scheme"], r["nodes"]);
        assert_eq!(r["status"], "solved", "{cell}, warm from the coarser mesh");
        assert_eq!(r["cold_status"], "solved", "{cell}, cold");
        // (A `jump`, a change above 5 %, is expected on coarse meshes:
        // discretization error, as long as the changes fall.)
        assert_eq!(
            r["not_falling"], "false",
            "{cell}: the objective's change grows"
        );
        let warm: f64 = r["objective"].parse().unwrap();
        let cold: f64 = r["cold_objective"].parse().unwrap();
        // Warm and cold land on the same optimum.
        assert!(
            (warm - cold).abs() <= 1e-3 * cold.abs(),
            "{cell}: warm {warm}, cold {cold}"
        );
        // A mesh warm-started from the coarser one takes fewer iterations
        // than its cold solve (Hermite-Simpson's: the trapezoidal stage
        // and Hermite-Simpson), as in every cell of docs/convergence.md's
        // matrix but Gait2354's trapezoidal 51 nodes. (Before the warm
        // starts' alpha_for_y, the flagship's and knee_small's trapezoidal
        // 101-node cells took 166 and 35 against 56 and 31 cold.) From the
        // 26-node solution the flagship's trapezoidal 51 nodes take 49
        // against 52 on the AMD EPYC VM, a margin that counts on another
        // CPU (a few iterations apart) can eat: there within 5.
        if !r["warm_from_nodes"].is_empty() {
            let n = |k: &str| r[k].parse::<usize>().unwrap_or(0);
            let (w, c) = (
                n("iterations"),
                n("cold_iterations") + n("cold_start_stage_iterations"),
            );
            let slack = if r["warm_from_nodes"] == "26" { 5 } else { 0 };
            assert!(w < c + slack, "{cell}: {w} iterations warm, {c} cold");
        }
    }
    rows
}

fn schemes_and_nodes(rows: &[HashMap<String, String>]) -> Vec<(String, String)> {
    rows.iter()
        .map(|r| (r["scheme"].clone(), r["nodes"].clone()))
        .collect()
}

#[test]
fn knee_small_converges_on_every_mesh_with_both_schemes() {
    let rows = study("knee_small.json", &["--nodes", "26,51,101"]);
    assert_eq!(
        schemes_and_nodes(&rows),
        [
            ("trapezoidal", "26"),
            ("trapezoidal", "51"),
            ("trapezoidal", "101"),
            ("hermite-simpson", "26"),
            ("hermite-simpson", "51"),
            ("hermite-simpson", "101"),
        ]
        .map(|(a, b)| (a.to_string(), b.to_string()))
    );
}

#[test]
fn the_flagship_converges_on_coarse_meshes_with_both_schemes() {
    study(
        "davy_audu_1987.json",
        &["--nodes", "26,51,101", "--schemes", "trapezoidal"],
    );
    study(
        "davy_audu_1987.json",
        &["--nodes", "26,51", "--schemes", "hermite-simpson"],
    );
}

/// The mesh start: on 401 nodes the default (no `--start`), the 201-node
/// solve first, then 401 nodes warm-started from it, to the optimum of a
/// single solve from the scheme's own start (`--start constant`), whose
/// first mesh is the run's; on 201 nodes (no coarser mesh of 201 nodes)
/// `--start mesh` is the default start, and the message says so.
#[test]
fn mesh_start_solves_the_coarser_mesh_first() {
    let knee = common::path("problems/knee_small.json");
    let dir = tempfile::tempdir().unwrap();
    let cwd = common::path("");
    let single = common::cli::solve(
        &knee,
        &dir.path().join("single"),
        &["--nodes", "401", "--start", "constant"],
        &cwd,
    );
    assert!(single["ipopt"].get("start_stage").is_none(), "{single}");
    let message = single["message"].as_str().unwrap();
    assert!(!message.contains("mesh start"), "{message}");
    for (name, args) in [
        ("default", &["--nodes", "401"][..]),
        ("mesh", &["--nodes", "401", "--start", "mesh"][..]),
    ] {
        let mesh = common::cli::solve(&knee, &dir.path().join(name), args, &cwd);
        let message = mesh["message"].as_str().unwrap();
        assert!(
            message.contains("mesh start: 201 nodes") && message.contains("then 401 nodes"),
            "{name}: {message}"
        );
        assert_eq!(mesh["nodes"], 401);
        let stage = &mesh["ipopt"]["start_stage"];
        assert_eq!(stage["status"], "Solve_Succeeded", "{stage}");
        assert!(stage["iterations"].as_u64().unwrap() > 0, "{stage}");
        let (a, b) = (
            single["objective"]["total"].as_f64().unwrap(),
            mesh["objective"]["total"].as_f64().unwrap(),
        );
        assert!((a - b).abs() <= 1e-6 * a.abs(), "single {a}, {name} {b}");
    }
    let coarse = common::cli::solve(
        &knee,
        &dir.path().join("coarse"),
        &["--nodes", "201", "--start", "mesh"],
        &cwd,
    );
    let message = coarse["message"].as_str().unwrap();
    assert!(message.contains("no coarser mesh"), "{message}");
    assert!(coarse["ipopt"].get("start_stage").is_none());
}

/// Hermite-Simpson on 401 nodes: the default trapezoidal start's
/// trapezoidal solve is itself mesh-started (201 nodes first), its
/// iterations counted in the start stage, to the optimum of the trapezoidal
/// start given explicitly (whose trapezoidal solve starts from constant).
#[test]
fn hermite_simpsons_trapezoidal_stage_is_mesh_started_on_fine_grids() {
    let knee = common::path("problems/knee_small.json");
    let dir = tempfile::tempdir().unwrap();
    let cwd = common::path("");
    let hs = ["--scheme", "hermite-simpson", "--nodes", "401"];
    let given = common::cli::solve(
        &knee,
        &dir.path().join("given"),
        &[&hs[..], &["--start", "trapezoidal"]].concat(),
        &cwd,
    );
    let default = common::cli::solve(&knee, &dir.path().join("default"), &hs, &cwd);
    let message = default["message"].as_str().unwrap();
    assert!(
        message.contains("started from the trapezoidal solution on the same grid")
            && message.contains("on its mesh start's 201 nodes"),
        "{message}"
    );
    let message = given["message"].as_str().unwrap();
    assert!(!message.contains("mesh start"), "{message}");
    let stage = |s: &serde_json::Value| s["ipopt"]["start_stage"]["iterations"].as_u64().unwrap();
    assert!(stage(&default) > 0 && stage(&given) > 0);
    assert_eq!(default["ipopt"]["start_stage"]["scheme"], "trapezoidal");
    let (a, b) = (
        given["objective"]["total"].as_f64().unwrap(),
        default["objective"]["total"].as_f64().unwrap(),
    );
    assert!((a - b).abs() <= 1e-6 * a.abs(), "given {a}, default {b}");
}

#[test]
fn bad_study_flags_name_the_flag_and_exit_2() {
    let knee = common::path("problems/knee_small.json");
    let k = knee.to_str().unwrap();
    for (args, want) in [
        (vec!["--study", "grid"], "--study grid"),
        (vec!["--study", "mesh", "--jump-tol=-1"], "--jump-tol -1"),
        (
            vec!["--study", "mesh", "--jump-tol", "NaN"],
            "--jump-tol NaN",
        ),
        (vec!["--jump-tol", "0"], "--jump-tol 0"),
        (vec!["--cold"], "--cold"),
        (
            vec!["--study", "mesh", "--solvers", "static"],
            "--solvers static",
        ),
        (vec!["--study", "mesh", "--nodes", "51"], "--nodes 51"),
        (vec!["--study", "mesh", "--repeats", "3"], "--repeats 3"),
    ] {
        let mut all = vec!["bench", k];
        all.extend(args.iter().copied());
        let o = colloc(&all, &common::path(""));
        let log = text(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {log}");
        assert!(log.contains(want), "{args:?}: expected `{want}` in: {log}");
        assert!(!log.contains("panicked"), "{args:?}: {log}");
    }
}

/// `--multistart K`: K starts per case, the same starts for the same seed
/// (the rows equal but for the wall times), the seed reported, and the
/// distinct optima with how often each was found.
#[test]
fn multistart_is_seeded_and_reports_the_optima() {
    let knee = common::path("problems/knee_small.json");
    let dir = tempfile::tempdir().unwrap();
    let mut tables = Vec::new();
    for run in ["a", "b"] {
        let out = dir.path().join(run);
        let o = colloc(
            &[
                "bench",
                knee.to_str().unwrap(),
                "--multistart",
                "4",
                "--seed",
                "5",
                "--nodes",
                "26",
                "--out",
                out.to_str().unwrap(),
            ],
            &common::path(""),
        );
        let log = text(&o);
        assert_eq!(o.status.code(), Some(0), "{log}");
        assert!(log.contains("seed 5"), "{log}");
        let md = std::fs::read_to_string(out.join("multistart.md")).unwrap();
        assert!(md.contains("of 4 |"), "{md}");
        let rows = read_csv(&out.join("multistart.csv"));
        assert_eq!(rows.len(), 4);
        let found: usize = md
            .lines()
            .filter(|l| l.starts_with("| trapezoidal | 26 |"))
            .map(|l| {
                let cells: Vec<&str> = l.split('|').map(str::trim).collect();
                cells[5]
                    .split(" of ")
                    .next()
                    .unwrap()
                    .parse::<usize>()
                    .unwrap()
            })
            .sum();
        assert_eq!(found, 4, "every start is counted once: {md}");
        tables.push(
            rows.into_iter()
                .map(|mut r| {
                    r.remove("wall_s");
                    r
                })
                .collect::<Vec<_>>(),
        );
    }
    assert_eq!(
        tables[0], tables[1],
        "the same seed gives the same starts and optima"
    );
    for (args, want) in [
        (vec!["--multistart", "1"], "--multistart 1"),
        (vec!["--seed", "3"], "--seed"),
        (vec!["--multistart", "3", "--solvers", "cg"], "--solvers cg"),
    ] {
        let mut all = vec!["bench", knee.to_str().unwrap()];
        all.extend(args.iter().copied());
        let o = colloc(&all, &common::path(""));
        let log = text(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {log}");
        assert!(log.contains(want), "{args:?}: {log}");
    }
}

/// The multipliers' step each start uses (docs/convergence.md, "The
/// multipliers' step"): a warm start from another mesh `safer-min-dual-infeas`,
/// Hermite-Simpson's start from the trapezoidal solution on its own grid
/// Ipopt's `primal`, a cold solve Ipopt's default (no option), and the
/// user's `alpha_for_y` over both.
#[test]
fn each_start_records_its_rule_for_the_multipliers_step() {
    let knee = common::path("problems/knee_small.json");
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cwd = common::path("");
    let rule = |s: &serde_json::Value| s["ipopt"]["options"]["alpha_for_y"].clone();
    let cold = common::cli::solve(&knee, &d.join("cold"), &["--nodes", "26"], &cwd);
    assert_eq!(
        rule(&cold),
        serde_json::Value::Null,
        "cold: Ipopt's default"
    );
    let source = d.join("cold/solution.json");
    let source = source.to_str().unwrap();
    let warm = common::cli::solve(
        &knee,
        &d.join("warm"),
        &["--nodes", "51", "--warm-start", source],
        &cwd,
    );
    assert_eq!(rule(&warm), "safer-min-dual-infeas");
    assert_eq!(warm["ipopt"]["warm_start"], "primal and multipliers");
    let hs = ["--nodes", "26", "--scheme", "hermite-simpson"];
    let staged = common::cli::solve(&knee, &d.join("hs"), &hs, &cwd);
    assert_eq!(rule(&staged), "primal", "{}", staged["message"]);
    assert!(
        staged["ipopt"]["start_stage"]["iterations"]
            .as_u64()
            .unwrap()
            > 0
    );
    let mine = ["--ipopt", "alpha_for_y=min"];
    for (name, args) in [
        ("hs-min", [&hs[..], &mine[..]].concat()),
        (
            "warm-min",
            [&["--nodes", "51", "--warm-start", source][..], &mine[..]].concat(),
        ),
    ] {
        let s = common::cli::solve(&knee, &d.join(name), &args, &cwd);
        assert_eq!(rule(&s), "min", "{name}: the user's rule wins");
    }
}
