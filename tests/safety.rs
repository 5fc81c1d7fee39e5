//! Issue 11, "what must be shown", through the real binary: outputs are put
//! in place whole (kill -9 during the write leaves the old or the new result),
//! a second run into one `--out` is refused, Ipopt's `output_file` cannot
//! touch an input, a closed stdout or stderr does not stop a run, Ctrl-C
//! writes an `interrupted` result, limits and physical domains are refused
//! fast with exit 2, and a NaN-producing file names the quantity.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use serde_json::{json, Value};

mod common;

use common::cli::{colloc, read_json, text, BIN};

fn flagship() -> Value {
    read_json(&common::flagship_path())
}

fn small() -> Value {
    read_json(&common::small_path())
}

fn write_json(path: &Path, v: &Value) {
    std::fs::write(path, serde_json::to_string_pretty(v).unwrap()).unwrap();
}

fn show(o: &Output) -> String {
    format!(
        "exit {:?}\n--- stdout:\n{}\n--- stderr:\n{}",
        o.status.code(),
        text(&o.stdout),
        text(&o.stderr)
    )
}

/// Exit 2, no panic, stderr containing every needle.
#[track_caller]
fn assert_refused(o: &Output, needles: &[&str]) {
    let err = text(&o.stderr);
    assert!(!err.contains("panicked"), "{}", show(o));
    assert_eq!(o.status.code(), Some(2), "{}", show(o));
    for n in needles {
        assert!(err.contains(n), "stderr lacks `{n}`: {}", show(o));
    }
}

fn solution(dir: &Path) -> Value {
    let t = std::fs::read_to_string(dir.join("solution.json")).expect("solution.json");
    serde_json::from_str(&t).expect("solution.json is complete JSON")
}

fn send(child: &Child, sig: i32) {
    // SAFETY: kill(2) on the pid of a child we spawned and have not reaped.
    let r = unsafe { libc::kill(child.id() as i32, sig) };
    assert_eq!(r, 0, "kill failed");
}

/// The files of a directory (names, sorted) and their contents, hidden
/// entries left out.
fn contents(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| !e.file_name().to_string_lossy().starts_with('.'))
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// The CSV and .sto files of a result (solution.json holds the run's time,
/// which differs from run to run).
fn tables(c: &[(String, Vec<u8>)]) -> Vec<(String, Vec<u8>)> {
    c.iter()
        .filter(|(n, _)| n != "solution.json")
        .cloned()
        .collect()
}

#[test]
fn kill_9_during_the_write_leaves_the_complete_old_or_the_complete_new_result() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = common::path("problems/davy_audu_1987.json");
    let p = p.to_str().unwrap();
    // The old and the new result: two simulations, 0.05 and 0.3 stimulation.
    let run_into = |out: &Path, s: &str, delay: Option<u64>| {
        let mut c = Command::new(BIN);
        c.args(["simulate", p, "--stimulation", s, "--out"])
            .arg(out)
            .current_dir(d)
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        if let Some(ms) = delay {
            c.env("COLLOC_TEST_WRITE_DELAY_MS", ms.to_string());
        }
        c
    };
    let (old_dir, new_dir) = (d.join("old"), d.join("new"));
    assert!(run_into(&old_dir, "0.05", None).status().unwrap().success());
    assert!(run_into(&new_dir, "0.3", None).status().unwrap().success());
    let old = contents(&old_dir);
    let new = contents(&new_dir);
    assert_ne!(tables(&old), tables(&new));
    let stim = |c: &[(String, Vec<u8>)]| -> f64 {
        let sol: Value =
            serde_json::from_slice(&c.iter().find(|(n, _)| n == "solution.json").unwrap().1)
                .expect("solution.json is complete JSON");
        sol["controls"]["vasti"][3].as_f64().unwrap()
    };
    assert_eq!(stim(&old), 0.05);
    assert_eq!(stim(&new), 0.3);
    // With 25 ms between the steps of the write (12 files, then the commit's
    // steps), kill at moments spread over the whole run and a little after
    // (the run's length measured first, so a loaded machine moves the
    // moments with it), each jittered at random.
    let started = std::time::Instant::now();
    let probe = d.join("probe");
    assert!(run_into(&probe, "0.3", Some(25))
        .status()
        .unwrap()
        .success());
    let full = started.elapsed().as_millis() as u64;
    // (At least 12 steps of 25 ms: without the write-delay hook, the
    // `test-hooks` feature that the dev-dependency turns on, the kills below
    // would prove nothing.)
    assert!(
        full >= 12 * 25,
        "the run took {full} ms: COLLOC_TEST_WRITE_DELAY_MS slowed nothing (is colloc built with the test-hooks feature?)"
    );
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let (mut saw_old, mut saw_new) = (0, 0);
    let tries = 16;
    for i in 0..tries {
        let out = d.join(format!("out{i}"));
        std::fs::create_dir(&out).unwrap();
        for (n, bytes) in &old {
            std::fs::write(out.join(n), bytes).unwrap();
        }
        let mut child = run_into(&out, "0.3", Some(25)).spawn().unwrap();
        let slot = full * (2 * i as u64 + 1) / (2 * tries as u64 - 4);
        let wait = slot + rng.random_range(0..full / (2 * tries as u64) + 1);
        std::thread::sleep(Duration::from_millis(wait));
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        let now = contents(&out);
        let names: Vec<&String> = now.iter().map(|(n, _)| n).collect();
        let old_names: Vec<&String> = old.iter().map(|(n, _)| n).collect();
        assert_eq!(names, old_names, "kill after {wait} ms: files {names:?}");
        if tables(&now) == tables(&old) {
            assert_eq!(stim(&now), 0.05, "kill after {wait} ms: a mix");
            saw_old += 1;
        } else {
            assert_eq!(
                tables(&now),
                tables(&new),
                "kill after {wait} ms: neither the old nor the new result"
            );
            assert_eq!(stim(&now), 0.3, "kill after {wait} ms: a mix");
            saw_new += 1;
        }
    }
    println!("{tries} kills: {saw_old} left the old result, {saw_new} the new one");
    assert!(saw_old > 0 && saw_new > 0, "{saw_old} old, {saw_new} new");
    // A later run into one of them cleans up the killed runs' staging
    // directories beside it.
    assert!(run_into(&d.join("out0"), "0.3", None)
        .status()
        .unwrap()
        .success());
    let stale: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".out0."))
        .collect();
    assert!(stale.is_empty(), "left behind: {stale:?}");
    assert_eq!(tables(&contents(&d.join("out0"))), tables(&new));
}

#[test]
fn a_second_run_into_the_same_out_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = common::path("problems/davy_audu_1987.json");
    let out = d.join("shared");
    let spawn = |delay: u64| {
        Command::new(BIN)
            .args([
                "simulate",
                p.to_str().unwrap(),
                "--stimulation",
                "0.1",
                "--out",
            ])
            .arg(&out)
            .env("COLLOC_TEST_WRITE_DELAY_MS", delay.to_string())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    // The first run holds the lock (its staging directory exists) ...
    let first = spawn(300);
    let started = Instant::now();
    while !std::fs::read_dir(d).unwrap().any(|e| {
        e.unwrap()
            .file_name()
            .to_string_lossy()
            .starts_with(".shared.")
    }) {
        assert!(started.elapsed() < Duration::from_secs(30), "no staging");
        std::thread::sleep(Duration::from_millis(5));
    }
    // ... so a second one is refused, naming the directory.
    let second = spawn(0).wait_with_output().unwrap();
    assert_refused(&second, &["--out", "shared", "another colloc run"]);
    let first = first.wait_with_output().unwrap();
    assert_eq!(first.status.code(), Some(0), "{}", show(&first));
    assert_eq!(solution(&out)["status"], "simulated");
    // Two started together: one writes, the other is refused (never both
    // writing, never an interleaved file).
    for _ in 0..3 {
        let (a, b) = (spawn(100), spawn(100));
        let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
        let mut codes = [a.status.code(), b.status.code()];
        codes.sort();
        assert_eq!(codes, [Some(0), Some(2)], "{}\n{}", show(&a), show(&b));
        let refused = if a.status.code() == Some(2) { &a } else { &b };
        assert_refused(refused, &["another colloc run"]);
        let sol = solution(&out);
        assert_eq!(sol["status"], "simulated");
        let rows = std::fs::read_to_string(out.join("states.sto")).unwrap();
        assert_eq!(rows.lines().count(), 6 + 1 + 101, "states.sto rows");
    }
}

#[test]
fn ipopt_output_file_cannot_touch_an_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let k = d.join("k.json");
    write_json(&k, &small());
    let before = std::fs::read(&k).unwrap();
    // The command: Ipopt's file goes inside the output directory.
    let o = colloc(&["run", "k.json", "--ipopt", "output_file=k.json", "-q"], d);
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    assert_eq!(std::fs::read(&k).unwrap(), before, "k.json changed");
    // (Ipopt 3.11 writes its file at print_level, 0 with -q: ask for 5.)
    let o = colloc(
        &[
            "run",
            "k.json",
            "--ipopt",
            "output_file=k.json",
            "--ipopt",
            "file_print_level=5",
            "-q",
        ],
        d,
    );
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    assert_eq!(std::fs::read(&k).unwrap(), before, "k.json changed");
    let log = d.join("colloc-out/k-ipopt-trapezoidal/k.json");
    let log = std::fs::read_to_string(log).expect("Ipopt's output file in the output directory");
    assert!(log.contains("Ipopt"), "{log}");
    // Into the input's own directory: refused before the solve.
    let o = colloc(
        &[
            "run",
            "k.json",
            "--ipopt",
            "output_file=k.json",
            "-q",
            "--out",
            ".",
        ],
        d,
    );
    assert_refused(&o, &["refusing", "k.json", "input"]);
    assert_eq!(std::fs::read(&k).unwrap(), before, "k.json changed");
    // A path, or the options file: refused with the flag or the JSON path.
    let o = colloc(&["run", "k.json", "--ipopt", "output_file=../k.json"], d);
    assert_refused(&o, &["--ipopt output_file=../k.json", "plain file name"]);
    let o = colloc(
        &["run", "k.json", "--ipopt", "option_file_name=ipopt.opt"],
        d,
    );
    assert_refused(&o, &["--ipopt option_file_name=ipopt.opt", "expected \"\""]);
    let mut v = small();
    v["solver"]["ipopt"]["output_file"] = json!("/tmp/x");
    write_json(&d.join("f.json"), &v);
    for cmd in ["check", "run"] {
        let o = colloc(&[cmd, "f.json"], d);
        assert_refused(&o, &["solver.ipopt.output_file", "plain file name"]);
    }
    // The same from the file, with the file named like Ipopt's output.
    let mut v = small();
    v["solver"]["ipopt"]["output_file"] = json!("k2.json");
    v["solver"]["ipopt"]["print_level"] = json!(0);
    let k2 = d.join("k2.json");
    write_json(&k2, &v);
    let before2 = std::fs::read(&k2).unwrap();
    let o = colloc(&["run", "k2.json"], d);
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    assert_eq!(std::fs::read(&k2).unwrap(), before2, "k2.json changed");
}

#[test]
fn ipopt_options_are_checked_with_their_path_or_flag() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: Vec<(&str, Value, &str)> = vec![
        ("tol", json!(0), "wrong value"),
        ("tol", json!("tight"), "wrong value type"),
        ("max_iters", json!(5), "wrong name"),
        ("max_iter", json!(2.5), "wrong value type"),
        ("mu_strategy", json!("fast"), "not a valid setting"),
        ("linear_solver", json!("ma27"), "only mumps"),
        (
            "nlp_scaling_method",
            json!("equilibration-based"),
            "needs HSL's MC19",
        ),
        ("warm_start_target_mu", json!(1e-4), "crashes this Ipopt"),
        ("option_file_name", json!("ipopt.opt"), "expected \"\""),
    ];
    for (name, value, needle) in cases {
        let mut v = small();
        v["solver"]["ipopt"][name] = value.clone();
        write_json(&d.join("p.json"), &v);
        let path = format!("solver.ipopt.{name}");
        for cmd in [vec!["check", "p.json"], vec!["run", "p.json", "--out", "o"]] {
            let o = colloc(&cmd, d);
            assert_refused(&o, &[&path, needle]);
        }
    }
    for (flag, needle) in [
        ("tol=NaN", "not finite"),
        ("tol=-1", "wrong value"),
        ("max_iterz=3", "wrong name"),
        ("print_level=99", "out of range"),
    ] {
        let o = colloc(
            &[
                "run",
                common::path("problems/knee_small.json").to_str().unwrap(),
                "--ipopt",
                flag,
                "--out",
                "o",
            ],
            d,
        );
        assert_refused(&o, &[&format!("--ipopt {flag}"), needle]);
    }
    assert!(
        !d.join("o").exists(),
        "a refused run left its output directory"
    );
}

/// Reads from `r` until EOF in a thread (so the child never blocks on a
/// full pipe), returning what was read.
fn drain(mut r: impl Read + Send + 'static) -> std::thread::JoinHandle<Vec<u8>> {
    std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = r.read_to_end(&mut v);
        v
    })
}

#[test]
fn a_closed_stdout_or_stderr_does_not_stop_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = common::path("problems/knee_small.json");
    // `| head -1`: stdout read for one line, then closed; Ipopt logs
    // (print_level 5) after that.
    let out = d.join("head");
    let mut child = Command::new(BIN)
        .args(["run", p.to_str().unwrap(), "--out"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let err = drain(child.stderr.take().unwrap());
    {
        let mut first = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut first)
            .unwrap();
        assert!(!first.is_empty());
    } // stdout closed here
    let status = child.wait().unwrap();
    let err = text(&err.join().unwrap());
    assert_eq!(status.code(), Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(solution(&out)["status"], "solved");
    assert_eq!(contents(&out).len(), 12, "the 12 files of a dynamic run");
    // Both closed before the run prints anything.
    let out = d.join("closed");
    let mut child = Command::new(BIN)
        .args(["run", p.to_str().unwrap(), "--out"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    drop(child.stderr.take());
    assert_eq!(child.wait().unwrap().code(), Some(0));
    assert_eq!(solution(&out)["status"], "solved");
    // A failing run keeps its exit code 1 with stdout closed.
    let mut v = small();
    v["solver"]["ipopt"]["max_iter"] = json!(2);
    write_json(&d.join("fails.json"), &v);
    let out = d.join("fails");
    let mut child = Command::new(BIN)
        .args(["run", "fails.json", "--out"])
        .arg(&out)
        .current_dir(d)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    assert_eq!(child.wait().unwrap().code(), Some(1));
    assert_eq!(solution(&out)["status"], "failed");
}

/// Whether a line of Ipopt's log is an iteration line (`  12  6.31e-01 ...`).
fn iteration_line(l: &str) -> bool {
    let mut w = l.split_whitespace();
    matches!(
        (w.next(), w.next()),
        (Some(a), Some(b)) if a.trim_end_matches('r').parse::<usize>().is_ok() && b.parse::<f64>().is_ok()
    )
}

#[test]
fn ctrl_c_writes_an_interrupted_result_that_compare_reads() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = common::path("problems/davy_audu_1987.json");
    let out = d.join("int");
    // The flagship on 201 nodes takes about 450 iterations.
    let mut child = Command::new(BIN)
        .args(["run", p.to_str().unwrap(), "--nodes", "201", "--out"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let err = drain(child.stderr.take().unwrap());
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let mut seen = None;
    for l in lines.by_ref() {
        let l = l.unwrap();
        if iteration_line(&l) {
            seen = Some(l);
            break;
        }
    }
    let seen = seen.expect("an iteration line");
    send(&child, libc::SIGINT);
    let rest = std::thread::spawn(move || {
        lines
            .map_while(Result::ok)
            .collect::<Vec<_>>()
            .join("\n")
            .into_bytes()
    });
    let status = child.wait().unwrap();
    let stdout = text(&rest.join().unwrap());
    let err = text(&err.join().unwrap());
    assert_eq!(status.code(), Some(130), "after `{seen}`\n{stdout}\n{err}");
    assert!(err.contains("interrupted"), "{err}");
    let sol = solution(&out);
    assert_eq!(sol["status"], "interrupted", "{}", sol["message"]);
    assert!(sol["message"]
        .as_str()
        .unwrap()
        .contains("User_Requested_Stop"));
    let iters = sol["iterations"].as_u64().unwrap();
    assert!(iters > 0 && iters < 400, "{iters} iterations");
    assert_eq!(sol["nodes"], 201);
    assert_eq!(contents(&out).len(), 12, "the 12 files of a dynamic run");
    println!("interrupted after {iters} iterations (signal sent after `{seen}`)");
    // compare reads it, against itself and against a solved run.
    let sol_path = out.join("solution.json");
    let o = colloc(
        &[
            "compare",
            sol_path.to_str().unwrap(),
            sol_path.to_str().unwrap(),
        ],
        d,
    );
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    assert!(text(&o.stdout).contains("interrupted"), "{}", show(&o));
}

#[test]
fn huge_node_counts_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = common::path("problems/davy_audu_1987.json");
    let p = p.to_str().unwrap();
    for args in [
        vec!["run", p, "--nodes", "1000000000000", "--out", "o"],
        vec!["run", p, "--nodes", "18446744073709551615", "--out", "o"],
        vec!["run", p, "--nodes", "10000000", "--out", "o"],
        vec!["bench", p, "--nodes", "1000000000000"],
        vec!["bench", p, "--mesh", "11,1000000000000"],
    ] {
        let started = Instant::now();
        let o = colloc(&args, d);
        let secs = started.elapsed().as_secs_f64();
        let flag = if args.contains(&"--mesh") {
            "--mesh"
        } else {
            "--nodes"
        };
        assert_refused(&o, &[flag, "expected 3 to 100000 nodes"]);
        assert!(secs < 1.0, "{args:?} took {secs} s");
    }
    assert!(!d.join("o").exists());
    // Within MAX_NODES but beyond this machine's memory: the estimate
    // refuses it before anything is allocated (when it is beyond).
    let problem = colloc::problem::Problem::load(Path::new(p)).unwrap();
    let size = colloc::transcription::NlpSize::of(
        &problem.ocp,
        colloc::transcription::Scheme::HermiteSimpson,
        100_000,
        colloc::model::system::CeDynamics::Implicit,
    );
    let limit = colloc::transcription::memory_limit();
    println!(
        "hermite-simpson on 100000 nodes: estimated {:.1} GiB, limit {:.1} GiB",
        size.estimated_bytes() as f64 / (1u64 << 30) as f64,
        limit as f64 / (1u64 << 30) as f64
    );
    assert!(size.check_memory(size.estimated_bytes() - 1).is_err());
    assert!(size.check_memory(size.estimated_bytes()).is_ok());
    if size.estimated_bytes() > limit {
        let started = Instant::now();
        let o = colloc(
            &[
                "run",
                p,
                "--nodes",
                "100000",
                "--scheme",
                "hermite-simpson",
                "--out",
                "o",
            ],
            d,
        );
        assert_refused(&o, &["GiB", "use fewer nodes"]);
        assert!(started.elapsed() < Duration::from_secs(2));
    }
}

#[test]
fn out_of_domain_bounds_and_repeated_keys_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    type Case = (fn(&mut Value), Vec<&'static str>);
    let cases: Vec<Case> = vec![
        (
            |v| v["bounds"]["calcium"] = json!([-1, 5]),
            vec!["bounds.calcium", "within [0, 1]", "[-1, 5]"],
        ),
        (
            |v| v["bounds"]["calcium"] = json!([0, 1.5]),
            vec!["bounds.calcium", "within [0, 1]"],
        ),
        (
            |v| v["bounds"]["stimulation"] = json!([-0.1, 1]),
            vec!["bounds.stimulation", "within [0, 1]"],
        ),
        (
            |v| v["bounds"]["ce_length_norm"] = json!([0, 2]),
            vec!["bounds.ce_length_norm", "positive"],
        ),
        (
            |v| v["bounds"]["velocity_rad_per_s"] = json!([50, -50]),
            vec!["bounds.velocity_rad_per_s", "lower < upper"],
        ),
        (
            |v| {
                v["simulation"]["substeps"] = json!(100_000);
                v["grid"]["nodes"] = json!(1001);
            },
            vec!["simulation.substeps", "RK4 steps"],
        ),
    ];
    for (i, (mutate, needles)) in cases.into_iter().enumerate() {
        let mut v = flagship();
        mutate(&mut v);
        let f = format!("b{i}.json");
        write_json(&d.join(&f), &v);
        for cmd in [vec!["check", &f], vec!["run", &f, "-q", "--out", "o"]] {
            assert_refused(&colloc(&cmd, d), &needles);
        }
    }
    // Repeated keys in the maps of the file.
    let t = std::fs::read_to_string(common::path("problems/davy_audu_1987.json")).unwrap();
    let hip = t.find("\"hip\": [").expect("reference.angles_deg.hip");
    let dup = format!("{}\"hip\": [0, 1, 2],\n{}", &t[..hip], &t[hip..]);
    std::fs::write(d.join("dup.json"), dup).unwrap();
    assert_refused(
        &colloc(&["check", "dup.json"], d),
        &["reference.angles_deg", "duplicate key `hip`"],
    );
    let mut v = flagship();
    v["solver"]["ipopt"] = json!({"tol": 1e-6});
    let t = serde_json::to_string_pretty(&v).unwrap();
    let t = t.replacen("\"tol\": 1e-6", "\"tol\": 1e-6, \"tol\": 1e-3", 1);
    let t = t.replacen("\"tol\": 0.000001", "\"tol\": 0.000001, \"tol\": 0.001", 1);
    assert!(t.matches("\"tol\"").count() >= 2, "no duplicate made");
    std::fs::write(d.join("dup2.json"), t).unwrap();
    assert_refused(
        &colloc(&["check", "dup2.json"], d),
        &["solver.ipopt", "duplicate key `tol`"],
    );
    // A byte-order mark is accepted.
    let t = std::fs::read_to_string(common::path("problems/davy_audu_1987.json")).unwrap();
    std::fs::write(d.join("bom.json"), format!("\u{feff}{t}")).unwrap();
    let o = colloc(&["check", "bom.json"], d);
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    // A problem file beyond the size limit is refused before it is read.
    let big = d.join("big.json");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(colloc::problem::MAX_PROBLEM_BYTES + 1).unwrap();
    let started = Instant::now();
    assert_refused(&colloc(&["check", "big.json"], d), &["too large", "bytes"]);
    assert!(started.elapsed() < Duration::from_secs(1));
}

#[test]
fn a_nan_producing_file_names_the_quantity_in_check_and_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // An absurd but valid parallel-element exponent: exp(k6 * stretch)
    // overflows wherever the vasti's parallel element is stretched.
    let mut v = flagship();
    let vasti = v["muscles"]
        .as_array()
        .unwrap()
        .iter()
        .position(|m| m["name"] == "vasti")
        .unwrap();
    v["muscles"][vasti]["parallel_exponent_per_m"] = json!(1e6);
    write_json(&d.join("nan.json"), &v);
    let o = colloc(&["check", "nan.json"], d);
    assert_refused(
        &o,
        &[
            "start point",
            "node ",
            "t = ",
            "parallel_force of vasti is inf",
            "CE length",
        ],
    );
    let o = colloc(&["run", "nan.json", "-q", "--out", "o"], d);
    assert_eq!(o.status.code(), Some(1), "{}", show(&o));
    let err = text(&o.stderr);
    assert!(err.contains("parallel_force of vasti is inf"), "{err}");
    let sol = solution(&d.join("o"));
    assert_eq!(sol["status"], "failed");
    let msg = sol["message"].as_str().unwrap();
    assert!(msg.contains("evaluations failed"), "{msg}");
    assert!(msg.contains("parallel_force of vasti"), "{msg}");
    assert!(msg.contains("non-finite values"), "{msg}");
    // The objective cannot be computed there: null, not a perfect 0.
    assert_eq!(
        sol["objective"]["total"],
        Value::Null,
        "{}",
        sol["objective"]
    );
}

#[test]
fn unusable_output_directories_are_refused_before_the_solve() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = common::path("problems/davy_audu_1987.json");
    let p = p.to_str().unwrap();
    std::os::unix::fs::symlink(d.join("nowhere"), d.join("dangling")).unwrap();
    std::fs::write(d.join("a_file"), "x").unwrap();
    std::fs::create_dir_all(d.join("has_sub/sub")).unwrap();
    for (out, needle) in [
        ("/proc/self", "--out /proc/self"),
        ("/proc/self/out", "cannot create"),
        ("/proc/version/out", "--out /proc/version/out"),
        ("dangling", "symbolic link to nothing"),
        ("a_file", "expected a directory"),
        ("has_sub", "a directory `sub`"),
    ] {
        let started = Instant::now();
        let o = colloc(&["run", p, "--out", out], d);
        assert_refused(&o, &[needle]);
        assert!(
            !text(&o.stdout).contains("Ipopt"),
            "solved first: {}",
            show(&o)
        );
        assert!(started.elapsed() < Duration::from_secs(2), "{out}");
    }
    // A read-only directory (not for root, whom permissions do not stop).
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        use std::os::unix::fs::PermissionsExt;
        let ro = d.join("ro");
        std::fs::create_dir(&ro).unwrap();
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
        let o = colloc(&["run", p, "--out", ro.join("out").to_str().unwrap()], d);
        assert_refused(&o, &["cannot create"]);
    }
}

#[test]
fn a_new_result_replaces_the_old_files_and_keeps_the_users() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = common::path("problems/davy_audu_1987.json");
    let p = p.to_str().unwrap();
    let out = d.join("o");
    let o = colloc(&["simulate", p, "--stimulation", "0.1", "--out", "o"], d);
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    assert!(out.join("controls.csv").exists());
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    std::os::unix::fs::symlink("notes.txt", out.join("link")).unwrap();
    use std::os::unix::fs::MetadataExt;
    let ino = std::fs::metadata(out.join("notes.txt")).unwrap().ino();
    // A static run has no controls.csv or energy_rate.csv: none are left.
    let o = colloc(&["run", p, "--solver", "static", "--out", "o"], d);
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    assert!(!out.join("controls.csv").exists(), "stale controls.csv");
    assert!(
        !out.join("energy_rate.csv").exists(),
        "stale energy_rate.csv"
    );
    assert_eq!(solution(&out)["solver"], "static");
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    assert_eq!(std::fs::metadata(out.join("notes.txt")).unwrap().ino(), ino);
    assert_eq!(
        std::fs::read_link(out.join("link")).unwrap(),
        PathBuf::from("notes.txt")
    );
    let hidden: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "left behind: {hidden:?}");
}

#[test]
fn reported_calcium_and_stimulation_lie_within_their_bounds() {
    use colloc::backend::Silent;
    use colloc::run::{run, RunSettings};
    let problem =
        colloc::problem::Problem::load(&common::path("problems/davy_audu_1987.json")).unwrap();
    let mut settings = RunSettings::from_problem(&problem);
    settings.set_ipopt("print_level", colloc_ipopt::OptionValue::Int(0));
    let outcome = run(&problem, &settings, &mut Silent).unwrap();
    let traj = outcome.trajectory().unwrap();
    let (_, shift) = colloc::solution::clamped(&problem.ocp, traj);
    // How far outside its bounds Ipopt's point is (honor_original_bounds no).
    let b = problem.ocp.bounds;
    let l = problem.ocp.model.layout();
    let mut outside: f64 = 0.0;
    for (x, u) in traj.states.iter().zip(&traj.controls) {
        for k in 0..l.muscles {
            let g = x[l.calcium(k)];
            outside = outside.max(b.calcium[0] - g).max(g - b.calcium[1]);
            outside = outside
                .max(b.stimulation[0] - u[k])
                .max(u[k] - b.stimulation[1]);
        }
    }
    println!("flagship: calcium and stimulation clamped by at most {shift:.3e}");
    assert_eq!(shift, outside.max(0.0));
    assert!(shift < 1e-6, "{shift}");
    let sol = colloc::run::solution(&problem, &outcome);
    assert_eq!(sol.status, colloc::backend::Status::Solved);
    for (m, s) in sol.controls.as_ref().unwrap() {
        assert!(s.iter().all(|v| (0.0..=1.0).contains(v)), "controls.{m}");
    }
    for (m, ms) in &sol.muscles {
        let g = ms.calcium.as_ref().unwrap();
        assert!(g.iter().all(|v| (0.0..=1.0).contains(v)), "calcium of {m}");
    }
}

#[test]
fn a_stop_flag_interrupts_the_collocation_solve_through_the_observer() {
    use colloc::backend::{BackendKind, Interruptible, IterationRecord, Observer, Status};
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let problem =
        colloc::problem::Problem::load(&common::path("problems/knee_small.json")).unwrap();
    let mut settings = colloc::run::RunSettings::from_problem(&problem);
    settings.set_ipopt("print_level", colloc_ipopt::OptionValue::Int(0));
    // The flag set at iteration 3 (as a signal handler would): the solve
    // stops there, status interrupted, with the last iterate.
    let flag = Arc::new(AtomicBool::new(false));
    let f2 = flag.clone();
    let mut seen = 0;
    let mut watch = |_: &str, r: &IterationRecord| {
        seen = r.iter;
        if r.iter == 3 {
            f2.store(true, Ordering::SeqCst);
        }
        true
    };
    let mut obs = Interruptible::new(&mut watch, flag.clone());
    assert!(obs.stop_flag().is_some());
    let outcome = colloc::run::run(&problem, &settings, &mut obs).unwrap();
    assert_eq!(outcome.status, Status::Interrupted, "{}", outcome.message);
    assert_eq!(outcome.iterations, 3, "{}", outcome.message);
    assert_eq!(seen, 3);
    let sol = colloc::run::solution(&problem, &outcome);
    assert_eq!(sol.status, Status::Interrupted);
    assert!(sol.objective.total.is_some());
    // The wrapper alone (the shooting back-end's way): false once set.
    let mut always = |_: &str, _: &IterationRecord| true;
    let flag = Arc::new(AtomicBool::new(false));
    let mut obs = Interruptible::new(&mut always, flag.clone());
    let r = IterationRecord::default();
    assert!(obs.iteration(BackendKind::Cg.name(), &r));
    flag.store(true, Ordering::SeqCst);
    assert!(!obs.iteration(BackendKind::Cg.name(), &r));
}

#[test]
fn the_memory_estimate_uses_the_sizes_the_transcription_builds() {
    use colloc::model::system::CeDynamics;
    use colloc::transcription::{NlpSize, Scheme, Transcription};
    use colloc_nlp::Nlp;
    let problem =
        colloc::problem::Problem::load(&common::path("problems/davy_audu_1987.json")).unwrap();
    for scheme in [Scheme::Trapezoidal, Scheme::HermiteSimpson] {
        for ce in [CeDynamics::Implicit, CeDynamics::Explicit] {
            for nodes in [3, 11, 101] {
                let size = NlpSize::of(&problem.ocp, scheme, nodes, ce);
                let grid = problem.grid.with_nodes(nodes);
                let t = Transcription::new(&problem.ocp, scheme, &grid, 0.02, ce);
                let what = format!("{scheme:?} {ce:?} {nodes}");
                assert_eq!(size.points, t.points.len(), "{what}");
                assert_eq!(size.variables, t.num_variables(), "{what}");
                assert_eq!(size.constraints, t.num_constraints(), "{what}");
                assert_eq!(
                    size.jacobian_nonzeros,
                    t.jacobian_structure().len(),
                    "{what}"
                );
                assert_eq!(size.hessian_nonzeros, t.hessian_structure().len(), "{what}");
            }
        }
    }
    // Measured peak resident sizes of `colloc run` (max_iter 5): the
    // estimate stays above them.
    for (scheme, nodes, measured_mb) in [
        (Scheme::Trapezoidal, 101, 26.2),
        (Scheme::Trapezoidal, 6401, 706.2),
        (Scheme::HermiteSimpson, 6401, 1511.1),
    ] {
        let est = NlpSize::of(&problem.ocp, scheme, nodes, CeDynamics::Implicit).estimated_bytes();
        let est_mb = est as f64 / 1e6;
        println!("{scheme:?} {nodes} nodes: estimated {est_mb:.0} MB, measured {measured_mb} MB");
        assert!(
            est_mb > measured_mb && est_mb < 3.0 * measured_mb,
            "{est_mb}"
        );
    }
}

#[test]
fn a_second_ctrl_c_ends_the_run_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = common::path("problems/davy_audu_1987.json");
    let out = d.join("twice");
    let mut child = Command::new(BIN)
        .args(["run", p.to_str().unwrap(), "--nodes", "201", "--out"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    assert!(lines
        .by_ref()
        .map_while(Result::ok)
        .any(|l| iteration_line(&l)));
    send(&child, libc::SIGINT);
    send(&child, libc::SIGINT);
    let rest = std::thread::spawn(move || lines.count());
    let status = child.wait().unwrap();
    rest.join().unwrap();
    assert_eq!(status.code(), Some(130));
    // Whatever the moment: no result yet, or a complete interrupted one.
    if out.join("solution.json").exists() {
        assert_eq!(solution(&out)["status"], "interrupted");
        assert_eq!(contents(&out).len(), 12, "the 12 files of a dynamic run");
    } else {
        assert!(contents(&out).is_empty());
    }
}
