//! A sweep's directory: the base problem as given, one complete problem file
//! per variant (each reproducible alone with `colloc run`), the manifest
//! that ties them to the swept values, and the runs.
//!
//! ```text
//! DIR/sweep.json            manifest: base problem, parameters, variants
//! DIR/problem.json          the base problem file, byte for byte
//! DIR/variants/0000.json    complete problem files, one per variant
//! DIR/runs/0000/            `colloc run` outputs (solution.json, ...)
//! DIR/records/0000.json     how the sweep ran it (warm start, wall time)
//! DIR/logs/0000.log         its console output
//! DIR/sweep.csv, sweep.md   the table (`colloc sweep collect DIR`)
//! DIR/figures/              objective parts and findings against each parameter
//! DIR/slurm/                job-array script and task logs (`--slurm`)
//! ```

use std::fs::File;
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::spec::{Spec, Variant};
use crate::output::write_file_atomically;
use crate::problem::{read_text_limited, Problem, MAX_PROBLEM_BYTES};

/// The manifest's format tag.
pub const FORMAT: &str = "colloc-sweep/1";

/// `DIR/sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    /// The base problem file as the user named it (for the record).
    pub problem: String,
    #[serde(flatten)]
    pub spec: Spec,
    pub variants: Vec<Entry>,
}

/// One variant and, if its problem file is invalid, why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    #[serde(flatten)]
    pub variant: Variant,
    /// The validation error (JSON path and message), as `check` gives it.
    pub invalid: Option<String>,
}

/// The paths inside a sweep directory.
#[derive(Debug, Clone)]
pub struct SweepDir {
    pub root: PathBuf,
}

impl SweepDir {
    /// The directory, as an absolute path (the records' commands and the
    /// Slurm script work from anywhere).
    pub fn new(root: &Path) -> SweepDir {
        SweepDir {
            root: std::path::absolute(root).unwrap_or_else(|_| root.to_path_buf()),
        }
    }
    pub fn manifest(&self) -> PathBuf {
        self.root.join("sweep.json")
    }
    pub fn base_problem(&self) -> PathBuf {
        self.root.join("problem.json")
    }
    pub fn variant_file(&self, id: &str) -> PathBuf {
        self.root.join("variants").join(format!("{id}.json"))
    }
    pub fn run_dir(&self, id: &str) -> PathBuf {
        self.root.join("runs").join(id)
    }
    pub fn solution(&self, id: &str) -> PathBuf {
        self.run_dir(id).join("solution.json")
    }
    pub fn record(&self, id: &str) -> PathBuf {
        self.root.join("records").join(format!("{id}.json"))
    }
    pub fn log(&self, id: &str) -> PathBuf {
        self.root.join("logs").join(format!("{id}.log"))
    }
    pub fn table_csv(&self) -> PathBuf {
        self.root.join("sweep.csv")
    }
    pub fn table_md(&self) -> PathBuf {
        self.root.join("sweep.md")
    }
    pub fn figures(&self) -> PathBuf {
        self.root.join("figures")
    }
    pub fn slurm(&self) -> PathBuf {
        self.root.join("slurm")
    }

    /// Reads the manifest of an existing sweep.
    pub fn read_manifest(&self) -> Result<Manifest, String> {
        let f = self.manifest();
        let text = read_text_limited(&f, 256 << 20, "sweep manifest")
            .map_err(|e| format!("{}: {e}", f.display()))?;
        let m: Manifest = serde_json::from_str(&text).map_err(|e| {
            format!(
                "{}: not a sweep manifest ({e}); is {} a `colloc sweep` directory?",
                f.display(),
                self.root.display()
            )
        })?;
        if m.format != FORMAT {
            return Err(format!(
                "{}: format `{}`, expected `{FORMAT}`",
                f.display(),
                m.format
            ));
        }
        let n = m.spec.parameters.len();
        if let Some((k, e)) = m.variants.iter().enumerate().find(|(_, e)| {
            e.variant.values.len() != n
                || e.variant.position.len() != n
                || e.variant.id.is_empty()
                || e.variant.id.contains(['/', '\\'])
        }) {
            return Err(format!(
                "{}: variants[{k}] (id `{}`) does not fit the {n} parameters; the manifest was edited?",
                f.display(),
                e.variant.id
            ));
        }
        Ok(m)
    }
}

impl Manifest {
    /// The valid variants, in sweep order.
    pub fn valid(&self) -> Vec<&Variant> {
        self.variants
            .iter()
            .filter(|e| e.invalid.is_none())
            .map(|e| &e.variant)
            .collect()
    }

    /// `path=value, ...` of a variant, for messages.
    pub fn describe(&self, v: &Variant) -> String {
        self.spec
            .parameters
            .iter()
            .zip(&v.values)
            .map(|(p, x)| format!("{}={}", p.path, x))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Locks the sweep directory for this process (`DIR/.lock`, flock): a
/// second local sweep into it is refused while the first runs.
pub fn lock(dir: &SweepDir) -> Result<File, String> {
    let path = dir.root.join(".lock");
    let f = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    // SAFETY: flock on a descriptor we own.
    let r = unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    if r != 0 {
        return Err(format!(
            "another colloc sweep is running in {}; wait for it (or stop it) and run again to resume",
            dir.root.display()
        ));
    }
    Ok(f)
}

/// Makes the problem file of every variant, checks each as `colloc check`
/// does, and writes the sweep directory (or checks that an existing one
/// holds the same sweep, to resume it). Returns the manifest.
pub fn prepare(problem: &Path, spec: Spec, dir: &SweepDir) -> Result<Manifest, String> {
    let shown = problem.display();
    if let (Ok(p), Ok(d)) = (problem.canonicalize(), dir.root.canonicalize()) {
        if p.starts_with(&d) {
            return Err(format!(
                "{shown} is inside the sweep directory {}; give the problem file from outside it",
                dir.root.display()
            ));
        }
    }
    let text = read_text_limited(problem, MAX_PROBLEM_BYTES, "problem file")
        .map_err(|e| format!("{shown}: {e}"))?;
    Problem::from_json(&text).map_err(|e| format!("{shown}: {e}"))?;
    let mut base: Value = serde_json::from_str(text.trim_start_matches('\u{feff}'))
        .map_err(|e| format!("{shown}: {e}"))?;
    absolute_warm_start(&mut base, problem)?;
    let paths: Vec<_> = spec
        .parameters
        .iter()
        .map(|p| p.json_path().canonical(&base))
        .collect();
    for i in 0..paths.len() {
        for j in 0..i {
            if paths[i].overlaps(&paths[j]) {
                return Err(format!(
                    "--set {} and --set {} set the same value of the problem ({} and {})",
                    spec.parameters[j].path, spec.parameters[i].path, paths[j], paths[i]
                ));
            }
        }
    }
    let mut entries = Vec::new();
    let mut texts = Vec::new();
    for v in spec.variants() {
        let mut value = base.clone();
        let mut invalid = None;
        for (p, x) in spec.parameters.iter().zip(&v.values) {
            if let Err(e) = p.json_path().set(&mut value, x.clone()) {
                invalid = Some(e);
                break;
            }
        }
        let text = serde_json::to_string_pretty(&value).expect("a Value serializes") + "\n";
        if invalid.is_none() {
            invalid = Problem::from_json(&text).err().map(|e| e.to_string());
        }
        texts.push(text);
        entries.push(Entry {
            variant: v,
            invalid,
        });
    }
    if let Some(e) = entries.iter().find_map(|e| e.invalid.as_ref()) {
        if entries.iter().all(|e| e.invalid.is_some()) {
            return Err(format!("no variant of the sweep is a valid problem: {e}"));
        }
    }
    let manifest = Manifest {
        format: FORMAT.into(),
        problem: problem.display().to_string(),
        spec,
        variants: entries,
    };
    write_dir(dir, &manifest, &text, &texts)?;
    Ok(manifest)
}

/// A relative `solver.warm_start` is relative to the problem file; the
/// variants live elsewhere, so it becomes absolute.
fn absolute_warm_start(base: &mut Value, problem: &Path) -> Result<(), String> {
    let Some(Value::String(f)) = base.pointer("/solver/warm_start").cloned() else {
        return Ok(());
    };
    if Path::new(&f).is_absolute() {
        return Ok(());
    }
    let dir = problem.parent().unwrap_or(Path::new("."));
    let abs = std::path::absolute(dir.join(&f))
        .map_err(|e| format!("{}: solver.warm_start: {e}", problem.display()))?;
    base["solver"]["warm_start"] = Value::String(abs.display().to_string());
    Ok(())
}

fn write_dir(dir: &SweepDir, m: &Manifest, base: &str, texts: &[String]) -> Result<(), String> {
    let io = |p: &Path, e: std::io::Error| format!("{}: {e}", p.display());
    let occupied = std::fs::read_dir(&dir.root)
        .map(|mut d| d.next().is_some())
        .unwrap_or(false);
    if occupied && !dir.manifest().exists() {
        return Err(format!(
            "{} exists and is not a sweep directory (no sweep.json); give a new or empty --out",
            dir.root.display()
        ));
    }
    if dir.manifest().exists() {
        let old = dir.read_manifest()?;
        let old_base = std::fs::read_to_string(dir.base_problem()).unwrap_or_default();
        if old.spec != m.spec || old_base != base {
            return Err(format!(
                "{} holds another sweep ({}); give a new --out, or the same problem and --set to resume it",
                dir.root.display(),
                if old_base != base {
                    "of another problem file"
                } else {
                    "of other parameters"
                }
            ));
        }
    }
    for sub in ["variants", "runs", "records", "logs"] {
        let p = dir.root.join(sub);
        std::fs::create_dir_all(&p).map_err(|e| io(&p, e))?;
    }
    write_if_changed(&dir.base_problem(), base.as_bytes())?;
    for (e, text) in m.variants.iter().zip(texts) {
        write_if_changed(&dir.variant_file(&e.variant.id), text.as_bytes())?;
    }
    let json = serde_json::to_string_pretty(m).expect("the manifest serializes") + "\n";
    write_if_changed(&dir.manifest(), json.as_bytes())
}

/// Writes a file atomically unless it already holds these bytes (a resumed
/// sweep leaves its files, and their times, alone).
fn write_if_changed(path: &Path, bytes: &[u8]) -> Result<(), String> {
    if std::fs::read(path).ok().as_deref() == Some(bytes) {
        return Ok(());
    }
    write_file_atomically(path, bytes).map_err(|e| format!("{}: {e}", path.display()))
}
