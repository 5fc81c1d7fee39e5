//! The command line of `colloc` (parsed by clap) and the flags of `colloc
//! run` applied over a problem file's settings. In the library so the tests
//! can feed it command lines in-process; `src/main.rs` runs the commands.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

use crate::backend::collocation::{check_ipopt_option, OptionRefused};
use crate::backend::BackendKind;
use crate::choice::UnknownChoice;
use crate::problem::{check_nodes, Problem};
use crate::report::compare::CompareError;
use crate::run::RunSettings;
use crate::transcription::Scheme;

/// Exit codes, as every command's help gives them (docs/usage.md).
const EXIT_CODES: &str = "Exit codes: 0 success; 1 a solve or simulation ran and failed (its \
outputs are still written); 2 bad input (the message names the JSON path or the flag); \
130 `run` or `sweep` stopped by Ctrl-C or SIGTERM (the last iterate is written, status \
interrupted).

Each command's --help lists the files it writes. Documentation: README.md and docs/usage.md.";

const RUN_HELP: &str = "Writes into --out (default colloc-out/<problem>-<tag>, <problem> the \
problem file's name without .json, the tag ipopt-trapezoidal, ipopt-hermite-simpson, static or \
cg: `colloc run problems/davy_audu_1987.json` writes colloc-out/davy_audu_1987-ipopt-trapezoidal):
  solution.json, angles.csv, controls.csv, muscle_forces.csv, joint_moments.csv, \
energy_rate.csv, states.sto, controls.sto, forces.sto, model.osim (a static run writes no \
controls.csv, energy_rate.csv or controls.sto); with --plot also angles, moments, \
stimulations and forces (.svg and .png); Ipopt's output_file if one is set. The directory \
is put in place whole when the run ends.

Exit codes: 0 solved; 1 the solve did not succeed (the outputs are still written, its \
status in solution.json) or the outputs could not be written; 2 bad input (the problem file, \
a flag, the warm start, an --out that is refused); 130 stopped by Ctrl-C or SIGTERM (the last \
iterate is written, status interrupted).";

const SIMULATE_HELP: &str = "Writes into --out (default colloc-out/<problem>-simulate) the \
files of `colloc run`: solution.json (status simulated), angles.csv, controls.csv, \
muscle_forces.csv, joint_moments.csv, energy_rate.csv, states.sto, controls.sto, forces.sto, \
model.osim.

Exit codes: 0 simulated; 1 the simulation stopped (the outputs are still written) or the \
outputs could not be written; 2 bad input (the problem file, --stimulation outside [0, 1], \
a stimulation CSV that is malformed or does not cover the grid).";

const CHECK_HELP: &str = "Writes nothing.

Exit codes: 0 the file is valid and the model finite at the start point and along the \
reference; 2 otherwise (the message names the JSON path, or the quantity, time and state \
where a non-finite value arose).";

const COMPARE_HELP: &str = "Prints the table; writes nothing else unless --out is given (the \
rows as CSV).

Exit codes: 0 compared; 1 the CSV could not be written; 2 a solution cannot be read or the \
two cannot be compared.";

const BENCH_HELP: &str = "Writes into --out (default colloc-out/<problem>-bench): bench.csv \
(every column unrounded), bench.md (the table and its notes), history.csv (every run's \
iterations) and runs/<run>/ (each run's `colloc run` outputs; <run> like ipopt-trapezoidal-101, \
static-101, cg-101). With --study mesh (default --out colloc-out/<problem>-mesh-study): \
mesh_study.csv, mesh_study.md, mesh_study.svg and .png (the log-log figure) and \
runs/ipopt-<scheme>-<nodes>/. With --multistart K (default --out \
colloc-out/<problem>-multistart): multistart.csv (one row per start) and multistart.md (the \
distinct optima). docs/convergence.md has the measured studies.

Exit codes: 0 every solve succeeded; 1 one did not (a cg run stopped by its time limit \
included; every output is still written); 2 bad input.";

const PLOT_HELP: &str = "Writes into --out (created if missing), each as .svg and .png: from \
solutions angles, moments, stimulations (dynamic solutions) and forces; from a bench directory \
convergence and mesh.

Exit codes: 0 figures written; 1 they could not be written; 2 bad input.";

const SWEEP_HELP: &str = "Writes into --out (default colloc-out/<problem>-sweep): sweep.json \
(the manifest), problem.json (the base problem), variants/NNNN.json (one problem file per \
variant), runs/NNNN/ (each variant's `colloc run` outputs), records/NNNN.json (how each ran, \
its exact command), logs/NNNN.log, sweep.csv and sweep.md (the table), figures/, and with \
--slurm slurm/ (sweep.sbatch, job ids, the tasks' logs). Running the same command again \
resumes it: solved variants are skipped, an interrupted one (Ctrl-C, a cancelled Slurm task, a \
time limit) continues from its last iterate (resume/NNNN.json; not with --cold), and with \
--submit only the array tasks with an unsolved variant are submitted (nothing if all are \
solved; refused while a job of the sweep is still queued or running).

On a cluster (from the login node; DIR on a file system the nodes share):

  colloc sweep problems/davy_audu_1987.json \\
      --set 'joints[knee].damping_N_m_s_per_rad=0:3.5:15' --out /shared/me/knee-damping \\
      --submit --chunk-size 3 --partition short --time 00:20:00 --mem-per-cpu 1G \\
      --account mylab --sbatch-option=--qos=normal \\
      --sbatch-setup 'module load gcc/12 openblas' \\
      --sbatch-setup 'export LD_LIBRARY_PATH=/shared/me/ipopt/lib:$LD_LIBRARY_PATH' \\
      --colloc /shared/me/colloc/target/release/colloc
  squeue --me --name knee-damping      # the job is named after DIR (or --job-name)
  colloc sweep collect /shared/me/knee-damping
  # cancelled or timed out? the same command again submits only what is unsolved

Each --sbatch-setup is one shell line (no newline, NUL or other control character but a \
tab), written into the script as eval 'LINE' after the #SBATCH lines and before colloc \
runs, in order; single-quote it for your own shell so that $VARIABLES reach the job \
unexpanded.

Exit codes: 0 every variant solved; 1 a run failed or is missing (everything else is still \
written), or sbatch failed; 2 bad input, an invalid variant (the others still run) or another \
sweep running in the directory; 130 stopped by Ctrl-C, SIGTERM or SIGHUP (run the same command \
again to resume). See docs/sweeps.md.";

const EXPORT_OSIM_HELP: &str = "Writes the --out file only.

Exit codes: 0 written; 1 it could not be written; 2 bad input (the problem file, an --out \
that is the problem file or a directory).";

#[derive(Parser, Debug)]
#[command(
    name = "colloc",
    version,
    about = "Direct-collocation optimal control of the swing phase of gait (Davy & Audu 1987)",
    after_help = EXIT_CODES
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// The flags of `colloc run` that override the problem file.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct RunFlags {
    /// Back-end: ipopt, static, cg (default: the file's solver.name).
    #[arg(long)]
    pub solver: Option<String>,
    /// Collocation scheme: trapezoidal, hermite-simpson (default: the file's
    /// solver.scheme).
    #[arg(long)]
    pub scheme: Option<String>,
    /// Number of grid nodes, 3 to 100000 (default: the file's grid.nodes).
    #[arg(long)]
    pub nodes: Option<usize>,
    /// Where a cold collocation solve starts: constant, static, trapezoidal,
    /// mesh (coarser meshes of at least 201 nodes solved first) (default:
    /// for trapezoidal, mesh on 400 nodes and more, else constant; for
    /// Hermite-Simpson, trapezoidal, its trapezoidal solve mesh-started on
    /// 400 nodes and more).
    #[arg(long)]
    pub start: Option<String>,
    /// Extra Ipopt option NAME=VALUE (repeatable).
    #[arg(long = "ipopt", value_name = "NAME=VALUE")]
    pub ipopt: Vec<String>,
    /// Start from a previous solution (its solution.json): Ipopt from its
    /// point and multipliers, conjugate gradients from its controls.
    #[arg(long, value_name = "SOLUTION.json")]
    pub warm_start: Option<PathBuf>,
    /// Quiet: no Ipopt log, no progress table (the summary lines stay).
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
    #[command(after_help = RUN_HELP)]
    Run {
        /// The problem file (JSON; its fields are in problems/README.md).
        problem: PathBuf,
        #[command(flatten)]
        flags: RunFlags,
        /// Output directory (default: colloc-out/<problem>-<tag>, the tag
        /// ipopt-trapezoidal, ipopt-hermite-simpson, static or cg).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also draw the four main figures (SVG and PNG) next to the solution.
        #[arg(long)]
        plot: bool,
    },
    /// Integrate the state equations forward for given stimulation histories.
    #[command(after_help = SIMULATE_HELP)]
    Simulate {
        /// The problem file (JSON).
        problem: PathBuf,
        /// Constant stimulation of every muscle, in [0, 1].
        #[arg(long, conflicts_with = "stimulation_csv")]
        stimulation: Option<f64>,
        /// CSV with a `time` column and one column per muscle.
        #[arg(long)]
        stimulation_csv: Option<PathBuf>,
        /// Output directory (default: colloc-out/<problem>-simulate).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Check a problem file, evaluate its model at the start point and along
    /// the reference, and print a summary.
    #[command(after_help = CHECK_HELP)]
    Check {
        /// The problem file (JSON).
        problem: PathBuf,
    },
    /// Compare two solution.json files side by side (any back-ends).
    #[command(after_help = COMPARE_HELP)]
    Compare {
        /// The first solution.json (its grid is the table's).
        a: PathBuf,
        /// The second solution.json (interpolated linearly onto A's nodes if
        /// the grids differ).
        b: PathBuf,
        /// Also write the table's rows as CSV to this file.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Benchmark back-ends x schemes x meshes: a table, CSVs and every run's solution.
    #[command(after_help = BENCH_HELP)]
    Bench(crate::report::bench::BenchArgs),
    /// Draw the paper's figures from solutions, or a bench directory's convergence plots.
    #[command(after_help = PLOT_HELP)]
    Plot(crate::plot::PlotArgs),
    /// Parameter study: solve variants of a problem (`--set PATH=VALUES`)
    /// here in parallel or as a Slurm job array, and tabulate them.
    #[command(after_help = SWEEP_HELP)]
    Sweep(crate::sweep::SweepArgs),
    /// Build a problem file from an OpenSim model and a trial: the
    /// sagittal leg of one side, its muscles, the measured motion and the
    /// swing window (docs/import.md).
    Import(crate::import::ImportArgs),
    /// Write the problem's model as an OpenSim model (.osim); every run
    /// also writes it beside its solution as model.osim.
    #[command(after_help = EXPORT_OSIM_HELP)]
    ExportOsim {
        /// The problem file (JSON).
        problem: PathBuf,
        /// The .osim file to write.
        #[arg(long)]
        out: PathBuf,
    },
}

/// A flag of `run` that is refused, named with its value's problem.
#[derive(Debug, thiserror::Error)]
pub enum FlagError {
    #[error("--solver: {0}")]
    Solver(UnknownChoice),
    #[error("--scheme: {0}")]
    Scheme(UnknownChoice),
    #[error("--start: {0}")]
    Start(UnknownChoice),
    #[error("--nodes: {0}")]
    Nodes(crate::problem::NodesError),
    #[error("--ipopt: expected NAME=VALUE, got `{0}`")]
    IpoptSyntax(String),
    #[error("--ipopt {given}: {source}")]
    Ipopt {
        given: String,
        source: OptionRefused,
    },
    #[error("--warm-start: {0}")]
    WarmStart(CompareError),
}

/// The problem file's settings with the flags applied; every flag checked
/// (node count, Ipopt options by name, type and range), the error naming it.
pub fn run_settings(problem: &Problem, flags: &RunFlags) -> Result<RunSettings, FlagError> {
    let mut settings = RunSettings::from_problem(problem);
    if let Some(s) = &flags.solver {
        settings.solver.backend = s.parse::<BackendKind>().map_err(FlagError::Solver)?;
    }
    if let Some(s) = &flags.scheme {
        settings.solver.collocation.scheme = s.parse::<Scheme>().map_err(FlagError::Scheme)?;
    }
    if let Some(s) = &flags.start {
        settings.solver.collocation.start = Some(
            s.parse::<crate::backend::collocation::StartPoint>()
                .map_err(FlagError::Start)?,
        );
    }
    if let Some(n) = flags.nodes {
        check_nodes(n).map_err(FlagError::Nodes)?;
        settings.grid = settings.grid.with_nodes(n);
    }
    for kv in &flags.ipopt {
        let Some((k, v)) = kv.split_once('=') else {
            return Err(FlagError::IpoptSyntax(kv.clone()));
        };
        let value = match v.parse::<f64>() {
            Ok(n) => colloc_ipopt::OptionValue::from_number(k, n),
            Err(_) => colloc_ipopt::OptionValue::Str(v.to_string()),
        };
        check_ipopt_option(k, &value, crate::solution::writers::OUTPUT_FILES).map_err(
            |source| FlagError::Ipopt {
                given: kv.clone(),
                source,
            },
        )?;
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
        let sol = crate::report::compare::read_solution(f).map_err(FlagError::WarmStart)?;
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
