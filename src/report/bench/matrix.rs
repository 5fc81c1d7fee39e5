//! The matrix run: every case solved `--repeats` times in-process with a
//! progress bar, the force distances to the reference run, the jump notes,
//! and the files written.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::format::{median, seconds, sig};
use super::settings::{backends, base_settings, cases, nodes, schemes, settings_for};
use super::{csv, history_csv, machine, markdown, BenchArgs, Case, Distance, RunResult};
use super::{BENCH_FILES, DEFAULT_JUMP_TOL};
use crate::backend::{Backend, BackendKind, IterationRecord, Observer, Status};
use crate::interop::osim::OsimModel;
use crate::problem::Problem;
use crate::report::{compare, BenchError};
use crate::run::{run_backend_with, solution_from, RunSettings, Statics};
use crate::solution::writers;
use crate::transcription::Scheme;

/// Feeds the progress bar from the back-end's iterations.
struct Progress<'a> {
    bar: &'a ProgressBar,
    what: String,
}

impl Observer for Progress<'_> {
    fn iteration(&mut self, _: &str, r: &IterationRecord) -> bool {
        self.bar.set_message(format!(
            "{}: iteration {}, objective {:.5e}",
            self.what, r.iter, r.objective
        ));
        true
    }
}

fn progress_bar(total: usize, quiet: bool) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr());
    let style =
        ProgressStyle::with_template("[{elapsed_precise}] {bar:24} {pos}/{len} runs done, {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> ");
    bar.set_style(style);
    bar.enable_steady_tick(Duration::from_millis(250));
    bar
}

/// The matrix's arguments, checked, and what they make: the problem, the
/// cases, the settings every case starts from and the output directory.
struct Plan {
    problem: Problem,
    cases: Vec<Case>,
    base: RunSettings,
    out: PathBuf,
}

/// Checks the flags in the order the messages have always come in.
fn plan(args: &BenchArgs) -> Result<Plan, BenchError> {
    if args.cold {
        return Err(BenchError::ColdWithoutStudy);
    }
    let problem = Problem::load(&args.problem).map_err(|source| BenchError::Problem {
        path: args.problem.clone(),
        source,
    })?;
    if args.repeats == 0 {
        return Err(BenchError::Repeats);
    }
    let kinds = backends(&args.solvers)?;
    let schemes = schemes(&args.schemes, &[problem.solver.collocation.scheme])?;
    let nodes = nodes(&args.nodes, &[problem.grid.nodes])?;
    if let Some(t) = args.jump_tol.filter(|t| !(t.is_finite() && *t > 0.0)) {
        return Err(BenchError::JumpTol(t));
    }
    let base = base_settings(&problem, args)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| crate::output::default_out(&args.problem, "bench"));
    crate::output::check_output_dir(&out, &BENCH_FILES, &[args.problem.as_path()])?;
    Ok(Plan {
        cases: cases(&kinds, &schemes, &nodes),
        problem,
        base,
        out,
    })
}

/// Runs the matrix; Ok(false) if a solve did not succeed, Err for bad input.
pub fn matrix(args: &BenchArgs) -> Result<bool, BenchError> {
    let plan = plan(args)?;
    let problem = &plan.problem;
    let matrix = &plan.cases;
    crate::outln!("machine: {}", machine());
    crate::outln!(
        "problem {}: {} run{} ({} solve{} each)",
        problem.name,
        matrix.len(),
        if matrix.len() == 1 { "" } else { "s" },
        args.repeats,
        if args.repeats == 1 { "" } else { "s" }
    );
    let bar = progress_bar(matrix.len() * args.repeats, args.quiet);
    let mut results = Vec::new();
    // Static optimization on each node count, solved at most once for every
    // case on it (a collocation's static start, the findings).
    let mut statics: Vec<Statics> = Vec::new();
    for case in matrix {
        let settings = settings_for(&plan.base, case);
        let backend = settings.settings();
        let k = match statics.iter().position(|s| s.grid() == settings.grid) {
            Some(k) => k,
            None => {
                statics.push(Statics::of_run(problem, &settings));
                statics.len() - 1
            }
        };
        let Some(r) = solve_case_with(
            problem,
            &settings,
            &backend,
            &statics[k],
            case,
            args.repeats,
            &bar,
        )?
        else {
            continue;
        };
        let line = format!(
            "{}: {} after {} iterations, {} (median of {})",
            case.describe(),
            r.sol.status.as_str(),
            r.sol.iterations,
            seconds(median(&r.walls)),
            r.walls.len()
        );
        bar.suspend(|| crate::outln!("{line}"));
        results.push(r);
    }
    bar.finish_and_clear();
    let cg_limit = plan.base.solver.shooting.time_limit_s;
    let table = tabulate(
        &mut results,
        problem,
        cg_limit,
        args.repeats,
        args.jump_tol.unwrap_or(DEFAULT_JUMP_TOL),
    );
    crate::outln!("\n{table}");
    let written = write_outputs(
        &plan.out,
        &results,
        &table,
        cg_limit,
        &args.problem,
        &OsimModel::from_problem(problem),
        &problem.name,
    )?;
    crate::outln!("wrote {} files to {}", written, plan.out.display());
    Ok(results.iter().all(|r| r.sol.status == Status::Solved))
}

/// The table of the runs `results` (in their order): each run's force
/// distance to the reference run (the Ipopt run with the most nodes) set,
/// then the Markdown table with its notes and the notes on jumps of the
/// objective larger than `jump_tol` between neighbouring meshes.
pub fn tabulate(
    results: &mut [RunResult],
    problem: &Problem,
    cg_limit: f64,
    repeats: usize,
    jump_tol: f64,
) -> String {
    let reference = add_distances(results);
    let mut table = markdown(results, problem, cg_limit, reference.as_deref(), repeats);
    table.push_str(&jump_notes(results, jump_tol));
    table
}

/// Solves one case with `backend` (any [`Backend`]; the matrix's are the
/// settings of `settings`) `repeats` times: the first solve's solution
/// with its findings and every solve's time and iterations (None if there
/// were no solves). `bar` shows the progress (`ProgressBar::hidden()`:
/// none).
pub fn solve_case(
    problem: &Problem,
    settings: &RunSettings,
    backend: &dyn Backend,
    case: &Case,
    repeats: usize,
    bar: &ProgressBar,
) -> Result<Option<RunResult>, BenchError> {
    let statics = Statics::of_run(problem, settings);
    solve_case_with(problem, settings, backend, &statics, case, repeats, bar)
}

/// [`solve_case`], with static optimization on the case's grid from
/// `statics` (the one owner of a run's, [`Statics`]), which other cases on
/// the same grid share: it is solved at most once there, for a
/// collocation's static start (`solver.start: static`) and for the
/// findings. A static start's solve time is counted in each solve's wall
/// time, as when every solve made it. (The static back-end's own solves
/// are what its case measures: they are not shared.)
pub fn solve_case_with(
    problem: &Problem,
    settings: &RunSettings,
    backend: &dyn Backend,
    statics: &Statics,
    case: &Case,
    repeats: usize,
    bar: &ProgressBar,
) -> Result<Option<RunResult>, BenchError> {
    let failed = |source| BenchError::Run {
        run: case.describe(),
        source,
    };
    let mut walls = Vec::new();
    let mut iterations = Vec::new();
    let mut first = None;
    let static_start_s = if repeats > 0
        && settings.warm_start.is_none()
        && backend.starts_from_static()
        && statics.grid() == settings.grid
    {
        let o = statics.outcome().map_err(|e| failed(e.clone()))?;
        o.solve_time_s
    } else {
        0.0
    };
    for r in 0..repeats {
        let mut progress = Progress {
            bar,
            what: format!("{} (solve {} of {})", case.describe(), r + 1, repeats),
        };
        progress.bar.set_message(progress.what.clone());
        let started = Instant::now();
        let outcome =
            run_backend_with(problem, settings, backend, statics, &mut progress).map_err(failed)?;
        walls.push(started.elapsed().as_secs_f64() + static_start_s);
        iterations.push(outcome.iterations);
        if first.is_none() {
            first = Some(outcome);
        }
        bar.inc(1);
    }
    Ok(first.map(|outcome| RunResult {
        case: case.clone(),
        sol: solution_from(problem, &outcome, statics),
        walls,
        iterations,
        distance: None,
    }))
}

/// The notes on neighbouring meshes of one back-end and scheme whose
/// objectives differ by more than `tol` (relative): another local optimum
/// or a failure rather than discretization error. Empty when none do.
pub fn jump_notes(results: &[RunResult], tol: f64) -> String {
    let mut s = String::new();
    for (i, a) in results.iter().enumerate() {
        let Some(b) = results.get(i + 1) else { break };
        if a.case.backend != b.case.backend || a.case.scheme != b.case.scheme {
            continue;
        }
        let (Some(ja), Some(jb)) = (a.sol.objective.total, b.sol.objective.total) else {
            continue;
        };
        let rel = (jb - ja).abs() / jb.abs().max(f64::MIN_POSITIVE);
        if rel > tol {
            let _ = writeln!(
                s,
                "- jump: {} to {}: the objective changes from {} to {} ({:.1} %, more than --jump-tol {}): another local optimum or a coarse mesh, not a converged answer.",
                a.case.id(),
                b.case.id(),
                sig(ja),
                sig(jb),
                100.0 * rel,
                tol
            );
        }
    }
    s
}

/// The reference of the force distance: the Ipopt run with the most nodes
/// (Hermite-Simpson before trapezoidal at equal nodes).
fn reference_index(results: &[RunResult]) -> Option<usize> {
    results
        .iter()
        .enumerate()
        .filter(|(_, r)| r.case.backend.is(BackendKind::Ipopt) && !r.sol.time.is_empty())
        .max_by_key(|(_, r)| (r.case.nodes, r.case.scheme == Some(Scheme::HermiteSimpson)))
        .map(|(i, _)| i)
}

/// Sets each run's force distance to the reference run's; returns the
/// reference's id.
fn add_distances(results: &mut [RunResult]) -> Option<String> {
    let k = reference_index(results)?;
    let id = results[k].case.id();
    let a = compare::from_solution(Path::new(&id), &results[k].sol).ok()?;
    for r in results.iter_mut() {
        let Ok(b) = compare::from_solution(Path::new(&r.case.id()), &r.sol) else {
            continue;
        };
        let Ok(c) = compare::compare(a.clone(), b) else {
            continue;
        };
        let per_muscle: Vec<(String, f64)> = c
            .muscles
            .iter()
            .map(|m| (m.name.clone(), m.rms_diff))
            .collect();
        let overall = (per_muscle.iter().map(|(_, d)| d * d).sum::<f64>()
            / per_muscle.len().max(1) as f64)
            .sqrt();
        r.distance = Some(Distance {
            reference: id.clone(),
            overall,
            per_muscle,
        });
    }
    Some(id)
}

/// Writes bench.csv, bench.md, history.csv and every run's outputs into
/// `out`; returns how many files.
fn write_outputs(
    out: &Path,
    results: &[RunResult],
    table: &str,
    cg_limit: f64,
    problem: &Path,
    model: &OsimModel,
    problem_name: &str,
) -> Result<usize, BenchError> {
    std::fs::create_dir_all(out).map_err(BenchError::write(out))?;
    let mut n = 0;
    for (name, text) in [
        ("bench.csv", csv(results, problem_name, cg_limit)),
        ("bench.md", table.to_string()),
        ("history.csv", history_csv(results)),
    ] {
        let p = out.join(name);
        // (Never into a FIFO, a device or through a link: refused.)
        crate::output::write_file_atomically(&p, text.as_bytes()).map_err(BenchError::write(&p))?;
        n += 1;
    }
    for r in results {
        let dir = out.join("runs").join(r.case.id());
        writers::check_output_dir(&dir, &[problem])?;
        n += writers::write_all(&r.sol, model, &dir)
            .map_err(BenchError::write(&dir))?
            .len();
    }
    Ok(n)
}
