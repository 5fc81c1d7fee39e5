//! The command line of `colloc` (parsed by clap) and the flags of `colloc
//! run` applied over a problem file's settings. In the library so the tests
//! can feed it command lines in-process; `src/main.rs` runs the commands.

use std::path::{Path, PathBuf};

use clap::{Parser, Subcommand};

use crate::backend::collocation::check_ipopt_option;
use crate::backend::BackendKind;
use crate::problem::{check_nodes, Problem};
use crate::run::RunSettings;
use crate::transcription::Scheme;

#[derive(Parser, Debug)]
#[command(
    name = "colloc",
    version,
    about = "Direct-collocation optimal control of the swing phase of gait (Davy & Audu 1987)"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// The flags of `colloc run` that override the problem file.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct RunFlags {
    /// Back-end: ipopt, static, cg.
    #[arg(long)]
    pub solver: Option<String>,
    /// Collocation scheme: trapezoidal, hermite-simpson.
    #[arg(long)]
    pub scheme: Option<String>,
    /// Number of grid nodes.
    #[arg(long)]
    pub nodes: Option<usize>,
    /// Where a cold collocation solve starts: constant, static, trapezoidal
    /// (default: trapezoidal for Hermite-Simpson, constant for trapezoidal).
    #[arg(long)]
    pub start: Option<String>,
    /// Extra Ipopt option NAME=VALUE (repeatable).
    #[arg(long = "ipopt", value_name = "NAME=VALUE")]
    pub ipopt: Vec<String>,
    /// Start from a previous solution (its solution.json): Ipopt from its
    /// point and multipliers, conjugate gradients from its controls.
    #[arg(long, value_name = "SOLUTION.json")]
    pub warm_start: Option<PathBuf>,
    /// Quiet: no Ipopt log, no progress table.
    #[arg(long, short)]
    pub quiet: bool,
    /// A sweep's own run into its run directory (`colloc sweep` passes
    /// it); without it, `--out DIR/runs/ID` of a sweep is refused.
    #[arg(long, hide = true)]
    pub sweep_run: bool,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Solve a problem with the back-end its file names (or --solver).
    Run {
        problem: PathBuf,
        #[command(flatten)]
        flags: RunFlags,
        /// Output directory (default: colloc-out/<problem>-<solver>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also draw the four main figures (SVG and PNG) next to the solution.
        #[arg(long)]
        plot: bool,
    },
    /// Integrate the state equations forward for given stimulation histories.
    Simulate {
        problem: PathBuf,
        /// Constant stimulation of every muscle, in [0, 1].
        #[arg(long, conflicts_with = "stimulation_csv")]
        stimulation: Option<f64>,
        /// CSV with a `time` column and one column per muscle.
        #[arg(long)]
        stimulation_csv: Option<PathBuf>,
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Check a problem file, evaluate its model at the start point and along
    /// the reference, and print a summary.
    Check { problem: PathBuf },
    /// Compare two solution.json files side by side (any back-ends).
    Compare {
        a: PathBuf,
        b: PathBuf,
        /// Also write the table's rows as CSV to this file.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Benchmark back-ends x schemes x meshes: a table, CSVs and every run's solution.
    Bench(crate::report::bench::BenchArgs),
    /// Draw the paper's figures from solutions, or a bench directory's convergence plots.
    Plot(crate::plot::PlotArgs),
    /// Parameter study: solve variants of a problem (`--set PATH=VALUES`)
    /// here in parallel or as a Slurm job array, and tabulate them.
    Sweep(crate::sweep::SweepArgs),
    /// Write the problem's model as an OpenSim model (.osim); every run
    /// also writes it beside its solution as model.osim.
    ExportOsim {
        problem: PathBuf,
        /// The .osim file to write.
        #[arg(long)]
        out: PathBuf,
    },
}

/// The default output directory: `colloc-out/<problem stem>-<tag>`.
pub fn default_out(problem: &Path, tag: &str) -> PathBuf {
    let stem = problem
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "problem".into());
    PathBuf::from("colloc-out").join(format!("{stem}-{tag}"))
}

/// The problem file's settings with the flags applied; every flag checked
/// (node count, Ipopt options by name, type and range), the error naming it.
pub fn run_settings(problem: &Problem, flags: &RunFlags) -> Result<RunSettings, String> {
    let mut settings = RunSettings::from_problem(problem);
    if let Some(s) = &flags.solver {
        settings.solver.backend = s
            .parse::<BackendKind>()
            .map_err(|e| format!("--solver: {e}"))?;
    }
    if let Some(s) = &flags.scheme {
        settings.solver.collocation.scheme =
            s.parse::<Scheme>().map_err(|e| format!("--scheme: {e}"))?;
    }
    if let Some(s) = &flags.start {
        settings.solver.collocation.start = Some(
            s.parse::<crate::backend::collocation::StartPoint>()
                .map_err(|e| format!("--start: {e}"))?,
        );
    }
    if let Some(n) = flags.nodes {
        check_nodes(n).map_err(|e| format!("--nodes: {e}"))?;
        settings.grid = settings.grid.with_nodes(n);
    }
    for kv in &flags.ipopt {
        let Some((k, v)) = kv.split_once('=') else {
            return Err(format!("--ipopt: expected NAME=VALUE, got `{kv}`"));
        };
        let value = match v.parse::<f64>() {
            Ok(n) => colloc_ipopt::OptionValue::from_number(k, n),
            Err(_) => colloc_ipopt::OptionValue::Str(v.to_string()),
        };
        check_ipopt_option(k, &value, crate::solution::writers::OUTPUT_FILES)
            .map_err(|e| format!("--ipopt {kv}: {e}"))?;
        settings.set_ipopt(k, value);
    }
    if flags.quiet {
        settings.set_ipopt("print_level", colloc_ipopt::OptionValue::Int(0));
        // Quiet is about the console: an `output_file` asked for still gets
        // Ipopt's log, at its default level unless one is given.
        let c = &settings.solver.collocation;
        if c.ipopt_output_file().is_some() && !c.ipopt.iter().any(|(k, _)| k == "file_print_level")
        {
            settings.set_ipopt("file_print_level", colloc_ipopt::OptionValue::Int(5));
        }
    }
    if let Some(f) = &flags.warm_start {
        let sol =
            crate::report::compare::read_solution(f).map_err(|e| format!("--warm-start: {e}"))?;
        settings.warm_start = Some(sol.warm_start(&problem.ocp));
    }
    Ok(settings)
}

/// The file names a run writes into its output directory: the output files
/// and Ipopt's `output_file`, if the collocation back-end runs with one.
pub fn run_output_files(settings: &RunSettings, plot: bool) -> Vec<String> {
    let mut files: Vec<String> = crate::solution::writers::OUTPUT_FILES
        .iter()
        .map(|s| s.to_string())
        .collect();
    if plot {
        for f in crate::plot::figures::SOLUTION_FIGURES {
            files.push(format!("{f}.svg"));
            files.push(format!("{f}.png"));
        }
    }
    if settings.backend() == BackendKind::Ipopt {
        if let Some(f) = settings.solver.collocation.ipopt_output_file() {
            files.push(f.to_string());
        }
    }
    files
}
