//! `colloc plot INPUT... --out FIGDIR [--label NAME]...`: the paper's
//! figures as SVG and PNG.
//!
//! An input is a `solution.json`, a run's output directory holding one, or
//! a `colloc bench` output directory (with `bench.csv`). From the solutions
//! (overlaid, one colour each, in the order given): `angles` (Fig. 3),
//! `moments` (Fig. 4), `stimulations` (Fig. 5; dynamic solutions only) and
//! `forces` (Fig. 6) ([`figures`]). From a bench directory: `convergence`
//! and `mesh` ([`bench`]). `colloc run ... --plot` draws the four main
//! figures next to its solution ([`run_figures`]).
//!
//! Exit codes: 0 figures written; 1 they could not be written; 2 bad input.

pub mod bench;
pub mod draw;
pub mod figures;
pub mod mesh_study;
mod raster;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

pub use draw::{render, Figure, PlotError};
pub use figures::{Figures, Input, InverseDynamics};

use crate::solution::Solution;

/// Arguments of `colloc plot`.
#[derive(Debug, Clone, clap::Args)]
pub struct PlotArgs {
    /// solution.json files, run output directories, or a bench directory.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Directory for the figures.
    #[arg(long)]
    pub out: PathBuf,
    /// Legend label of each solution, in order (default: back-end, scheme, nodes).
    #[arg(long)]
    pub label: Vec<String>,
}

/// What an input path holds.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    Solution(PathBuf),
    Bench(PathBuf),
}

/// Resolves an input path: a file is a solution; a directory with
/// `bench.csv` a bench directory; one with `solution.json` a run's.
pub fn source(path: &Path) -> Result<Source, PlotError> {
    // A FIFO, a device or a socket is named for what it is, not read.
    if let Ok(m) = std::fs::metadata(path) {
        if !m.is_file() && !m.is_dir() {
            return Err(PlotError::Input(format!(
                "{}: it is {}; expected a solution.json, a run's output directory or a bench directory",
                path.display(),
                crate::output::kind::describe(&m)
            )));
        }
    }
    if path.is_file() {
        return Ok(Source::Solution(path.to_path_buf()));
    }
    if path.is_dir() {
        if path.join("bench.csv").is_file() {
            return Ok(Source::Bench(path.to_path_buf()));
        }
        if path.join("solution.json").is_file() {
            return Ok(Source::Solution(path.join("solution.json")));
        }
        return Err(PlotError::Input(format!(
            "{}: neither a run's output directory (no solution.json) nor a bench directory (no bench.csv)",
            path.display()
        )));
    }
    Err(PlotError::Input(format!(
        "{}: no such file or directory",
        path.display()
    )))
}

/// Labels for the solutions: the given ones, else back-end, scheme and
/// nodes, with the directory's name added where two would read the same.
fn labels(paths: &[PathBuf], sols: &[Solution], given: &[String]) -> Vec<String> {
    let mut out: Vec<String> = sols.iter().map(figures::label_of).collect();
    for i in 0..out.len() {
        if out.iter().filter(|l| **l == out[i]).count() > 1 {
            let dir = paths[i]
                .parent()
                .and_then(|p| p.file_name())
                .map(|n| n.to_string_lossy().to_string())
                .unwrap_or_else(|| paths[i].display().to_string());
            out[i] = format!("{} ({dir})", out[i]);
        }
    }
    for (o, g) in out.iter_mut().zip(given) {
        *o = g.clone();
    }
    out
}

/// Draws every figure the inputs allow into `out`; returns the files.
pub fn plot(inputs: &[PathBuf], out: &Path, given: &[String]) -> Result<Vec<PathBuf>, PlotError> {
    // --out is a directory (made if missing): anything else is bad input,
    // refused before any figure is drawn.
    if let Ok(m) = std::fs::metadata(out) {
        if !m.is_dir() {
            return Err(PlotError::Input(format!(
                "--out {}: it is {}; expected a directory for the figures",
                out.display(),
                crate::output::kind::describe(&m)
            )));
        }
    } else if std::fs::symlink_metadata(out).is_ok() {
        return Err(PlotError::Input(format!(
            "--out {}: it is a symbolic link to nothing; expected a directory for the figures",
            out.display()
        )));
    }
    let mut sol_paths = Vec::new();
    let mut benches = Vec::new();
    for p in inputs {
        match source(p)? {
            Source::Solution(s) => sol_paths.push(s),
            Source::Bench(b) => benches.push(b),
        }
    }
    if benches.len() > 1 {
        return Err(PlotError::Input(
            "give one bench directory at a time (its figures have fixed names)".into(),
        ));
    }
    if given.len() > sol_paths.len() {
        return Err(PlotError::Input(format!(
            "--label: {} labels for {} solutions",
            given.len(),
            sol_paths.len()
        )));
    }
    for p in sol_paths.iter().chain(&benches) {
        if crate::output::same_file(out, p) {
            return Err(PlotError::Input(format!(
                "--out {}: it is an input",
                out.display()
            )));
        }
    }
    let mut sols = Vec::new();
    for p in &sol_paths {
        let sol = crate::report::compare::read_solution(p)
            .map_err(|e| PlotError::Input(e.to_string()))?;
        if sol.time.len() < 2 {
            return Err(PlotError::Input(format!(
                "{}: key `time`: expected at least 2 nodes, got {}",
                p.display(),
                sol.time.len()
            )));
        }
        sols.push(sol);
    }
    let mut written = Vec::new();
    if !sols.is_empty() {
        let names = labels(&sol_paths, &sols, given);
        let inputs = names
            .into_iter()
            .zip(sols)
            .map(|(label, sol)| Input { label, sol })
            .collect();
        let figs = Figures::new(inputs);
        for (stem, fig) in figs.all() {
            written.extend(render(&fig, out, stem)?);
        }
    }
    if let Some(dir) = benches.first() {
        written.extend(bench_figures(dir, out)?);
    }
    Ok(written)
}

/// The convergence and mesh figures of a bench directory.
pub fn bench_figures(dir: &Path, out: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let table = bench::Table::read(&dir.join("bench.csv"))?;
    let title = table
        .column("problem", "bench.csv")
        .ok()
        .and_then(|k| table.rows.first().map(|r| r[k].clone()))
        .or_else(|| dir.file_name().map(|n| n.to_string_lossy().to_string()))
        .unwrap_or_default();
    let mut written = Vec::new();
    let hist = dir.join("history.csv");
    if hist.is_file() {
        if let Some(fig) = bench::convergence(&bench::Table::read(&hist)?, &title)? {
            written.extend(render(&fig, out, "convergence")?);
        }
    }
    written.extend(render(&bench::mesh(&table, &title)?, out, "mesh")?);
    Ok(written)
}

/// `colloc run ... --plot`: the four main figures of `sol` into `out`. A
/// dynamic solution's moments are drawn against the inverse-dynamics
/// moments of `statics`, the run's static optimization on the same grid
/// (the one its findings compare with; left out if there is none).
pub fn run_figures(
    sol: &Solution,
    statics: Option<&Solution>,
    out: &Path,
) -> Result<Vec<PathBuf>, PlotError> {
    let mut figs = Figures::new(vec![Input {
        label: figures::label_of(sol),
        sol: sol.clone(),
    }]);
    if figs.inverse_dynamics.is_none() {
        figs.inverse_dynamics = statics
            .filter(|s| s.time.len() == sol.time.len())
            .and_then(InverseDynamics::of_static);
    }
    let mut written = Vec::new();
    for (stem, fig) in figs.all() {
        written.extend(render(&fig, out, stem)?);
    }
    Ok(written)
}

/// The `colloc plot` command.
pub fn main(args: &PlotArgs) -> ExitCode {
    match plot(&args.inputs, &args.out, &args.label) {
        Ok(files) => {
            crate::outln!("wrote {} figures to {}", files.len(), args.out.display());
            ExitCode::SUCCESS
        }
        Err(e @ PlotError::Input(_)) => {
            crate::errln!("error: {e}");
            ExitCode::from(2)
        }
        Err(e) => {
            crate::errln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
