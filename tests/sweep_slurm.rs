//! `colloc sweep --submit` on a real Slurm (issue 14): a single-node cluster
//! started on this machine by `.ci/slurm-local` (Debian's slurm-wlm and
//! munge, as root), a sweep of the small knee problem submitted as a job
//! array of chunks, waited for, collected, every result checked; the
//! daemons it started are stopped again. Skipped where Slurm cannot be
//! started (not root, or no slurm-wlm), except under `CI=true`, where
//! `.ci/run` installs it and the test fails instead.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::cli::{read_json, stdout_and_stderr, BIN};

struct Cluster {
    state: PathBuf,
    conf: String,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new(script())
            .args(["down", "--state-dir"])
            .arg(&self.state)
            .status();
    }
}

fn script() -> PathBuf {
    common::path(".ci/slurm-local")
}

fn skip_or_fail(why: &str) {
    if std::env::var("CI").as_deref() == Ok("true") {
        panic!("CI=true and {why} (.ci/run installs slurm-wlm and munge)");
    }
    eprintln!("skipped: {why}");
}

fn start(state: &Path) -> Result<Cluster, String> {
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        return Err("not root: slurm-local starts slurmd as root".into());
    }
    let o = Command::new(script())
        .args(["up", "--timeout", "90", "--state-dir"])
        .arg(state)
        .output()
        .map_err(|e| format!("cannot run .ci/slurm-local: {e}"))?;
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    let conf = out
        .lines()
        .find_map(|l| l.strip_prefix("export SLURM_CONF="))
        .map(String::from);
    match (o.status.success(), conf) {
        (true, Some(conf)) => Ok(Cluster {
            state: state.to_path_buf(),
            conf,
        }),
        _ => {
            // `up` leaves nothing running when it fails; make sure.
            let _ = Command::new(script())
                .args(["down", "--state-dir"])
                .arg(state)
                .status();
            Err(format!(
                "slurm-local up failed: {}{}",
                out,
                String::from_utf8_lossy(&o.stderr)
            ))
        }
    }
}

#[test]
fn a_sweep_runs_as_a_slurm_job_array_and_is_collected() {
    let tmp = tempfile::tempdir().unwrap();
    let cluster = match start(&tmp.path().join("slurm")) {
        Ok(c) => c,
        Err(why) => return skip_or_fail(&why),
    };
    let problem = common::path("problems/knee_small.json");
    let o = Command::new(BIN)
        .arg("sweep")
        .arg(&problem)
        .args([
            "--set",
            "joints[0].damping_N_m_s_per_rad=0:3.5:8",
            "--out",
            "s",
        ])
        .args(["--submit", "--chunk-size", "2", "--time", "00:10:00"])
        .env("SLURM_CONF", &cluster.conf)
        .current_dir(tmp.path())
        .output()
        .unwrap();
    let all = stdout_and_stderr(&o);
    assert!(o.status.success(), "{all}");
    let sbatch = std::fs::read_to_string(tmp.path().join("s/slurm/sweep.sbatch")).unwrap();
    assert!(sbatch.contains("#SBATCH --array=0-3\n"), "{sbatch}");
    assert!(sbatch.contains("#SBATCH --time=00:10:00\n"), "{sbatch}");
    let id = job_id(&all);
    // Before the tasks end, collect says what is missing (exit 1) or, if
    // they were quick, all is solved (exit 0); it never fails otherwise.
    let early = Command::new(BIN)
        .args(["sweep", "collect", "s", "-q"])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    assert!(
        matches!(early.status.code(), Some(0 | 1)),
        "{}",
        stdout_and_stderr(&early)
    );
    let w = Command::new(script())
        .args(["wait", &id, "--timeout", "180", "--state-dir"])
        .arg(&cluster.state)
        .env("SLURM_CONF", &cluster.conf)
        .output()
        .unwrap();
    assert!(w.status.success(), "{}", stdout_and_stderr(&w));
    let o = Command::new(BIN)
        .args(["sweep", "collect", "s"])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    let table = stdout_and_stderr(&o);
    assert!(o.status.success(), "{table}");
    assert!(table.contains("8 solved"), "{table}");
    // Every variant solved by its array task, the second of each chunk
    // warm-started from the first; each task left its log.
    let dir = tmp.path().join("s");
    let m = read_json(&dir.join("sweep.json"));
    for (k, v) in m["variants"].as_array().unwrap().iter().enumerate() {
        let id = v["id"].as_str().unwrap();
        let sol = read_json(&dir.join(format!("runs/{id}/solution.json")));
        assert_eq!(sol["status"], "solved", "{id}");
        let c = v["values"][0].as_f64().unwrap();
        let file = read_json(&dir.join(format!("variants/{id}.json")));
        assert_eq!(file["joints"][0]["damping_N_m_s_per_rad"].as_f64(), Some(c));
        let r = read_json(&dir.join(format!("records/{id}.json")));
        assert_eq!(r["status"], "solved");
        if k % 2 == 1 {
            assert!(r["warm_start_from"].is_string(), "{id}: {r}");
        }
    }
    let logs = std::fs::read_dir(dir.join("slurm/logs")).unwrap().count();
    assert_eq!(logs, 4, "one log per array task");
    // The job is named after the sweep directory.
    assert!(sbatch.contains("#SBATCH --job-name=s\n"), "{sbatch}");
    cancel_and_resubmit(&cluster, tmp.path());
    drop(cluster);
}

/// `colloc sweep ... --submit` in `cwd` with `args`: its output.
fn submit(cluster: &Cluster, cwd: &Path, args: &[&str]) -> (bool, String) {
    let o = Command::new(BIN)
        .arg("sweep")
        .arg(common::path("problems/davy_audu_1987.json"))
        .args(args)
        .env("SLURM_CONF", &cluster.conf)
        .current_dir(cwd)
        .output()
        .unwrap();
    (o.status.success(), stdout_and_stderr(&o))
}

fn job_id(out: &str) -> String {
    let id = out
        .split("submitted job array ")
        .nth(1)
        .and_then(|r| r.split([' ', ';']).next())
        .unwrap_or_else(|| panic!("no job id in: {out}"))
        .trim()
        .to_string();
    assert!(id.chars().all(|c| c.is_ascii_digit()), "{id}");
    id
}

fn wait(cluster: &Cluster, id: &str) -> (bool, String) {
    let w = Command::new(script())
        .args(["wait", id, "--timeout", "240", "--state-dir"])
        .arg(&cluster.state)
        .env("SLURM_CONF", &cluster.conf)
        .output()
        .unwrap();
    (w.status.success(), stdout_and_stderr(&w))
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Issue 26: a task cancelled mid-solve (scancel: SIGTERM to every process
/// of the task) and the same command again. Only the task with an unsolved
/// variant is submitted, nothing solved runs again, and the cancelled
/// variant resumes from its last iterate: its first iterate is the one the
/// cancelled run stopped at, and it takes fewer iterations than the same
/// variant from scratch. Then everything is solved and a third submission
/// submits nothing. The flagship at 201 nodes (variant 0000, about 60
/// iterations, several seconds) is cancelled 2.5 s into its run; 26 and 51
/// nodes are the quick tasks 1 and 2.
fn cancel_and_resubmit(cluster: &Cluster, cwd: &Path) {
    let args = [
        "--set",
        "grid.nodes=201,26,51",
        "--out",
        "c",
        "--submit",
        "--chunk-size",
        "1",
        "--sbatch-setup",
        "export COLLOC_TEST_SETUP='ran before colloc'",
        "--sbatch-setup",
        "echo \"set-up: $COLLOC_TEST_SETUP\"",
    ];
    let (ok, out) = submit(cluster, cwd, &args);
    assert!(ok, "{out}");
    let id = job_id(&out);
    let dir = cwd.join("c");
    let sbatch = std::fs::read_to_string(dir.join("slurm/sweep.sbatch")).unwrap();
    assert!(sbatch.contains("#SBATCH --job-name=c\n"), "{sbatch}");
    assert!(sbatch.contains("#SBATCH --array=0-2\n"), "{sbatch}");
    // While that job is queued or running, submitting again is refused.
    let o = Command::new(BIN)
        .arg("sweep")
        .arg(common::path("problems/davy_audu_1987.json"))
        .args(args)
        .env("SLURM_CONF", &cluster.conf)
        .current_dir(cwd)
        .output()
        .unwrap();
    let again = stdout_and_stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{again}");
    assert!(
        again.contains(&format!(
            "job {id} of this sweep is still queued or running"
        )),
        "{again}"
    );
    // Cancel task 0 once its run has been started for 2.5 s.
    let log = dir.join("logs/0000.log");
    let t = std::time::Instant::now();
    while !std::fs::read_to_string(&log).is_ok_and(|l| l.contains("== ")) {
        assert!(
            t.elapsed().as_secs() < 120,
            "variant 0000's run never started"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(2500));
    let c = Command::new("scancel")
        .arg(format!("{id}_0"))
        .env("SLURM_CONF", &cluster.conf)
        .output()
        .unwrap();
    assert!(c.status.success(), "{}", stdout_and_stderr(&c));
    let (ok, why) = wait(cluster, &id);
    assert!(
        !ok && why.contains("ArrayTaskId=0 "),
        "task 0 cancelled: {why}"
    );
    assert!(
        !why.contains("ArrayTaskId=1 ") && !why.contains("ArrayTaskId=2 "),
        "{why}"
    );
    let r0 = read_json(&dir.join("records/0000.json"));
    assert_eq!(r0["status"], "interrupted", "cancelled mid-solve: {r0}");
    let stopped = read_json(&dir.join("runs/0000/solution.json"));
    assert_eq!(stopped["status"], "interrupted");
    let stopped_at = stopped["history"]
        .as_array()
        .unwrap()
        .last()
        .unwrap()
        .clone();
    // The set-up lines ran in the task, before colloc.
    let task_logs: String = std::fs::read_dir(dir.join("slurm/logs"))
        .unwrap()
        .map(|e| std::fs::read_to_string(e.unwrap().path()).unwrap())
        .collect();
    assert!(
        task_logs.contains("set-up: ran before colloc"),
        "{task_logs}"
    );
    // What was solved, byte for byte.
    let kept: Vec<(PathBuf, Vec<u8>)> = ["0001", "0002"]
        .iter()
        .flat_map(|v| {
            [
                dir.join(format!("runs/{v}/solution.json")),
                dir.join(format!("records/{v}.json")),
            ]
        })
        .map(|p| {
            let b = bytes(&p);
            (p, b)
        })
        .collect();
    // The same command again: only task 0.
    let (ok, out) = submit(cluster, cwd, &args);
    assert!(ok, "{out}");
    assert!(out.contains("1 of 3 array tasks, 0:"), "{out}");
    let sbatch = std::fs::read_to_string(dir.join("slurm/sweep.sbatch")).unwrap();
    assert!(sbatch.contains("#SBATCH --array=0\n"), "{sbatch}");
    let id2 = job_id(&out);
    let (ok, why) = wait(cluster, &id2);
    assert!(ok, "{why}");
    for (p, b) in &kept {
        assert!(
            &bytes(p) == b,
            "{} changed: a solved variant ran again",
            p.display()
        );
    }
    let r0 = read_json(&dir.join("records/0000.json"));
    assert_eq!(r0["status"], "solved", "{r0}");
    let n_before = r0["resumed"]["interrupted_after"]
        .as_u64()
        .expect("resumed");
    assert_eq!(Some(n_before), stopped["iterations"].as_u64(), "{r0}");
    assert_eq!(r0["warm_start_from"], serde_json::Value::Null, "{r0}");
    let resumed = read_json(&dir.join("runs/0000/solution.json"));
    assert_eq!(resumed["ipopt"]["warm_start"], "primal and multipliers");
    // With the cancelled (cold) run's rule for the multipliers' step, not
    // the warm start's.
    assert_eq!(resumed["ipopt"]["options"]["alpha_for_y"], "primal");
    assert_eq!(
        stopped["ipopt"]["options"].get("alpha_for_y"),
        None,
        "the cold run has Ipopt's default"
    );
    // It starts where the cancelled run stopped: the same objective
    // (Ipopt's primal infeasibility there includes its slacks, which a
    // restart sets anew), not the problem's own start.
    let first = &resumed["history"][0];
    let (f0, f1) = (
        first["objective"].as_f64().unwrap(),
        stopped_at["objective"].as_f64().unwrap(),
    );
    assert!(
        (f0 - f1).abs() <= 1e-9 * f1.abs(),
        "{first} vs {stopped_at}"
    );
    let cold_start = &stopped["history"][0]["objective"];
    assert_ne!(&first["objective"], cold_start, "{first}");
    // From scratch, the same variant alone.
    let o = Command::new(BIN)
        .arg("run")
        .arg(dir.join("variants/0000.json"))
        .args(["--out", "scratch", "-q"])
        .current_dir(cwd)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stdout_and_stderr(&o));
    let scratch = read_json(&cwd.join("scratch/solution.json"));
    let (n_resumed, n_scratch) = (
        resumed["iterations"].as_u64().unwrap(),
        scratch["iterations"].as_u64().unwrap(),
    );
    eprintln!(
        "variant 0000: cancelled after {n_before} iterations, resumed in {n_resumed}; {n_scratch} from scratch"
    );
    assert!(
        n_resumed < n_scratch,
        "{n_resumed} resumed, {n_scratch} from scratch"
    );
    let (o1, o2) = (
        resumed["objective"]["total"].as_f64().unwrap(),
        scratch["objective"]["total"].as_f64().unwrap(),
    );
    assert!(
        (o1 - o2).abs() <= 1e-6 * o2,
        "{o1} resumed, {o2} from scratch"
    );
    // The table says so.
    let o = Command::new(BIN)
        .args(["sweep", "collect", "c", "-q"])
        .current_dir(cwd)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stdout_and_stderr(&o));
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    assert!(
        csv.contains(&format!("resumed after {n_before} iterations")),
        "{csv}"
    );
    // Everything solved: a third submission submits nothing.
    let jobs = bytes(&dir.join("slurm/jobs"));
    let (ok, out) = submit(cluster, cwd, &args);
    assert!(ok, "{out}");
    assert!(out.contains("is solved: nothing to submit"), "{out}");
    assert_eq!(bytes(&dir.join("slurm/jobs")), jobs, "no job submitted");
}
