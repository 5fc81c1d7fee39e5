//! bench.csv (one row per case, every column unrounded) and history.csv
//! (every run's iterations).

use std::fmt::Write as _;

use super::format::{field, median, min_max, num, opt_num};
use super::{joints, muscles, RunResult};
use crate::backend::collocation::IpoptReport;
use crate::backend::BackendKind;

/// bench.csv's columns before the per-joint and per-muscle ones.
const COLUMNS: [&str; 36] = [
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
];

/// bench.csv.
pub fn csv(results: &[RunResult], problem: &str, cg_limit: f64) -> String {
    let joints = joints(results);
    let muscles = muscles(results);
    let mut head: Vec<String> = COLUMNS.iter().map(|s| s.to_string()).collect();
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
        let mut row = run_cells(r, problem);
        row.extend(evaluation_cells(r));
        row.extend(time_cells(r));
        row.extend(objective_cells(r, cg_limit));
        for j in &joints {
            row.push(opt_num(r.sol.tracking_rms_deg.get(j).copied().flatten()));
        }
        row.extend(distance_cells(r, &muscles));
        row.push(
            r.sol
                .ipopt()
                .and_then(|i| i.start_stage.as_ref())
                .map(|st| st.iterations.to_string())
                .unwrap_or_default(),
        );
        s.push_str(&row.join(","));
        s.push('\n');
    }
    s
}

/// `problem` to `iterations_differ`: which run, and how it ended.
fn run_cells(r: &RunResult, problem: &str) -> Vec<String> {
    vec![
        field(problem),
        r.case.id(),
        r.case.backend.name().into(),
        r.case.scheme.map(|s| s.name()).unwrap_or("").into(),
        r.case.nodes.to_string(),
        r.sol.status.as_str().into(),
        field(r.sol.backend_status().unwrap_or_default()),
        r.hit_time_limit().to_string(),
        r.sol.iterations.to_string(),
        r.iterations
            .iter()
            .any(|&i| i != r.iterations[0])
            .to_string(),
    ]
}

/// `evaluations` to `model_evaluations`: the callbacks' counts.
fn evaluation_cells(r: &RunResult) -> Vec<String> {
    let ip = r.sol.ipopt();
    let count = |f: fn(&IpoptReport) -> usize| ip.map(|r| f(r).to_string()).unwrap_or_default();
    vec![
        r.evaluations().map(|e| e.to_string()).unwrap_or_default(),
        count(|r| r.evaluation_calls.objective),
        count(|r| r.evaluation_calls.gradient),
        count(|r| r.evaluation_calls.constraints),
        count(|r| r.evaluation_calls.jacobian),
        count(|r| r.evaluation_calls.hessian),
        r.sol
            .cg()
            .map(|c| c.model_evaluations.to_string())
            .unwrap_or_default(),
    ]
}

/// `repeats` to `evaluation_share`: the wall times and the share in
/// colloc's evaluations.
fn time_cells(r: &RunResult) -> Vec<String> {
    let (lo, hi) = min_max(&r.walls);
    vec![
        r.walls.len().to_string(),
        num(median(&r.walls)),
        num(lo),
        num(hi),
        num(r.sol.solve_time_s),
        opt_num(r.sol.ipopt().map(|r| r.evaluation_time_s.total)),
        opt_num(r.evaluation_share()),
    ]
}

/// `objective` to `static_passband_hz`: the objective and its parts, the
/// final infeasibilities and the back-ends' own settings.
fn objective_cells(r: &RunResult, cg_limit: f64) -> Vec<String> {
    let o = &r.sol.objective;
    let ip = r.sol.ipopt();
    vec![
        opt_num(o.total),
        opt_num(o.tracking),
        opt_num(o.terminal),
        opt_num(o.energy),
        opt_num(o.stimulation_rate),
        opt_num(o.initial_state),
        opt_num(r.sol.cg().and_then(|c| c.objective_trapezoid.total)),
        opt_num(r.max_defect()),
        opt_num(ip.map(|r| r.final_inf_pr)),
        opt_num(ip.map(|r| r.final_inf_du)),
        if r.case.backend.is(BackendKind::Cg) {
            num(cg_limit)
        } else {
            String::new()
        },
        opt_num(r.sol.static_opt().map(|s| s.filter.passband_hz)),
    ]
}

/// The force distance, overall and per muscle, and the reference run.
fn distance_cells(r: &RunResult, muscles: &[String]) -> Vec<String> {
    let mut row = vec![opt_num(r.distance.as_ref().map(|d| d.overall))];
    for m in muscles {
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
    row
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
