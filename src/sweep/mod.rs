//! Parameter studies: `colloc sweep PROBLEM --set PATH=VALUES ... --out DIR`
//! writes one complete problem file per variant, solves them with `colloc
//! run` processes here (`--jobs N`) or as a Slurm job array (`--slurm`,
//! `--submit`), each warm-started from its nearest solved neighbour, and
//! gathers one table and its figures (`colloc sweep collect DIR`).
//!
//! Exit codes: 0 every variant solved; 1 a run failed or is missing
//! (everything else is still written); 2 bad input (an invalid variant is
//! reported with its JSON path, the others still run); 130 interrupted.

pub mod figures;
mod order;
pub mod path;
pub mod plan;
pub mod record;
pub mod runner;
pub mod slurm;
pub mod spec;
pub mod table;
pub mod verify;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Subcommand;

use plan::{Manifest, SweepDir};
use runner::{RunnerSettings, StopSignals};
use slurm::SlurmError;
use spec::{Combine, Spec, SpecError};

use crate::plot::PlotError;
use crate::{errln, outln};

/// A sweep's flags that are refused before anything is written, and what
/// stops `collect`; each names the flag or the file.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error(transparent)]
    Spec(#[from] SpecError),
    #[error(transparent)]
    Slurm(#[from] SlurmError),
    #[error("--out {}: exists and is not a directory", .0.display())]
    OutNotADirectory(PathBuf),
    #[error("--colloc {}: {source}", path.display())]
    Colloc {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("--colloc {}: not an executable file", .0.display())]
    NotExecutable(PathBuf),
    #[error("cannot find this colloc executable ({0}); give --colloc")]
    CurrentExe(std::io::Error),
    /// The table's CSV could not be made.
    #[error("{0}")]
    Table(std::io::Error),
    #[error("{}: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Figures(#[from] PlotError),
}

#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    #[command(flatten)]
    pub new: NewSweep,
}

#[derive(Debug, Subcommand)]
pub enum SweepAction {
    /// Gather a sweep's results (whenever they are there): the table
    /// (sweep.csv, sweep.md, Markdown on stdout) and the figures.
    #[command(
        after_help = "Writes into DIR: sweep.csv, sweep.md and figures/ (from whatever \
runs are there).

Exit codes: 0 every valid variant is solved; 1 one is not (failed, interrupted or not run \
yet), or the table could not be written; 2 DIR is not a sweep directory."
    )]
    Collect {
        /// The sweep directory (the sweep's --out).
        dir: PathBuf,
        /// No table on stdout.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Run one array task of a sweep (what the Slurm script calls).
    #[command(hide = true)]
    Task {
        dir: PathBuf,
        #[arg(long)]
        task: usize,
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        chunk_size: u64,
        /// No warm starts (the sweep's --cold).
        #[arg(long)]
        cold: bool,
    },
}

#[derive(Debug, Clone, Default, clap::Args)]
pub struct NewSweep {
    /// The base problem file.
    #[arg(required = true)]
    pub problem: Option<PathBuf>,
    /// A swept parameter: PATH=START:STOP:COUNT or PATH=V1,V2,... (repeatable;
    /// PATH as `check` prints it, e.g. joints[1].damping_N_m_s_per_rad or
    /// muscles[vasti].shortening_rate_per_s).
    #[arg(long = "set", value_name = "PATH=VALUES")]
    pub set: Vec<String>,
    /// Pair the parameters' values (the k-th of each) instead of every combination.
    #[arg(long)]
    pub zip: bool,
    /// A sweep file: {"set": [{"path": P, "values": [...] or "START:STOP:COUNT"}], "zip": false}.
    #[arg(long, value_name = "SWEEP.json")]
    pub file: Option<PathBuf>,
    /// The sweep directory (default colloc-out/<problem>-sweep); an existing
    /// sweep there is resumed.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Runs at once on this machine (each is one process, one thread).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=256))]
    pub jobs: u64,
    /// No warm starts: every run from the problem file's own start.
    #[arg(long)]
    pub cold: bool,
    /// Write a Slurm job-array script (DIR/slurm/sweep.sbatch) instead of running here.
    #[arg(long)]
    pub slurm: bool,
    /// Hand the script to sbatch (implies --slurm).
    #[arg(long)]
    pub submit: bool,
    #[command(flatten)]
    pub slurm_options: slurm::SlurmOptions,
    /// The colloc executable the runs use (on a cluster: its path on the
    /// nodes; default: this one).
    #[arg(long, value_name = "PATH")]
    pub colloc: Option<PathBuf>,
    /// Quiet: no progress bar, no per-run lines, no table on stdout.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn main(args: &SweepArgs) -> ExitCode {
    match &args.action {
        Some(SweepAction::Collect { dir, quiet }) => cmd_collect(dir, *quiet),
        Some(SweepAction::Task {
            dir,
            task,
            chunk_size,
            cold,
        }) => cmd_task(dir, *task, *chunk_size as usize, *cold),
        None => cmd_sweep(&args.new),
    }
}

fn usage(msg: impl std::fmt::Display) -> ExitCode {
    errln!("error: {msg}");
    ExitCode::from(2)
}

fn failure(msg: impl std::fmt::Display) -> ExitCode {
    errln!("error: {msg}");
    ExitCode::from(1)
}

/// The parameters from `--set` and `--file`.
fn spec_of(a: &NewSweep) -> Result<Spec, SpecError> {
    let mut params = Vec::new();
    let mut zip = a.zip;
    if let Some(f) = &a.file {
        let (p, z) = spec::read_sweep_file(f)?;
        params.extend(p);
        zip |= z;
    }
    for s in &a.set {
        params.push(spec::parse_set(s)?);
    }
    Spec::new(params, if zip { Combine::Zip } else { Combine::Grid })
}

/// The colloc the runs use: `--colloc` (a relative path made absolute, a
/// bare name left to the PATH) or this one.
fn colloc_exe(given: Option<&Path>) -> Result<PathBuf, SweepError> {
    match given {
        Some(p) if p.components().count() > 1 => {
            std::path::absolute(p).map_err(|source| SweepError::Colloc {
                path: p.to_path_buf(),
                source,
            })
        }
        Some(p) => Ok(p.to_path_buf()),
        None => std::env::current_exe().map_err(SweepError::CurrentExe),
    }
}

/// A new sweep's flags, each checked before anything is written.
struct Checked {
    spec: Spec,
    out: PathBuf,
    dir: SweepDir,
    slurm: bool,
    colloc: PathBuf,
}

fn check_flags(a: &NewSweep, problem: &Path) -> Result<Checked, SweepError> {
    let spec = spec_of(a)?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| crate::output::default_out(problem, "sweep"));
    if out.exists() && !out.is_dir() {
        return Err(SweepError::OutNotADirectory(out));
    }
    let dir = SweepDir::new(&out);
    let slurm = a.slurm || a.submit;
    let colloc = colloc_exe(a.colloc.as_deref())?;
    if slurm {
        slurm::check_options(&a.slurm_options, &dir)?;
    } else if a.colloc.is_some() && !runner::is_executable(&colloc) {
        return Err(SweepError::NotExecutable(colloc));
    }
    Ok(Checked {
        spec,
        out,
        dir,
        slurm,
        colloc,
    })
}

fn cmd_sweep(a: &NewSweep) -> ExitCode {
    let problem = a.problem.as_deref().expect("clap requires PROBLEM");
    let Checked {
        spec,
        out,
        dir,
        slurm,
        colloc,
    } = match check_flags(a, problem) {
        Ok(c) => c,
        Err(e) => return usage(e),
    };
    let manifest = match plan::prepare(problem, spec, &dir) {
        Ok(m) => m,
        Err(e) => return usage(e),
    };
    let invalid = report_invalid(&manifest);
    if !a.quiet {
        outln!(
            "{} variants of {} ({} valid) in {}",
            manifest.variants.len(),
            problem.display(),
            manifest.valid().len(),
            out.display()
        );
    }
    if slurm {
        slurm_mode(a, &dir, &manifest, &colloc, invalid)
    } else {
        run_here(a, &dir, &manifest, colloc, invalid)
    }
}

/// Runs the sweep's valid variants on this machine, then gathers the
/// table.
fn run_here(
    a: &NewSweep,
    dir: &SweepDir,
    manifest: &Manifest,
    colloc: PathBuf,
    invalid: usize,
) -> ExitCode {
    // One local sweep in a directory at a time (Slurm tasks share it by design).
    let _lock = match plan::lock(dir) {
        Ok(l) => l,
        Err(e) => return usage(e),
    };
    let todo: Vec<usize> = (0..manifest.variants.len())
        .filter(|&k| manifest.variants[k].invalid.is_none())
        .collect();
    let settings = RunnerSettings {
        colloc,
        jobs: a.jobs as usize,
        cold: a.cold,
        quiet: a.quiet,
        grace: runner::GRACE,
    };
    let stop = stop_signals();
    let tally = match runner::run_variants(dir, manifest, &todo, &settings, &stop) {
        Ok(t) => t,
        Err(e) => return failure(e),
    };
    let complete = collect(dir, manifest, a.quiet);
    if tally.interrupted {
        errln!(
            "interrupted: {} solved, {} failed this time; run the same command again to resume",
            tally.solved,
            tally.failed
        );
        return ExitCode::from(130);
    }
    match complete {
        Err(e) => failure(e),
        Ok(_) if invalid > 0 => ExitCode::from(2),
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
    }
}

fn slurm_mode(
    a: &NewSweep,
    dir: &SweepDir,
    m: &Manifest,
    colloc: &Path,
    invalid: usize,
) -> ExitCode {
    let done = if invalid > 0 {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    };
    let chunk_size = a.slurm_options.chunk_size as usize;
    let all = slurm::chunks(m, chunk_size).len();
    // Only the tasks with a variant left to solve (a resubmission).
    let run = slurm::unfinished_tasks(dir, m, chunk_size);
    if run.is_empty() {
        outln!(
            "every valid variant in {} is solved: nothing to submit (colloc sweep collect {} gathers the table)",
            dir.root.display(),
            dir.root.display()
        );
        return done;
    }
    if a.submit {
        // Tasks of an earlier submission still queued or running would run
        // the same variants again beside the new ones.
        match slurm::queued_jobs(dir) {
            Ok(q) if !q.is_empty() => {
                return usage(format!(
                    "--submit: job {} of this sweep is still queued or running (squeue -j {}); wait for it or cancel it (scancel {}), then submit again",
                    q.join(", "),
                    q.join(","),
                    q.join(" ")
                ))
            }
            Ok(_) => {}
            Err(e) => errln!("warning: cannot tell whether this sweep's earlier jobs still run: {e}"),
        }
    }
    let (script, tasks) = match slurm::write_script(dir, m, &a.slurm_options, colloc, a.cold, &run)
    {
        Ok(x) => x,
        Err(e) => return usage(e),
    };
    if tasks < all {
        outln!(
            "wrote {} ({tasks} of {all} array tasks, {}: the others' variants are solved)",
            script.display(),
            slurm::array_ranges(&run)
        );
    } else {
        outln!("wrote {} ({tasks} array tasks)", script.display());
    }
    if a.submit {
        match slurm::submit(dir, &script) {
            Ok(id) => outln!(
                "submitted job array {id} ({}); gather the results with: colloc sweep collect {}",
                slurm::job_name(&a.slurm_options, dir),
                dir.root.display()
            ),
            Err(e) => return failure(e),
        }
    } else {
        outln!("submit it with: sbatch {}", script.display());
    }
    done
}

/// Prints each invalid variant's error; returns how many.
fn report_invalid(m: &Manifest) -> usize {
    let mut n = 0;
    for e in &m.variants {
        if let Some(why) = &e.invalid {
            errln!(
                "error: variant {} ({}) is not a valid problem: {why}",
                e.variant.id,
                m.describe(&e.variant)
            );
            n += 1;
        }
    }
    n
}

/// Ctrl-C, SIGTERM and SIGHUP stop the sweep: no new run starts, running
/// ones stop and write their last iterate (see `StopSignals`); a second
/// one of the same signal ends the sweep at once (exit 130), and its runs
/// with it (they get SIGTERM when it dies).
fn stop_signals() -> StopSignals {
    let s = StopSignals::default();
    #[cfg(unix)]
    for (sig, flag) in [
        (signal_hook::consts::SIGINT, &s.interrupt),
        (signal_hook::consts::SIGTERM, &s.terminate),
        (signal_hook::consts::SIGHUP, &s.terminate),
    ] {
        // The shutdown first: it acts only once the flag is set.
        let ok = signal_hook::flag::register_conditional_shutdown(sig, 130, flag.clone())
            .and_then(|_| signal_hook::flag::register(sig, flag.clone()));
        if let Err(e) = ok {
            errln!("warning: a signal will end the sweep without stopping its runs: {e}");
        }
    }
    s
}

/// Writes the table (CSV and Markdown) and the figures; prints the
/// Markdown unless quiet. Ok(true) if every valid variant solved.
fn collect(dir: &SweepDir, m: &Manifest, quiet: bool) -> Result<bool, SweepError> {
    let t = table::SweepTable::collect(dir, m);
    let csv = t.csv().map_err(SweepError::Table)?;
    let md = t.markdown();
    let w = |path: PathBuf, b: &[u8]| {
        crate::output::write_file_atomically(&path, b)
            .map_err(|source| SweepError::Write { path, source })
    };
    w(dir.table_csv(), &csv)?;
    w(dir.table_md(), md.as_bytes())?;
    let figs = figures::write(&t, &dir.figures())?;
    let counts = t.counts();
    let summary = counts
        .iter()
        .map(|(s, n)| format!("{n} {s}"))
        .collect::<Vec<_>>()
        .join(", ");
    if !quiet {
        outln!("{md}");
        outln!(
            "{summary}; wrote {}, {} and {} figure files in {}",
            dir.table_csv().display(),
            dir.table_md().display(),
            figs.len(),
            dir.figures().display()
        );
    }
    let solved = t.rows.iter().filter(|r| r.status.solved()).count();
    Ok(solved == m.valid().len())
}

fn cmd_collect(root: &Path, quiet: bool) -> ExitCode {
    let dir = SweepDir::new(root);
    let m = match dir.read_manifest() {
        Ok(m) => m,
        Err(e) => return usage(e),
    };
    match collect(&dir, &m, quiet) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => failure(e),
    }
}

fn cmd_task(root: &Path, task: usize, chunk_size: usize, cold: bool) -> ExitCode {
    let dir = SweepDir::new(root);
    let m = match dir.read_manifest() {
        Ok(m) => m,
        Err(e) => return usage(e),
    };
    let chunks = slurm::chunks(&m, chunk_size);
    let Some(todo) = chunks.get(task) else {
        return usage(format!(
            "--task {task}: the sweep has {} tasks of {chunk_size} variants",
            chunks.len()
        ));
    };
    let colloc = match colloc_exe(None) {
        Ok(c) => c,
        Err(e) => return usage(e),
    };
    let settings = RunnerSettings {
        colloc,
        jobs: 1,
        cold,
        quiet: false,
        grace: runner::TASK_GRACE,
    };
    let stop = stop_signals();
    match runner::run_variants(&dir, &m, todo, &settings, &stop) {
        Ok(t) if t.interrupted => ExitCode::from(130),
        Ok(t) if t.failed == 0 => ExitCode::SUCCESS,
        Ok(_) => ExitCode::from(1),
        Err(e) => failure(e),
    }
}
