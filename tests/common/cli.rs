//! Running the `colloc` binary from the command-line tests.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

/// The binary cargo built for these tests.
pub const BIN: &str = env!("CARGO_BIN_EXE_colloc");

/// Runs `colloc args...` in `cwd` and waits for it.
pub fn colloc(args: &[&str], cwd: &Path) -> Output {
    Command::new(BIN)
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("run colloc")
}

/// Bytes a process printed, as text.
pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Everything a process printed: stdout, then stderr.
pub fn stdout_and_stderr(o: &Output) -> String {
    format!("{}{}", text(&o.stdout), text(&o.stderr))
}

/// A JSON file (a solution or a problem), parsed; panics naming the file.
pub fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Runs `colloc args...` in `cwd` (no stdin, stdout discarded) and waits at
/// most `limit`: past it the process is killed and the caller's test fails
/// (a hang). The exit code (None: ended by a signal) and stderr.
pub fn colloc_within(args: &[&str], cwd: &Path, limit: Duration) -> (Option<i32>, String) {
    let mut child = Command::new(BIN)
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run colloc");
    let mut err = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut err, &mut s);
        s
    });
    let started = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return (status.code(), reader.join().unwrap());
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("colloc {args:?} did not finish in {limit:?}: a hang");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// `colloc run PROBLEM -q EXTRA... --out OUT` in `cwd`: the run must
/// succeed and its status be `solved`; its `solution.json`, parsed.
#[track_caller]
pub fn solve(problem: &Path, out: &Path, extra: &[&str], cwd: &Path) -> Value {
    let mut args = vec!["run", problem.to_str().unwrap(), "-q"];
    args.extend_from_slice(extra);
    args.extend(["--out", out.to_str().unwrap()]);
    let r = colloc(&args, cwd);
    assert!(
        r.status.success(),
        "colloc {}: {}",
        args.join(" "),
        stdout_and_stderr(&r)
    );
    let sol = read_json(&out.join("solution.json"));
    assert_eq!(sol["status"], "solved", "{}", sol["message"]);
    sol
}

/// OpenSim's Python `py` running `tests/opensim/SCRIPT ARGS...` in `cwd`:
/// everything it printed (also printed here, for `--nocapture`); the test
/// fails, naming the script and showing its log, if the script fails.
#[track_caller]
/// `tests/opensim/import_check.py` on an imported problem and its solution
/// against the OpenSim model it came from, with the further `args`
/// (`--motion`, `--expect`, `--tol`); its log.
pub fn import_check(
    py: &Path,
    osim: &Path,
    problem: &Path,
    solution: &Path,
    args: &[&str],
    cwd: &Path,
) -> String {
    let mut all = vec![
        "--osim",
        osim.to_str().unwrap(),
        "--problem",
        problem.to_str().unwrap(),
        "--solution",
        solution.to_str().unwrap(),
    ];
    all.extend_from_slice(args);
    opensim_script(py, "import_check.py", &all, cwd)
}

pub fn opensim_script(py: &Path, script: &str, args: &[&str], cwd: &Path) -> String {
    let r = Command::new(py)
        .arg(super::path(&format!("tests/opensim/{script}")))
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap_or_else(|e| panic!("run tests/opensim/{script}: {e}"));
    let log = stdout_and_stderr(&r);
    println!("{script}:\n{log}");
    assert!(r.status.success(), "{script} failed:\n{log}");
    log
}
