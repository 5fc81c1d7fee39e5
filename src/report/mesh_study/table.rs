//! mesh_study.md (one table per scheme, and the notes) and
//! mesh_study.csv (every column unrounded).

use std::fmt::Write as _;

use super::{Plan, Row};
use crate::backend::Status;
use crate::problem::Problem;
use crate::report::bench;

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
pub(super) fn markdown(rows: &[Row], problem: &Problem, plan: &Plan) -> String {
    let mut s = String::new();
    let cold = rows.iter().any(|r| r.cold.is_some());
    for &scheme in &plan.schemes {
        let _ = writeln!(s, "**{}**\n", scheme.name());
        let head = header(cold);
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
        for r in rows.iter().filter(|r| r.scheme == scheme) {
            let row = row(r, cold, plan.jump_tol);
            let _ = writeln!(s, "| {} |", row.join(" | "));
        }
        let _ = writeln!(s);
    }
    s.push_str(&notes(problem, cold, plan.jump_tol));
    s
}

/// A scheme's table header; the cold iterations only when they ran.
fn header(cold: bool) -> Vec<&'static str> {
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
    head
}

/// The cold solve's iterations, with its status unless it solved.
fn cold_cell(cold: Option<&super::Solve>) -> String {
    cold.map_or("n/a".into(), |c| {
        if c.status == Status::Solved {
            c.iterations_cell()
        } else {
            format!("{} ({})", c.iterations_cell(), c.status.as_str())
        }
    })
}

/// `jump > 5 %`, `not falling`, both or none.
fn flags_cell(r: &Row, jump_tol: f64) -> String {
    let mut flags = Vec::new();
    if r.jump {
        flags.push(format!("jump > {} %", 100.0 * jump_tol));
    }
    if r.not_falling {
        flags.push("not falling".to_string());
    }
    flags.join(", ")
}

/// One mesh's row.
fn row(r: &Row, cold: bool, jump_tol: f64) -> Vec<String> {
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
        row.push(cold_cell(r.cold.as_ref()));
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
        flags_cell(r, jump_tol),
    ]);
    row
}

/// The notes under the tables.
fn notes(problem: &Problem, cold: bool, jump_tol: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Problem {}; machine: {}.",
        problem.name,
        bench::machine()
    );
    let _ = writeln!(
        s,
        "- iterations: the coarsest mesh from the scheme's default start (a+b: the start's own solves, of a iterations, then b on the mesh: Hermite-Simpson after a trapezoidal solve on the same grid; on 400 nodes and more, the mesh start's solves on coarser meshes), each finer one warm-started from the next coarser mesh's solution{}.",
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
        100.0 * jump_tol,
        jump_tol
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
