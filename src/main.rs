//! `colloc`: solve, simulate, compare and benchmark swing-phase problems.
//!
//! Exit codes: 0 success; 1 a solver or simulation ran and failed (its
//! outputs are still written); 2 bad input (problem file, flags, CSV).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use colloc::problem::Problem;
use colloc::run::{run, RunSettings};
use colloc::simulate::{initial_state, simulate, Stimulation};
use colloc::solution::{self, writers, Solution, Status};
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

#[derive(Subcommand)]
enum Command {
    /// Solve a problem with the back-end its file names (or --solver).
    Run {
        problem: PathBuf,
        /// Back-end: ipopt, static.
        #[arg(long)]
        solver: Option<String>,
        /// Collocation scheme: trapezoidal, hermite-simpson.
        #[arg(long)]
        scheme: Option<String>,
        /// Number of grid nodes.
        #[arg(long)]
        nodes: Option<usize>,
        /// Output directory (default: colloc-out/<problem>-<solver>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Extra Ipopt option NAME=VALUE (repeatable).
        #[arg(long = "ipopt", value_name = "NAME=VALUE")]
        ipopt: Vec<String>,
        /// Quiet: no Ipopt log.
        #[arg(long, short)]
        quiet: bool,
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
    /// Time repeated solves (or --mesh N1,N2,...: mesh convergence).
    Bench(colloc::report::bench::BenchArgs),
}

fn main() -> ExitCode {
    // Die quietly on a closed pipe (`colloc ... | head`) instead of panicking
    // in println!, as command-line tools do.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    match cli.command {
        Command::Check { problem } => match Problem::load(&problem) {
            Ok(p) => {
                let l = p.model.layout();
                println!(
                    "{}: {} joints ({}), {} muscles ({}), {} nodes over [{}, {}] s, solver {} ({})",
                    problem.display(),
                    l.joints,
                    p.joint_names().join(", "),
                    l.muscles,
                    p.muscle_names().join(", "),
                    p.file.grid.nodes,
                    p.file.grid.t0_s,
                    p.file.grid.tf_s,
                    p.file.solver.name,
                    p.file.solver.scheme
                );
                ExitCode::SUCCESS
            }
            Err(e) => bad_input(&problem, &e.to_string()),
        },
        Command::Simulate {
            problem,
            stimulation,
            stimulation_csv,
            out,
        } => cmd_simulate(&problem, stimulation, stimulation_csv.as_deref(), out),
        Command::Compare { a, b, out } => colloc::report::compare::main(&a, &b, out.as_deref()),
        Command::Bench(args) => colloc::report::bench::main(&args),
        Command::Run {
            problem,
            solver,
            scheme,
            nodes,
            out,
            ipopt,
            quiet,
        } => cmd_run(&problem, solver, scheme, nodes, out, &ipopt, quiet),
    }
}

fn bad_input(file: &Path, msg: &str) -> ExitCode {
    eprintln!("error: {}: {msg}", file.display());
    ExitCode::from(2)
}

fn default_out(problem: &Path, tag: &str) -> PathBuf {
    let stem = problem
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "problem".into());
    PathBuf::from("colloc-out").join(format!("{stem}-{tag}"))
}

fn write(problem: &Problem, sol: &Solution, out: &Path, inputs: &[&Path]) -> Result<(), String> {
    writers::check_output_dir(out, inputs)?;
    let doc = solution::to_json(problem, sol);
    let files = writers::write_all(&doc, out, &problem.joint_names(), &problem.muscle_names())
        .map_err(|e| format!("cannot write outputs to {}: {e}", out.display()))?;
    println!("wrote {} files to {}", files.len(), out.display());
    Ok(())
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
    let stimulation = match (stim, csv) {
        (Some(s), _) => {
            if !(0.0..=1.0).contains(&s) {
                eprintln!("error: --stimulation: expected a value in [0, 1], got {s}");
                return ExitCode::from(2);
            }
            Stimulation::Constant(s)
        }
        (None, Some(f)) => match std::fs::read_to_string(f)
            .map_err(|e| e.to_string())
            .and_then(|t| Stimulation::from_csv(&t, &problem.muscle_names()))
            .and_then(|s| {
                s.covers(problem.file.grid.t0_s, problem.file.grid.tf_s)
                    .map(|_| s)
            }) {
            Ok(s) => s,
            Err(e) => return bad_input(f, &e),
        },
        (None, None) => {
            eprintln!("error: give --stimulation S or --stimulation-csv FILE");
            return ExitCode::from(2);
        }
    };
    let out = out.unwrap_or_else(|| default_out(path, "simulate"));
    let mut inputs = vec![path];
    if let Some(c) = csv {
        inputs.push(c);
    }
    if let Err(e) = writers::check_output_dir(&out, &inputs) {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    let started = std::time::Instant::now();
    let x0 = initial_state(&problem, problem.file.simulation.calcium);
    let time = problem.grid();
    let (traj, status, message) = match simulate(
        &problem.model,
        &time,
        &x0,
        &stimulation,
        problem.file.simulation.substeps,
    ) {
        Ok(t) => (
            t,
            Status::Simulated,
            format!(
                "simulated {} nodes with RK4, {} substeps per interval",
                time.len(),
                problem.file.simulation.substeps
            ),
        ),
        Err((t, e)) => (t, Status::Failed, format!("simulation stopped: {e}")),
    };
    let ocp = colloc::ocp::Ocp::new(&problem);
    let mut sol = Solution::new("simulate", status, message.clone());
    sol.objective = solution::objective_on_nodes(&ocp, &traj.time, &traj.states, &traj.controls);
    sol.time = traj.time;
    sol.states = traj.states;
    sol.controls = traj.controls;
    sol.solve_time_s = started.elapsed().as_secs_f64();
    println!("{message} in {:.3} s", sol.solve_time_s);
    if let Err(e) = write(&problem, &sol, &out, &inputs) {
        eprintln!("error: {e}");
        return ExitCode::from(1);
    }
    if status == Status::Failed {
        eprintln!("error: {message}");
        return ExitCode::from(1);
    }
    ExitCode::SUCCESS
}

fn cmd_run(
    path: &Path,
    solver: Option<String>,
    scheme: Option<String>,
    nodes: Option<usize>,
    out: Option<PathBuf>,
    ipopt: &[String],
    quiet: bool,
) -> ExitCode {
    let problem = match Problem::load(path) {
        Ok(p) => p,
        Err(e) => return bad_input(path, &e.to_string()),
    };
    let mut settings = RunSettings::from_problem(&problem);
    if let Some(s) = solver {
        if !["ipopt", "static", "cg"].contains(&s.as_str()) {
            eprintln!("error: --solver: unknown solver `{s}`; expected one of: ipopt, static, cg");
            return ExitCode::from(2);
        }
        settings.solver = s;
    }
    if let Some(s) = scheme {
        match Scheme::parse(&s) {
            Some(sc) => settings.scheme = sc,
            None => {
                eprintln!("error: --scheme: unknown scheme `{s}`; expected trapezoidal or hermite-simpson");
                return ExitCode::from(2);
            }
        }
    }
    if let Some(n) = nodes {
        if n < 3 {
            eprintln!("error: --nodes: expected at least 3 nodes, got {n}");
            return ExitCode::from(2);
        }
        settings.nodes = n;
    }
    for kv in ipopt {
        let Some((k, v)) = kv.split_once('=') else {
            eprintln!("error: --ipopt: expected NAME=VALUE, got `{kv}`");
            return ExitCode::from(2);
        };
        let value = match v.parse::<f64>() {
            Ok(n) => colloc_ipopt::OptionValue::from_number(k, n),
            Err(_) => colloc_ipopt::OptionValue::Str(v.to_string()),
        };
        settings.ipopt_overrides.push((k.to_string(), value));
    }
    if quiet {
        settings
            .ipopt_overrides
            .push(("print_level".into(), colloc_ipopt::OptionValue::Int(0)));
    }
    let tag = if settings.solver == "ipopt" {
        format!("{}-{}", settings.solver, settings.scheme.name())
    } else {
        settings.solver.clone()
    };
    let out = out.unwrap_or_else(|| default_out(path, &tag));
    if let Err(e) = writers::check_output_dir(&out, &[path]) {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    let mut sol = match run(&problem, &settings) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if sol.static_result.is_none() && !sol.states.is_empty() {
        let f = colloc::report::findings(&problem, &sol);
        sol.extra.insert("findings".into(), f);
    }
    println!("{}", sol.message);
    if sol.static_result.is_some() {
        println!("{:.3} s", sol.solve_time_s);
    } else {
        println!(
        "objective {:.6} (tracking {:.6}, terminal {:.6}, energy {:.6}, stimulation rate {:.6}); {:.3} s",
        sol.objective.total, sol.objective.tracking, sol.objective.terminal, sol.objective.energy, sol.objective.stimulation_rate, sol.solve_time_s
    );
    }
    if let Err(e) = write(&problem, &sol, &out, &[path]) {
        eprintln!("error: {e}");
        return ExitCode::from(1);
    }
    if sol.status != Status::Solved {
        eprintln!("error: the solve did not succeed: {}", sol.message);
        return ExitCode::from(1);
    }
    ExitCode::SUCCESS
}
