//! Property test (issue 22): `colloc sweep`'s `--set` grammar and the files
//! of a sweep directory (manifest, records, results, variants), mutated at
//! random, never panic, never hang, and end in exit 0, 1 or 2; a variant
//! file whose bytes were changed, or a result whose bytes were changed
//! while its record is intact, is never counted as solved.
//!
//! - `COLLOC_FUZZ_SWEEP_CASES` cases of each test (default 2000) run
//!   in-process (the parser, `Spec`, the manifest reader and the table that
//!   `sweep collect` writes, exit code as `collect` maps it);
//! - every `COLLOC_FUZZ_SWEEP_BINARY_EVERY`-th case (default 200) also goes
//!   through the real binary (`sweep --slurm` plans the sweep for a
//!   `--set`; `sweep collect` for a mutated directory) with a timeout.
//!
//! The benchmark profile (docs/hostile-input.md):
//! `COLLOC_FUZZ_SWEEP_CASES=100000 cargo test --release --test fuzz_sweep -- --nocapture`.

mod common;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use clap::Parser;
use colloc::cli::Cli;
use colloc::sweep::plan::SweepDir;
use colloc::sweep::spec::{parse_set, Combine, Spec};
use colloc::sweep::table::SweepTable;
use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn count(var: &str, default: usize) -> usize {
    std::env::var(var)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// One case may take this long (in-process) before it counts as a hang.
const CASE_LIMIT: Duration = Duration::from_secs(20);

/// Runs the binary with a timeout; its exit code (a hang or a signal fails).
fn binary(args: &[&str], cwd: &Path) -> i32 {
    let (code, err) = common::cli::colloc_within(args, cwd, Duration::from_secs(120));
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    let code = code.unwrap_or_else(|| panic!("{args:?} died by a signal: {err}"));
    assert!(matches!(code, 0..=2), "{args:?} exited {code}: {err}");
    code
}

const PIECES: &[&str] = &[
    "grid",
    ".",
    "nodes",
    "tf_s",
    "t0_s",
    "[",
    "]",
    "0",
    "1",
    "2",
    "-1",
    "joints",
    "muscles",
    "vasti",
    "hip",
    "damping_N_m_s_per_rad",
    "solver",
    "warm_start",
    "backend",
    "=",
    "=",
    ":",
    ":",
    ",",
    ",",
    "\"",
    "'",
    "\\",
    "\n",
    "\r",
    "$(",
    ")",
    "`",
    "-",
    "1e400",
    "-1e400",
    "NaN",
    "inf",
    "1e-300",
    "100000",
    "100001",
    "99999",
    "1e9",
    "0:1:5",
    "0:1:100001",
    "5:5:1",
    "0:1:1",
    " ",
    "{",
    "}",
    "true",
    "null",
    "😀",
    "\u{0}",
    "\u{feff}",
    "/dev/zero",
    "/etc/passwd",
    "..",
    "[0.014,-0.228]",
    "\"a,b\"",
    "hermite-simpson",
    "static",
    "3.17",
    "18446744073709551616",
    "%",
    "*",
    "#",
    "~",
    ";",
    "|",
    "&",
    ">",
];

/// A random `--set` argument, mostly near the grammar.
fn random_set(rng: &mut ChaCha8Rng) -> String {
    let templates = [
        "grid.nodes=5,7",
        "joints[0].damping_N_m_s_per_rad=0:3:5",
        "muscles[vasti].shortening_rate_per_s=1,2",
        "grid.tf_s=0.3:0.5:3",
        "solver.backend=static,ipopt",
    ];
    let from_template = rng.random_bool(0.7);
    let mut s = if from_template {
        templates.choose(rng).unwrap().to_string()
    } else {
        String::new()
    };
    // A template as it is, or changed in a few places; or pieces.
    let changes = match (from_template, rng.random_bool(0.4)) {
        (true, true) => 0,
        (true, false) => rng.random_range(1..4),
        (false, _) => rng.random_range(1..10),
    };
    for _ in 0..changes {
        let piece = PIECES.choose(rng).unwrap();
        if s.is_empty() || rng.random_bool(0.5) {
            s.push_str(piece);
        } else {
            let mut at = rng.random_range(0..=s.len());
            while !s.is_char_boundary(at) {
                at -= 1;
            }
            if rng.random_bool(0.3) {
                let mut end = (at + rng.random_range(1..4)).min(s.len());
                while !s.is_char_boundary(end) {
                    end -= 1;
                }
                s.replace_range(at..end, piece);
            } else {
                s.insert_str(at, piece);
            }
        }
    }
    s
}

#[test]
fn set_arguments_never_panic_or_hang_and_exit_0_1_2() {
    let cases = count("COLLOC_FUZZ_SWEEP_CASES", 2000);
    let every = count("COLLOC_FUZZ_SWEEP_BINARY_EVERY", 200).max(1);
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let knee = common::path("problems/knee_small.json");
    let started = Instant::now();
    let (mut parsed, mut refused, mut planned) = (0usize, 0usize, 0usize);
    let mut codes = std::collections::BTreeMap::new();
    for i in 0..cases {
        let mut rng = ChaCha8Rng::seed_from_u64(0x5e7_0000 + i as u64);
        let n = rng.random_range(1..=3);
        let sets: Vec<String> = (0..n).map(|_| random_set(&mut rng)).collect();
        let zip = rng.random_bool(0.2);
        let t = Instant::now();
        let r = catch_unwind(AssertUnwindSafe(|| {
            let mut params = Vec::new();
            for s in &sets {
                match parse_set(s) {
                    Ok(p) => params.push(p),
                    Err(e) => {
                        assert!(e.to_string().starts_with("--set "), "{s:?}: {e}");
                        return None;
                    }
                }
            }
            let spec = Spec::new(params, if zip { Combine::Zip } else { Combine::Grid }).ok()?;
            let n = spec.count();
            assert!((1..=colloc::sweep::spec::MAX_VARIANTS).contains(&n));
            if n <= 2000 {
                assert_eq!(spec.variants().len(), n);
            }
            let mut argv = vec!["colloc".to_string(), "sweep".into(), "p.json".into()];
            for s in &sets {
                argv.push(format!("--set={s}"));
            }
            let _ = Cli::try_parse_from(&argv);
            Some(spec)
        }));
        let spec = r.unwrap_or_else(|_| panic!("case {i}: {sets:?} panicked"));
        assert!(
            t.elapsed() < CASE_LIMIT,
            "case {i}: {sets:?} took {:?}",
            t.elapsed()
        );
        match &spec {
            Some(_) => parsed += 1,
            None => refused += 1,
        }
        // In-process plan of small sweeps (as `sweep` would, into a new dir).
        if let Some(spec) = spec.filter(|s| s.count() <= 20 && i % 10 == 0) {
            let dir = SweepDir::new(&d.join(format!("p{i}")));
            let r = catch_unwind(AssertUnwindSafe(|| {
                colloc::sweep::plan::prepare(&knee, spec, &dir).is_ok()
            }));
            if r.unwrap_or_else(|_| panic!("case {i}: prepare of {sets:?} panicked")) {
                planned += 1;
            }
            let _ = std::fs::remove_dir_all(&dir.root);
        }
        // (A NUL cannot be in a process's argument.)
        if i % every == 0 && !sets.iter().any(|s| s.contains('\0')) {
            let out = d.join(format!("b{i}"));
            let mut args = vec![
                "sweep".to_string(),
                knee.display().to_string(),
                "--slurm".into(),
                "-q".into(),
                "--out".into(),
                out.display().to_string(),
            ];
            for s in &sets {
                args.push(format!("--set={s}"));
            }
            let a: Vec<&str> = args.iter().map(String::as_str).collect();
            let code = binary(&a, d);
            *codes.entry(code).or_insert(0) += 1;
            let _ = std::fs::remove_dir_all(&out);
        }
    }
    println!(
        "{cases} --set cases in {:.1} s: {parsed} parsed, {refused} refused, {planned} planned in-process; binary exit codes {codes:?}",
        started.elapsed().as_secs_f64()
    );
    assert!(parsed > 0 && refused > 0);
}

/// A sweep directory with real results: its files and their pristine bytes.
struct Fixture {
    root: PathBuf,
    files: Vec<(PathBuf, Vec<u8>)>,
}

fn fixture(d: &Path) -> Fixture {
    let knee = common::path("problems/knee_small.json");
    let root = d.join("s");
    let code = binary(
        &[
            "sweep",
            knee.to_str().unwrap(),
            "--set",
            "grid.nodes=5,7",
            "--set",
            "joints[0].damping_N_m_s_per_rad=0,1",
            "--out",
            root.to_str().unwrap(),
            "-q",
        ],
        d,
    );
    assert_eq!(code, 0);
    let mut files = vec![root.join("sweep.json"), root.join("problem.json")];
    for id in ["0000", "0001", "0002", "0003"] {
        files.push(root.join(format!("records/{id}.json")));
        files.push(root.join(format!("runs/{id}/solution.json")));
        files.push(root.join(format!("variants/{id}.json")));
    }
    let files = files
        .into_iter()
        .map(|p| {
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect();
    Fixture { root, files }
}

/// A mutation of a file's bytes: flips, cuts, insertions of tokens, JSON
/// values changed (status, digests, ids, values), or the file replaced by
/// something else (a FIFO, a link to /dev/zero, a directory, nothing).
fn mutate(path: &Path, orig: &[u8], others: &[(PathBuf, Vec<u8>)], rng: &mut ChaCha8Rng) {
    let _ = std::fs::remove_file(path);
    let _ = std::fs::remove_dir(path);
    let c = |p: &Path| std::ffi::CString::new(p.as_os_str().as_encoded_bytes()).unwrap();
    match rng.random_range(0..20) {
        0 => {} // removed
        1 => {
            // SAFETY: mkfifo(3) with a NUL-terminated path.
            unsafe { libc::mkfifo(c(path).as_ptr(), 0o644) };
        }
        2 => std::os::unix::fs::symlink("/dev/zero", path).unwrap(),
        3 => std::fs::create_dir(path).unwrap(),
        4 => std::fs::write(path, &others.choose(rng).unwrap().1).unwrap(),
        5..=11 => {
            // A JSON value changed.
            let mut v: serde_json::Value = match serde_json::from_slice(orig) {
                Ok(v) => v,
                Err(_) => serde_json::Value::Null,
            };
            let keys = [
                "status",
                "solution_sha256",
                "problem_sha256",
                "id",
                "values",
                "position",
                "variants",
                "format",
                "parameters",
                "sha256",
                "invalid",
                "combine",
                "nodes",
                "time",
                "wall_s",
            ];
            let replacements = [
                serde_json::json!("solved"),
                serde_json::json!(null),
                serde_json::json!(""),
                serde_json::json!("../../etc"),
                serde_json::json!(1e300),
                serde_json::json!(-1),
                serde_json::json!([]),
                serde_json::json!([18446744073709551615u64, 0]),
                serde_json::json!({}),
                serde_json::json!("0000"),
                serde_json::json!(
                    "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
                ),
            ];
            fn walk(
                v: &mut serde_json::Value,
                key: &str,
                with: &serde_json::Value,
                rng: &mut ChaCha8Rng,
            ) {
                match v {
                    serde_json::Value::Object(m) => {
                        if let Some(x) = m.get_mut(key) {
                            if rng.random_bool(0.7) {
                                *x = with.clone();
                                return;
                            }
                        }
                        for (_, x) in m.iter_mut() {
                            walk(x, key, with, rng);
                        }
                    }
                    serde_json::Value::Array(a) => {
                        for x in a.iter_mut() {
                            walk(x, key, with, rng);
                        }
                    }
                    _ => {}
                }
            }
            let key = keys.choose(rng).unwrap();
            let with = replacements.choose(rng).unwrap();
            walk(&mut v, key, with, rng);
            std::fs::write(path, v.to_string()).unwrap();
        }
        _ => {
            // Bytes flipped, cut, doubled or tokens put in.
            let mut b = orig.to_vec();
            for _ in 0..rng.random_range(1..4) {
                if b.is_empty() {
                    break;
                }
                let at = rng.random_range(0..b.len());
                match rng.random_range(0..4) {
                    0 => b[at] ^= 1 << rng.random_range(0..8),
                    1 => b.truncate(at),
                    2 => {
                        let end = (at + rng.random_range(1..200)).min(b.len());
                        let span = b[at..end].to_vec();
                        b.splice(at..at, span);
                    }
                    _ => {
                        let t = ["\"", "}", "]", ",", "null", "1e400", "\u{0}", "\n"]
                            .choose(rng)
                            .unwrap();
                        b.splice(at..at, t.bytes());
                    }
                }
            }
            std::fs::write(path, b).unwrap();
        }
    }
}

fn restore(f: &Fixture) {
    for (p, b) in &f.files {
        if std::fs::symlink_metadata(p).is_ok_and(|m| m.is_dir()) {
            let _ = std::fs::remove_dir(p);
        }
        let same = std::fs::symlink_metadata(p).is_ok_and(|m| m.is_file())
            && std::fs::read(p).ok().as_deref() == Some(b.as_slice());
        if !same {
            let _ = std::fs::remove_file(p);
            std::fs::write(p, b).unwrap();
        }
    }
}

#[test]
fn mutated_sweep_directories_never_panic_or_hang_and_never_pass_a_changed_result() {
    let cases = count("COLLOC_FUZZ_SWEEP_CASES", 2000);
    let every = count("COLLOC_FUZZ_SWEEP_BINARY_EVERY", 200).max(1);
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let f = fixture(d);
    let dir = SweepDir::new(&f.root);
    let started = Instant::now();
    let mut codes = std::collections::BTreeMap::new();
    let mut binary_codes = std::collections::BTreeMap::new();
    for i in 0..cases {
        let mut rng = ChaCha8Rng::seed_from_u64(0xd1_0000 + i as u64);
        for _ in 0..rng.random_range(1..=3) {
            let (p, orig) = f.files.choose(&mut rng).unwrap();
            mutate(p, orig, &f.files, &mut rng);
        }
        // What differs from the fixture once every mutation is done (a
        // second mutation of a file may give back its bytes).
        let changed: Vec<PathBuf> = f
            .files
            .iter()
            .filter(|(p, orig)| {
                let now = std::fs::symlink_metadata(p)
                    .ok()
                    .filter(|m| m.is_file())
                    .and_then(|_| std::fs::read(p).ok());
                now.as_deref() != Some(orig.as_slice())
            })
            .map(|(p, _)| p.clone())
            .collect();
        let t = Instant::now();
        let r = catch_unwind(AssertUnwindSafe(|| match dir.read_manifest() {
            Err(e) => {
                assert!(!e.to_string().is_empty());
                (2u8, Vec::new())
            }
            Ok(m) => {
                let table = SweepTable::collect(&dir, &m);
                table.csv().expect("the CSV of any table");
                let _ = table.markdown();
                let solved: Vec<String> = table
                    .rows
                    .iter()
                    .filter(|r| r.status.solved())
                    .map(|r| r.id.clone())
                    .collect();
                let code = if solved.len() == m.valid().len() {
                    0
                } else {
                    1
                };
                (code, solved)
            }
        }));
        let (code, solved) =
            r.unwrap_or_else(|_| panic!("case {i}: collect of {changed:?} panicked"));
        assert!(
            t.elapsed() < CASE_LIMIT,
            "case {i}: {changed:?} took {:?}",
            t.elapsed()
        );
        // A variant file whose bytes changed never passes as solved, nor a
        // result whose bytes changed while its record is intact (without
        // the record, only the result's own problem digest ties it; see
        // docs/hostile-input.md). The manifest unchanged, so the ids are
        // the fixture's.
        if !changed.iter().any(|p| p.ends_with("sweep.json")) {
            for id in &solved {
                let record_changed = changed
                    .iter()
                    .any(|p| p.ends_with(format!("records/{id}.json")));
                for p in &changed {
                    let s = p.display().to_string();
                    let theirs = s.ends_with(&format!("variants/{id}.json"))
                        || (!record_changed && s.contains(&format!("runs/{id}/")));
                    assert!(!theirs, "case {i}: {id} solved though {s} was changed");
                }
            }
        }
        *codes.entry(code).or_insert(0) += 1;
        if i % every == 0 {
            let c = binary(&["sweep", "collect", f.root.to_str().unwrap(), "-q"], d);
            *binary_codes.entry(c).or_insert(0) += 1;
        }
        restore(&f);
    }
    // The pristine directory still collects as all solved.
    restore(&f);
    assert_eq!(
        binary(&["sweep", "collect", f.root.to_str().unwrap(), "-q"], d),
        0
    );
    println!(
        "{cases} mutated sweep directories in {:.1} s: collect's exit codes {codes:?}; through the binary {binary_codes:?}",
        started.elapsed().as_secs_f64()
    );
    assert!(codes.len() >= 2, "{codes:?}");
}
