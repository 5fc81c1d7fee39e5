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
    let id = all
        .split("submitted job array ")
        .nth(1)
        .and_then(|r| r.split(';').next())
        .expect("a job id")
        .trim()
        .to_string();
    assert!(id.chars().all(|c| c.is_ascii_digit()), "{id}");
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
    drop(cluster);
}
