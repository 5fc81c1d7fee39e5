//! `colloc bench PROBLEM --study mesh [--schemes ...] [--nodes ...]
//! [--cold] [--jump-tol REL]`: a mesh-refinement study of the collocation
//! back-end.
//!
//! Per scheme (default both), the meshes (default 26, 51, 101, 201, 401
//! nodes) are solved in ascending order, the coarsest from the scheme's
//! default start and each finer one warm-started from the solution on the
//! next coarser mesh (its point and multipliers, interpolated in time, as
//! `--warm-start` does). `--cold` also solves every mesh from its default
//! start, to compare the iterations. Each mesh is reported with its
//! objective (1) and its parts, the change of the objective from the next
//! coarser mesh and the order it implies, the state error against the
//! finest mesh of the same scheme and its observed order, the largest
//! joint-angle error, and the share of stimulations on a bound.
//!
//! - State error: over every state component (joint angles and
//!   velocities, each muscle's calcium and CE length), the largest
//!   difference at the mesh's nodes from the finest mesh's solution there,
//!   divided by that component's range over the finest solution (at least
//!   1e-3); the largest over components. The default meshes nest (each
//!   mesh's nodes are nodes of every finer one), so no interpolation
//!   enters; otherwise the finest solution is interpolated linearly.
//! - Observed order between meshes k-1 and k: ln(e_{k-1}/e_k) / ln(h_{k-1}/h_k)
//!   for the state errors e (not for the finest mesh, whose error is 0 by
//!   definition), and the same ratio of successive objective changes
//!   |J_{k-1} - J_{k-2}| / |J_k - J_{k-1}| for the objective (no
//!   reference needed). Near the finest mesh the state error includes the
//!   finest mesh's own error, which lowers the last observed order.
//! - Jumps: a mesh whose objective differs from the next coarser mesh's by
//!   more than `--jump-tol` (relative, default 0.05) is flagged `jump`,
//!   and one whose change is larger than the previous change
//!   `not falling`: signs of another local optimum, or of a failure, rather
//!   than of discretization error.
//!
//! Writes to DIR (default colloc-out/<problem>-mesh-study): `mesh_study.csv`
//! (every column unrounded), `mesh_study.md` (the tables and notes),
//! `mesh_study.svg` and `.png` (the log-log figure: state error and
//! objective change against the node spacing, with slopes 2 and 4, and the
//! iterations against the nodes) and `runs/ipopt-<scheme>-<nodes>/` (each
//! warm-chain solve's `colloc run` outputs).
//!
//! Exit codes: 0 every solve succeeded; 1 one did not (every output is
//! still written); 2 bad input.

mod errors;
mod table;

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::backend::{BackendKind, Outcome, Silent, Status};
use crate::ocp::Trajectory;
use crate::problem::Problem;
use crate::report::bench::{self, BenchArgs};
use crate::report::BenchError;
use crate::run::{run, solution, RunSettings};
use crate::solution::{writers, Objective, Solution};
use crate::transcription::Scheme;

use errors::{errors, on_bound};
pub use errors::{order, state_error};
pub use table::csv;
use table::markdown;

/// Draws a study directory's figure from its CSV (the figures layer's
/// `plot::mesh_study::render_dir`, handed down by the command line, since
/// reports sit below figures); its error is handed up as it is.
pub type DrawStudy = fn(&Path) -> Result<Vec<PathBuf>, Box<dyn std::error::Error + Send + Sync>>;

/// The meshes of a study unless `--nodes` says otherwise.
pub const DEFAULT_NODES: [usize; 5] = [26, 51, 101, 201, 401];

/// The files the study writes at the top of its output directory.
pub const STUDY_FILES: [&str; 4] = [
    "mesh_study.csv",
    "mesh_study.md",
    "mesh_study.svg",
    "mesh_study.png",
];

/// One solve: its status, iterations (the trapezoidal start's first, if
/// any), wall time and objective.
#[derive(Debug, Clone)]
pub struct Solve {
    pub status: Status,
    pub solver_status: String,
    pub iterations: usize,
    pub start_stage_iterations: Option<usize>,
    pub wall_s: f64,
    pub objective: Option<f64>,
}

impl Solve {
    fn of(outcome: &Outcome, wall_s: f64) -> Solve {
        let ip = outcome.ipopt();
        Solve {
            status: outcome.status,
            solver_status: ip.map(|r| r.status.clone()).unwrap_or_default(),
            iterations: outcome.iterations,
            start_stage_iterations: ip
                .and_then(|r| r.start_stage.as_ref())
                .map(|s| s.iterations),
            wall_s,
            objective: outcome.objective.as_ref().map(|o| o.total),
        }
    }

    /// `a+b` for a staged solve, else the iterations.
    pub fn iterations_cell(&self) -> String {
        match self.start_stage_iterations {
            Some(a) => format!("{a}+{}", self.iterations),
            None => self.iterations.to_string(),
        }
    }

    /// All the iterations the solve took (both stages).
    pub fn total_iterations(&self) -> usize {
        self.iterations + self.start_stage_iterations.unwrap_or(0)
    }
}

/// One mesh of one scheme.
#[derive(Debug, Clone)]
pub struct Row {
    pub scheme: Scheme,
    pub nodes: usize,
    /// Node spacing, s.
    pub h: f64,
    /// The warm chain's solve (the coarsest from the default start).
    pub warm: Solve,
    /// The nodes of the mesh it was warm-started from.
    pub warm_from: Option<usize>,
    /// The cold solve (`--cold`).
    pub cold: Option<Solve>,
    pub objective: Objective,
    /// |J - J of the next coarser mesh|.
    pub objective_change: Option<f64>,
    pub objective_order: Option<f64>,
    /// Relative state error against the finest mesh (0 for the finest).
    pub state_error: Option<f64>,
    pub state_order: Option<f64>,
    /// Largest joint-angle difference from the finest mesh, deg.
    pub angle_error_deg: Option<f64>,
    /// Share of the (node, muscle) stimulations on a bound (within 1e-6).
    pub stimulation_on_bound: Option<f64>,
    pub jump: bool,
    pub not_falling: bool,
}

/// A run's id (`ipopt-<scheme>-<nodes>`) and its solution.
type NamedSolution = (String, Solution);

/// The study's arguments, checked.
struct Plan {
    schemes: Vec<Scheme>,
    nodes: Vec<usize>,
    cold: bool,
    jump_tol: f64,
    out: PathBuf,
}

fn plan(args: &BenchArgs) -> Result<Plan, BenchError> {
    if let Some(bad) = args
        .solvers
        .iter()
        .find(|s| s.trim().parse::<BackendKind>() != Ok(BackendKind::Ipopt))
    {
        return Err(BenchError::StudySolvers(bad.clone()));
    }
    if args.repeats != 1 {
        return Err(BenchError::StudyRepeats(args.repeats));
    }
    let schemes = bench::schemes(
        &args.schemes,
        &[Scheme::Trapezoidal, Scheme::HermiteSimpson],
    )?;
    let mut nodes = bench::nodes(&args.nodes, &DEFAULT_NODES)?;
    nodes.sort();
    nodes.dedup();
    if nodes.len() < 2 {
        return Err(BenchError::StudyMeshes(nodes.first().copied().unwrap_or(0)));
    }
    let jump_tol = args.jump_tol.unwrap_or(bench::DEFAULT_JUMP_TOL);
    if !(jump_tol.is_finite() && jump_tol > 0.0) {
        return Err(BenchError::JumpTol(jump_tol));
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| crate::output::default_out(&args.problem, "mesh-study"));
    Ok(Plan {
        schemes,
        nodes,
        cold: args.cold,
        jump_tol,
        out,
    })
}

/// Entry point of `colloc bench --study mesh`: Ok(false) if a solve did
/// not succeed, Err for bad input.
pub fn study(args: &BenchArgs, problem: &Problem, draw: DrawStudy) -> Result<bool, BenchError> {
    let plan = plan(args)?;
    let base = bench::base_settings(problem, args)?;
    crate::output::check_output_dir(&plan.out, &STUDY_FILES, &[args.problem.as_path()])?;
    crate::outln!("machine: {}", bench::machine());
    crate::outln!(
        "problem {}: mesh study, {} x nodes {}, each mesh warm-started from the next coarser one{}",
        problem.name,
        plan.schemes
            .iter()
            .map(|s| s.name())
            .collect::<Vec<_>>()
            .join(", "),
        plan.nodes
            .iter()
            .map(|n| n.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        if plan.cold {
            ", and each from its cold start"
        } else {
            ""
        }
    );
    let mut rows = Vec::new();
    let mut sols = Vec::new();
    for &scheme in &plan.schemes {
        let (r, s) = chain(problem, &base, scheme, &plan)?;
        rows.extend(r);
        sols.extend(s);
    }
    let table = markdown(&rows, problem, &plan);
    crate::outln!("\n{table}");
    write_outputs(
        &plan.out,
        &rows,
        &sols,
        &table,
        problem,
        &args.problem,
        draw,
    )?;
    crate::outln!("wrote the mesh study to {}", plan.out.display());
    Ok(rows.iter().all(|r| {
        r.warm.status == Status::Solved
            && r.cold.as_ref().is_none_or(|c| c.status == Status::Solved)
    }))
}

fn settings(base: &RunSettings, scheme: Scheme, nodes: usize) -> RunSettings {
    let mut s = base.clone();
    s.solver.backend = BackendKind::Ipopt;
    s.solver.collocation.scheme = scheme;
    s.grid = s.grid.with_nodes(nodes);
    s
}

fn timed(problem: &Problem, settings: &RunSettings) -> Result<(Outcome, f64), BenchError> {
    let started = Instant::now();
    let o = run(problem, settings, &mut Silent).map_err(|source| BenchError::Run {
        run: format!(
            "{} {} nodes",
            settings.solver.collocation.scheme.name(),
            settings.grid.nodes
        ),
        source,
    })?;
    Ok((o, started.elapsed().as_secs_f64()))
}

/// One scheme's meshes: the warm chain (and the cold solves), then the
/// errors against its finest mesh.
fn chain(
    problem: &Problem,
    base: &RunSettings,
    scheme: Scheme,
    plan: &Plan,
) -> Result<(Vec<Row>, Vec<NamedSolution>), BenchError> {
    let mut rows: Vec<Row> = Vec::new();
    let mut trajectories: Vec<Option<Trajectory>> = Vec::new();
    let mut sols = Vec::new();
    let mut previous: Option<(usize, Solution)> = None;
    for &n in &plan.nodes {
        let mut s = settings(base, scheme, n);
        let warm_from = previous.as_ref().map(|(m, _)| *m);
        s.warm_start = previous
            .as_ref()
            .map(|(_, sol)| sol.warm_start(&problem.ocp));
        let (outcome, wall) = timed(problem, &s)?;
        let warm = Solve::of(&outcome, wall);
        let cold = if plan.cold {
            let c = settings(base, scheme, n);
            let (o, w) = timed(problem, &c)?;
            Some(Solve::of(&o, w))
        } else {
            None
        };
        let sol = solution(problem, &outcome);
        crate::outln!(
            "{} {n} nodes: {}",
            scheme.name(),
            progress_line(&sol, &warm, warm_from, cold.as_ref())
        );
        let solved = outcome.status == Status::Solved;
        trajectories.push(outcome.trajectory().filter(|_| solved).cloned());
        rows.push(Row {
            scheme,
            nodes: n,
            h: (problem.ocp.tf - problem.ocp.t0) / (n - 1) as f64,
            warm,
            warm_from,
            cold,
            objective: sol.objective,
            stimulation_on_bound: outcome
                .trajectory()
                .map(|t| on_bound(t, problem.ocp.bounds.stimulation)),
            objective_change: None,
            objective_order: None,
            state_error: None,
            state_order: None,
            angle_error_deg: None,
            jump: false,
            not_falling: false,
        });
        sols.push((format!("ipopt-{}-{n}", scheme.name()), sol.clone()));
        // A failed mesh is no start for the next one: it starts cold.
        previous = solved.then_some((n, sol));
    }
    errors(&mut rows, &trajectories, &problem.ocp, plan.jump_tol);
    Ok((rows, sols))
}

/// What a mesh's solve gave, after `<scheme> <n> nodes: `.
fn progress_line(
    sol: &Solution,
    warm: &Solve,
    warm_from: Option<usize>,
    cold: Option<&Solve>,
) -> String {
    format!(
        "{} after {} iterations{}{}, objective {}",
        sol.status.as_str(),
        warm.iterations_cell(),
        warm_from
            .map(|m| format!(" (warm from {m} nodes)"))
            .unwrap_or_default(),
        cold.map(|c| format!("; cold {} after {}", c.status.as_str(), c.iterations_cell()))
            .unwrap_or_default(),
        sol.objective
            .total
            .map(|j| format!("{j:.6}"))
            .unwrap_or_else(|| "n/a".into())
    )
}

fn write_outputs(
    out: &Path,
    rows: &[Row],
    sols: &[NamedSolution],
    table: &str,
    problem: &Problem,
    problem_path: &Path,
    draw: DrawStudy,
) -> Result<(), BenchError> {
    std::fs::create_dir_all(out).map_err(BenchError::write(out))?;
    let csv_text = csv(rows, &problem.name);
    for (name, text) in [
        ("mesh_study.csv", &csv_text),
        ("mesh_study.md", &table.to_string()),
    ] {
        let p = out.join(name);
        crate::output::write_file_atomically(&p, text.as_bytes()).map_err(BenchError::write(&p))?;
    }
    draw(out).map_err(BenchError::Figure)?;
    let model = crate::interop::osim::OsimModel::from_problem(problem);
    for (id, sol) in sols {
        let dir = out.join("runs").join(id);
        writers::check_output_dir(&dir, &[problem_path])?;
        writers::write_all(sol, &model, &dir).map_err(BenchError::write(&dir))?;
    }
    Ok(())
}
