//! `colloc bench` end to end on the small problem: timing, mesh and static
//! modes print their numbers and exit 0; a failing solve exits 1; bad flags
//! exit 2.

mod common;

use std::path::Path;
use std::process::Output;

use common::cli::{colloc, stdout_and_stderr as text};

/// `colloc bench PROBLEM args...`, from the repository root.
fn bench(problem: &Path, args: &[&str]) -> Output {
    let mut all = vec!["bench", problem.to_str().unwrap()];
    all.extend_from_slice(args);
    colloc(&all, &common::path(""))
}

#[test]
fn timing_mode_prints_times_iterations_and_evaluation_shares() {
    let o = bench(&common::small_path(), &["--repeats", "2"]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    for needle in [
        "machine: nproc",
        "build profile",
        "wall time: median",
        "iterations",
        "status solved",
        "objective",
        "gradient",
        "constraints",
        "jacobian",
        "hessian",
        "total",
    ] {
        assert!(t.contains(needle), "`{needle}` missing from:\n{t}");
    }
}

#[test]
fn mesh_mode_prints_one_row_per_mesh_and_differences() {
    let o = bench(
        &common::small_path(),
        &["--mesh", "11,21", "--scheme", "hermite-simpson"],
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    assert!(t.contains("11->21"), "{t}");
    assert!(
        t.contains("biceps_femoris_sh") && t.contains("vasti"),
        "{t}"
    );
    let rows = t
        .lines()
        .filter(|l| l.trim_start().starts_with("11 ") || l.trim_start().starts_with("21 "))
        .count();
    assert!(rows >= 2, "{t}");
}

#[test]
fn static_mode_prints_the_time_per_instant() {
    let o = bench(
        &common::small_path(),
        &["--solver", "static", "--repeats", "2"],
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    assert!(t.contains("time per instant: median"), "{t}");
}

#[test]
fn a_failed_solve_exits_1_and_bad_flags_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(common::small_path()).unwrap()).unwrap();
    doc["solver"]["ipopt"]["max_iter"] = serde_json::json!(2);
    let failing = dir.path().join("fails.json");
    std::fs::write(&failing, serde_json::to_string(&doc).unwrap()).unwrap();
    let o = bench(&failing, &["--repeats", "1"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let o = bench(&failing, &["--mesh", "11"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    for args in [
        &["--mesh", "2,11"][..],
        &["--solver", "cg"],
        &["--scheme", "euler"],
        &["--repeats", "0"],
        &["--nodes", "2"],
    ] {
        let o = bench(&common::small_path(), args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
    }
}
