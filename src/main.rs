//! `colloc`: solve, simulate, compare and benchmark swing-phase problems.
//!
//! Exit codes: 0 success; 1 a solver or simulation ran and failed (its
//! outputs are still written); 2 bad input (problem file, flags, CSV).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use colloc::backend::{BackendKind, Silent, Status};
use colloc::problem::Problem;
use colloc::run::{run, solution, RunSettings};
use colloc::simulate::{simulate, Stimulation};
use colloc::solution::{self, writers, Solution};
use colloc::transcription::Scheme;

#[derive(Parser)]
#[command(
    name = "colloc",
    version,
    about = "Direct-collocation optimal control of the swing phase of gait (Davy & Audu 1987)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The flags of `colloc run` that override the problem file.
#[derive(Debug, Clone, clap::Args)]
struct RunFlags {
    /// Back-end: ipopt, static, cg.
    #[arg(long)]
    solver: Option<String>,
    /// Collocation scheme: trapezoidal, hermite-simpson.
    #[arg(long)]
    scheme: Option<String>,
    /// Number of grid nodes.
    #[arg(long)]
    nodes: Option<usize>,
    /// Extra Ipopt option NAME=VALUE (repeatable).
    #[arg(long = "ipopt", value_name = "NAME=VALUE")]
    ipopt: Vec<String>,
    /// Quiet: no Ipopt log.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Command {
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
    /// Check a problem file and print a summary.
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
    Bench(colloc::report::bench::BenchArgs),
    /// Draw the paper's figures from solutions, or a bench directory's convergence plots.
    Plot(colloc::plot::PlotArgs),
}

fn main() -> ExitCode {
    // Die quietly on a closed pipe (`colloc ... | head`) instead of panicking
    // in println!, as command-line tools do.
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to the default before any
    // thread starts has no preconditions.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    match cli.command {
        Command::Check { problem } => cmd_check(&problem),
        Command::Simulate {
            problem,
            stimulation,
            stimulation_csv,
            out,
        } => cmd_simulate(&problem, stimulation, stimulation_csv.as_deref(), out),
        Command::Compare { a, b, out } => colloc::report::compare::main(&a, &b, out.as_deref()),
        Command::Bench(args) => colloc::report::bench::main(&args),
        Command::Plot(args) => colloc::plot::main(&args),
        Command::Run {
            problem,
            flags,
            out,
            plot,
        } => cmd_run(&problem, &flags, out, plot),
    }
}

fn bad_input(file: &Path, msg: &str) -> ExitCode {
    eprintln!("error: {}: {msg}", file.display());
    ExitCode::from(2)
}

fn usage(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {msg}");
    ExitCode::from(2)
}

fn default_out(problem: &Path, tag: &str) -> PathBuf {
    let stem = problem
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "problem".into());
    PathBuf::from("colloc-out").join(format!("{stem}-{tag}"))
}

fn cmd_check(path: &Path) -> ExitCode {
    match Problem::load(path) {
        Ok(p) => {
            let l = p.ocp.model.layout();
            println!(
                "{}: {} joints ({}), {} muscles ({}), {} nodes over [{}, {}] s, solver {} ({})",
                path.display(),
                l.joints,
                p.ocp.joint_names().join(", "),
                l.muscles,
                p.ocp.muscle_names().join(", "),
                p.grid.nodes,
                p.grid.t0,
                p.grid.tf,
                p.solver.backend,
                p.solver.collocation.scheme
            );
            ExitCode::SUCCESS
        }
        Err(e) => bad_input(path, &e.to_string()),
    }
}

fn write(sol: &Solution, out: &Path, inputs: &[&Path]) -> Result<(), String> {
    writers::check_output_dir(out, inputs).map_err(|e| e.to_string())?;
    let files = writers::write_all(sol, out)
        .map_err(|e| format!("cannot write outputs to {}: {e}", out.display()))?;
    println!("wrote {} files to {}", files.len(), out.display());
    Ok(())
}

/// The stimulation `colloc simulate` is asked for.
fn stimulation_of(
    problem: &Problem,
    stim: Option<f64>,
    csv: Option<&Path>,
) -> Result<Stimulation, ExitCode> {
    match (stim, csv) {
        (Some(s), _) => {
            if !(0.0..=1.0).contains(&s) {
                return Err(usage(format!(
                    "--stimulation: expected a value in [0, 1], got {s}"
                )));
            }
            Ok(Stimulation::Constant(s))
        }
        (None, Some(f)) => std::fs::read_to_string(f)
            .map_err(|e| e.to_string())
            .and_then(|t| {
                Stimulation::from_csv(&t, &problem.ocp.muscle_names()).map_err(|e| e.to_string())
            })
            .and_then(|s| {
                s.covers(problem.grid.t0, problem.grid.tf)
                    .map(|_| s)
                    .map_err(|e| e.to_string())
            })
            .map_err(|e| bad_input(f, &e)),
        (None, None) => Err(usage("give --stimulation S or --stimulation-csv FILE")),
    }
}

fn cmd_simulate(
    path: &Path,
    stim: Option<f64>,
    csv: Option<&Path>,
    out: Option<PathBuf>,
) -> ExitCode {
    let problem = match Problem::load(path) {
        Ok(p) => p,
        Err(e) => return bad_input(path, &e.to_string()),
    };
    let stimulation = match stimulation_of(&problem, stim, csv) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let out = out.unwrap_or_else(|| default_out(path, "simulate"));
    let mut inputs = vec![path];
    if let Some(c) = csv {
        inputs.push(c);
    }
    if let Err(e) = writers::check_output_dir(&out, &inputs) {
        return usage(e);
    }
    let started = std::time::Instant::now();
    let sim = &problem.simulation;
    let x0 = problem.ocp.initial_state(sim.calcium);
    let time = problem.grid.times();
    let (traj, status, message) =
        match simulate(&problem.ocp.model, &time, &x0, &stimulation, sim.substeps) {
            Ok(t) => (
                t,
                Status::Simulated,
                format!(
                    "simulated {} nodes with RK4, {} substeps per interval",
                    time.len(),
                    sim.substeps
                ),
            ),
            Err((t, e)) => (t, Status::Failed, format!("simulation stopped: {e}")),
        };
    let secs = started.elapsed().as_secs_f64();
    let sol = solution::simulated(
        &problem.ocp,
        &traj,
        status,
        message.clone(),
        secs,
        &problem.name,
    );
    println!("{message} in {:.3} s", sol.solve_time_s);
    if let Err(e) = write(&sol, &out, &inputs) {
        eprintln!("error: {e}");
        return ExitCode::from(1);
    }
    if status == Status::Failed {
        eprintln!("error: {message}");
        return ExitCode::from(1);
    }
    ExitCode::SUCCESS
}

/// One line per iteration of the back-ends that print no log of their own
/// (Ipopt prints its own table).
#[derive(Default)]
struct ProgressTable {
    header: bool,
}

impl colloc::backend::Observer for ProgressTable {
    fn iteration(&mut self, backend: BackendKind, r: &colloc::backend::IterationRecord) -> bool {
        if backend == BackendKind::Ipopt {
            return true;
        }
        if !self.header {
            println!(
                "{:>5} {:>14} {:>11} {:>11} {:>7} {:>9}",
                "iter", "objective", "|proj grad|", "step", "evals", "seconds"
            );
            self.header = true;
        }
        println!(
            "{:>5} {:>14.8e} {:>11.3e} {:>11.3e} {:>7} {:>9.2}{}",
            r.iter,
            r.objective,
            r.inf_du,
            r.step_norm.unwrap_or(0.0),
            r.evaluations.unwrap_or(0),
            r.time_s,
            if r.restart == Some(true) { "  r" } else { "" }
        );
        true
    }
}

/// The problem file's settings with the flags applied.
fn run_settings(problem: &Problem, flags: &RunFlags) -> Result<RunSettings, String> {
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
    if let Some(n) = flags.nodes {
        if n < 3 {
            return Err(format!("--nodes: expected at least 3 nodes, got {n}"));
        }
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
        settings.set_ipopt(k, value);
    }
    if flags.quiet {
        settings.set_ipopt("print_level", colloc_ipopt::OptionValue::Int(0));
    }
    Ok(settings)
}

fn cmd_run(path: &Path, flags: &RunFlags, out: Option<PathBuf>, plot: bool) -> ExitCode {
    let problem = match Problem::load(path) {
        Ok(p) => p,
        Err(e) => return bad_input(path, &e.to_string()),
    };
    let settings = match run_settings(&problem, flags) {
        Ok(s) => s,
        Err(e) => return usage(e),
    };
    let out = out.unwrap_or_else(|| default_out(path, &settings.tag()));
    if let Err(e) = writers::check_output_dir(&out, &[path]) {
        return usage(e);
    }
    let mut table = ProgressTable::default();
    let observer: &mut dyn colloc::backend::Observer =
        if flags.quiet { &mut Silent } else { &mut table };
    let outcome = match run(&problem, &settings, observer) {
        Ok(o) => o,
        Err(e) => return usage(e),
    };
    let sol = solution(&problem, &outcome);
    println!("{}", sol.message);
    match &outcome.objective {
        None => println!("{:.3} s", sol.solve_time_s),
        Some(o) => {
            let initial = if o.initial_state != 0.0 {
                format!(", free initial state {:.6}", o.initial_state)
            } else {
                String::new()
            };
            println!(
                "objective {:.6} (tracking {:.6}, terminal {:.6}, energy {:.6}, stimulation rate {:.6}{initial}); {:.3} s",
                o.total, o.tracking, o.terminal, o.energy, o.stimulation_rate, sol.solve_time_s
            )
        }
    }
    if let Err(e) = write(&sol, &out, &[path]) {
        eprintln!("error: {e}");
        return ExitCode::from(1);
    }
    if plot {
        match colloc::plot::run_figures(&problem, &sol, &out) {
            Ok(files) => println!("wrote {} figures to {}", files.len(), out.display()),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(1);
            }
        }
    }
    if sol.status != Status::Solved {
        eprintln!("error: the solve did not succeed: {}", sol.message);
        return ExitCode::from(1);
    }
    ExitCode::SUCCESS
}
