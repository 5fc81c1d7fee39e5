//! `colloc bench PROBLEM.json [--solvers ipopt,cg,static]
//! [--schemes trapezoidal,hermite-simpson] [--nodes 26,51,101,201]
//! [--repeats K] [--out DIR] [--cg-time-limit S] [--cg-max-iter N]
//! [--ipopt NAME=VALUE]... [-q]`: every combination of back-end, scheme and
//! node count (static and cg have no scheme: once per node count), each
//! solved `K` times.
//!
//! Prints a Markdown table (back-end, scheme, nodes, status, iterations,
//! evaluations, wall time median [min, max] of the K solves, share of the
//! solve time in colloc's evaluations, the objective (1) and its parts, the
//! largest defect, the tracking RMS per joint, and the distance of each
//! solution's muscle forces to the finest-mesh Ipopt solution's) and writes
//! to DIR: `bench.csv` (the same rows, every column unrounded, and the
//! distance per muscle), `bench.md` (the table and its notes), `history.csv`
//! (objective and infeasibilities against iteration and seconds, one block
//! per run) and each run's outputs under `runs/<run>/` (`solution.json` and
//! the CSVs of `colloc run`), from which `colloc plot` draws.
//!
//! The wall time is the back-end's whole run (transcription set-up
//! included), measured around `backend::solve`; building the solution file
//! and its findings is not timed. The force distance is the RMS over every
//! muscle and node of the difference of the forces, the run's interpolated
//! linearly onto the reference's grid ([`crate::report::compare`]).
//!
//! A progress bar on stderr shows which run is going and how many remain
//! (not when stderr is not a terminal; `-q` hides it).
//!
//! Exit codes: 0 every solve succeeded; 1 one ran and did not succeed (a cg
//! run stopped by the time limit included; every output is still written);
//! 2 bad input.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use colloc_ipopt::OptionValue;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::backend::{BackendKind, IterationRecord, Observer, Status};
use crate::problem::Problem;
use crate::report::compare;
use crate::run::{run, solution, RunSettings};
use crate::solution::{writers, Solution};
use crate::transcription::Scheme;

/// Arguments of `colloc bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// The problem file (JSON).
    pub problem: PathBuf,
    /// Back-ends, comma separated: ipopt, cg, static (default: ipopt).
    #[arg(long, alias = "solver", value_delimiter = ',', num_args = 1..)]
    pub solvers: Vec<String>,
    /// Collocation schemes of the ipopt runs: trapezoidal, hermite-simpson
    /// (default: the problem file's).
    #[arg(long, alias = "scheme", value_delimiter = ',', num_args = 1..)]
    pub schemes: Vec<String>,
    /// Node counts, e.g. 26,51,101,201 (default: the problem file's).
    #[arg(long, alias = "mesh", value_delimiter = ',', num_args = 1..)]
    pub nodes: Vec<usize>,
    /// Solves of each combination; the table gives the median, min and max
    /// wall time.
    #[arg(long, default_value_t = 1)]
    pub repeats: usize,
    /// Output directory (default: colloc-out/<problem>-bench).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Wall-clock limit of each cg run, s (solver.cg.time_limit_s).
    #[arg(long, value_name = "SECONDS")]
    pub cg_time_limit: Option<f64>,
    /// Iteration limit of each cg run (solver.cg.max_iter).
    #[arg(long, value_name = "N")]
    pub cg_max_iter: Option<usize>,
    /// Extra Ipopt option NAME=VALUE for the ipopt runs (repeatable).
    #[arg(long = "ipopt", value_name = "NAME=VALUE")]
    pub ipopt: Vec<String>,
    /// Quiet: no progress bar.
    #[arg(long, short)]
    pub quiet: bool,
    /// A study instead of the matrix: `mesh`, the collocation back-end on
    /// refined meshes (default nodes 26,51,101,201,401, both schemes), each
    /// warm-started from the next coarser one, with the state error against
    /// the finest mesh and the observed orders (src/report/mesh_study.rs).
    #[arg(long, value_name = "STUDY")]
    pub study: Option<String>,
    /// Mesh study: also solve every mesh from its cold (default) start.
    #[arg(long)]
    pub cold: bool,
    /// Relative change of the objective between neighbouring meshes above
    /// which they are flagged as a jump (default 0.05).
    #[arg(long, value_name = "REL")]
    pub jump_tol: Option<f64>,
    /// Local optima: K starts per scheme and mesh (the default start and
    /// K-1 perturbed ones), the distinct optima with how often each was
    /// found (src/report/multistart.rs).
    #[arg(long, value_name = "K")]
    pub multistart: Option<usize>,
    /// Seed of --multistart's perturbed starts (default 1).
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
}

/// The default `--jump-tol`: a relative change of the objective between
/// neighbouring meshes (or parameter values, in `sweep collect`) above 5 %
/// is flagged.
pub const DEFAULT_JUMP_TOL: f64 = 0.05;

/// One combination of the matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Case {
    pub backend: BackendKind,
    /// The collocation scheme (ipopt only).
    pub scheme: Option<Scheme>,
    pub nodes: usize,
}

impl Case {
    /// The run's name: `ipopt-trapezoidal-101`, `static-101`, `cg-101`.
    pub fn id(&self) -> String {
        match self.scheme {
            Some(s) => format!("{}-{}-{}", self.backend.name(), s.name(), self.nodes),
            None => format!("{}-{}", self.backend.name(), self.nodes),
        }
    }

    fn describe(&self) -> String {
        match self.scheme {
            Some(s) => format!("{} {}, {} nodes", self.backend.name(), s.name(), self.nodes),
            None => format!("{}, {} nodes", self.backend.name(), self.nodes),
        }
    }
}

/// The distance of a run's forces to the reference run's.
#[derive(Debug, Clone, PartialEq)]
pub struct Distance {
    /// The reference run's id.
    pub reference: String,
    /// RMS over every muscle and node, N.
    pub overall: f64,
    /// RMS per muscle, N.
    pub per_muscle: Vec<(String, f64)>,
}

/// One combination's result: the first solve's solution and every solve's time.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub case: Case,
    pub sol: Solution,
    pub walls: Vec<f64>,
    pub iterations: Vec<usize>,
    pub distance: Option<Distance>,
}

impl RunResult {
    /// Whether a cg run stopped on its time limit.
    pub fn hit_time_limit(&self) -> bool {
        self.sol
            .cg
            .as_ref()
            .is_some_and(|c| c.status == "time_limit")
    }

    /// The status as the table shows it: `solved`, or what stopped the
    /// run (the back-end's own status).
    pub fn status_cell(&self, cg_limit: f64) -> String {
        if self.hit_time_limit() {
            return format!("time limit ({} s)", num(cg_limit));
        }
        let own = self
            .sol
            .ipopt
            .as_ref()
            .map(|r| r.status.clone())
            .or_else(|| self.sol.cg.as_ref().map(|r| r.status.clone()));
        match (self.sol.status, own) {
            (Status::Solved, _) => "solved".into(),
            (s, Some(o)) => format!("{} ({o})", s.as_str()),
            (s, None) => s.as_str().into(),
        }
    }

    /// Evaluations: Ipopt's objective evaluations, cg's
    /// objective-and-gradient evaluations; none for static.
    pub fn evaluations(&self) -> Option<usize> {
        if let Some(r) = &self.sol.ipopt {
            return Some(r.evaluation_calls.objective);
        }
        self.sol.cg.as_ref().map(|r| r.evaluations)
    }

    /// Share of the solve time in colloc's evaluations (Ipopt only: the cg
    /// report does not time its evaluations).
    pub fn evaluation_share(&self) -> Option<f64> {
        self.sol.ipopt.as_ref().map(|r| r.evaluation_share)
    }

    pub fn max_defect(&self) -> Option<f64> {
        self.sol.ipopt.as_ref().map(|r| r.max_defect)
    }
}

/// Median of a non-empty list (mean of the middle two for an even length).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let n = s.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

fn min_max(v: &[f64]) -> (f64, f64) {
    (
        v.iter().cloned().fold(f64::INFINITY, f64::min),
        v.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    )
}

/// A CSV number: shortest round-trip form, exponent notation when very
/// small or large; empty when not finite.
fn num(x: f64) -> String {
    if !x.is_finite() {
        String::new()
    } else if x == 0.0 || (1e-4..1e9).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

fn opt_num(x: Option<f64>) -> String {
    x.map(num).unwrap_or_default()
}

/// A CSV text field: commas and line breaks replaced (no quoting needed).
fn field(s: &str) -> String {
    s.replace([',', '\n', '\r'], ";")
}

/// Six significant digits, for the table.
fn sig(x: f64) -> String {
    if !x.is_finite() {
        return "n/a".into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let e = x.abs().log10().floor() as i32;
    if !(-3..6).contains(&e) {
        format!("{x:.4e}")
    } else {
        let d = (5 - e).max(0) as usize;
        format!("{x:.d$}")
    }
}

fn seconds(s: f64) -> String {
    if s < 0.01 {
        format!("{:.2} ms", 1e3 * s)
    } else if s < 1.0 {
        format!("{:.1} ms", 1e3 * s)
    } else if s < 10.0 {
        format!("{s:.2} s")
    } else {
        format!("{s:.1} s")
    }
}

/// Parses a comma list of back-ends.
fn backends(names: &[String]) -> Result<Vec<BackendKind>, String> {
    if names.is_empty() {
        return Ok(vec![BackendKind::Ipopt]);
    }
    let mut out = Vec::new();
    for n in names {
        let k = n
            .trim()
            .parse::<BackendKind>()
            .map_err(|e| format!("--solvers: {e}"))?;
        if !out.contains(&k) {
            out.push(k);
        }
    }
    Ok(out)
}

pub fn schemes(names: &[String], default: &[Scheme]) -> Result<Vec<Scheme>, String> {
    if names.is_empty() {
        return Ok(default.to_vec());
    }
    let mut out = Vec::new();
    for n in names {
        let s = n
            .trim()
            .parse::<Scheme>()
            .map_err(|e| format!("--schemes: {e}"))?;
        if !out.contains(&s) {
            out.push(s);
        }
    }
    Ok(out)
}

/// `--nodes`, or `default` if none is given; each node count checked.
pub fn nodes(given: &[usize], default: &[usize]) -> Result<Vec<usize>, String> {
    let nodes = if given.is_empty() {
        default.to_vec()
    } else {
        given.to_vec()
    };
    for &n in &nodes {
        crate::problem::check_nodes(n).map_err(|e| format!("--nodes (--mesh): {e}"))?;
    }
    Ok(nodes)
}

/// The matrix: back-ends in the given order, schemes, nodes ascending.
pub fn cases(backends: &[BackendKind], schemes: &[Scheme], nodes: &[usize]) -> Vec<Case> {
    let mut nodes = nodes.to_vec();
    nodes.sort();
    nodes.dedup();
    let mut out = Vec::new();
    for &backend in backends {
        if backend == BackendKind::Ipopt {
            for &s in schemes {
                for &n in &nodes {
                    out.push(Case {
                        backend,
                        scheme: Some(s),
                        nodes: n,
                    });
                }
            }
        } else {
            for &n in &nodes {
                out.push(Case {
                    backend,
                    scheme: None,
                    nodes: n,
                });
            }
        }
    }
    out
}

/// `NAME=VALUE` as an Ipopt option (numbers as numbers).
fn ipopt_option(kv: &str) -> Result<(String, OptionValue), String> {
    let Some((k, v)) = kv.split_once('=') else {
        return Err(format!("--ipopt: expected NAME=VALUE, got `{kv}`"));
    };
    let value = match v.parse::<f64>() {
        Ok(n) => OptionValue::from_number(k, n),
        Err(_) => OptionValue::Str(v.to_string()),
    };
    Ok((k.to_string(), value))
}

/// The settings every run starts from: the file's, with the flags applied.
pub(crate) fn base_settings(problem: &Problem, args: &BenchArgs) -> Result<RunSettings, String> {
    let mut settings = RunSettings::from_problem(problem);
    for kv in &args.ipopt {
        let (k, v) = ipopt_option(kv)?;
        settings.set_ipopt(&k, v);
    }
    settings.set_ipopt("print_level", OptionValue::Int(0));
    if let Some(t) = args.cg_time_limit {
        if !(t.is_finite() && t > 0.0) {
            return Err(format!(
                "--cg-time-limit: expected a positive time in s, got {t}"
            ));
        }
        settings.solver.shooting.time_limit_s = t;
    }
    if let Some(n) = args.cg_max_iter {
        if n == 0 {
            return Err("--cg-max-iter: expected at least 1 iteration".into());
        }
        settings.solver.shooting.max_iter = n;
    }
    settings
        .solver
        .shooting
        .validate()
        .map_err(|e| format!("solver.cg: {e}"))?;
    Ok(settings)
}

fn settings_for(base: &RunSettings, case: &Case) -> RunSettings {
    let mut s = base.clone();
    s.solver.backend = case.backend;
    if let Some(scheme) = case.scheme {
        s.solver.collocation.scheme = scheme;
    }
    s.grid = s.grid.with_nodes(case.nodes);
    s
}

/// The machine and build profile, in one line.
pub fn machine() -> String {
    let nproc = std::thread::available_parallelism()
        .map(|n| n.get().to_string())
        .unwrap_or_else(|_| "?".into());
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    let profile = if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    };
    format!("nproc {nproc}, CPU {cpu}; build profile {profile}")
}

/// Feeds the progress bar from the back-end's iterations.
struct Progress<'a> {
    bar: &'a ProgressBar,
    what: String,
}

impl Observer for Progress<'_> {
    fn iteration(&mut self, _: BackendKind, r: &IterationRecord) -> bool {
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

/// Runs the matrix; Ok(false) if a solve did not succeed, Err for bad input.
pub fn matrix(args: &BenchArgs) -> Result<bool, String> {
    if args.cold {
        return Err("--cold: only with --study mesh".into());
    }
    let problem =
        Problem::load(&args.problem).map_err(|e| format!("{}: {e}", args.problem.display()))?;
    if args.repeats == 0 {
        return Err("--repeats: expected at least 1".into());
    }
    let kinds = backends(&args.solvers)?;
    let schemes = schemes(&args.schemes, &[problem.solver.collocation.scheme])?;
    let nodes = nodes(&args.nodes, &[problem.grid.nodes])?;
    if let Some(t) = args.jump_tol.filter(|t| !(t.is_finite() && *t > 0.0)) {
        return Err(format!(
            "--jump-tol {t}: expected a positive relative tolerance (e.g. 0.05)"
        ));
    }
    let base = base_settings(&problem, args)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| crate::output::default_out(&args.problem, "bench"));
    crate::output::check_output_dir(&out, &BENCH_FILES, &[args.problem.as_path()])
        .map_err(|e| e.to_string())?;
    let matrix = cases(&kinds, &schemes, &nodes);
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
    for case in &matrix {
        let settings = settings_for(&base, case);
        let mut walls = Vec::new();
        let mut iterations = Vec::new();
        let mut first = None;
        for r in 0..args.repeats {
            let mut progress = Progress {
                bar: &bar,
                what: format!("{} (solve {} of {})", case.describe(), r + 1, args.repeats),
            };
            progress.bar.set_message(progress.what.clone());
            let started = Instant::now();
            let outcome = run(&problem, &settings, &mut progress)
                .map_err(|e| format!("{}: {e}", case.describe()))?;
            walls.push(started.elapsed().as_secs_f64());
            iterations.push(outcome.iterations);
            if first.is_none() {
                first = Some(outcome);
            }
            bar.inc(1);
        }
        let Some(outcome) = first else { continue };
        let sol = solution(&problem, &outcome);
        let line = format!(
            "{}: {} after {} iterations, {} (median of {})",
            case.describe(),
            sol.status.as_str(),
            sol.iterations,
            seconds(median(&walls)),
            walls.len()
        );
        bar.suspend(|| crate::outln!("{line}"));
        results.push(RunResult {
            case: *case,
            sol,
            walls,
            iterations,
            distance: None,
        });
    }
    bar.finish_and_clear();
    let reference = add_distances(&mut results);
    let cg_limit = base.solver.shooting.time_limit_s;
    let mut table = markdown(
        &results,
        &problem,
        cg_limit,
        reference.as_deref(),
        args.repeats,
    );
    table.push_str(&jump_notes(
        &results,
        args.jump_tol.unwrap_or(DEFAULT_JUMP_TOL),
    ));
    crate::outln!("\n{table}");
    let written = write_outputs(
        &out,
        &results,
        &table,
        cg_limit,
        &args.problem,
        &crate::interop::osim::OsimModel::from_problem(&problem),
        &problem.name,
    )?;
    crate::outln!("wrote {} files to {}", written, out.display());
    Ok(results.iter().all(|r| r.sol.status == Status::Solved))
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

/// The files `colloc bench` writes at the top of its output directory.
pub const BENCH_FILES: [&str; 3] = ["bench.csv", "bench.md", "history.csv"];

/// The reference of the force distance: the Ipopt run with the most nodes
/// (Hermite-Simpson before trapezoidal at equal nodes).
fn reference_index(results: &[RunResult]) -> Option<usize> {
    results
        .iter()
        .enumerate()
        .filter(|(_, r)| r.case.backend == BackendKind::Ipopt && !r.sol.time.is_empty())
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

/// The joints, in the first solution's order.
fn joints(results: &[RunResult]) -> Vec<String> {
    results
        .first()
        .map(|r| r.sol.joint_names())
        .unwrap_or_default()
}

fn muscles(results: &[RunResult]) -> Vec<String> {
    results
        .first()
        .map(|r| r.sol.muscle_names())
        .unwrap_or_default()
}

/// The Markdown table and its notes.
pub fn markdown(
    results: &[RunResult],
    problem: &Problem,
    cg_limit: f64,
    reference: Option<&str>,
    repeats: usize,
) -> String {
    let joints = joints(results);
    let with_initial = results
        .iter()
        .any(|r| r.sol.objective.initial_state.is_some_and(|x| x != 0.0));
    let mut s = String::new();
    let wall_head = if repeats > 1 {
        format!("wall time, median [min, max] of {repeats}")
    } else {
        "wall time".into()
    };
    let mut head = vec![
        "back-end".to_string(),
        "scheme".into(),
        "nodes".into(),
        "status".into(),
        "iterations".into(),
        "evaluations".into(),
        wall_head,
        "in colloc's evaluations".into(),
        "objective".into(),
        "tracking".into(),
        "terminal".into(),
        "energy".into(),
        "stimulation rate".into(),
    ];
    if with_initial {
        head.push("initial state".into());
    }
    head.push("largest defect".into());
    head.push(format!("tracking RMS {} (deg)", joints.join(" / ")));
    head.push("force distance (N)".into());
    let _ = writeln!(s, "| {} |", head.join(" | "));
    let _ = writeln!(
        s,
        "|{}",
        head.iter()
            .enumerate()
            .map(|(i, _)| if i < 4 { "---|" } else { "---:|" })
            .collect::<String>()
    );
    let mut differ = false;
    let mut staged = false;
    for r in results {
        let o = &r.sol.objective;
        let (lo, hi) = min_max(&r.walls);
        let wall = if r.walls.len() > 1 {
            format!(
                "{} [{}, {}]",
                seconds(median(&r.walls)),
                seconds(lo),
                seconds(hi)
            )
        } else {
            seconds(median(&r.walls))
        };
        let mut iters = r.sol.iterations.to_string();
        if let Some(st) = r.sol.ipopt.as_ref().and_then(|i| i.start_stage.as_ref()) {
            iters = format!("{}+{iters}", st.iterations);
            staged = true;
        }
        if r.iterations.iter().any(|&i| i != r.iterations[0]) {
            iters.push('*');
            differ = true;
        }
        let na = |x: Option<f64>| x.map(sig).unwrap_or_else(|| "n/a".into());
        let mut row = vec![
            r.case.backend.name().to_string(),
            r.case.scheme.map(|s| s.name()).unwrap_or("-").to_string(),
            r.case.nodes.to_string(),
            r.status_cell(cg_limit),
            iters,
            r.evaluations()
                .map(|e| e.to_string())
                .unwrap_or_else(|| "n/a".into()),
            wall,
            r.evaluation_share()
                .map(|x| format!("{:.0} %", 100.0 * x))
                .unwrap_or_else(|| "n/a".into()),
            na(o.total),
            na(o.tracking),
            na(o.terminal),
            na(o.energy),
            na(o.stimulation_rate),
        ];
        if with_initial {
            row.push(na(o.initial_state));
        }
        row.push(
            r.max_defect()
                .map(|d| format!("{d:.1e}"))
                .unwrap_or_else(|| "n/a".into()),
        );
        // Static optimization takes the reference's kinematics as given.
        let tracks = r.case.backend != BackendKind::Static;
        let track: Vec<String> = joints
            .iter()
            .map(|j| match r.sol.tracking_rms_deg.get(j).copied().flatten() {
                Some(x) if tracks => format!("{x:.2}"),
                _ => "n/a".into(),
            })
            .collect();
        row.push(if tracks {
            track.join(" / ")
        } else {
            "n/a".into()
        });
        row.push(match &r.distance {
            Some(d) if d.reference == r.case.id() => "0 (reference)".into(),
            Some(d) => format!("{:.1}", d.overall),
            None => "n/a".into(),
        });
        let _ = writeln!(s, "| {} |", row.join(" | "));
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "Problem {}; machine: {}.", problem.name, machine());
    let _ = writeln!(
        s,
        "- evaluations: Ipopt's objective evaluations (bench.csv has the count of every callback); \
         cg's objective-and-gradient evaluations (one integration and its adjoint each; bench.csv has the model evaluations)."
    );
    let _ = writeln!(
        s,
        "- in colloc's evaluations: the share of Ipopt's solve time spent in colloc's callbacks (the rest is Ipopt and MUMPS); \
         the cg report does not time its evaluations (n/a)."
    );
    if results.iter().any(|r| r.case.backend == BackendKind::Cg) {
        let _ = writeln!(
            s,
            "- cg's objective is Simpson's rule on the nodes, as in the paper (bench.csv: `objective_trapezoid`, the same trajectory scored by the trapezoidal rule); \
             each cg run is limited to {} s (solver.cg.time_limit_s; `--cg-time-limit`).",
            num(cg_limit)
        );
    }
    if results
        .iter()
        .any(|r| r.case.backend == BackendKind::Static)
    {
        let hz: Vec<String> = results
            .iter()
            .filter_map(|r| {
                r.sol
                    .static_opt
                    .as_ref()
                    .map(|st| format!("{:.1} Hz at {} nodes", st.filter.passband_hz, r.case.nodes))
            })
            .collect();
        let _ = writeln!(
            s,
            "- static optimization has no objective (1), no scheme and no tracking (it takes the reference's kinematics as given); \
             its NERD filter's passband is relative to the node spacing ({}).",
            hz.join(", ")
        );
    }
    match reference {
        Some(id) => {
            let _ = writeln!(
                s,
                "- force distance: RMS over every muscle and node of the difference between a run's muscle forces and {id}'s, \
                 the run's interpolated linearly onto {id}'s grid (as `colloc compare` does)."
            );
        }
        None => {
            let _ = writeln!(s, "- force distance: n/a (no Ipopt run to compare with).");
        }
    }
    if differ {
        let _ = writeln!(
            s,
            "- *: the iterations differ between the solves (the first solve's are shown)."
        );
    }
    if staged {
        let _ = writeln!(
            s,
            "- a+b iterations: Hermite-Simpson from the trapezoidal start (`solver.start`), a the trapezoidal solve's on the same grid, b its own; the wall time covers both."
        );
    }
    s
}

/// bench.csv.
pub fn csv(results: &[RunResult], problem: &str, cg_limit: f64) -> String {
    let joints = joints(results);
    let muscles = muscles(results);
    let mut head: Vec<String> = [
        "problem",
        "run",
        "solver",
        "scheme",
        "nodes",
        "status",
        "solver_status",
        "stopped_on_time_limit",
        "iterations",
        "iterations_differ",
        "evaluations",
        "objective_evaluations",
        "gradient_evaluations",
        "constraint_evaluations",
        "jacobian_evaluations",
        "hessian_evaluations",
        "model_evaluations",
        "repeats",
        "wall_median_s",
        "wall_min_s",
        "wall_max_s",
        "solve_time_s",
        "evaluation_time_s",
        "evaluation_share",
        "objective",
        "tracking",
        "terminal",
        "energy",
        "stimulation_rate",
        "initial_state",
        "objective_trapezoid",
        "max_defect",
        "final_inf_pr",
        "final_inf_du",
        "cg_time_limit_s",
        "static_passband_hz",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for j in &joints {
        head.push(format!("tracking_rms_{j}_deg"));
    }
    head.push("force_distance_N".into());
    for m in &muscles {
        head.push(format!("force_distance_{m}_N"));
    }
    head.push("reference_run".into());
    head.push("start_stage_iterations".into());
    let mut s = head.join(",");
    s.push('\n');
    for r in results {
        let o = &r.sol.objective;
        let ip = r.sol.ipopt.as_ref();
        let cg = r.sol.cg.as_ref();
        let (lo, hi) = min_max(&r.walls);
        let count = |f: fn(&crate::backend::collocation::IpoptReport) -> usize| {
            ip.map(|r| f(r).to_string()).unwrap_or_default()
        };
        let mut row: Vec<String> = vec![
            field(problem),
            r.case.id(),
            r.case.backend.name().into(),
            r.case.scheme.map(|s| s.name()).unwrap_or("").into(),
            r.case.nodes.to_string(),
            r.sol.status.as_str().into(),
            field(
                &ip.map(|r| r.status.clone())
                    .or_else(|| cg.map(|r| r.status.clone()))
                    .unwrap_or_default(),
            ),
            r.hit_time_limit().to_string(),
            r.sol.iterations.to_string(),
            r.iterations
                .iter()
                .any(|&i| i != r.iterations[0])
                .to_string(),
            r.evaluations().map(|e| e.to_string()).unwrap_or_default(),
            count(|r| r.evaluation_calls.objective),
            count(|r| r.evaluation_calls.gradient),
            count(|r| r.evaluation_calls.constraints),
            count(|r| r.evaluation_calls.jacobian),
            count(|r| r.evaluation_calls.hessian),
            cg.map(|c| c.model_evaluations.to_string())
                .unwrap_or_default(),
            r.walls.len().to_string(),
            num(median(&r.walls)),
            num(lo),
            num(hi),
            num(r.sol.solve_time_s),
            opt_num(ip.map(|r| r.evaluation_time_s.total)),
            opt_num(r.evaluation_share()),
            opt_num(o.total),
            opt_num(o.tracking),
            opt_num(o.terminal),
            opt_num(o.energy),
            opt_num(o.stimulation_rate),
            opt_num(o.initial_state),
            opt_num(cg.and_then(|c| c.objective_trapezoid.total)),
            opt_num(r.max_defect()),
            opt_num(ip.map(|r| r.final_inf_pr)),
            opt_num(ip.map(|r| r.final_inf_du)),
            if r.case.backend == BackendKind::Cg {
                num(cg_limit)
            } else {
                String::new()
            },
            opt_num(r.sol.static_opt.as_ref().map(|s| s.filter.passband_hz)),
        ];
        for j in &joints {
            row.push(opt_num(r.sol.tracking_rms_deg.get(j).copied().flatten()));
        }
        row.push(opt_num(r.distance.as_ref().map(|d| d.overall)));
        for m in &muscles {
            row.push(opt_num(r.distance.as_ref().and_then(|d| {
                d.per_muscle.iter().find(|(n, _)| n == m).map(|(_, x)| *x)
            })));
        }
        row.push(
            r.distance
                .as_ref()
                .map(|d| d.reference.clone())
                .unwrap_or_default(),
        );
        row.push(
            ip.and_then(|i| i.start_stage.as_ref())
                .map(|st| st.iterations.to_string())
                .unwrap_or_default(),
        );
        s.push_str(&row.join(","));
        s.push('\n');
    }
    s
}

/// history.csv: every run's iterations (the first solve's).
pub fn history_csv(results: &[RunResult]) -> String {
    let mut s = String::from("run,solver,scheme,nodes,iter,time_s,objective,inf_pr,inf_du\n");
    for r in results {
        for h in &r.sol.history {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{}",
                r.case.id(),
                r.case.backend.name(),
                r.case.scheme.map(|s| s.name()).unwrap_or(""),
                r.case.nodes,
                h.iter,
                num(h.time_s),
                num(h.objective),
                num(h.inf_pr),
                num(h.inf_du)
            );
        }
    }
    s
}

fn write_outputs(
    out: &Path,
    results: &[RunResult],
    table: &str,
    cg_limit: f64,
    problem: &Path,
    model: &crate::interop::osim::OsimModel,
    problem_name: &str,
) -> Result<usize, String> {
    let err = |p: &Path, e: std::io::Error| format!("cannot write {}: {e}", p.display());
    std::fs::create_dir_all(out).map_err(|e| err(out, e))?;
    let mut n = 0;
    for (name, text) in [
        ("bench.csv", csv(results, problem_name, cg_limit)),
        ("bench.md", table.to_string()),
        ("history.csv", history_csv(results)),
    ] {
        let p = out.join(name);
        // (Never into a FIFO, a device or through a link: refused.)
        crate::output::write_file_atomically(&p, text.as_bytes()).map_err(|e| err(&p, e))?;
        n += 1;
    }
    for r in results {
        let dir = out.join("runs").join(r.case.id());
        writers::check_output_dir(&dir, &[problem]).map_err(|e| e.to_string())?;
        n += writers::write_all(&r.sol, model, &dir)
            .map_err(|e| err(&dir, e))?
            .len();
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_lists() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&[]).is_nan());
    }

    #[test]
    fn the_matrix_runs_static_and_cg_once_per_node_count() {
        let c = cases(
            &[BackendKind::Ipopt, BackendKind::Static, BackendKind::Cg],
            &[Scheme::Trapezoidal, Scheme::HermiteSimpson],
            &[51, 26, 51],
        );
        let ids: Vec<String> = c.iter().map(Case::id).collect();
        assert_eq!(
            ids,
            [
                "ipopt-trapezoidal-26",
                "ipopt-trapezoidal-51",
                "ipopt-hermite-simpson-26",
                "ipopt-hermite-simpson-51",
                "static-26",
                "static-51",
                "cg-26",
                "cg-51"
            ]
        );
    }

    #[test]
    fn significant_digits() {
        assert_eq!(sig(0.631108123), "0.631108");
        assert_eq!(sig(12.3456789), "12.3457");
        assert_eq!(sig(2.5e-5), "2.5000e-5");
        assert_eq!(num(f64::NAN), "");
        assert_eq!(field("a,b"), "a;b");
    }
}
