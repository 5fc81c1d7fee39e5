//! `colloc sweep` (issue 14) on the small knee problem: every variant a
//! complete problem file that reproduces its result alone, warm starts from
//! the nearest solved neighbour reaching the cold optimum, the table,
//! invalid variants reported by JSON path, resuming after a kill -9 and
//! after Ctrl-C without redoing what was solved.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::cli::{colloc, read_json, stdout_and_stderr, BIN};
use serde_json::Value;

const DAMPING: &str = "joints[0].damping_N_m_s_per_rad";

fn problem() -> String {
    common::path("problems/knee_small.json")
        .display()
        .to_string()
}

/// The rows of a CSV file, by header.
fn csv_rows(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            header
                .iter()
                .cloned()
                .zip(rec.iter().map(String::from))
                .collect()
        })
        .collect()
}

fn objective(solution: &Path) -> f64 {
    read_json(solution)["objective"]["total"].as_f64().unwrap()
}

#[test]
fn a_sweep_solves_every_variant_and_each_reproduces_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let set = format!("{DAMPING}=0:3:5");
    let o = colloc(
        &[
            "sweep",
            &problem(),
            "--set",
            &set,
            "--set",
            "grid.nodes=17,21",
            "--jobs",
            "2",
            "--out",
            "s",
        ],
        tmp.path(),
    );
    let all = stdout_and_stderr(&o);
    assert!(o.status.success(), "{all}");
    let dir = tmp.path().join("s");
    let rows = csv_rows(&dir.join("sweep.csv"));
    assert_eq!(rows.len(), 10, "5 dampings x 2 meshes");
    let m = read_json(&dir.join("sweep.json"));
    let mut warm = 0;
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row["status"], "solved", "{row:?}");
        // Grid order: the last parameter varies fastest.
        let c: f64 = row[DAMPING].parse().unwrap();
        assert!((c - 0.75 * (k / 2) as f64).abs() < 1e-12, "{c}");
        assert_eq!(row["grid.nodes"], if k % 2 == 0 { "17" } else { "21" });
        // The variant's file holds its values, and the run used them.
        let id = m["variants"][k]["id"].as_str().unwrap();
        let v = read_json(&dir.join(format!("variants/{id}.json")));
        assert_eq!(v["joints"][0]["damping_N_m_s_per_rad"].as_f64().unwrap(), c);
        let sol = dir.join(format!("runs/{id}/solution.json"));
        assert_eq!(read_json(&sol)["nodes"], v["grid"]["nodes"]);
        assert!(!row["holds: vasti silent throughout swing"].is_empty());
        // The bound was 7 before the torque and energy lines joined the claims.
        assert!(row["claims_holding"].parse::<usize>().unwrap() <= 9);
        if !row["warm_start_from"].is_empty() {
            warm += 1;
        }
    }
    assert!(
        warm >= 7,
        "most variants start from a solved neighbour: {warm} of 10"
    );
    // Each variant alone: a cold one from its problem file, a warm-started
    // one with the warm start its record names, give the sweep's result
    // exactly (a warm start may end in another local optimum than a cold
    // start: the table says which variant each started from).
    for (k, row) in rows.iter().enumerate().step_by(3) {
        let id = m["variants"][k]["id"].as_str().unwrap();
        let record = read_json(&dir.join(format!("records/{id}.json")));
        let mut args: Vec<String> = record["command"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a.as_str().unwrap().to_string())
            .collect();
        assert_eq!(
            args.contains(&"--warm-start".to_string()),
            !row["warm_start_from"].is_empty()
        );
        let alone = tmp.path().join(format!("alone{id}"));
        let out = args.iter().position(|a| a == "--out").unwrap() + 1;
        args[out] = alone.display().to_string();
        args.push("-q".into());
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = colloc(&a, tmp.path());
        assert!(o.status.success(), "{}", stdout_and_stderr(&o));
        let a = objective(&alone.join("solution.json"));
        let b = objective(&dir.join(format!("runs/{id}/solution.json")));
        assert_eq!(a, b, "variant {id} reproduces exactly");
    }
    // The table on stdout and the figures.
    assert!(
        all.contains("| the paper \\ joints[0].damping_N_m_s_per_rad, grid.nodes |"),
        "{all}"
    );
    for f in [
        "objective-joints_0_damping_N_m_s_per_rad.png",
        "findings-grid_nodes.svg",
    ] {
        assert!(dir.join("figures").join(f).is_file(), "{f}");
    }
    // Collecting again gives the same table.
    let before = std::fs::read(dir.join("sweep.csv")).unwrap();
    let o = colloc(&["sweep", "collect", "s", "-q"], tmp.path());
    assert!(o.status.success(), "{}", stdout_and_stderr(&o));
    assert_eq!(std::fs::read(dir.join("sweep.csv")).unwrap(), before);
}

#[test]
fn zipped_parameters_and_a_sweep_file() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(
        tmp.path().join("sweep.json"),
        format!(r#"{{"set": [{{"path": "{DAMPING}", "values": [0.5, 1.0, 2.0]}}, {{"path": "muscles[vasti].shortening_rate_per_s", "values": "8:12:3"}}], "zip": true}}"#),
    )
    .unwrap();
    let o = colloc(
        &[
            "sweep",
            &problem(),
            "--file",
            "sweep.json",
            "--out",
            "z",
            "-q",
        ],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", stdout_and_stderr(&o));
    let rows = csv_rows(&tmp.path().join("z/sweep.csv"));
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[2][DAMPING], "2.0");
    // Integer ends give integers.
    assert_eq!(rows[2]["muscles[vasti].shortening_rate_per_s"], "12");
    let v = read_json(&tmp.path().join("z/variants/0001.json"));
    let vasti = v["muscles"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["name"] == "vasti")
        .unwrap();
    assert_eq!(vasti["shortening_rate_per_s"].as_f64(), Some(10.0));
}

#[test]
fn invalid_variants_are_named_by_json_path_and_the_rest_still_run() {
    let tmp = tempfile::tempdir().unwrap();
    let set = format!("{DAMPING}=-1,1");
    let o = colloc(
        &["sweep", &problem(), "--set", &set, "--out", "bad", "-q"],
        tmp.path(),
    );
    let all = stdout_and_stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{all}");
    assert!(all.contains("variant 0000"), "{all}");
    assert!(all.contains(DAMPING), "{all}");
    let rows = csv_rows(&tmp.path().join("bad/sweep.csv"));
    assert_eq!(rows[0]["status"], "invalid");
    assert!(rows[0]["message"].contains(DAMPING), "{:?}", rows[0]);
    assert_eq!(rows[1]["status"], "solved");
    // A path that fits no variant, a malformed range, a different sweep in
    // the same directory, an occupied directory: refused, nothing run.
    for (args, says) in [
        (
            vec!["--set", "joints[3].damping_N_m_s_per_rad=1"],
            "has 1 elements, no index 3",
        ),
        (vec!["--set", "grid.nodes=1:2"], "START:STOP:COUNT"),
        (vec!["--set", "grid.nodes=17,21"], "holds another sweep"),
        (vec!["--set", "grid.nodes"], "expected PATH=VALUES"),
        (
            vec![
                "--set",
                "joints[0].damping_N_m_s_per_rad=1,2",
                "--set",
                "joints[knee].damping_N_m_s_per_rad=3,4",
            ],
            "set the same value",
        ),
        (
            vec![
                "--set",
                "grid.nodes=17",
                "--slurm",
                "--sbatch-option",
                "qos=short",
            ],
            "--sbatch-option",
        ),
        (
            vec!["--set", "grid.nodes=17", "--slurm", "--partition", "a b"],
            "--partition",
        ),
        (
            vec![
                "--set",
                "grid.nodes=17",
                "--slurm",
                "--sbatch-setup",
                "module load a\necho b",
            ],
            "--sbatch-setup `module load a\\necho b`: holds a line break",
        ),
        (
            vec!["--set", "grid.nodes=17", "--slurm", "--sbatch-setup", " "],
            "--sbatch-setup ` `: is empty",
        ),
        (
            vec![
                "--set",
                "grid.nodes=17",
                "--slurm",
                "--sbatch-setup",
                "echo 'open",
            ],
            "--sbatch-setup `echo 'open`: is not a complete shell line",
        ),
        (
            vec![
                "--set",
                "grid.nodes=17",
                "--slurm",
                "--job-name",
                "my sweep",
            ],
            "--job-name `my sweep`",
        ),
        (vec![], "nothing to sweep"),
    ] {
        let mut a = vec!["sweep", "PROBLEM", "--out", "bad", "-q"];
        a.extend(args);
        let p = problem();
        a[1] = &p;
        let o = colloc(&a, tmp.path());
        let all = stdout_and_stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {all}");
        assert!(all.contains(says), "{a:?}: {all}");
        assert!(!all.contains("panicked"), "{all}");
    }
    std::fs::write(tmp.path().join("afile"), "mine").unwrap();
    let o = colloc(
        &["sweep", &problem(), "--set", &set, "--out", "afile", "-q"],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stdout_and_stderr(&o).contains("--out"),
        "{}",
        stdout_and_stderr(&o)
    );
    assert_eq!(
        std::fs::read_to_string(tmp.path().join("afile")).unwrap(),
        "mine"
    );
    std::fs::create_dir(tmp.path().join("mine")).unwrap();
    std::fs::write(tmp.path().join("mine/notes.txt"), "mine").unwrap();
    let o = colloc(
        &["sweep", &problem(), "--set", &set, "--out", "mine", "-q"],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stdout_and_stderr(&o).contains("not a sweep directory"));
    assert_eq!(
        std::fs::read_to_string(tmp.path().join("mine/notes.txt")).unwrap(),
        "mine"
    );
}

/// (inode, modification time) of every solved run's solution.json.
fn solved_runs(dir: &Path) -> Vec<(String, u64, std::time::SystemTime)> {
    use std::os::unix::fs::MetadataExt;
    let mut out = Vec::new();
    let Ok(runs) = std::fs::read_dir(dir.join("runs")) else {
        return out;
    };
    for e in runs {
        let p = e.unwrap().path().join("solution.json");
        if let Ok(md) = std::fs::metadata(&p) {
            if read_json(&p)["status"] == "solved" {
                out.push((p.display().to_string(), md.ino(), md.modified().unwrap()));
            }
        }
    }
    out.sort();
    out
}

fn start_sweep(cwd: &Path, set: &str) -> std::process::Child {
    Command::new(BIN)
        .args(["sweep", &problem(), "--set", set, "--out", "r", "-q"])
        .current_dir(cwd)
        // Slow each run's writing down so the sweep can be stopped midway.
        .env("COLLOC_TEST_WRITE_DELAY_MS", "40")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn wait_for_solved(dir: &Path, n: usize) {
    let t = Instant::now();
    while solved_runs(dir).len() < n {
        assert!(t.elapsed() < Duration::from_secs(60), "no progress");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_killed_or_interrupted_sweep_resumes_without_redoing_solved_variants() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    let set = format!("{DAMPING}=0:3.5:8");
    // kill -9 after two runs are in place.
    let mut child = start_sweep(tmp.path(), &set);
    wait_for_solved(&dir, 2);
    child.kill().unwrap();
    child.wait().unwrap();
    // A run the sweep had started finishes on its own; let it.
    std::thread::sleep(Duration::from_millis(1500));
    let before = solved_runs(&dir);
    assert!(before.len() >= 2 && before.len() < 8, "{}", before.len());
    // Ctrl-C (SIGINT) after one more: exit 130, the run in flight stops.
    let child = start_sweep(tmp.path(), &set);
    wait_for_solved(&dir, before.len() + 1);
    // SAFETY: kill(2) on our own child.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGINT);
    }
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    if o.status.code() != Some(0) {
        assert_eq!(o.status.code(), Some(130), "{err}");
        assert!(
            err.contains("run the same command again to resume"),
            "{err}"
        );
    }
    let middle = solved_runs(&dir);
    for b in &before {
        assert!(middle.contains(b), "{} was redone", b.0);
    }
    // The last resume finishes the sweep and touches no solved run.
    let o = colloc(
        &["sweep", &problem(), "--set", &set, "--out", "r"],
        tmp.path(),
    );
    let all = stdout_and_stderr(&o);
    assert!(o.status.success(), "{all}");
    assert!(
        all.contains(&format!(
            "{} variants already solved: skipped",
            middle.len()
        )),
        "{all}"
    );
    let after = solved_runs(&dir);
    assert_eq!(after.len(), 8);
    for b in &middle {
        assert!(after.contains(b), "{} was redone", b.0);
    }
    let rows = csv_rows(&dir.join("sweep.csv"));
    assert!(rows.iter().all(|r| r["status"] == "solved"));
    let _: Value = read_json(&dir.join("sweep.json"));
}

/// The child processes of `pid` (Linux).
fn children(pid: u32) -> Vec<i32> {
    std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/children"))
        .unwrap_or_default()
        .split_whitespace()
        .filter_map(|p| p.parse().ok())
        .collect()
}

#[test]
fn a_second_sweep_into_the_same_directory_is_refused_and_sigterm_to_all_keeps_the_last_iterate() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    let set = format!("{DAMPING}=0:3.5:8");
    let child = start_sweep(tmp.path(), &set);
    wait_for_solved(&dir, 1);
    let o = colloc(
        &["sweep", &problem(), "--set", &set, "--out", "r", "-q"],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stdout_and_stderr(&o));
    assert!(stdout_and_stderr(&o).contains("another colloc sweep is running"));
    // As Slurm cancels a job: SIGTERM to the sweep and to its run at once.
    // The run writes its last iterate; the sweep records it as interrupted
    // (not as a run that wrote nothing) and exits 130.
    let t = Instant::now();
    let runs = loop {
        let c = children(child.id());
        if !c.is_empty() {
            break c;
        }
        assert!(t.elapsed() < Duration::from_secs(30), "no run started");
        std::thread::sleep(Duration::from_millis(5));
    };
    for pid in runs.iter().copied().chain([child.id() as i32]) {
        // SAFETY: kill(2) on our own (grand)children.
        unsafe {
            libc::kill(pid, libc::SIGTERM);
        }
    }
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(130), "{err}");
    let mut statuses = Vec::new();
    for e in std::fs::read_dir(dir.join("records")).unwrap() {
        let r = read_json(&e.unwrap().path());
        statuses.push(r["status"].as_str().unwrap().to_string());
    }
    assert!(
        statuses.iter().all(|s| s == "solved" || s == "interrupted"),
        "{statuses:?}"
    );
}

/// `--slurm` on a sweep that is partly solved writes an array of the
/// unfinished tasks only (compressed ranges), nothing when all are solved;
/// the job is named after the directory, or --job-name; the set-up lines
/// run, in order, before colloc.
#[test]
fn a_slurm_script_runs_only_the_unfinished_tasks_and_the_set_up() {
    let tmp = tempfile::tempdir().unwrap();
    let set = format!("{DAMPING}=0:3.5:6");
    let o = colloc(
        &[
            "sweep",
            &problem(),
            "--set",
            &set,
            "--out",
            "my+sweep#1",
            "-q",
        ],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", stdout_and_stderr(&o));
    let dir = tmp.path().join("my+sweep#1");
    let slurm = |extra: &[&str]| {
        let mut a = vec![
            "sweep",
            "P",
            "--set",
            &set,
            "--out",
            "my+sweep#1",
            "--slurm",
        ];
        let p = problem();
        a[1] = &p;
        a.extend_from_slice(extra);
        let o = colloc(&a, tmp.path());
        let all = stdout_and_stderr(&o);
        assert!(o.status.success(), "{a:?}: {all}");
        all
    };
    let all = slurm(&["--chunk-size", "1"]);
    assert!(all.contains("is solved: nothing to submit"), "{all}");
    assert!(!dir.join("slurm/sweep.sbatch").exists(), "{all}");
    // Variants 1, 2 and 4 unsolved (their results gone).
    for v in ["0001", "0002", "0004"] {
        std::fs::remove_dir_all(dir.join(format!("runs/{v}"))).unwrap();
        std::fs::remove_file(dir.join(format!("records/{v}.json"))).unwrap();
    }
    let all = slurm(&["--chunk-size", "1"]);
    assert!(all.contains("3 of 6 array tasks, 1-2,4:"), "{all}");
    let script = std::fs::read_to_string(dir.join("slurm/sweep.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=1-2,4\n"), "{script}");
    assert!(
        script.contains("#SBATCH --job-name=my+sweep_1\n"),
        "{script}"
    );
    // Chunks of 2: tasks 0 (0000, 0001), 1 (0002, 0003) and 2 (0004, 0005).
    let all = slurm(&["--chunk-size", "2", "--job-name", "knee.c1"]);
    assert!(all.contains("wrote"), "{all}");
    let script = std::fs::read_to_string(dir.join("slurm/sweep.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=0-2\n"), "{script}");
    assert!(script.contains("#SBATCH --job-name=knee.c1\n"), "{script}");
    // The set-up runs before colloc (a stand-in that only says it ran).
    slurm(&[
        "--chunk-size",
        "1",
        "--colloc",
        "/bin/true",
        "--sbatch-setup",
        "echo \"first: $0\" >> setup.txt",
        "--sbatch-setup",
        "printf 'second %s\\n' \"it's\" >> setup.txt",
    ]);
    let script = dir.join("slurm/sweep.sbatch");
    let run = std::process::Command::new("bash")
        .arg(&script)
        .current_dir(tmp.path())
        .env("SLURM_ARRAY_TASK_ID", "1")
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", stdout_and_stderr(&run));
    let said = std::fs::read_to_string(tmp.path().join("setup.txt")).unwrap();
    assert_eq!(
        said,
        format!("first: {}\nsecond it's\n", script.display()),
        "{said}"
    );
}
