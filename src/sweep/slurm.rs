//! A sweep as a Slurm job array: one array task per chunk of variants (in
//! sweep order, so a chunk's runs warm-start one another), each task
//! `colloc sweep task DIR --task K`. Nothing here is particular to one
//! cluster: resources are options, `sbatch` is whatever is on the PATH
//! (with the site's configuration, or `SLURM_CONF`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus};

use super::plan::{Manifest, SweepDir};

/// A Slurm option refused, or a Slurm command that failed; each names the
/// flag (a refused value with its control characters escaped) or the file.
#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    #[error("--slurm: the sweep directory {} has a space, a quote, a backslash, a control character or `%`, which an `#SBATCH --output` line cannot hold; choose another --out", escape_controls(.0))]
    Directory(String),
    #[error(
        "{flag} `{}`: expected one word, without spaces, quotes, backslashes or control characters",
        escape_controls(value)
    )]
    NotAWord { flag: &'static str, value: String },
    #[error("--sbatch-option `{}`: expected an sbatch option on one line, without control characters, e.g. --sbatch-option=--qos=short", escape_controls(.0))]
    SbatchOption(String),
    #[error("--sbatch-option `{option}`: colloc sets {name} itself (one array task per chunk, one CPU, its logs)")]
    SbatchOptionOwned { option: String, name: String },
    #[error("--sbatch-setup `{}`: {why}; give one shell line per --sbatch-setup, e.g. --sbatch-setup 'module load ipopt'", escape_controls(line))]
    SetupLine { line: String, why: String },
    #[error("no array tasks to run of {0}")]
    NoTasks(usize),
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
    #[error("cannot run squeue ({0})")]
    Squeue(std::io::Error),
    #[error("squeue failed ({status}): {stderr}")]
    SqueueFailed { status: ExitStatus, stderr: String },
    #[error("--submit: cannot run sbatch ({source}); is this a Slurm login node? The script is {}", script.display())]
    Sbatch {
        source: std::io::Error,
        script: PathBuf,
    },
    #[error("--submit: sbatch failed ({status}): {stderr}")]
    SbatchFailed { status: ExitStatus, stderr: String },
    #[error("--submit: sbatch printed no job id: `{0}`")]
    NoJobId(String),
}

/// The job array's resources and where things are on the cluster.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct SlurmOptions {
    /// Variants per array task (run one after the other, warm-started).
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u64).range(1..))]
    pub chunk_size: u64,
    /// sbatch --partition.
    #[arg(long)]
    pub partition: Option<String>,
    /// sbatch --time per task (e.g. 00:30:00).
    #[arg(long)]
    pub time: Option<String>,
    /// sbatch --mem-per-cpu (e.g. 1G).
    #[arg(long)]
    pub mem_per_cpu: Option<String>,
    /// sbatch --account.
    #[arg(long)]
    pub account: Option<String>,
    /// At most this many array tasks at once (the array's %N).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_running: Option<u64>,
    /// Any other sbatch option, written as an `#SBATCH` line (repeatable),
    /// e.g. --sbatch-option=--qos=short.
    #[arg(long, value_name = "OPTION")]
    pub sbatch_option: Vec<String>,
    /// A shell line the job runs before colloc, e.g. 'module load ipopt'
    /// (repeatable, in order; one line each, run by `eval`, so a line
    /// cannot reach into the next; one that fails ends the task).
    #[arg(long, value_name = "LINE")]
    pub sbatch_setup: Vec<String>,
    /// The job's name in squeue (default: the sweep directory's name,
    /// letters, digits and `._+-` kept, anything else as `_`).
    #[arg(long, value_name = "NAME")]
    pub job_name: Option<String>,
}

/// The array's chunks: which valid variants (indices into the manifest's
/// variants) task `k` runs.
pub fn chunks(m: &Manifest, chunk_size: usize) -> Vec<Vec<usize>> {
    let valid: Vec<usize> = m
        .variants
        .iter()
        .enumerate()
        .filter(|(_, e)| e.invalid.is_none())
        .map(|(k, _)| k)
        .collect();
    valid
        .chunks(chunk_size.max(1))
        .map(|c| c.to_vec())
        .collect()
}

/// Checks the options and the directory for an `#SBATCH` script (which
/// sbatch reads word by word, without shell quoting).
pub fn check_options(opts: &SlurmOptions, dir: &SweepDir) -> Result<(), SlurmError> {
    let shown = dir.root.display().to_string();
    if !sbatch_word(&shown) || shown.contains('%') {
        return Err(SlurmError::Directory(shown));
    }
    for (flag, v) in [
        ("--job-name", &opts.job_name),
        ("--partition", &opts.partition),
        ("--time", &opts.time),
        ("--mem-per-cpu", &opts.mem_per_cpu),
        ("--account", &opts.account),
    ] {
        if let Some(v) = v {
            if !sbatch_word(v) {
                return Err(SlurmError::NotAWord {
                    flag,
                    value: v.clone(),
                });
            }
        }
    }
    for o in &opts.sbatch_option {
        if !o.starts_with('-') || o.contains(char::is_control) {
            return Err(SlurmError::SbatchOption(o.clone()));
        }
        let name = o.split(['=', ' ']).next().unwrap_or("");
        if [
            "--array",
            "-a",
            "--output",
            "-o",
            "--ntasks",
            "-n",
            "--cpus-per-task",
            "-c",
        ]
        .contains(&name)
        {
            return Err(SlurmError::SbatchOptionOwned {
                option: o.clone(),
                name: name.to_string(),
            });
        }
    }
    for line in &opts.sbatch_setup {
        check_setup_line(line)?;
    }
    Ok(())
}

/// A `--sbatch-setup` line: one line of shell, complete on its own. It is
/// written into the script single-quoted, as `eval 'LINE'`, so that nothing
/// in it (an open quote, a trailing backslash, a here-document) reaches the
/// lines after it; what is refused is what cannot be one line (a NUL, a
/// newline or carriage return, any other control character but a tab), an
/// empty line and, where bash is at hand, a line `bash -n` does not accept.
pub fn check_setup_line(line: &str) -> Result<(), SlurmError> {
    let refuse = |why: &str| {
        Err(SlurmError::SetupLine {
            line: line.to_string(),
            why: why.to_string(),
        })
    };
    if line.contains('\0') {
        return refuse("holds a NUL character");
    }
    if line.contains(['\n', '\r']) {
        return refuse("holds a line break (a newline or carriage return)");
    }
    if line.chars().any(|c| c.is_control() && c != '\t') {
        return refuse("holds a control character");
    }
    if line.trim().is_empty() {
        return refuse("is empty");
    }
    // A syntax check now rather than in the task's log hours later.
    if let Ok(o) = Command::new("bash").arg("-n").arg("-c").arg(line).output() {
        if !o.status.success() {
            let why = String::from_utf8_lossy(&o.stderr);
            return refuse(&format!(
                "is not a complete shell line (bash -n: {})",
                escape_controls(why.trim())
            ));
        }
    }
    Ok(())
}

/// The job's name: `--job-name`, else the sweep directory's name with
/// every character but ASCII letters, digits and `._+-` as `_` (sbatch
/// reads an `#SBATCH` line word by word, and `squeue` shows the first 8
/// characters by default), at most 64 characters; `colloc-sweep` if
/// nothing is left.
pub fn job_name(opts: &SlurmOptions, dir: &SweepDir) -> String {
    if let Some(n) = &opts.job_name {
        return n.clone();
    }
    let base = dir
        .root
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name: String = base
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '+' | '-') {
                c
            } else {
                '_'
            }
        })
        .take(64)
        .collect();
    if name.chars().all(|c| c == '_' || c == '.') {
        "colloc-sweep".into()
    } else {
        name
    }
}

/// Task indices as Slurm's `--array` takes them: runs of consecutive
/// indices as ranges, `0-3,7,9-12`.
pub fn array_ranges(tasks: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < tasks.len() {
        let mut j = i;
        while j + 1 < tasks.len() && tasks[j + 1] == tasks[j] + 1 {
            j += 1;
        }
        parts.push(if j > i {
            format!("{}-{}", tasks[i], tasks[j])
        } else {
            tasks[i].to_string()
        });
        i = j + 1;
    }
    parts.join(",")
}

/// The array tasks with a valid variant that is not solved (as far as its
/// result checks, see `verify`): what a (re)submission runs.
pub fn unfinished_tasks(dir: &SweepDir, m: &Manifest, chunk_size: usize) -> Vec<usize> {
    chunks(m, chunk_size)
        .iter()
        .enumerate()
        .filter(|(_, c)| {
            c.iter()
                .any(|&k| !super::verify::check(dir, &m.variants[k]).solved())
        })
        .map(|(t, _)| t)
        .collect()
}

/// Single-quotes a word for the shell: inside single quotes bash gives no
/// character a meaning (not `$`, `` ` ``, `\\`, `;` nor a newline); a
/// single quote itself is closed, escaped and reopened.
pub fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// Text for a `#` comment line of the script: control characters (a
/// newline would end the comment, and what follows would run) written as
/// escapes (`\n`, `\u{1b}`).
pub fn escape_controls(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// A value an `#SBATCH` line holds as one word: sbatch splits its lines at
/// white space and gives quotes and backslashes a meaning of its own.
fn sbatch_word(s: &str) -> bool {
    !s.is_empty()
        && !s
            .chars()
            .any(|c| c.is_whitespace() || c.is_control() || matches!(c, '"' | '\'' | '\\'))
}

/// Writes `DIR/slurm/sweep.sbatch` for the array tasks `run` (indices
/// into [`chunks`], ascending, not empty); returns its path and the
/// array's task count.
pub fn write_script(
    dir: &SweepDir,
    m: &Manifest,
    opts: &SlurmOptions,
    colloc: &Path,
    cold: bool,
    run: &[usize],
) -> Result<(PathBuf, usize), SlurmError> {
    check_options(opts, dir)?;
    let tasks = chunks(m, opts.chunk_size as usize).len();
    if run.is_empty() || run.iter().any(|&t| t >= tasks) {
        return Err(SlurmError::NoTasks(tasks));
    }
    let logs = dir.slurm().join("logs");
    std::fs::create_dir_all(&logs).map_err(|source| SlurmError::Io {
        path: logs.clone(),
        source,
    })?;
    let mut s = script_header(dir, m, opts, run, tasks);
    s.push_str(&script_body(dir, opts, colloc, cold));
    let path = dir.slurm().join("sweep.sbatch");
    crate::output::write_file_atomically(&path, s.as_bytes()).map_err(|source| SlurmError::Io {
        path: path.clone(),
        source,
    })?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755));
    }
    Ok((path, run.len()))
}

/// The script's first lines: what it is, how to submit it and gather its
/// results, and its `#SBATCH` lines (the array of the tasks `run` of
/// `tasks`, one CPU each, the logs, the resources).
fn script_header(
    dir: &SweepDir,
    m: &Manifest,
    opts: &SlurmOptions,
    run: &[usize],
    tasks: usize,
) -> String {
    let shown = dir.root.display().to_string();
    let chunk_size = opts.chunk_size as usize;
    let mut s = String::new();
    let _ = writeln!(s, "#!/bin/bash");
    let _ = writeln!(
        s,
        "# colloc sweep of {}: {} valid variants in {tasks} array tasks of up to {chunk_size}.",
        escape_controls(&m.problem),
        m.valid().len()
    );
    let _ = writeln!(s, "# Submit: sbatch {shown}/slurm/sweep.sbatch");
    let _ = writeln!(s, "# Gather (any time): colloc sweep collect {shown}");
    if run.len() < tasks {
        let _ = writeln!(
            s,
            "# {} of the {tasks} tasks: the others' variants are all solved.",
            run.len()
        );
    }
    let _ = writeln!(s, "#SBATCH --job-name={}", job_name(opts, dir));
    let throttle = opts
        .max_running
        .map(|n| format!("%{n}"))
        .unwrap_or_default();
    let _ = writeln!(s, "#SBATCH --array={}{throttle}", array_ranges(run));
    let _ = writeln!(s, "#SBATCH --ntasks=1");
    let _ = writeln!(s, "#SBATCH --cpus-per-task=1");
    let _ = writeln!(s, "#SBATCH --output={shown}/slurm/logs/%A_%a.out");
    for (flag, v) in [
        ("partition", &opts.partition),
        ("time", &opts.time),
        ("mem-per-cpu", &opts.mem_per_cpu),
        ("account", &opts.account),
    ] {
        if let Some(v) = v {
            let _ = writeln!(s, "#SBATCH --{flag}={v}");
        }
    }
    for o in &opts.sbatch_option {
        let _ = writeln!(s, "#SBATCH {o}");
    }
    s
}

/// The script's commands: one thread per solve, the set-up lines, then the
/// array task as `colloc sweep task`.
fn script_body(dir: &SweepDir, opts: &SlurmOptions, colloc: &Path, cold: bool) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "set -eo pipefail");
    let _ = writeln!(s, "# One thread per solve (Ipopt with MUMPS is serial).");
    let _ = writeln!(s, "export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1");
    if !opts.sbatch_setup.is_empty() {
        let _ = writeln!(
            s,
            "# The job's set-up (--sbatch-setup), each line as given, run by eval (a failing one ends the task):"
        );
        for line in &opts.sbatch_setup {
            let _ = writeln!(s, "eval {}", quote(line));
        }
    }
    let _ = writeln!(s, "set -u");
    let _ = writeln!(
        s,
        "exec {} sweep task {} --task \"$SLURM_ARRAY_TASK_ID\" --chunk-size {}{}",
        quote(&colloc.display().to_string()),
        quote(&dir.root.display().to_string()),
        opts.chunk_size,
        if cold { " --cold" } else { "" }
    );
    s
}

/// The job ids in `DIR/slurm/jobs` that `squeue` still lists (pending,
/// running, ...): Ok(empty) if none or there is no job list; an error if
/// squeue cannot be asked.
pub fn queued_jobs(dir: &SweepDir) -> Result<Vec<String>, SlurmError> {
    let jobs = dir.slurm().join("jobs");
    if std::fs::symlink_metadata(&jobs).is_err() {
        return Ok(Vec::new());
    }
    let ours = crate::problem::read_text_limited(&jobs, 1 << 20, "job list").map_err(|reason| {
        SlurmError::Read {
            file: jobs.clone(),
            reason,
        }
    })?;
    let ours: Vec<&str> = ours
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    if ours.is_empty() {
        return Ok(Vec::new());
    }
    // Every job's array job id (%F; a plain job's own id): a job id that
    // has aged out of slurmctld would make `squeue -j` fail.
    let out = Command::new("squeue")
        .args(["-h", "-o", "%F"])
        .output()
        .map_err(SlurmError::Squeue)?;
    if !out.status.success() {
        return Err(SlurmError::SqueueFailed {
            status: out.status,
            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        });
    }
    let listed = String::from_utf8_lossy(&out.stdout);
    let listed: std::collections::BTreeSet<&str> = listed.lines().map(str::trim).collect();
    let mut q: Vec<String> = ours
        .into_iter()
        .filter(|id| listed.contains(id))
        .map(String::from)
        .collect();
    q.dedup();
    Ok(q)
}

/// `sbatch --parsable SCRIPT`: the job id. Appends it to `DIR/slurm/jobs`.
pub fn submit(dir: &SweepDir, script: &Path) -> Result<String, SlurmError> {
    let out = Command::new("sbatch")
        .arg("--parsable")
        .arg(script)
        .output()
        .map_err(|source| SlurmError::Sbatch {
            source,
            script: script.to_path_buf(),
        })?;
    if !out.status.success() {
        return Err(SlurmError::SbatchFailed {
            status: out.status,
            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        });
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(SlurmError::NoJobId(text.trim().to_string()));
    }
    let jobs = dir.slurm().join("jobs");
    // (Not a FIFO or device: that is refused by the write below.)
    let mut prev =
        crate::problem::read_text_limited(&jobs, 1 << 20, "job list").unwrap_or_default();
    prev.push_str(&id);
    prev.push('\n');
    crate::output::write_file_atomically(&jobs, prev.as_bytes())
        .map_err(|source| SlurmError::Io { path: jobs, source })?;
    Ok(id)
}
