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

use super::path::JsonPath;
use super::spec::{Spec, Variant};
use crate::output::{read_regular, write_file_atomically, KindError};
use crate::problem::{read_text_limited, Problem, ProblemError, MAX_PROBLEM_BYTES};

/// Largest manifest read, bytes (100 000 variants of a few parameters take
/// about 30 MB).
pub const MAX_MANIFEST_BYTES: u64 = 256 << 20;

/// The manifest's format tag.
pub const FORMAT: &str = "colloc-sweep/1";

/// Why a sweep directory cannot be planned, read or written; each names
/// the file or the flag.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// A file or directory colloc would write into is of the wrong kind.
    #[error(transparent)]
    Layout(#[from] KindError),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// A file that cannot be read (the reader's message).
    #[error("{}: {reason}", file.display())]
    Read {
        file: PathBuf,
        reason: crate::problem::ReadTextError,
    },
    #[error("{}: not a sweep manifest ({source}); is {} a `colloc sweep` directory?", file.display(), root.display())]
    NotAManifest {
        file: PathBuf,
        root: PathBuf,
        source: serde_json::Error,
    },
    #[error("{}: format `{format}`, expected `{FORMAT}`", file.display())]
    Format { file: PathBuf, format: String },
    #[error("{}: parameters[{i}].path `{path}` is not a JSON path of a problem file; the manifest was edited?", file.display())]
    ManifestPath {
        file: PathBuf,
        i: usize,
        path: String,
    },
    #[error("{}: {n} variants; expected at most {}; the manifest was edited?", file.display(), super::spec::MAX_VARIANTS)]
    ManifestSize { file: PathBuf, n: usize },
    #[error("{}: variants[{k}] (id `{id}`) does not fit the {n} parameters; the manifest was edited?", file.display())]
    ManifestVariant {
        file: PathBuf,
        k: usize,
        id: String,
        n: usize,
    },
    #[error("another colloc sweep is running in {}; wait for it (or stop it) and run again to resume", .0.display())]
    Locked(PathBuf),
    #[error("{} is inside the sweep directory {}; give the problem file from outside it", problem.display(), root.display())]
    InsideSweep { problem: PathBuf, root: PathBuf },
    #[error("{}: {source}", file.display())]
    Problem { file: PathBuf, source: ProblemError },
    #[error("{}: {source}", file.display())]
    Json {
        file: PathBuf,
        source: serde_json::Error,
    },
    #[error("{}: solver.warm_start: {source}", file.display())]
    WarmStart {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("--set {first} and --set {second} set the same value of the problem ({first_canonical} and {second_canonical})")]
    Overlap {
        first: String,
        second: String,
        first_canonical: JsonPath,
        second_canonical: JsonPath,
    },
    #[error("no variant of the sweep is a valid problem: {0}")]
    NoValidVariant(String),
    #[error("{} exists and is not a sweep directory (no sweep.json); give a new or empty --out", .0.display())]
    NotASweep(PathBuf),
    #[error("{} holds another sweep ({}); give a new --out, or the same problem and --set to resume it", root.display(), if *other_problem { "of another problem file" } else { "of other parameters" })]
    AnotherSweep { root: PathBuf, other_problem: bool },
}

/// `path: error` of an I/O failure.
fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> PlanError + '_ {
    move |source| PlanError::Io {
        path: path.to_path_buf(),
        source,
    }
}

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
    /// SHA-256 of the variant's problem file (`variants/ID.json`): a run's
    /// result counts only if its record names this digest (`verify`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sha256: Option<String>,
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
    /// The copy of a variant's interrupted result that its resumed run
    /// starts from (kept, so that the record's command reproduces it).
    pub fn resume(&self, id: &str) -> PathBuf {
        self.root.join("resume").join(format!("{id}.json"))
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

    /// Checks that the directories colloc writes into inside the sweep
    /// directory are real directories (a symbolic link, e.g. `figures`
    /// pointing elsewhere, would lead the writes outside), and that the
    /// files it replaces there are regular files.
    pub fn check_layout(&self) -> Result<(), KindError> {
        for sub in [
            "variants", "runs", "records", "logs", "figures", "slurm", "resume",
        ] {
            crate::output::check_owned_dir(&self.root.join(sub))?;
        }
        crate::output::check_owned_dir(&self.slurm().join("logs"))?;
        for f in [
            self.manifest(),
            self.base_problem(),
            self.table_csv(),
            self.table_md(),
            self.root.join(".lock"),
            self.slurm().join("sweep.sbatch"),
            self.slurm().join("jobs"),
        ] {
            crate::output::check_output_file(&f)?;
        }
        Ok(())
    }

    /// Reads the manifest of an existing sweep.
    pub fn read_manifest(&self) -> Result<Manifest, PlanError> {
        let f = self.manifest();
        self.check_layout()?;
        let text =
            read_text_limited(&f, MAX_MANIFEST_BYTES, "sweep manifest").map_err(|reason| {
                PlanError::Read {
                    file: f.clone(),
                    reason,
                }
            })?;
        let m: Manifest =
            serde_json::from_str(&text).map_err(|source| PlanError::NotAManifest {
                file: f.clone(),
                root: self.root.clone(),
                source,
            })?;
        if m.format != FORMAT {
            return Err(PlanError::Format {
                file: f,
                format: m.format,
            });
        }
        let n = m.spec.parameters.len();
        if let Some((i, p)) = m
            .spec
            .parameters
            .iter()
            .enumerate()
            .find(|(_, p)| p.path.parse::<JsonPath>().is_err())
        {
            return Err(PlanError::ManifestPath {
                file: f,
                i,
                path: p.path.clone(),
            });
        }
        if m.variants.len() > super::spec::MAX_VARIANTS {
            return Err(PlanError::ManifestSize {
                file: f,
                n: m.variants.len(),
            });
        }
        // An id names files and directories (`runs/ID`): digits only, as
        // the plan writes them (no `..`, no `/`).
        if let Some((k, e)) = m.variants.iter().enumerate().find(|(_, e)| {
            e.variant.values.len() != n
                || e.variant.position.len() != n
                || e.variant.id.is_empty()
                || e.variant.id.len() > 12
                || !e.variant.id.bytes().all(|b| b.is_ascii_digit())
        }) {
            return Err(PlanError::ManifestVariant {
                file: f,
                k,
                id: e.variant.id.clone(),
                n,
            });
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

/// The sweep directory `out` is a run directory of (`DIR/runs/ID` where
/// `DIR/sweep.json` exists), if any.
pub fn sweep_of_run_dir(out: &Path) -> Option<PathBuf> {
    let out = std::path::absolute(out).ok()?;
    let runs = out.parent()?;
    if runs.file_name()? != "runs" {
        return None;
    }
    let root = runs.parent()?;
    root.join("sweep.json").exists().then(|| root.to_path_buf())
}

/// Locks the sweep directory for this process (`DIR/.lock`, flock): a
/// second local sweep into it is refused while the first runs.
pub fn lock(dir: &SweepDir) -> Result<File, PlanError> {
    let path = dir.root.join(".lock");
    let f = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(io_error(&path))?;
    // SAFETY: flock on a descriptor we own.
    let r = unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    if r != 0 {
        return Err(PlanError::Locked(dir.root.clone()));
    }
    Ok(f)
}

/// Makes the problem file of every variant, checks each as `colloc check`
/// does, and writes the sweep directory (or checks that an existing one
/// holds the same sweep, to resume it). Returns the manifest.
pub fn prepare(problem: &Path, spec: Spec, dir: &SweepDir) -> Result<Manifest, PlanError> {
    let (text, base) = read_base(problem, dir)?;
    check_overlaps(&spec, &base)?;
    let variants = spec.variants();
    let checked = check_variants(&base, &spec, &variants);
    let entries = check_warm_starts(dir, &variants, checked);
    if let Some(e) = entries.iter().find_map(|e| e.invalid.as_ref()) {
        if entries.iter().all(|e| e.invalid.is_some()) {
            return Err(PlanError::NoValidVariant(e.clone()));
        }
    }
    let mut manifest = Manifest {
        format: FORMAT.into(),
        problem: problem.display().to_string(),
        spec: spec.clone(),
        variants: entries,
    };
    // The files are written, and their digests taken, in one pass.
    write_dir(dir, &mut manifest, &text, &|k| {
        pretty(&variant_value(&base, &spec, &variants[k]).0)
    })?;
    Ok(manifest)
}

/// The base problem file, from outside the sweep directory and valid: its
/// text and its JSON, with a relative `solver.warm_start` made absolute.
fn read_base(problem: &Path, dir: &SweepDir) -> Result<(String, Value), PlanError> {
    if let (Ok(p), Ok(d)) = (problem.canonicalize(), dir.root.canonicalize()) {
        if p.starts_with(&d) {
            return Err(PlanError::InsideSweep {
                problem: problem.to_path_buf(),
                root: dir.root.clone(),
            });
        }
    }
    let file = || problem.to_path_buf();
    let text = read_text_limited(problem, MAX_PROBLEM_BYTES, "problem file").map_err(|reason| {
        PlanError::Read {
            file: file(),
            reason,
        }
    })?;
    Problem::from_json(&text).map_err(|source| PlanError::Problem {
        file: file(),
        source,
    })?;
    let mut base: Value =
        serde_json::from_str(text.trim_start_matches('\u{feff}')).map_err(|source| {
            PlanError::Json {
                file: file(),
                source,
            }
        })?;
    absolute_warm_start(&mut base, problem)?;
    Ok((text, base))
}

/// Refuses two parameters that set the same value of the problem (a path
/// by name and the same by index, or one inside the other).
fn check_overlaps(spec: &Spec, base: &Value) -> Result<(), PlanError> {
    let paths: Vec<_> = spec
        .parameters
        .iter()
        .map(|p| p.json_path().canonical(base))
        .collect();
    for i in 0..paths.len() {
        for j in 0..i {
            if paths[i].overlaps(&paths[j]) {
                return Err(PlanError::Overlap {
                    first: spec.parameters[j].path.clone(),
                    second: spec.parameters[i].path.clone(),
                    first_canonical: paths[j].clone(),
                    second_canonical: paths[i].clone(),
                });
            }
        }
    }
    Ok(())
}

/// A variant's problem file: the base with the variant's values set, and
/// the error of the first value that does not fit, if one does not.
fn variant_value(base: &Value, spec: &Spec, v: &Variant) -> (Value, Option<String>) {
    let mut value = base.clone();
    for (p, x) in spec.parameters.iter().zip(&v.values) {
        if let Err(e) = p.json_path().set(&mut value, x.clone()) {
            return (value, Some(e.to_string()));
        }
    }
    (value, None)
}

/// A problem file's text as the variants' files hold it.
fn pretty(value: &Value) -> String {
    serde_json::to_string_pretty(value).expect("a Value serializes") + "\n"
}

/// Each variant checked as `check` does, on every core, from compact text
/// (faster to make and read; an invalid variant is checked again from its
/// file's text, for the line and column of the message): its error, if
/// invalid, and its `solver.warm_start`, if valid and it has one. Only the
/// errors are kept: the files are made again to be written rather than
/// held (a gigabyte for 100 000 flagship variants).
fn check_variants(
    base: &Value,
    spec: &Spec,
    variants: &[Variant],
) -> Vec<(Option<String>, Option<String>)> {
    par_map(variants.len(), |k| {
        let (value, mut invalid) = variant_value(base, spec, &variants[k]);
        if invalid.is_none() {
            let compact = serde_json::to_string(&value).expect("a Value serializes");
            if Problem::from_json(&compact).is_err() {
                invalid = Problem::from_json(&pretty(&value))
                    .err()
                    .map(|e| e.to_string());
            }
        }
        let warm = match value.pointer("/solver/warm_start") {
            Some(Value::String(f)) if invalid.is_none() => Some(f.clone()),
            _ => None,
        };
        (invalid, warm)
    })
}

/// The manifest's entries: each distinct warm start read once (the run
/// would refuse it, exit 2, after the sweep started; the plan says so
/// first), its error that of every variant that names it.
fn check_warm_starts(
    dir: &SweepDir,
    variants: &[Variant],
    checked: Vec<(Option<String>, Option<String>)>,
) -> Vec<Entry> {
    let mut warm_checked: std::collections::HashMap<String, Option<String>> = Default::default();
    let mut entries = Vec::with_capacity(variants.len());
    for (v, (mut invalid, warm)) in variants.iter().zip(checked) {
        if let Some(f) = warm {
            invalid = warm_checked
                .entry(f.clone())
                .or_insert_with(|| {
                    // Relative: to the variant's file, as `colloc run` reads it.
                    let file = dir.root.join("variants").join(&f);
                    crate::report::compare::read_solution(&file)
                        .err()
                        .map(|e| format!("solver.warm_start: {e}"))
                })
                .clone();
        }
        entries.push(Entry {
            variant: v.clone(),
            sha256: None,
            invalid,
        });
    }
    entries
}

/// `f(0), ..., f(n - 1)` on every core, in order.
pub fn par_map<T: Send>(n: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let threads = std::thread::available_parallelism()
        .map(|t| t.get())
        .unwrap_or(1)
        .clamp(1, 16)
        .min(n.max(1));
    if threads <= 1 || n < 64 {
        return (0..n).map(f).collect();
    }
    let chunk = n.div_ceil(threads);
    let f = &f;
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                s.spawn(move || {
                    (t * chunk..((t + 1) * chunk).min(n))
                        .map(f)
                        .collect::<Vec<T>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    })
}

/// A relative `solver.warm_start` is relative to the problem file; the
/// variants live elsewhere, so it becomes absolute.
fn absolute_warm_start(base: &mut Value, problem: &Path) -> Result<(), PlanError> {
    let Some(Value::String(f)) = base.pointer("/solver/warm_start").cloned() else {
        return Ok(());
    };
    if Path::new(&f).is_absolute() {
        return Ok(());
    }
    let dir = problem.parent().unwrap_or(Path::new("."));
    let abs = std::path::absolute(dir.join(&f)).map_err(|source| PlanError::WarmStart {
        file: problem.to_path_buf(),
        source,
    })?;
    base["solver"]["warm_start"] = Value::String(abs.display().to_string());
    Ok(())
}

/// Writes the sweep directory: the base problem, every variant's file
/// (their digests go into `m`), then the manifest.
fn write_dir(
    dir: &SweepDir,
    m: &mut Manifest,
    base: &str,
    text_of: &(dyn Fn(usize) -> String + Sync),
) -> Result<(), PlanError> {
    dir.check_layout()?;
    let occupied = std::fs::read_dir(&dir.root)
        .map(|mut d| d.next().is_some())
        .unwrap_or(false);
    if occupied && !dir.manifest().exists() {
        return Err(PlanError::NotASweep(dir.root.clone()));
    }
    if dir.manifest().exists() {
        let old = dir.read_manifest()?;
        let old_base = read_text_limited(&dir.base_problem(), MAX_PROBLEM_BYTES, "base problem")
            .unwrap_or_default();
        if old.spec != m.spec || old_base != base {
            return Err(PlanError::AnotherSweep {
                root: dir.root.clone(),
                other_problem: old_base != base,
            });
        }
    }
    for sub in ["variants", "runs", "records", "logs"] {
        let p = dir.root.join(sub);
        std::fs::create_dir_all(&p).map_err(io_error(&p))?;
    }
    write_if_changed(&dir.base_problem(), base.as_bytes(), true)?;
    // The variants' files unsynced, on every core, then one flush of the
    // file system before the manifest (written last, synced) names them: a
    // power loss leaves no manifest over missing variants. (An fsync per
    // file made 20 000 variants take minutes.)
    let written = par_map(m.variants.len(), |k| {
        let path = dir.variant_file(&m.variants[k].variant.id);
        let text = text_of(k);
        write_if_changed(&path, text.as_bytes(), false)
            .map(|_| crate::output::digest::sha256_hex(text.as_bytes()))
    });
    for (e, digest) in m.variants.iter_mut().zip(written) {
        e.sha256 = Some(digest?);
    }
    crate::output::sync_filesystem(&dir.root).map_err(io_error(&dir.root))?;
    let json = serde_json::to_string(m).expect("the manifest serializes") + "\n";
    write_if_changed(&dir.manifest(), json.as_bytes(), true)
}

/// Writes a file atomically unless it already holds these bytes (a resumed
/// sweep leaves its files, and their times, alone); `sync`: fsynced.
fn write_if_changed(path: &Path, bytes: &[u8], sync: bool) -> Result<(), PlanError> {
    // (A FIFO or device there is not read: write_file_atomically refuses it.)
    let limit = bytes.len() as u64;
    if read_regular(path, limit, "file").ok().as_deref() == Some(bytes) {
        return Ok(());
    }
    let r = if sync {
        write_file_atomically(path, bytes)
    } else {
        write_new_or_replace(path, bytes)
    };
    r.map_err(io_error(path))
}

/// An unsynced write of a file nobody can be reading yet (a new sweep's
/// variant, named by no manifest until the plan is flushed): created new
/// (`O_EXCL`, never through a link) and written in place, which saves the
/// temporary file and the rename per variant; an existing file is replaced
/// atomically. A partial file a killed plan leaves is rewritten by the next
/// (its bytes differ).
fn write_new_or_replace(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
    {
        Ok(mut f) => f.write_all(bytes),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            crate::output::write_file_atomically_unsynced(path, bytes)
        }
        Err(e) => Err(e),
    }
}
