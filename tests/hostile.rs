//! Issue 22, "hostile input, round 2": one test per class of what a hostile
//! user tried, through the real binary, with the reproducing
//! commands among the cases (docs/hostile-input.md lists the guarantees).
//!
//! - what goes into a script is quoted or refused: nothing in a name runs;
//! - inputs are regular files or refused, read with a cap; outputs are
//!   never a device, a FIFO or a symbolic link leading elsewhere;
//! - degenerate grids are refused at `check`, post-processing loops are
//!   bounded;
//! - a sweep directory is trusted only as far as it checks;
//! - Ctrl-C at any moment of a run gives 130 and an `interrupted` result,
//!   or leaves the old one whole.

mod common;

use std::os::unix::fs::symlink;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::cli::{read_json, text, BIN};
use serde_json::Value;

fn problem(name: &str) -> PathBuf {
    common::path(&format!("problems/{name}"))
}

/// Runs `colloc args` in `cwd`; a run longer than `limit` is a hang (killed,
/// and the test fails). Returns the exit code and stderr.
fn colloc_within(args: &[&str], cwd: &Path, limit: Duration) -> (Option<i32>, String) {
    let (code, err) = common::cli::colloc_within(args, cwd, limit);
    assert!(!err.contains("panicked"), "colloc {args:?} panicked: {err}");
    (code, err)
}

/// Exit 2 within 30 s, stderr naming every needle.
#[track_caller]
fn refused(args: &[&str], cwd: &Path, needles: &[&str]) {
    let (code, err) = colloc_within(args, cwd, Duration::from_secs(30));
    assert_eq!(code, Some(2), "colloc {args:?}: {err}");
    for n in needles {
        assert!(
            err.contains(n),
            "colloc {args:?}: stderr lacks `{n}`: {err}"
        );
    }
}

fn mkfifo(p: &Path) {
    let c = std::ffi::CString::new(p.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: mkfifo(3) with a NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0, "mkfifo");
}

fn is_fifo(p: &Path) -> bool {
    use std::os::unix::fs::FileTypeExt;
    std::fs::symlink_metadata(p).is_ok_and(|m| m.file_type().is_fifo())
}

/// A copy of the null device in `dir` when running as root (mknod), else
/// None: the test never points colloc at the machine's own /dev nodes as
/// an output, in case the guard it tests were broken.
fn null_device(dir: &Path) -> Option<PathBuf> {
    let p = dir.join("null");
    let c = std::ffi::CString::new(p.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: mknod(2) with a NUL-terminated path; fails unless root.
    let r = unsafe { libc::mknod(c.as_ptr(), libc::S_IFCHR | 0o666, libc::makedev(1, 3)) };
    (r == 0).then_some(p)
}

fn is_char_device(p: &Path) -> bool {
    use std::os::unix::fs::FileTypeExt;
    std::fs::symlink_metadata(p).is_ok_and(|m| m.file_type().is_char_device())
}

/// Every file name under `dir` (recursively, links not followed).
fn all_names(dir: &Path, out: &mut Vec<String>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        out.push(e.file_name().to_string_lossy().into_owned());
        if e.file_type().unwrap().is_dir() {
            all_names(&e.path(), out);
        }
    }
}

// ---- 1. Scripts: quoted for the shell and for #SBATCH, or refused ----

/// Names with every shell metacharacter, quotes and newlines; each would
/// create a file called `pwned` (or `pwned2`) if any of it ran.
const HOSTILE_NAMES: &[&str] = &[
    "p\ntouch pwned\nx.json",
    "p\rtouch pwned\rx.json",
    "$(touch pwned).json",
    "`touch pwned`.json",
    "p;touch pwned;.json",
    "p&&touch pwned.json",
    "p|touch pwned.json",
    "p'$(touch pwned)'.json",
    "p\"$(touch pwned)\".json",
    "p\\\"$(touch pwned)\\\".json",
    "p>pwned.json",
    "p<pwned.json",
    "p*?[a].json",
    "p#!{a,b}~%.json",
    "p\u{1b}]0;x\u{7}.json",
    " p\t.json",
];

#[test]
fn names_with_shell_metacharacters_never_run_in_the_sbatch_script() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    // A stand-in colloc under a hostile directory name, recording its argv.
    let bin_dir = d.join("bin $(touch pwned2) `touch pwned2`;'\"");
    std::fs::create_dir(&bin_dir).unwrap();
    let fake = bin_dir.join("colloc");
    std::fs::write(&fake, "#!/bin/sh\nprintf '%s\\0' \"$@\" > \"$ARGS_FILE\"\n").unwrap();
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    let outs = [
        "s",
        "s$(touch${IFS}pwned)x",
        "s`touch${IFS}pwned`",
        "s;touch${IFS}pwned",
    ];
    for (i, name) in HOSTILE_NAMES.iter().enumerate() {
        let case = d.join(format!("case{i}"));
        std::fs::create_dir(&case).unwrap();
        std::fs::copy(problem("knee_small.json"), case.join(name)).unwrap();
        let out = outs[i % outs.len()];
        let args = [
            "sweep",
            name,
            "--set",
            "grid.nodes=5,7",
            "--slurm",
            "--out",
            out,
            "--colloc",
            fake.to_str().unwrap(),
            "--partition",
            "$(touch${IFS}pwned)",
            "--sbatch-option=--comment=`touch pwned`;$(touch pwned)",
        ];
        let (code, err) = colloc_within(&args, &case, Duration::from_secs(60));
        assert_eq!(code, Some(0), "case {i} {name:?}: {err}");
        let script = case.join(out).join("slurm/sweep.sbatch");
        let body = std::fs::read_to_string(&script).unwrap();
        // bash reads it as a script...
        let n = Command::new("bash")
            .arg("-n")
            .arg(&script)
            .output()
            .unwrap();
        assert!(
            n.status.success(),
            "case {i}: bash -n: {}\n{body}",
            text(&n.stderr)
        );
        // ... sbatch reads every #SBATCH line (they come before the first
        // line that is not a comment) ...
        let lines: Vec<&str> = body.lines().collect();
        let first_command = lines
            .iter()
            .position(|l| !l.starts_with('#'))
            .expect("a command line");
        let sbatch_lines = lines.iter().filter(|l| l.starts_with("#SBATCH")).count();
        assert_eq!(
            lines[..first_command]
                .iter()
                .filter(|l| l.starts_with("#SBATCH"))
                .count(),
            sbatch_lines,
            "case {i}: an #SBATCH line after a command\n{body}"
        );
        assert_eq!(sbatch_lines, 7, "case {i}:\n{body}");
        // ... and running it (as an array task would) runs colloc with its
        // arguments as given, and nothing else.
        let args_file = d.join(format!("args{i}"));
        let run = Command::new("bash")
            .arg(&script)
            .current_dir(&case)
            .env("SLURM_ARRAY_TASK_ID", "0")
            .env("ARGS_FILE", &args_file)
            .output()
            .unwrap();
        assert!(run.status.success(), "case {i}: {}", text(&run.stderr));
        let argv: Vec<String> = std::fs::read(&args_file)
            .unwrap()
            .split(|b| *b == 0)
            .filter(|a| !a.is_empty())
            .map(|a| String::from_utf8_lossy(a).into_owned())
            .collect();
        let dir = std::path::absolute(case.join(out)).unwrap();
        assert_eq!(
            argv,
            [
                "sweep",
                "task",
                dir.to_str().unwrap(),
                "--task",
                "0",
                "--chunk-size",
                "4"
            ],
            "case {i}"
        );
        let mut names = Vec::new();
        all_names(d, &mut names);
        assert!(
            !names.iter().any(|n| n.starts_with("pwned")),
            "case {i} {name:?}: something ran: {names:?}\n{body}"
        );
    }
    // What an #SBATCH line cannot hold as one word is refused, exit 2.
    let case = d.join("refused");
    std::fs::create_dir(&case).unwrap();
    std::fs::copy(problem("knee_small.json"), case.join("p.json")).unwrap();
    for bad in [
        &["--out", "s x"][..],
        &["--out", "s\nx"],
        &["--out", "s'x"],
        &["--out", "s\"x"],
        &["--out", "s%x"],
        &["--partition", "a\ntouch pwned"],
        &["--time", "1 2"],
        &["--account", "a'b"],
        &["--sbatch-option=--qos=a\ntouch pwned"],
        &["--sbatch-option=--qos=a\rb"],
    ] {
        let mut args = vec!["sweep", "p.json", "--set", "grid.nodes=5,7", "--slurm"];
        args.extend_from_slice(bad);
        if !bad.contains(&"--out") {
            args.extend(["--out", "s"]);
        }
        refused(&args, &case, &[]);
    }
    let mut names = Vec::new();
    all_names(d, &mut names);
    assert!(!names.iter().any(|n| n.starts_with("pwned")), "{names:?}");
}

// ---- 2. Inputs are regular files; outputs never replace special files ----

#[test]
fn special_files_are_named_and_refused_as_inputs_and_outputs() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let knee = problem("knee_small.json");
    let knee = knee.to_str().unwrap();
    let fifo = d.join("fifo");
    mkfifo(&fifo);
    let fifo_s = fifo.to_str().unwrap();
    // A solution to compare with and to warm-start from.
    let (code, err) = colloc_within(
        &["simulate", knee, "--stimulation", "0.1", "--out", "sim"],
        d,
        Duration::from_secs(60),
    );
    assert_eq!(code, Some(0), "{err}");
    let sol = d.join("sim/solution.json");
    let sol = sol.to_str().unwrap();
    // Inputs: FIFOs, devices and directories, named, never read (no hang).
    refused(
        &["check", fifo_s],
        d,
        &["a FIFO", "expected a regular file"],
    );
    refused(&["run", fifo_s, "--out", "o"], d, &["a FIFO"]);
    refused(&["check", "/dev/zero"], d, &["a character device"]);
    refused(&["check", "/dev/null"], d, &["a character device"]);
    refused(&["check", "."], d, &["a directory"]);
    refused(
        &["run", knee, "--warm-start", "/dev/zero", "--out", "o"],
        d,
        &["--warm-start", "a character device"],
    );
    refused(
        &["run", knee, "--warm-start", fifo_s, "--out", "o"],
        d,
        &["--warm-start", "a FIFO"],
    );
    refused(
        &["compare", "/dev/zero", "/dev/zero"],
        d,
        &["a character device"],
    );
    refused(&["compare", fifo_s, sol], d, &["a FIFO"]);
    refused(
        &["plot", "/dev/zero", "--out", "figs"],
        d,
        &["a character device"],
    );
    refused(
        &["simulate", knee, "--stimulation-csv", fifo_s, "--out", "o"],
        d,
        &["a FIFO"],
    );
    refused(
        &["sweep", knee, "--file", fifo_s, "--out", "s"],
        d,
        &["a FIFO"],
    );
    // A regular file over the cap is refused by its size, the cap named.
    let big = d.join("big.json");
    std::fs::File::create(&big)
        .unwrap()
        .set_len((16 << 20) + 1)
        .unwrap();
    refused(
        &["check", big.to_str().unwrap()],
        d,
        &["too large", "at most 16777216 bytes"],
    );
    let big_sol = d.join("big_solution.json");
    std::fs::File::create(&big_sol)
        .unwrap()
        .set_len((512 << 20) + 1)
        .unwrap();
    refused(
        &["compare", big_sol.to_str().unwrap(), sol],
        d,
        &["too large", "at most"],
    );
    // Outputs: a FIFO, a device, a symbolic link are refused, never replaced.
    let link = d.join("link.osim");
    symlink(d.join("elsewhere.osim"), &link).unwrap();
    let mut targets = vec![fifo.clone(), link.clone()];
    if let Some(dev) = null_device(d) {
        targets.push(dev);
    }
    for t in &targets {
        let ts = t.to_str().unwrap();
        refused(
            &["export-osim", knee, "--out", ts],
            d,
            &["--out", "colloc writes only regular files"],
        );
        refused(&["compare", sol, sol, "--out", ts], d, &["--out"]);
    }
    assert!(is_fifo(&fifo), "the FIFO was replaced");
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(!d.join("elsewhere.osim").exists());
    if targets.len() == 3 {
        assert!(is_char_device(&targets[2]), "the device node was replaced");
    }
    // plot: an existing file as --out is bad input (2), not a failure.
    std::fs::write(d.join("afile"), "x").unwrap();
    refused(
        &["plot", sol, "--out", "afile"],
        d,
        &["--out afile", "expected a directory"],
    );
    // --out . (or an ancestor of the working directory) is refused: the
    // swap would move the shell's own directory away.
    let sub = d.join("work");
    std::fs::create_dir(&sub).unwrap();
    refused(
        &["simulate", knee, "--stimulation", "0.1", "--out", "."],
        &sub,
        &["working directory"],
    );
    refused(
        &["simulate", knee, "--stimulation", "0.1", "--out", ".."],
        &sub,
        &["working directory"],
    );
    assert!(sub.is_dir());
    // What was refused wrote nothing.
    assert!(!d.join("o").exists());
}

// ---- 3. Degenerate grids refused; post-processing loops bounded ----

#[test]
fn degenerate_grids_are_refused_at_check_and_the_lag_loop_is_bounded() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let base = read_json(&problem("knee_small.json"));
    for tf in [1e-9, 1e-300, 5e-324] {
        let mut v = base.clone();
        let t0 = v["grid"]["t0_s"].as_f64().unwrap_or(0.0);
        v["grid"]["t0_s"] = Value::from(t0);
        v["grid"]["tf_s"] = Value::from(t0 + tf);
        let f = d.join(format!("tf{tf:e}.json"));
        std::fs::write(&f, serde_json::to_string(&v).unwrap()).unwrap();
        let fs = f.to_str().unwrap();
        refused(&["check", fs], d, &["grid.tf_s"]);
        refused(&["run", fs, "-q", "--out", "o"], d, &["grid.tf_s"]);
    }
    // The findings' lag search on any grid: at most 2n - 1 shifts.
    for dt in [1e-300, 1e-9, 5e-324, 0.0, f64::NAN, 1e300] {
        let n = 2001;
        let time: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        let s: Vec<f64> = (0..n).map(|i| ((i % 17) as f64).sin()).collect();
        let f: Vec<f64> = (0..n).map(|i| ((i % 13) as f64).cos()).collect();
        let started = Instant::now();
        let lag = colloc::report::lag_by_correlation(&time, &s, &f);
        assert!(lag.is_finite(), "dt {dt}: {lag}");
        // Not a speed test: a loop over 1e8 or 1e300 shifts never ends.
        assert!(started.elapsed() < Duration::from_secs(60), "dt {dt}");
    }
}

// ---- 4./5./6./9./11. A sweep directory is trusted only as far as it checks ----

fn csv_status(dir: &Path) -> Vec<(String, String)> {
    let mut r = csv::Reader::from_path(dir.join("sweep.csv")).unwrap();
    let h: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let (iv, is) = (
        h.iter().position(|c| c == "variant").unwrap(),
        h.iter().position(|c| c == "status").unwrap(),
    );
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            (rec[iv].to_string(), rec[is].to_string())
        })
        .collect()
}

#[test]
fn a_sweep_directory_is_trusted_only_as_far_as_it_checks() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let knee = problem("knee_small.json");
    let knee = knee.to_str().unwrap();
    let (code, err) = colloc_within(
        &["sweep", knee, "--set", "grid.nodes=5,7", "--out", "s", "-q"],
        d,
        Duration::from_secs(300),
    );
    assert_eq!(code, Some(0), "{err}");
    let s = d.join("s");
    let collect = |want: Option<i32>| {
        let (code, err) =
            colloc_within(&["sweep", "collect", "s", "-q"], d, Duration::from_secs(60));
        assert_eq!(code, want, "{err}");
        csv_status(&s)
    };
    assert_eq!(
        collect(Some(0)),
        [
            ("0000".into(), "solved".into()),
            ("0001".into(), "solved".into())
        ]
    );
    // 11. A run into a sweep's run directory is refused.
    refused(
        &["run", knee, "--out", "s/runs/0000"],
        d,
        &["run directory of the sweep"],
    );
    // 6. A foreign result (another problem's solution) copied in.
    let (code, err) = colloc_within(
        &["run", knee, "-q", "--nodes", "9", "--out", "other"],
        d,
        Duration::from_secs(300),
    );
    assert_eq!(code, Some(0), "{err}");
    let kept = std::fs::read(s.join("runs/0000/solution.json")).unwrap();
    std::fs::copy(
        d.join("other/solution.json"),
        s.join("runs/0000/solution.json"),
    )
    .unwrap();
    assert_eq!(collect(Some(1))[0], ("0000".into(), "foreign".into()));
    // ... and the record edited to match it: the problem digest still differs.
    let rec_path = s.join("records/0000.json");
    let rec_text = std::fs::read_to_string(&rec_path).unwrap();
    let mut rec: Value = serde_json::from_str(&rec_text).unwrap();
    rec["solution_sha256"] = Value::from(colloc::output::digest::sha256_hex(
        &std::fs::read(d.join("other/solution.json")).unwrap(),
    ));
    std::fs::write(&rec_path, rec.to_string()).unwrap();
    assert_eq!(collect(Some(1))[0], ("0000".into(), "foreign".into()));
    std::fs::write(&rec_path, rec_text).unwrap();
    std::fs::write(s.join("runs/0000/solution.json"), &kept).unwrap();
    assert_eq!(collect(Some(0))[0], ("0000".into(), "solved".into()));
    // A tampered variant file.
    let vf = s.join("variants/0000.json");
    let vtext = std::fs::read(&vf).unwrap();
    std::fs::write(&vf, [&vtext[..], b" "].concat()).unwrap();
    assert_eq!(collect(Some(1))[0], ("0000".into(), "tampered".into()));
    std::fs::write(&vf, &vtext).unwrap();
    // 5. A missing result, recorded as solved.
    let kept1 = std::fs::read(s.join("runs/0001/solution.json")).unwrap();
    std::fs::remove_file(s.join("runs/0001/solution.json")).unwrap();
    assert_eq!(collect(Some(1))[1], ("0001".into(), "missing".into()));
    // 5. The run directory a symbolic link to /etc.
    std::fs::rename(s.join("runs/0001"), d.join("run1")).unwrap();
    symlink("/etc", s.join("runs/0001")).unwrap();
    assert_eq!(collect(Some(1))[1], ("0001".into(), "tampered".into()));
    std::fs::remove_file(s.join("runs/0001")).unwrap();
    std::fs::rename(d.join("run1"), s.join("runs/0001")).unwrap();
    // 4./7. The solution a link to /dev/zero, or a FIFO: no hang.
    symlink("/dev/zero", s.join("runs/0001/solution.json")).unwrap();
    assert_eq!(collect(Some(1))[1], ("0001".into(), "unreadable".into()));
    std::fs::remove_file(s.join("runs/0001/solution.json")).unwrap();
    mkfifo(&s.join("runs/0001/solution.json"));
    assert_eq!(collect(Some(1))[1], ("0001".into(), "unreadable".into()));
    std::fs::remove_file(s.join("runs/0001/solution.json")).unwrap();
    std::fs::write(s.join("runs/0001/solution.json"), &kept1).unwrap();
    assert_eq!(collect(Some(0))[1], ("0001".into(), "solved".into()));
    // 9. figures/ a symbolic link elsewhere: refused, nothing written there.
    let elsewhere = d.join("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    std::fs::remove_dir_all(s.join("figures")).unwrap();
    symlink(&elsewhere, s.join("figures")).unwrap();
    refused(
        &["sweep", "collect", "s", "-q"],
        d,
        &["figures", "a symbolic link"],
    );
    assert_eq!(std::fs::read_dir(&elsewhere).unwrap().count(), 0);
    std::fs::remove_file(s.join("figures")).unwrap();
    // A record that is a FIFO, and a manifest that is one: named, no hang.
    let rec1 = s.join("records/0001.json");
    let rec1_text = std::fs::read(&rec1).unwrap();
    std::fs::remove_file(&rec1).unwrap();
    mkfifo(&rec1);
    assert_eq!(collect(Some(1))[1], ("0001".into(), "tampered".into()));
    std::fs::remove_file(&rec1).unwrap();
    std::fs::write(&rec1, rec1_text).unwrap();
    let m = std::fs::read(s.join("sweep.json")).unwrap();
    std::fs::remove_file(s.join("sweep.json")).unwrap();
    mkfifo(&s.join("sweep.json"));
    refused(&["sweep", "collect", "s"], d, &["a FIFO"]);
    std::fs::remove_file(s.join("sweep.json")).unwrap();
    std::fs::write(s.join("sweep.json"), m).unwrap();
    // A resumed sweep runs a foreign result again rather than skipping it.
    std::fs::copy(
        d.join("other/solution.json"),
        s.join("runs/0000/solution.json"),
    )
    .unwrap();
    let (code, err) = colloc_within(
        &["sweep", knee, "--set", "grid.nodes=5,7", "--out", "s", "-q"],
        d,
        Duration::from_secs(300),
    );
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(collect(Some(0))[0], ("0000".into(), "solved".into()));
    assert_eq!(
        read_json(&s.join("runs/0000/solution.json"))["nodes"],
        Value::from(5)
    );
}

// ---- 12. Warm starts checked before anything runs ----

#[test]
fn warm_start_files_are_checked_by_check_and_before_a_sweep() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let mut v = read_json(&problem("knee_small.json"));
    v["solver"]["warm_start"] = Value::from("/dev/zero");
    std::fs::write(d.join("w.json"), v.to_string()).unwrap();
    refused(
        &["check", "w.json"],
        d,
        &["solver.warm_start", "a character device"],
    );
    let knee = problem("knee_small.json");
    let knee = knee.to_str().unwrap();
    for w in ["/etc/passwd", "/dev/zero"] {
        let set = format!("solver.warm_start={w}");
        refused(
            &["sweep", knee, "--set", &set, "--out", "s"],
            d,
            &["solver.warm_start"],
        );
    }
    assert!(
        !d.join("s/runs").exists() || std::fs::read_dir(d.join("s/runs")).unwrap().count() == 0
    );
}

// ---- 8. Ctrl-C at any moment of a run ----

#[test]
fn an_early_ctrl_c_ends_the_run_with_130_even_with_sigint_ignored() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let flagship = problem("davy_audu_1987.json");
    for (i, ms) in [2u64, 20, 50, 100, 200, 400].into_iter().enumerate() {
        let out = d.join(format!("o{i}"));
        let mut cmd = Command::new(BIN);
        cmd.arg("run")
            .arg(&flagship)
            .args(["--scheme", "hermite-simpson", "-q", "--out"])
            .arg(&out)
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        // As a shell's background job starts it: SIGINT ignored.
        // SAFETY: signal(2) between fork and exec is async-signal-safe.
        unsafe {
            cmd.pre_exec(|| {
                libc::signal(libc::SIGINT, libc::SIG_IGN);
                Ok(())
            });
        }
        let mut child = cmd.spawn().unwrap();
        // From the moment the Rust runtime of colloc has started (it
        // catches SIGSEGV for its stack guard, just before main()), then
        // `ms` later: the problem is still loading at 2-50 ms, where the
        // issue's SIGINT was lost. (Before the process runs at all, an
        // ignored SIGINT is discarded by the kernel, and a default one ends
        // the process by the signal, writing nothing.)
        let started = Instant::now();
        while !catches(child.id(), libc::SIGSEGV) {
            assert!(
                started.elapsed() < Duration::from_secs(30),
                "colloc never started"
            );
            if child.try_wait().unwrap().is_some() {
                panic!("the run ended before it started");
            }
            std::thread::sleep(Duration::from_micros(200));
        }
        std::thread::sleep(Duration::from_millis(ms));
        // SAFETY: kill(2) on our own child.
        unsafe {
            libc::kill(child.id() as i32, libc::SIGINT);
        }
        let status = child.wait().unwrap();
        let mut err = String::new();
        let _ = std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err);
        assert_eq!(status.code(), Some(130), "SIGINT after {ms} ms: {err}");
        // An interrupted result, or (before the solve) none: never `solved`.
        if out.join("solution.json").exists() {
            let sol = read_json(&out.join("solution.json"));
            assert_eq!(sol["status"], "interrupted", "after {ms} ms");
        }
    }
}

/// Whether process `pid` has a handler for `sig` (/proc/PID/status, SigCgt).
fn catches(pid: u32, sig: i32) -> bool {
    let Ok(s) = std::fs::read_to_string(format!("/proc/{pid}/status")) else {
        return false;
    };
    s.lines()
        .find_map(|l| l.strip_prefix("SigCgt:"))
        .and_then(|h| u64::from_str_radix(h.trim(), 16).ok())
        .is_some_and(|m| m & (1 << (sig - 1)) != 0)
}

// ---- 10. -q keeps Ipopt's output_file ----

#[test]
fn quiet_runs_keep_ipopts_output_file() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let knee = problem("knee_small.json");
    let knee = knee.to_str().unwrap();
    let mut sizes = Vec::new();
    for q in [false, true] {
        let out = format!("o{q}");
        let mut args = vec![
            "run",
            knee,
            "--ipopt",
            "output_file=ipopt.log",
            "--out",
            &out,
        ];
        if q {
            args.push("-q");
        }
        let (code, err) = colloc_within(&args, d, Duration::from_secs(300));
        assert_eq!(code, Some(0), "{err}");
        sizes.push(
            std::fs::metadata(d.join(&out).join("ipopt.log"))
                .unwrap()
                .len(),
        );
    }
    assert!(sizes[1] > 1000, "{sizes:?}");
}
