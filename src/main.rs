//! `colloc`: solve, simulate, compare and benchmark swing-phase problems.
//!
//! Exit codes: 0 success; 1 a solver or simulation ran and failed (its
//! outputs are still written); 2 bad input (problem file, flags, CSV).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use clap::Parser;

use colloc::backend::{BackendKind, Interruptible, Silent, Status};
use colloc::cli::{run_output_files, run_settings, Cli, Command, RunFlags};
use colloc::output::default_out;
use colloc::output::OutputTarget;
use colloc::problem::{read_text_limited, Problem};
use colloc::run::{check_evaluations, run_to_solution};
use colloc::simulate::{simulate, Stimulation};
use colloc::solution::{self, writers, Solution};
use colloc::{errln, outln};

/// Exit status of a run stopped by Ctrl-C (SIGINT) or SIGTERM, after it
/// wrote its last iterate (128 + SIGINT, as shells report it).
const INTERRUPTED: u8 = 130;

fn main() -> ExitCode {
    // `colloc run` catches Ctrl-C and SIGTERM first of all, before it even
    // parses its command line: a signal while the problem loads must not be
    // lost, nor ignored when the run was started with SIGINT ignored (a
    // shell's background job). The solve then stops at its first
    // iteration and writes that iterate, status `interrupted`, exit 130.
    let run_flag = std::env::args_os()
        .nth(1)
        .is_some_and(|a| a == "run")
        .then(interrupt_flag);
    // A closed pipe (`colloc run ... | head -1`) must not end a run before
    // it writes its outputs: ignore SIGPIPE (writes to the pipe then fail
    // with EPIPE, which every print of the CLI ignores, see colloc::console;
    // Ipopt's own log just fails to write).
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition before any thread starts has
    // no preconditions.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_IGN);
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
        Command::Bench(args) => {
            colloc::report::bench_main(&args, |dir| Ok(colloc::plot::mesh_study::render_dir(dir)?))
        }
        Command::Plot(args) => colloc::plot::main(&args),
        Command::Run {
            problem,
            flags,
            out,
            plot,
        } => cmd_run(
            &problem,
            &flags,
            out,
            plot,
            run_flag.unwrap_or_else(interrupt_flag),
        ),
        Command::Sweep(args) => colloc::sweep::main(&args),
        Command::ExportOsim { problem, out } => colloc::commands::export_osim(&problem, &out),
        Command::Import(args) => colloc::import::main(&args),
    }
}

fn bad_input(file: &Path, msg: &str) -> ExitCode {
    errln!("error: {}: {msg}", file.display());
    ExitCode::from(2)
}

fn usage(msg: impl std::fmt::Display) -> ExitCode {
    errln!("error: {msg}");
    ExitCode::from(2)
}

fn cmd_check(path: &Path) -> ExitCode {
    let p = match Problem::load(path) {
        Ok(p) => p,
        Err(e) => return bad_input(path, &e.to_string()),
    };
    if let Err(e) = check_evaluations(&p) {
        return bad_input(path, &e.to_string());
    }
    // The previous solution a run would start from must be one.
    if let Some(f) = &p.solver.warm_start_file {
        let file = path.parent().unwrap_or(Path::new(".")).join(f);
        if let Err(e) = colloc::report::compare::read_solution(&file) {
            return bad_input(path, &format!("solver.warm_start: {e}"));
        }
    }
    let l = p.ocp.model.layout();
    outln!(
        "{}: {} joints ({}), {} muscles ({}), {} nodes over [{}, {}] s, solver {} ({}); the model is finite at the start point and along the reference",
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

/// Writes the outputs (a solution of `problem`) into the target's staging
/// directory and puts it in place.
/// Why a run's outputs were not put in place.
#[derive(Debug, thiserror::Error)]
enum WriteError {
    #[error("cannot write outputs to {shown}: {source}")]
    Write {
        shown: String,
        source: std::io::Error,
    },
    #[error(transparent)]
    Commit(#[from] colloc::output::OutputError),
}

fn write(sol: &Solution, problem: &Problem, target: OutputTarget) -> Result<(), WriteError> {
    let shown = target.shown().display().to_string();
    let model = colloc::interop::osim::OsimModel::from_problem(problem);
    let files =
        writers::write_all(sol, &model, target.staging()).map_err(|source| WriteError::Write {
            shown: shown.clone(),
            source,
        })?;
    target.commit()?;
    outln!("wrote {} files to {shown}", files.len());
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
        (None, Some(f)) => {
            read_text_limited(f, colloc::problem::MAX_PROBLEM_BYTES, "stimulation CSV")
                .map_err(|e| e.to_string())
                .and_then(|t| {
                    Stimulation::from_csv(&t, &problem.ocp.muscle_names())
                        .map_err(|e| e.to_string())
                })
                .and_then(|s| {
                    s.covers(problem.grid.t0, problem.grid.tf)
                        .map(|_| s)
                        .map_err(|e| e.to_string())
                })
                .map_err(|e| bad_input(f, &e))
        }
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
    let files: Vec<String> = writers::OUTPUT_FILES
        .iter()
        .map(|s| s.to_string())
        .collect();
    let target = match OutputTarget::prepare(&out, &files, &inputs) {
        Ok(t) => t,
        Err(e) => return usage(e),
    };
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
        &colloc::run::subject(&problem),
        &traj,
        status,
        message.clone(),
        secs,
    );
    outln!("{} in {:.3} s", sol.message, sol.solve_time_s);
    if let Err(e) = write(&sol, &problem, target) {
        errln!("error: {e}");
        return ExitCode::from(1);
    }
    if sol.status == Status::Failed {
        errln!("error: {}", sol.message);
        return ExitCode::from(1);
    }
    ExitCode::SUCCESS
}

/// Ctrl-C (SIGINT) and SIGTERM set the returned flag, which stops the
/// solver at its next iteration (the run then writes its last iterate,
/// status `interrupted`); a second one ends the process at once.
fn interrupt_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    #[cfg(unix)]
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // The shutdown must be registered first: it acts only once the flag
        // is set, i.e. on the second signal.
        let ok = signal_hook::flag::register_conditional_shutdown(
            sig,
            i32::from(INTERRUPTED),
            flag.clone(),
        )
        .and_then(|_| signal_hook::flag::register(sig, flag.clone()));
        if let Err(e) = ok {
            errln!("warning: Ctrl-C will end the run without writing it: {e}");
        }
    }
    flag
}

/// One line per iteration of the back-ends that print no log of their own
/// (Ipopt prints its own table).
#[derive(Default)]
struct ProgressTable {
    header: bool,
}

impl colloc::backend::Observer for ProgressTable {
    fn iteration(&mut self, backend: &str, r: &colloc::backend::IterationRecord) -> bool {
        if backend == BackendKind::Ipopt.name() {
            return true;
        }
        if !self.header {
            outln!(
                "{:>5} {:>14} {:>11} {:>11} {:>7} {:>9}",
                "iter",
                "objective",
                "|proj grad|",
                "step",
                "evals",
                "seconds"
            );
            self.header = true;
        }
        outln!(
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

/// The line before a cold collocation run's first solve when its start
/// solves something else first: Hermite-Simpson's trapezoidal start, the
/// mesh start.
fn start_line(coll: &colloc::backend::collocation::CollocationSettings, nodes: usize) {
    use colloc::backend::collocation::{mesh_sequence_text, StartPoint};
    if coll.starts_from_trapezoidal(nodes) {
        outln!(
            "Hermite-Simpson from the trapezoidal start: first the trapezoidal NLP on the same grid{} (--start constant skips it)",
            if coll.trapezoidal_stage_start(nodes) == StartPoint::Mesh {
                ", itself mesh-started (the default on 400 nodes and more)"
            } else {
                ""
            }
        );
    } else if coll.start_point_on(nodes) == StartPoint::Mesh {
        outln!(
            "mesh start{}: {} nodes solved first, each solution the start of the next mesh, up to {nodes} nodes (--start {} skips it)",
            if coll.start.is_none() { " (the default on 400 nodes and more)" } else { "" },
            mesh_sequence_text(nodes),
            coll.scheme_start().name()
        );
    }
}

/// `colloc run`; `flag` is set by Ctrl-C or SIGTERM (see `interrupt_flag`,
/// installed before anything else).
fn cmd_run(
    path: &Path,
    flags: &RunFlags,
    out: Option<PathBuf>,
    plot: bool,
    flag: Arc<AtomicBool>,
) -> ExitCode {
    let problem = match Problem::load(path) {
        Ok(p) => p,
        Err(e) => return bad_input(path, &e.to_string()),
    };
    let mut settings = match run_settings(&problem, flags) {
        Ok(s) => s,
        Err(e) => return usage(e),
    };
    // The previous solution a run starts from is an input too.
    let warm_file = match warm_start_file(path, &problem, flags, &mut settings) {
        Ok(f) => f,
        Err(code) => return code,
    };
    let out = out.unwrap_or_else(|| default_out(path, &settings.tag()));
    // A sweep's run directory belongs to the sweep (its record ties the
    // result to the variant); only the sweep's own runs write there.
    if !flags.sweep_run {
        if let Some(sweep) = colloc::sweep::plan::sweep_of_run_dir(&out) {
            return usage(format!(
                "--out {}: it is a run directory of the sweep in {}; the sweep writes its results there itself (colloc sweep ... resumes it); choose another --out",
                out.display(),
                sweep.display()
            ));
        }
    }
    let mut inputs = vec![path];
    if let Some(f) = &warm_file {
        inputs.push(f);
    }
    // Locked, checked and with its staging directory before any solve.
    let target = match OutputTarget::prepare(&out, &run_output_files(&settings, plot), &inputs) {
        Ok(t) => t,
        Err(e) => return usage(e),
    };
    settings.solver.collocation.ipopt_output_dir = Some(target.staging().to_path_buf());
    let mut table = ProgressTable::default();
    let observer: &mut dyn colloc::backend::Observer =
        if flags.quiet { &mut Silent } else { &mut table };
    if !flags.quiet
        && settings.warm_start.is_none()
        && settings.backend() == colloc::backend::BackendKind::Ipopt
    {
        start_line(&settings.solver.collocation, settings.grid.nodes);
    }
    let products =
        match run_to_solution(&problem, &settings, &mut Interruptible::new(observer, flag)) {
            Ok(r) => r,
            Err(e) => return usage(e),
        };
    let (outcome, sol) = (&products.outcome, &products.solution);
    print_summary(outcome, sol);
    // The figures go into the staging directory too: in place with the
    // solution, or not at all.
    if plot {
        match colloc::plot::run_figures(sol, products.statics.as_ref(), target.staging()) {
            Ok(files) => outln!("drew {} figures", files.len()),
            Err(e) => {
                errln!("error: {e}");
                return ExitCode::from(1);
            }
        }
    }
    if let Err(e) = write(sol, &problem, target) {
        errln!("error: {e}");
        return ExitCode::from(1);
    }
    exit_code(sol)
}

/// The warm start the problem file names (`solver.warm_start`, relative to
/// the file), read into `settings` unless `--warm-start` gave one; the
/// file the run starts from, if any (an input the outputs must not
/// overwrite).
fn warm_start_file(
    path: &Path,
    problem: &Problem,
    flags: &RunFlags,
    settings: &mut colloc::run::RunSettings,
) -> Result<Option<PathBuf>, ExitCode> {
    if settings.warm_start.is_some() {
        return Ok(flags.warm_start.clone());
    }
    let Some(f) = &problem.solver.warm_start_file else {
        return Ok(flags.warm_start.clone());
    };
    let file = path.parent().unwrap_or(Path::new(".")).join(f);
    match colloc::report::compare::read_solution(&file) {
        Ok(s) => settings.warm_start = Some(s.warm_start(&problem.ocp)),
        Err(e) => return Err(bad_input(path, &format!("solver.warm_start: {e}"))),
    }
    Ok(Some(file))
}

/// The run's summary lines: the solver's message, then the objective and
/// its parts (dynamic back-ends) and the solve time.
fn print_summary(outcome: &colloc::backend::Outcome, sol: &Solution) {
    outln!("{}", sol.message);
    let o = sol.objective;
    let part = |v: Option<f64>| v.map_or("unknown".to_string(), |x| format!("{x:.6}"));
    match &outcome.objective {
        None => outln!("{:.3} s", sol.solve_time_s),
        Some(_) => {
            let initial = match o.initial_state {
                Some(v) if v != 0.0 => format!(", free initial state {v:.6}"),
                _ => String::new(),
            };
            outln!(
                "objective {} (tracking {}, terminal {}, energy {}, stimulation rate {}{initial}); {:.3} s",
                part(o.total),
                part(o.tracking),
                part(o.terminal),
                part(o.energy),
                part(o.stimulation_rate),
                sol.solve_time_s
            )
        }
    }
}

/// A written solution's exit code: 0 solved, INTERRUPTED interrupted, 1
/// for a solve that did not succeed (said on stderr).
fn exit_code(sol: &Solution) -> ExitCode {
    match sol.status {
        Status::Solved => ExitCode::SUCCESS,
        Status::Interrupted => {
            errln!(
                "interrupted: the last iterate is written, status `interrupted`: {}",
                sol.message
            );
            ExitCode::from(INTERRUPTED)
        }
        _ => {
            errln!("error: the solve did not succeed: {}", sol.message);
            ExitCode::from(1)
        }
    }
}
