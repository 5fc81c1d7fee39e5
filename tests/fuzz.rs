//! Property test (issue 11): mutated problem files and command lines never
//! panic, never hang, and end in exit code 0, 1, 2 or 130.
//!
//! - In-process, `COLLOC_FUZZ_CASES` cases (default 3000): mutations of the
//!   flagship's JSON text (bytes flipped, spans cut or doubled, tokens and
//!   extreme numbers put in, truncation) and of its parsed values (a value
//!   anywhere replaced by one of another type or an extreme number, a key
//!   removed, an array grown or shrunk), fed to `Problem::from_json`; random
//!   command lines fed to the CLI's parser and, for `run`, to its flag
//!   handling over the flagship; for some files that load, `colloc check`'s
//!   evaluation of the model. All under `catch_unwind`, each case timed.
//! - Through the real binary, `COLLOC_FUZZ_BINARY_CASES` cases (default
//!   40): `check` or a capped `run` (11 nodes, `max_iter 5`) of mutated
//!   files, with a timeout, checking the exit code and that nothing panicked.
//!
//! `COLLOC_FUZZ_CASES=100000 COLLOC_FUZZ_BINARY_CASES=300 cargo test
//! --release --test fuzz -- --nocapture` runs the full count
//! (docs/robustness.md).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::{Duration, Instant};

use clap::Parser;
use colloc::cli::{run_settings, Cli, Command as Cmd};
use colloc::problem::Problem;
use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};

mod common;

fn count(var: &str, default: usize) -> usize {
    std::env::var(var)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

const NUMBERS: &[&str] = &[
    "0",
    "-0",
    "1",
    "-1",
    "0.5",
    "2",
    "3",
    "7",
    "1e-300",
    "1e300",
    "-1e300",
    "1.7e308",
    "5e-324",
    "1e6",
    "-1e6",
    "100000",
    "100001",
    "4294967296",
    "9007199254740993",
    "1e19",
    "18446744073709551615",
    "18446744073709551616",
    "-9223372036854775808",
    "1e400",
    "-1e400",
    "0.000001",
    "3.17",
    "101",
];

const TOKENS: &[&str] = &[
    ",",
    "{",
    "}",
    "[",
    "]",
    "\"",
    ":",
    "null",
    "true",
    "NaN",
    "Infinity",
    "\"\\u0000\"",
    "\u{feff}",
    "\"\\ud800\"",
    "\"x\": 1,",
    "//",
    "\n",
    "\"hip\": [1],",
    "\"tol\": 0,",
];

const STRINGS: &[&str] = &[
    "",
    "hip",
    "knee",
    "ankle",
    "pelvis",
    "thigh",
    "vasti",
    "time",
    "ipopt",
    "static",
    "cg",
    "trapezoidal",
    "hermite-simpson",
    "implicit",
    "explicit",
    "nominal",
    "positive-part",
    "signed",
    "../x",
    "a b",
    "\u{0}",
    "ÿ",
    "mumps",
    "ma27",
    "yes",
];

fn random_number(rng: &mut ChaCha8Rng) -> Value {
    let s = NUMBERS.choose(rng).unwrap();
    serde_json::from_str::<Value>(s).unwrap_or_else(|_| json!(rng.random_range(-1e3..1e3)))
}

fn random_value(rng: &mut ChaCha8Rng) -> Value {
    match rng.random_range(0..9) {
        0..=2 => random_number(rng),
        3 => json!(STRINGS.choose(rng).unwrap()),
        4 => Value::Null,
        5 => json!(rng.random_bool(0.5)),
        6 => json!([]),
        7 => json!({}),
        _ => {
            let n = rng.random_range(0..5);
            Value::Array((0..n).map(|_| random_number(rng)).collect())
        }
    }
}

/// JSON pointers of every value in `v`.
fn pointers(v: &Value, at: &mut String, out: &mut Vec<String>) {
    out.push(at.clone());
    let len = at.len();
    match v {
        Value::Object(o) => {
            for (k, x) in o {
                at.push('/');
                at.push_str(&k.replace('~', "~0").replace('/', "~1"));
                pointers(x, at, out);
                at.truncate(len);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                at.push_str(&format!("/{i}"));
                pointers(x, at, out);
                at.truncate(len);
            }
        }
        _ => {}
    }
}

/// One mutation of the parsed flagship (1 to 3 changes).
fn mutate_value(base: &Value, all: &[String], rng: &mut ChaCha8Rng) -> String {
    let mut v = base.clone();
    for _ in 0..rng.random_range(1..=3) {
        let p = all.choose(rng).unwrap();
        if p.is_empty() {
            continue;
        }
        let (parent, key) = p.rsplit_once('/').unwrap();
        let key = key.replace("~1", "/").replace("~0", "~");
        let Some(target) = v.pointer_mut(parent) else {
            continue;
        };
        match (rng.random_range(0..6), target) {
            (0, Value::Object(o)) => {
                o.remove(&key);
            }
            (1, Value::Array(a)) if !a.is_empty() => {
                a.pop();
            }
            (2, Value::Array(a)) if !a.is_empty() => {
                let x = a[rng.random_range(0..a.len())].clone();
                a.push(x);
            }
            (3, Value::Object(o)) => {
                o.insert(STRINGS.choose(rng).unwrap().to_string(), random_value(rng));
            }
            (_, t) => {
                if let Some(x) = match t {
                    Value::Object(o) => o.get_mut(&key),
                    Value::Array(a) => key.parse::<usize>().ok().and_then(|i| a.get_mut(i)),
                    _ => None,
                } {
                    *x = random_value(rng);
                }
            }
        }
    }
    serde_json::to_string_pretty(&v).unwrap()
}

/// One mutation of the flagship's text.
fn mutate_text(base: &str, rng: &mut ChaCha8Rng) -> String {
    let mut b = base.as_bytes().to_vec();
    for _ in 0..rng.random_range(1..=2) {
        if b.is_empty() {
            break;
        }
        let i = rng.random_range(0..b.len());
        match rng.random_range(0..7) {
            0 => b[i] = rng.random_range(0..=255u8),
            1 => {
                let j = (i + rng.random_range(1..60)).min(b.len());
                b.drain(i..j);
            }
            2 => {
                let j = (i + rng.random_range(1..60)).min(b.len());
                let span = b[i..j].to_vec();
                b.splice(i..i, span);
            }
            3 => {
                let t = TOKENS.choose(rng).unwrap().as_bytes().to_vec();
                b.splice(i..i, t);
            }
            4 => {
                // The number that starts at or after i, replaced.
                if let Some(s) = b[i..].iter().position(|c| c.is_ascii_digit()) {
                    let s = i + s;
                    let e = s + b[s..]
                        .iter()
                        .position(|c| !(c.is_ascii_digit() || b".eE+-".contains(c)))
                        .unwrap_or(b.len() - s);
                    let n = NUMBERS.choose(rng).unwrap().as_bytes().to_vec();
                    b.splice(s..e, n);
                }
            }
            5 => b.truncate(i),
            _ => {
                // A key repeated: the text of one `"key": value` line doubled.
                let start = b[..i]
                    .iter()
                    .rposition(|&c| c == b'\n')
                    .map_or(0, |p| p + 1);
                let end = i + b[i..]
                    .iter()
                    .position(|&c| c == b'\n')
                    .unwrap_or(b.len() - i);
                let line = b[start..end].to_vec();
                let mut ins = line.clone();
                if !line.ends_with(b",") {
                    ins.push(b',');
                }
                ins.push(b'\n');
                b.splice(start..start, ins);
            }
        }
    }
    String::from_utf8_lossy(&b).into_owned()
}

const IPOPT_NAMES: &[&str] = &[
    "tol",
    "max_iter",
    "print_level",
    "mu_strategy",
    "output_file",
    "option_file_name",
    "linear_solver",
    "acceptable_tol",
    "resto.tol",
    "max_cpu_time",
    "bogus",
    "",
    "=",
    "hessian_approximation",
    "nlp_scaling_method",
    "bound_push",
];
const IPOPT_VALUES: &[&str] = &[
    "1e-8",
    "0",
    "-1",
    "NaN",
    "inf",
    "-inf",
    "1e400",
    "3",
    "3.5",
    "2147483648",
    "adaptive",
    "",
    "x=y",
    "ipopt.out",
    "../in.json",
    "/etc/passwd",
    "mumps",
    "ma27",
    "limited-memory",
];

/// A random command line.
fn command_line(rng: &mut ChaCha8Rng, problem: &str) -> Vec<String> {
    let sub = *[
        "run", "run", "run", "check", "simulate", "compare", "bench", "plot", "",
    ]
    .choose(rng)
    .unwrap();
    let mut a = vec!["colloc".to_string(), sub.to_string()];
    if rng.random_bool(0.9) {
        a.push(problem.to_string());
    }
    for _ in 0..rng.random_range(0..6) {
        let num = NUMBERS.choose(rng).unwrap().to_string();
        let flag: Vec<String> = match rng.random_range(0..12) {
            0 => vec!["--solver".into(), STRINGS.choose(rng).unwrap().to_string()],
            1 => vec!["--scheme".into(), STRINGS.choose(rng).unwrap().to_string()],
            2 | 3 => vec!["--nodes".into(), num],
            4 | 5 => vec![
                "--ipopt".into(),
                format!(
                    "{}={}",
                    IPOPT_NAMES.choose(rng).unwrap(),
                    IPOPT_VALUES.choose(rng).unwrap()
                ),
            ],
            6 => vec!["-q".into()],
            7 => vec!["--out".into(), STRINGS.choose(rng).unwrap().to_string()],
            8 => vec!["--stimulation".into(), num],
            9 => vec![
                "--mesh".into(),
                format!("{num},{}", NUMBERS.choose(rng).unwrap()),
            ],
            10 => vec!["--repeats".into(), num],
            _ => vec![TOKENS.choose(rng).unwrap().to_string()],
        };
        a.extend(flag);
    }
    a
}

#[test]
fn mutated_problem_files_and_command_lines_never_panic() {
    let cases = count("COLLOC_FUZZ_CASES", 3000);
    let text = std::fs::read_to_string(common::flagship_path()).unwrap();
    let base: Value = serde_json::from_str(&text).unwrap();
    let mut all = Vec::new();
    pointers(&base, &mut String::new(), &mut all);
    let flagship = Problem::from_json(&text).unwrap();
    let problem_path = common::flagship_path();
    let problem_path = problem_path.to_str().unwrap();
    let started = Instant::now();
    let (mut loaded, mut refused, mut evaluated, mut cli_ok, mut cli_refused) = (0, 0, 0, 0, 0);
    let mut slowest = (Duration::ZERO, String::new());
    // Panics are failures here; keep their messages out of the output.
    std::panic::set_hook(Box::new(|_| {}));
    for i in 0..cases {
        let mut rng = ChaCha8Rng::seed_from_u64(0x11_0000 + i as u64);
        let t0 = Instant::now();
        let (what, outcome) = match i % 3 {
            0 => {
                let doc = mutate_text(&text, &mut rng);
                let r = catch_unwind(AssertUnwindSafe(|| Problem::from_json(&doc)));
                ("text", r.map(|r| r.ok()))
            }
            1 => {
                let doc = mutate_value(&base, &all, &mut rng);
                let r = catch_unwind(AssertUnwindSafe(|| Problem::from_json(&doc)));
                ("value", r.map(|r| r.ok()))
            }
            _ => {
                let argv = command_line(&mut rng, problem_path);
                let r = catch_unwind(AssertUnwindSafe(|| match Cli::try_parse_from(&argv) {
                    Ok(Cli {
                        command: Cmd::Run { flags, .. },
                    }) => run_settings(&flagship, &flags).is_ok(),
                    Ok(_) => true,
                    Err(_) => false,
                }));
                match r {
                    Ok(true) => cli_ok += 1,
                    Ok(false) => cli_refused += 1,
                    Err(_) => {
                        let _ = std::panic::take_hook();
                        panic!("case {i}: the CLI panicked on {argv:?}");
                    }
                }
                ("cli", Ok(None))
            }
        };
        match outcome {
            Err(_) => {
                let _ = std::panic::take_hook();
                panic!(
                    "case {i} ({what}): Problem::from_json panicked (seed {})",
                    0x11_0000 + i
                );
            }
            Ok(Some(p)) => {
                loaded += 1;
                // The model evaluation of `colloc check`, on small grids.
                if p.grid.nodes <= 201 && rng.random_bool(0.3) {
                    let r = catch_unwind(AssertUnwindSafe(|| {
                        colloc::run::check_evaluations(&p).is_ok()
                    }));
                    if r.is_err() {
                        let _ = std::panic::take_hook();
                        panic!("case {i} ({what}): check_evaluations panicked");
                    }
                    evaluated += 1;
                }
            }
            Ok(None) if what != "cli" => refused += 1,
            Ok(None) => {}
        }
        let dt = t0.elapsed();
        if dt > slowest.0 {
            slowest = (dt, format!("case {i} ({what})"));
        }
        assert!(
            dt < Duration::from_secs(20),
            "case {i} ({what}) took {dt:?}: a hang"
        );
    }
    let _ = std::panic::take_hook();
    println!(
        "{cases} cases in {:.1} s: files {loaded} loaded ({evaluated} evaluated), {refused} refused; command lines {cli_ok} accepted, {cli_refused} refused; slowest {:?} ({})",
        started.elapsed().as_secs_f64(),
        slowest.0,
        slowest.1
    );
    assert!(loaded > 0 && refused > 0 && cli_ok > 0 && cli_refused > 0);
}

#[test]
fn mutated_problem_files_through_the_binary_exit_0_1_2_only() {
    let cases = count("COLLOC_FUZZ_BINARY_CASES", 40);
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let text = std::fs::read_to_string(common::flagship_path()).unwrap();
    let base: Value = serde_json::from_str(&text).unwrap();
    let mut all = Vec::new();
    pointers(&base, &mut String::new(), &mut all);
    let started = Instant::now();
    let mut codes = std::collections::BTreeMap::new();
    for i in 0..cases {
        let mut rng = ChaCha8Rng::seed_from_u64(0x22_0000 + i as u64);
        let doc = if rng.random_bool(0.5) {
            mutate_value(&base, &all, &mut rng)
        } else {
            mutate_text(&text, &mut rng)
        };
        let f = d.join(format!("m{i}.json"));
        std::fs::write(&f, &doc).unwrap();
        let fs = f.to_str().unwrap().to_string();
        let out = d.join(format!("o{i}"));
        let os = out.to_str().unwrap().to_string();
        let args: Vec<&str> = if i % 2 == 0 {
            vec!["check", &fs]
        } else {
            vec![
                "run",
                &fs,
                "-q",
                "--nodes",
                "11",
                "--ipopt",
                "max_iter=5",
                "--out",
                &os,
            ]
        };
        let (code, err) = common::cli::colloc_within(&args, d, Duration::from_secs(180));
        assert!(
            !err.contains("panicked"),
            "case {i}: {args:?} panicked: {err}"
        );
        assert!(
            matches!(code, Some(0 | 1 | 2 | 130)),
            "case {i}: {args:?} exited {code:?}: {err}"
        );
        if code == Some(2) {
            assert!(err.starts_with("error: "), "case {i}: {err}");
        }
        *codes.entry(code.unwrap()).or_insert(0) += 1;
        let _ = std::fs::remove_dir_all(&out);
    }
    println!(
        "{cases} mutated files through the binary in {:.1} s: exit codes {codes:?}",
        started.elapsed().as_secs_f64()
    );
}
