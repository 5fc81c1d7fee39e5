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

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::backend::{BackendKind, Outcome, Silent, Status};
use crate::ocp::trajectory::interpolate;
use crate::ocp::{Ocp, Trajectory};
use crate::problem::Problem;
use crate::report::bench::{self, BenchArgs};
use crate::run::{run, solution, RunSettings};
use crate::solution::{writers, Objective, Solution};
use crate::transcription::Scheme;

/// Draws a study directory's figure from its CSV (the figures layer's
/// `plot::mesh_study::render_dir`, handed down by the command line, since
/// reports sit below figures).
pub type DrawStudy = fn(&Path) -> Result<Vec<PathBuf>, String>;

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

fn plan(args: &BenchArgs) -> Result<Plan, String> {
    if let Some(bad) = args
        .solvers
        .iter()
        .find(|s| s.trim().parse::<BackendKind>() != Ok(BackendKind::Ipopt))
    {
        return Err(format!(
            "--solvers {bad}: a mesh study (--study mesh) studies the collocation back-end; give --solvers ipopt or leave it out"
        ));
    }
    if args.repeats != 1 {
        return Err(format!(
            "--repeats {}: a mesh study solves each mesh once (its times are single runs)",
            args.repeats
        ));
    }
    let schemes = bench::schemes(
        &args.schemes,
        &[Scheme::Trapezoidal, Scheme::HermiteSimpson],
    )?;
    let mut nodes = bench::nodes(&args.nodes, &DEFAULT_NODES)?;
    nodes.sort();
    nodes.dedup();
    if nodes.len() < 2 {
        return Err(format!(
            "--nodes {}: a mesh study needs at least two meshes",
            nodes.first().copied().unwrap_or(0)
        ));
    }
    let jump_tol = args.jump_tol.unwrap_or(bench::DEFAULT_JUMP_TOL);
    if !(jump_tol.is_finite() && jump_tol > 0.0) {
        return Err(format!(
            "--jump-tol {jump_tol}: expected a positive relative tolerance (e.g. 0.05)"
        ));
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
pub fn study(args: &BenchArgs, problem: &Problem, draw: DrawStudy) -> Result<bool, String> {
    let plan = plan(args)?;
    let base = bench::base_settings(problem, args)?;
    crate::output::check_output_dir(&plan.out, &STUDY_FILES, &[args.problem.as_path()])
        .map_err(|e| e.to_string())?;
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

fn timed(problem: &Problem, settings: &RunSettings) -> Result<(Outcome, f64), String> {
    let started = Instant::now();
    let o = run(problem, settings, &mut Silent).map_err(|e| {
        format!(
            "{} {} nodes: {e}",
            settings.solver.collocation.scheme.name(),
            settings.grid.nodes
        )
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
) -> Result<(Vec<Row>, Vec<NamedSolution>), String> {
    let span = problem.ocp.tf - problem.ocp.t0;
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
            "{} {n} nodes: {} after {} iterations{}{}, objective {}",
            scheme.name(),
            sol.status.as_str(),
            warm.iterations_cell(),
            warm_from
                .map(|m| format!(" (warm from {m} nodes)"))
                .unwrap_or_default(),
            cold.as_ref()
                .map(|c| format!("; cold {} after {}", c.status.as_str(), c.iterations_cell()))
                .unwrap_or_default(),
            sol.objective
                .total
                .map(|j| format!("{j:.6}"))
                .unwrap_or_else(|| "n/a".into())
        );
        let solved = outcome.status == Status::Solved;
        trajectories.push(outcome.trajectory().filter(|_| solved).cloned());
        rows.push(Row {
            scheme,
            nodes: n,
            h: span / (n - 1) as f64,
            warm,
            warm_from,
            cold,
            objective: sol.objective,
            objective_change: None,
            objective_order: None,
            state_error: None,
            state_order: None,
            angle_error_deg: None,
            stimulation_on_bound: outcome
                .trajectory()
                .map(|t| on_bound(t, problem.ocp.bounds.stimulation)),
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

/// The share of the (node, muscle) stimulations within 1e-6 of a bound.
fn on_bound(t: &Trajectory, bounds: [f64; 2]) -> f64 {
    let mut on = 0usize;
    let mut all = 0usize;
    for u in &t.controls {
        for &s in u {
            all += 1;
            if (s - bounds[0]).abs() < 1e-6 || (bounds[1] - s).abs() < 1e-6 {
                on += 1;
            }
        }
    }
    if all == 0 {
        0.0
    } else {
        on as f64 / all as f64
    }
}

/// Relative state error of `t` against `reference` (module comment) and the
/// largest joint-angle difference (deg).
pub fn state_error(t: &Trajectory, reference: &Trajectory, joints: usize) -> (f64, f64) {
    let nx = reference.states.first().map_or(0, |x| x.len());
    let mut worst: f64 = 0.0;
    let mut angle: f64 = 0.0;
    for i in 0..nx {
        let r = reference.state_series(i);
        let lo = r.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = r.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let range = (hi - lo).max(1e-3);
        let mut e: f64 = 0.0;
        for (k, &time) in t.time.iter().enumerate() {
            let exact = reference
                .time
                .iter()
                .position(|&tr| (tr - time).abs() <= 1e-12 * (1.0 + time.abs()));
            let v = match exact {
                Some(j) => r[j],
                None => interpolate(&reference.time, &r, time),
            };
            e = e.max((t.states[k][i] - v).abs());
        }
        if !e.is_finite() {
            return (f64::NAN, f64::NAN);
        }
        worst = worst.max(e / range);
        if i < joints {
            angle = angle.max(e.to_degrees());
        }
    }
    (worst, angle)
}

/// The observed order from two errors on two spacings.
pub fn order(e_coarse: f64, e_fine: f64, h_coarse: f64, h_fine: f64) -> Option<f64> {
    let p = (e_coarse / e_fine).ln() / (h_coarse / h_fine).ln();
    (p.is_finite() && e_coarse > 0.0 && e_fine > 0.0).then_some(p)
}

/// Fills the changes, orders, errors and flags of one scheme's rows.
fn errors(rows: &mut [Row], trajectories: &[Option<Trajectory>], ocp: &Ocp, jump_tol: f64) {
    let joints = ocp.model.layout().joints;
    let finest = trajectories.last().and_then(|t| t.as_ref());
    for k in 0..rows.len() {
        if let (Some(t), Some(f)) = (&trajectories[k], finest) {
            let (e, a) = state_error(t, f, joints);
            rows[k].state_error = Some(e);
            rows[k].angle_error_deg = Some(a);
        }
        if k == 0 {
            continue;
        }
        let (hp, hk) = (rows[k - 1].h, rows[k].h);
        if let (Some(jp), Some(jk)) = (rows[k - 1].objective.total, rows[k].objective.total) {
            let d = (jk - jp).abs();
            rows[k].objective_change = Some(d);
            rows[k].jump = d > jump_tol * jk.abs().max(f64::MIN_POSITIVE);
            if let Some(dp) = rows[k - 1].objective_change {
                // d_{k-1} / d_k = (h_{k-2} / h_{k-1})^p for J_h = J + C h^p
                // on meshes refined by a constant ratio.
                rows[k].objective_order = order(dp, d, rows[k - 2].h, hp);
                rows[k].not_falling = d > dp;
            }
        }
        if k + 1 < rows.len() {
            if let (Some(ep), Some(ek)) = (rows[k - 1].state_error, rows[k].state_error) {
                rows[k].state_order = order(ep, ek, hp, hk);
            }
        }
    }
}

fn opt(x: Option<f64>, f: impl Fn(f64) -> String) -> String {
    x.map(f).unwrap_or_else(|| "n/a".into())
}

fn g6(x: f64) -> String {
    format!("{x:.6}")
}

fn e2(x: f64) -> String {
    format!("{x:.2e}")
}

/// The Markdown tables (one per scheme) and their notes.
fn markdown(rows: &[Row], problem: &Problem, plan: &Plan) -> String {
    let mut s = String::new();
    let cold = rows.iter().any(|r| r.cold.is_some());
    for &scheme in &plan.schemes {
        let rs: Vec<&Row> = rows.iter().filter(|r| r.scheme == scheme).collect();
        let _ = writeln!(s, "**{}**\n", scheme.name());
        let mut head = vec![
            "nodes",
            "h (ms)",
            "status",
            "iterations (warm from the coarser mesh)",
        ];
        if cold {
            head.push("iterations (cold)");
        }
        head.extend([
            "objective",
            "tracking",
            "terminal",
            "energy",
            "stimulation rate",
            "change from the coarser mesh",
            "order (objective)",
            "state error vs finest",
            "order (states)",
            "angle error vs finest (deg)",
            "stimulations on a bound",
            "flags",
        ]);
        let _ = writeln!(s, "| {} |", head.join(" | "));
        let _ = writeln!(
            s,
            "|{}",
            head.iter()
                .enumerate()
                .map(|(i, _)| if i == 2 || i + 1 == head.len() {
                    "---|"
                } else {
                    "---:|"
                })
                .collect::<String>()
        );
        for r in rs {
            let o = &r.objective;
            let mut row = vec![
                r.nodes.to_string(),
                format!("{:.3}", 1e3 * r.h),
                if r.warm.status == Status::Solved {
                    "solved".into()
                } else {
                    format!("{} ({})", r.warm.status.as_str(), r.warm.solver_status)
                },
                r.warm.iterations_cell(),
            ];
            if cold {
                row.push(r.cold.as_ref().map_or("n/a".into(), |c| {
                    if c.status == Status::Solved {
                        c.iterations_cell()
                    } else {
                        format!("{} ({})", c.iterations_cell(), c.status.as_str())
                    }
                }));
            }
            let mut flags = Vec::new();
            if r.jump {
                flags.push(format!("jump > {} %", 100.0 * plan.jump_tol));
            }
            if r.not_falling {
                flags.push("not falling".to_string());
            }
            row.extend([
                opt(o.total, g6),
                opt(o.tracking, g6),
                opt(o.terminal, g6),
                opt(o.energy, g6),
                opt(o.stimulation_rate, g6),
                opt(r.objective_change, e2),
                opt(r.objective_order, |p| format!("{p:.2}")),
                match r.state_error {
                    Some(0.0) => "0 (finest)".into(),
                    e => opt(e, e2),
                },
                opt(r.state_order, |p| format!("{p:.2}")),
                match r.angle_error_deg {
                    Some(0.0) => "0".into(),
                    e => opt(e, e2),
                },
                opt(r.stimulation_on_bound, |x| format!("{:.0} %", 100.0 * x)),
                flags.join(", "),
            ]);
            let _ = writeln!(s, "| {} |", row.join(" | "));
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(
        s,
        "Problem {}; machine: {}.",
        problem.name,
        bench::machine()
    );
    let _ = writeln!(
        s,
        "- iterations: the coarsest mesh from the scheme's default start (a+b: Hermite-Simpson after a trapezoidal solve of a iterations on the same grid), each finer one warm-started from the next coarser mesh's solution{}.",
        if cold {
            "; cold: the same mesh from its default start"
        } else {
            ""
        }
    );
    let _ = writeln!(
        s,
        "- state error: the largest difference of any state (joint angles and velocities, calcium, CE length) from the finest mesh's at the mesh's nodes, over that state's range; order: ln(e_coarse / e_fine) / ln(h_coarse / h_fine) between neighbouring meshes (objective: of successive changes). Trapezoidal collocation is of order 2, Hermite-Simpson of order 4 where the solution is smooth; stimulations on their bounds (a kink in time) and the energy's positive parts lower it."
    );
    let _ = writeln!(
        s,
        "- flags: `jump`, the objective differs from the coarser mesh's by more than {} % (--jump-tol {}); `not falling`, it changed more than between the two meshes before: another local optimum, or a failure, rather than discretization error.",
        100.0 * plan.jump_tol,
        plan.jump_tol
    );
    s
}

fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else {
        String::new()
    }
}

fn onum(x: Option<f64>) -> String {
    x.map(num).unwrap_or_default()
}

/// mesh_study.csv.
pub fn csv(rows: &[Row], problem: &str) -> String {
    let mut s = String::from(
        "problem,scheme,nodes,h_s,status,solver_status,iterations,start_stage_iterations,warm_from_nodes,wall_s,\
         cold_status,cold_iterations,cold_start_stage_iterations,cold_wall_s,cold_objective,\
         objective,tracking,terminal,energy,stimulation_rate,initial_state,objective_change,objective_order,\
         state_error,state_order,angle_error_deg,stimulation_on_bound,jump,not_falling\n",
    );
    for r in rows {
        let o = &r.objective;
        let c = r.cold.as_ref();
        let f: Vec<String> = vec![
            problem.replace([',', '\n', '\r'], ";"),
            r.scheme.name().into(),
            r.nodes.to_string(),
            num(r.h),
            r.warm.status.as_str().into(),
            r.warm.solver_status.clone(),
            r.warm.iterations.to_string(),
            r.warm
                .start_stage_iterations
                .map(|i| i.to_string())
                .unwrap_or_default(),
            r.warm_from.map(|n| n.to_string()).unwrap_or_default(),
            num(r.warm.wall_s),
            c.map(|c| c.status.as_str().to_string()).unwrap_or_default(),
            c.map(|c| c.iterations.to_string()).unwrap_or_default(),
            c.and_then(|c| c.start_stage_iterations)
                .map(|i| i.to_string())
                .unwrap_or_default(),
            c.map(|c| num(c.wall_s)).unwrap_or_default(),
            onum(c.and_then(|c| c.objective)),
            onum(o.total),
            onum(o.tracking),
            onum(o.terminal),
            onum(o.energy),
            onum(o.stimulation_rate),
            onum(o.initial_state),
            onum(r.objective_change),
            onum(r.objective_order),
            onum(r.state_error),
            onum(r.state_order),
            onum(r.angle_error_deg),
            onum(r.stimulation_on_bound),
            r.jump.to_string(),
            r.not_falling.to_string(),
        ];
        s.push_str(&f.join(","));
        s.push('\n');
    }
    s
}

fn write_outputs(
    out: &Path,
    rows: &[Row],
    sols: &[NamedSolution],
    table: &str,
    problem: &Problem,
    problem_path: &Path,
    draw: DrawStudy,
) -> Result<(), String> {
    let err = |p: &Path, e: std::io::Error| format!("cannot write {}: {e}", p.display());
    std::fs::create_dir_all(out).map_err(|e| err(out, e))?;
    let csv_text = csv(rows, &problem.name);
    for (name, text) in [
        ("mesh_study.csv", &csv_text),
        ("mesh_study.md", &table.to_string()),
    ] {
        let p = out.join(name);
        crate::output::write_file_atomically(&p, text.as_bytes()).map_err(|e| err(&p, e))?;
    }
    draw(out)?;
    let model = crate::interop::osim::OsimModel::from_problem(problem);
    for (id, sol) in sols {
        let dir = out.join("runs").join(id);
        writers::check_output_dir(&dir, &[problem_path]).map_err(|e| e.to_string())?;
        writers::write_all(sol, &model, &dir).map_err(|e| err(&dir, e))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_observed_order_of_a_known_power_law() {
        // e = C h^p: the order is p whatever C and the ratio of the spacings.
        for p in [1.0, 2.0, 4.0] {
            let e = |h: f64| 3.7 * h.powf(p);
            let got = order(e(0.02), e(0.01), 0.02, 0.01).unwrap();
            assert!((got - p).abs() < 1e-12, "{got} vs {p}");
            let got = order(e(0.018), e(0.009 * 0.9), 0.018, 0.0081).unwrap();
            assert!((got - p).abs() < 1e-12, "{got} vs {p}");
        }
        assert_eq!(order(0.0, 1.0, 0.02, 0.01), None);
    }

    fn trajectory(n: usize, f: impl Fn(f64) -> f64) -> Trajectory {
        let time: Vec<f64> = (0..n).map(|i| i as f64 / (n - 1) as f64).collect();
        Trajectory {
            states: time.iter().map(|&t| vec![f(t), 2.0 * f(t)]).collect(),
            controls: time.iter().map(|_| vec![0.0]).collect(),
            time,
        }
    }

    #[test]
    fn state_error_compares_at_the_coarse_nodes_over_the_range() {
        let fine = trajectory(5, |t| t);
        // Off by 0.1 at every node in the first component (range 1), by
        // 0.1 in the second too (range 2): the relative error is 0.1.
        let mut coarse = trajectory(3, |t| t);
        for x in &mut coarse.states {
            x[0] += 0.1;
            x[1] += 0.1;
        }
        let (e, angle) = state_error(&coarse, &fine, 1);
        assert!((e - 0.1).abs() < 1e-12, "{e}");
        assert!((angle - 0.1f64.to_degrees()).abs() < 1e-9, "{angle}");
        assert_eq!(state_error(&fine, &fine, 1), (0.0, 0.0));
    }
}
