//! bench.md: the Markdown table of the matrix (one row per case) and the
//! notes that say what its columns mean for these runs.

use std::fmt::Write as _;

use super::format::{median, min_max, num, seconds, sig};
use super::{joints, machine, RunResult};
use crate::backend::BackendKind;
use crate::problem::Problem;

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
    let head = header(&joints, with_initial, repeats);
    let _ = writeln!(s, "| {} |", head.join(" | "));
    let _ = writeln!(
        s,
        "|{}",
        head.iter()
            .enumerate()
            .map(|(i, _)| if i < 4 { "---|" } else { "---:|" })
            .collect::<String>()
    );
    for r in results {
        let row = row(r, &joints, with_initial, cg_limit);
        let _ = writeln!(s, "| {} |", row.join(" | "));
    }
    let _ = writeln!(s);
    s.push_str(&notes(results, problem, cg_limit, reference));
    s
}

/// The table's header: the optional `initial state` column only when a run
/// has that cost.
fn header(joints: &[String], with_initial: bool, repeats: usize) -> Vec<String> {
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
    head
}

/// The median wall time, with the range when there were several solves.
fn wall_cell(walls: &[f64]) -> String {
    let (lo, hi) = min_max(walls);
    if walls.len() > 1 {
        format!(
            "{} [{}, {}]",
            seconds(median(walls)),
            seconds(lo),
            seconds(hi)
        )
    } else {
        seconds(median(walls))
    }
}

/// Whether a run's solves took different iterations.
fn iterations_differ(r: &RunResult) -> bool {
    r.iterations.iter().any(|&i| i != r.iterations[0])
}

/// The iterations of a run that started from a trapezoidal stage.
fn start_stage(r: &RunResult) -> Option<usize> {
    r.sol
        .ipopt()
        .and_then(|i| i.start_stage.as_ref())
        .map(|st| st.iterations)
}

/// `a+b` for a staged run, `*` when the solves' iterations differ.
fn iterations_cell(r: &RunResult) -> String {
    let mut iters = r.sol.iterations.to_string();
    if let Some(a) = start_stage(r) {
        iters = format!("{a}+{iters}");
    }
    if iterations_differ(r) {
        iters.push('*');
    }
    iters
}

/// The tracking RMS per joint; static optimization takes the reference's
/// kinematics as given and has none.
fn tracking_cell(r: &RunResult, joints: &[String]) -> String {
    if r.case.backend.is(BackendKind::Static) {
        return "n/a".into();
    }
    let track: Vec<String> = joints
        .iter()
        .map(|j| match r.sol.tracking_rms_deg.get(j).copied().flatten() {
            Some(x) => format!("{x:.2}"),
            None => "n/a".into(),
        })
        .collect();
    track.join(" / ")
}

/// One run's row.
fn row(r: &RunResult, joints: &[String], with_initial: bool, cg_limit: f64) -> Vec<String> {
    let o = &r.sol.objective;
    let na = |x: Option<f64>| x.map(sig).unwrap_or_else(|| "n/a".into());
    let mut row = vec![
        r.case.backend.name().to_string(),
        r.case.scheme.map(|s| s.name()).unwrap_or("-").to_string(),
        r.case.nodes.to_string(),
        r.status_cell(cg_limit),
        iterations_cell(r),
        r.evaluations()
            .map(|e| e.to_string())
            .unwrap_or_else(|| "n/a".into()),
        wall_cell(&r.walls),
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
    row.push(tracking_cell(r, joints));
    row.push(match &r.distance {
        Some(d) if d.reference == r.case.id() => "0 (reference)".into(),
        Some(d) => format!("{:.1}", d.overall),
        None => "n/a".into(),
    });
    row
}

/// The notes under the table: what the columns mean, and the notes of the
/// back-ends that ran.
fn notes(
    results: &[RunResult],
    problem: &Problem,
    cg_limit: f64,
    reference: Option<&str>,
) -> String {
    let mut s = String::new();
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
    s.push_str(&backend_notes(results, cg_limit));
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
    if results.iter().any(iterations_differ) {
        let _ = writeln!(
            s,
            "- *: the iterations differ between the solves (the first solve's are shown)."
        );
    }
    if results.iter().any(|r| start_stage(r).is_some()) {
        let _ = writeln!(
            s,
            "- a+b iterations: a the start's own solves (`solver.start`: Hermite-Simpson's trapezoidal solve on the same grid; on 400 nodes and more, the mesh start's solves on coarser meshes), b the solve on the case's grid; the wall time covers both."
        );
    }
    s
}

/// The notes on cg's objective and time limit and on static
/// optimization's filter, when they ran.
fn backend_notes(results: &[RunResult], cg_limit: f64) -> String {
    let mut s = String::new();
    if results.iter().any(|r| r.case.backend.is(BackendKind::Cg)) {
        let _ = writeln!(
            s,
            "- cg's objective is Simpson's rule on the nodes, as in the paper (bench.csv: `objective_trapezoid`, the same trajectory scored by the trapezoidal rule); \
             each cg run is limited to {} s (solver.cg.time_limit_s; `--cg-time-limit`).",
            num(cg_limit)
        );
    }
    if results
        .iter()
        .any(|r| r.case.backend.is(BackendKind::Static))
    {
        let hz: Vec<String> = results
            .iter()
            .filter_map(|r| {
                r.sol
                    .static_opt()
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
    s
}
