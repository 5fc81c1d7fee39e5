//! Direct collocation solved by Ipopt: the transcription's NLP
//! ([`crate::transcription`]) handed to the Ipopt wrapper (`colloc-ipopt`).

mod report;
mod settings;
mod warm;

use std::time::Instant;

use colloc_ipopt::{IpoptSolution, OptionValue, Options};
use colloc_nlp::Nlp;
use serde_json::{json, Value};

use super::{
    BackendError, BackendKind, IterationRecord, Observer, Outcome, Produced, Report, Status,
};
use crate::ocp::{Grid, Ocp};
use crate::transcription::{memory_limit, EvalFailure, NlpSize, Scheme, Transcription};
pub use report::{EvaluationTimes, IpoptReport, KktResiduals, PerEvaluation, StartStage};
pub use settings::{
    check_ipopt_option, mesh_sequence, mesh_sequence_text, CollocationSettings, OptionRefused,
    StartPoint, MESH_START_BASE,
};
pub use warm::NlpPoint;

/// Transcribes `ocp` on `grid` and solves the NLP with Ipopt, from the
/// transcription's own start, warm-started from a previous solution, or,
/// for a cold Hermite-Simpson solve with the trapezoidal start
/// ([`CollocationSettings::start_point`]), from the trapezoidal solution on
/// the same grid.
pub fn solve(
    ocp: &Ocp,
    grid: &Grid,
    settings: &CollocationSettings,
    start: Option<&super::WarmStart>,
    observer: &mut dyn Observer,
) -> Result<Outcome, BackendError> {
    check_size(ocp, grid, settings)?;
    if start.is_none() && settings.start_point_on(grid.nodes) == StartPoint::Mesh {
        return solve_by_mesh_sequence(ocp, grid, settings, observer);
    }
    if start.is_none() && settings.starts_from_trapezoidal(grid.nodes) {
        return solve_from_trapezoidal(ocp, grid, settings, observer);
    }
    solve_once(ocp, grid, settings, start, observer)
}

/// The Hermite-Simpson solve's settings after its trapezoidal start: Ipopt's
/// own rule for the constraint multipliers' step (`alpha_for_y primal`)
/// instead of the warm starts' `safer-min-dual-infeas`, unless the caller
/// sets one (a later option of the same name wins). The start is the
/// solution of the same grid, its multipliers mapped node for node, not
/// interpolated from another mesh; over the 25 Hermite-Simpson cells of
/// docs/convergence.md's matrix the warm starts' rule took 798 iterations
/// here against 760 (the flagship's 51 nodes 125 against 75).
fn same_grid_start(settings: &CollocationSettings) -> CollocationSettings {
    let mut s = settings.clone();
    s.ipopt.insert(0, ("alpha_for_y".into(), "primal".into()));
    s
}

/// The trapezoidal start of a Hermite-Simpson solve: the trapezoidal NLP on
/// the same grid from [`CollocationSettings::trapezoidal_stage_start`] (the
/// constant start, or on 400 nodes and more the mesh start; the same Ipopt
/// options, without an `output_file`, which the second solve writes), then
/// Hermite-Simpson from its point and multipliers. If the trapezoidal solve
/// does not succeed, Hermite-Simpson starts from the constant start; if it
/// was interrupted, its outcome is the run's. The outcome's iterations and
/// history (its times from the run's start), and the report's set-up and
/// evaluation times, are the Hermite-Simpson solve's; its `solve_time_s`
/// and the report's `wall_time_s` cover both solves; the report's
/// `start_stage` says what the first one did (a mesh start's coarse solves
/// included). Ipopt's limits (`max_iter`, `max_cpu_time`) apply to each
/// solve.
fn solve_from_trapezoidal(
    ocp: &Ocp,
    grid: &Grid,
    settings: &CollocationSettings,
    observer: &mut dyn Observer,
) -> Result<Outcome, BackendError> {
    let started = Instant::now();
    let mut first = settings.clone();
    first.scheme = Scheme::Trapezoidal;
    first.start = Some(settings.trapezoidal_stage_start(grid.nodes));
    first.ipopt.retain(|(k, _)| k != "output_file");
    let mut pre = solve(ocp, grid, &first, None, observer)?;
    // A mesh-started trapezoidal solve's coarse solves count in the stage.
    let coarse = all_iterations(&pre) - pre.iterations;
    let stage = StartStage {
        scheme: Scheme::Trapezoidal.name().into(),
        status: pre.ipopt().map(|r| r.status.clone()).unwrap_or_default(),
        iterations: all_iterations(&pre),
        objective: pre.objective.as_ref().map(|o| o.total),
        wall_time_s: started.elapsed().as_secs_f64(),
    };
    if pre.status == Status::Interrupted {
        // The run ends with the trapezoidal solve's iterate (its scheme
        // says so).
        pre.message
            .push_str("; interrupted during the trapezoidal start of a Hermite-Simpson run");
        if let Report::Ipopt(r) = &mut pre.report {
            r.start_stage = Some(stage);
        }
        return Ok(pre);
    }
    let warm = warm_start_from(&pre);
    // (From the constant start, when the trapezoidal solve gave no point,
    // the settings are the run's own.)
    let hs = match &warm {
        Some(_) => same_grid_start(settings),
        None => settings.clone(),
    };
    let mut o = solve_once(ocp, grid, &hs, warm.as_ref(), observer)?;
    let mesh_note = if coarse > 0 {
        format!(
            ", {coarse} of them on its mesh start's {} nodes",
            mesh_sequence_text(grid.nodes)
        )
    } else {
        String::new()
    };
    o.message.push_str(&if warm.is_some() {
        format!(
            "; started from the trapezoidal solution on the same grid ({} iterations, {:.2} s{mesh_note})",
            stage.iterations, stage.wall_time_s
        )
    } else {
        format!(
            "; the trapezoidal start gave no usable point (Ipopt {} after {} iterations), so it started from the constant start",
            stage.status, stage.iterations
        )
    });
    // The time a user waits for the Hermite-Simpson solution: both solves;
    // its iterations' times count from the run's start, after the first.
    o.solve_time_s += pre.solve_time_s;
    for rec in &mut o.history {
        rec.time_s += stage.wall_time_s;
    }
    if let Report::Ipopt(r) = &mut o.report {
        r.warm_start = None;
        r.wall_time_s = started.elapsed().as_secs_f64();
        r.start_stage = Some(stage);
    }
    Ok(o)
}

/// The `mesh` start ([`StartPoint::Mesh`]): the same scheme on the coarser
/// meshes of [`mesh_sequence`], the coarsest from the scheme's default
/// start (for Hermite-Simpson its trapezoidal stage), each finer one and
/// then the run's grid warm-started from the solution before it. A coarse
/// solve that does not succeed is no start: the next mesh starts from the
/// default start; an interrupted one ends the run with its outcome (on its
/// coarser grid, the message says so). The outcome is the run's grid's
/// solve; the report's `start_stage` sums the coarse solves (their
/// iterations, the last one's status and objective, their whole time), and
/// the message lists each mesh's iterations; `solve_time_s` and the
/// report's `wall_time_s` cover every solve. Ipopt's limits apply to each
/// solve, and the coarse solves write no `output_file`.
fn solve_by_mesh_sequence(
    ocp: &Ocp,
    grid: &Grid,
    settings: &CollocationSettings,
    observer: &mut dyn Observer,
) -> Result<Outcome, BackendError> {
    let started = Instant::now();
    let mut fine = settings.clone();
    // The scheme's own default start, which a mesh start never is: for the
    // coarsest mesh, and for the run's grid if the last coarse solve gave
    // no usable point.
    fine.start = Some(settings.scheme_start());
    let mut coarse = fine.clone();
    coarse.ipopt.retain(|(k, _)| k != "output_file");
    let meshes = mesh_sequence(grid.nodes);
    let mut warm: Option<super::WarmStart> = None;
    let mut notes = Vec::new();
    let mut stage: Option<StartStage> = None;
    let mut solve_time = 0.0;
    for &n in &meshes {
        let g = grid.with_nodes(n);
        let t = Instant::now();
        let mut o = solve(ocp, &g, &coarse, warm.as_ref(), observer)?;
        let iterations = all_iterations(&o);
        notes.push(format!("{n} nodes {iterations} iterations"));
        solve_time += o.solve_time_s;
        add_to_stage(
            &mut stage,
            settings,
            &o,
            iterations,
            t.elapsed().as_secs_f64(),
        );
        if o.status == Status::Interrupted {
            o.message.push_str(&format!(
                "; interrupted during the mesh start, on {n} nodes of {}",
                grid.nodes
            ));
            return Ok(o);
        }
        warm = warm_start_from(&o);
    }
    let mut o = solve(ocp, grid, &fine, warm.as_ref(), observer)?;
    if meshes.is_empty() {
        o.message.push_str(&format!(
            "; mesh start: no coarser mesh of at least {MESH_START_BASE} nodes, so the default start"
        ));
        return Ok(o);
    }
    o.message.push_str(&format!(
        "; mesh start: {}, then {} nodes{}",
        notes.join(", "),
        grid.nodes,
        if warm.is_some() {
            ""
        } else {
            " from the default start (the last coarse solve gave no usable point)"
        }
    ));
    o.solve_time_s += solve_time;
    let before = stage.as_ref().map_or(0.0, |s| s.wall_time_s);
    for rec in &mut o.history {
        rec.time_s += before;
    }
    if let Report::Ipopt(r) = &mut o.report {
        r.wall_time_s = started.elapsed().as_secs_f64();
        if warm.is_some() {
            r.start_stage = stage;
        }
    }
    Ok(o)
}

/// A solve's iterations with those of its start stage (Hermite-Simpson's
/// trapezoidal solve, a mesh start's coarse solves).
fn all_iterations(o: &Outcome) -> usize {
    o.iterations
        + o.ipopt()
            .and_then(|r| r.start_stage.as_ref())
            .map_or(0, |s| s.iterations)
}

/// Adds a coarse mesh's solve, of `iterations` (its start stage's too) and
/// `wall_s` seconds, to the mesh start's stage: the last one's status and
/// objective, the sums of iterations and time.
fn add_to_stage(
    stage: &mut Option<StartStage>,
    settings: &CollocationSettings,
    o: &Outcome,
    iterations: usize,
    wall_s: f64,
) {
    let st = stage.get_or_insert(StartStage {
        scheme: settings.scheme.name().into(),
        status: String::new(),
        iterations: 0,
        objective: None,
        wall_time_s: 0.0,
    });
    st.status = o.ipopt().map(|r| r.status.clone()).unwrap_or_default();
    st.iterations += iterations;
    st.objective = o.objective.as_ref().map(|p| p.total);
    st.wall_time_s += wall_s;
}

/// A start from an earlier solve (the trapezoidal stage of a
/// Hermite-Simpson run, a coarser mesh): its trajectory and Ipopt's point,
/// if it solved and has one.
fn warm_start_from(o: &Outcome) -> Option<super::WarmStart> {
    match (&o.status, &o.produced, o.ipopt()) {
        (Status::Solved, Produced::Trajectory(tr), Some(r)) if r.point.is_some() => {
            Some(super::WarmStart {
                trajectory: tr.clone(),
                ce_velocity: None,
                point: r.point.clone(),
            })
        }
        _ => None,
    }
}

/// The grid's node count and the NLP's estimated memory, checked before
/// anything of the size of the grid is allocated (and, for a staged run,
/// for the scheme asked for, before the trapezoidal start).
pub fn check_size(
    ocp: &Ocp,
    grid: &Grid,
    settings: &CollocationSettings,
) -> Result<(), BackendError> {
    if grid.nodes < 3 {
        return Err(BackendError::TooFewNodes(grid.nodes));
    }
    NlpSize::of(ocp, settings.scheme, grid.nodes, settings.muscle_dynamics)
        .check_memory(memory_limit())
        .map_err(|e| BackendError::TooLarge(e.to_string()))
}

/// One Ipopt solve of the transcription, from `start` or else the
/// transcription's own (its scheme's settings; the size checked by
/// [`solve`]).
fn solve_once(
    ocp: &Ocp,
    grid: &Grid,
    settings: &CollocationSettings,
    start: Option<&super::WarmStart>,
    observer: &mut dyn Observer,
) -> Result<Outcome, BackendError> {
    let started = Instant::now();
    let mut nlp = Transcription::new(
        ocp,
        settings.scheme,
        grid,
        settings.start_stimulation,
        settings.muscle_dynamics,
    );
    nlp.scaling = settings.nlp_scaling;
    let options = settings.ipopt_options();
    let warm = start.map(|s| nlp.warm_start(s));
    let stop = observer.stop_flag();
    let mut watch = |it: &colloc_nlp::Iterate| {
        observer.iteration(BackendKind::Ipopt.name(), &IterationRecord::from(it))
    };
    let mut solver = colloc_ipopt::Solver::new(&options).observer(&mut watch);
    if let Some(w) = &warm {
        solver = solver.start(w);
    }
    if let Some(flag) = stop.as_deref() {
        solver = solver.stop_flag(flag);
    }
    let setup = started.elapsed().as_secs_f64();
    let res = solver
        .solve(&mut nlp)
        .map_err(|e| BackendError::Ipopt(e.to_string()))?;
    let wall = started.elapsed().as_secs_f64();
    let x = res.x.clone();
    // None where the model cannot be evaluated at the returned point: the
    // solution file then says null, not a perfect-looking 0.
    let parts = nlp.objective_parts(&x);
    let mut report = ipopt_report(
        &mut nlp,
        &res,
        &options.effective_with_start(warm.as_ref()),
        wall,
    );
    if res.finalized {
        report.point = Some(nlp.nlp_point(&res.x, &res.lambda, &res.z_lower, &res.z_upper));
    }
    report.setup_time_s = setup;
    report.warm_start = warm.as_ref().map(|w| {
        if w.has_multipliers() {
            "primal and multipliers".to_string()
        } else {
            "primal".to_string()
        }
    });
    Ok(Outcome {
        backend: BackendKind::Ipopt.name().to_string(),
        status: status_of(&res),
        message: message(&res, nlp.failed_evaluations, nlp.first_failure.as_ref()),
        scheme: Some(settings.scheme),
        produced: Produced::Trajectory(nlp.node_trajectory(&x)),
        objective: parts,
        iterations: res.iterations,
        solve_time_s: res.solve_time_s,
        history: res.history.iter().map(IterationRecord::from).collect(),
        report: Report::Ipopt(Box::new(report)),
    })
}

/// The back-end status of Ipopt's answer: solved, interrupted (a stop the
/// observer asked for, not a panicking callback) or failed.
fn status_of(res: &IpoptSolution) -> Status {
    if res.status.is_success() {
        Status::Solved
    } else if res.status == colloc_ipopt::SolveStatus::UserRequestedStop
        && res.callback_panic.is_none()
    {
        Status::Interrupted
    } else {
        Status::Failed
    }
}

/// The run's one-line summary.
fn message(res: &IpoptSolution, failed_evaluations: usize, first: Option<&EvalFailure>) -> String {
    let mut message = format!(
        "Ipopt {} (status {}) after {} iterations; primal infeasibility {:.3e}, dual infeasibility {:.3e}",
        res.status.name(),
        res.status.code(),
        res.iterations,
        res.final_inf_pr,
        res.final_inf_du
    );
    if let Some(p) = &res.callback_panic {
        message.push_str(&format!("; an evaluation panicked: {p}"));
    }
    if failed_evaluations > 0 {
        message.push_str(&format!(
            "; {failed_evaluations} evaluations failed (non-finite values)"
        ));
        if let Some(f) = first {
            message.push_str(&format!(", the first {f}"));
        }
    }
    message
}

/// Ipopt's statistics, the NLP's size and the KKT residuals at the returned point.
fn ipopt_report(
    nlp: &mut Transcription,
    res: &IpoptSolution,
    options: &Options,
    wall: f64,
) -> IpoptReport {
    let max_defect = nlp.max_defect(&res.x);
    let (stationarity, complementarity) =
        kkt_residuals(nlp, &res.x, &res.lambda, &res.z_lower, &res.z_upper);
    let et = res.eval_times;
    let options: serde_json::Map<String, Value> = options
        .iter()
        .map(|(k, v)| {
            let v = match v {
                OptionValue::Str(s) => json!(s),
                OptionValue::Num(n) => json!(n),
                OptionValue::Int(i) => json!(i),
            };
            (k.to_string(), v)
        })
        .collect();
    IpoptReport {
        status: res.status.name().to_string(),
        status_code: res.status.code(),
        final_inf_pr: res.final_inf_pr,
        final_inf_du: res.final_inf_du,
        kkt: KktResiduals {
            stationarity,
            complementarity,
            primal: max_defect,
            note: "unscaled, at the returned point: max |grad f + J' lambda - z_L + z_U| over free variables; max |z (x - bound)|".into(),
        },
        max_defect,
        max_defect_note: "largest |constraint| at the returned point: collocation defects and, in the implicit form, the force-velocity residuals (divided by P)".into(),
        num_variables: nlp.num_variables(),
        num_constraints: nlp.num_constraints(),
        jacobian_nonzeros: nlp.jacobian_structure().len(),
        hessian_nonzeros: nlp.hessian_structure().len(),
        wall_time_s: wall,
        setup_time_s: 0.0,
        evaluation_time_s: EvaluationTimes {
            each: PerEvaluation {
                objective: et.objective_s,
                gradient: et.gradient_s,
                constraints: et.constraints_s,
                jacobian: et.jacobian_s,
                hessian: et.hessian_s,
            },
            total: et.total_s(),
        },
        evaluation_calls: PerEvaluation {
            objective: et.objective_calls,
            gradient: et.gradient_calls,
            constraints: et.constraints_calls,
            jacobian: et.jacobian_calls,
            hessian: et.hessian_calls,
        },
        evaluation_share: if res.solve_time_s > 0.0 {
            et.total_s() / res.solve_time_s
        } else {
            0.0
        },
        options,
        warm_start: None,
        start_stage: None,
        point: None,
    }
}

/// Unscaled KKT residuals at x with Ipopt's multipliers: stationarity of
/// the Lagrangian over the free variables, and complementarity of the bounds.
fn kkt_residuals<P: Nlp>(
    nlp: &mut P,
    x: &[f64],
    lambda: &[f64],
    zl: &[f64],
    zu: &[f64],
) -> (f64, f64) {
    let n = nlp.num_variables();
    let (mut lo, mut hi) = (vec![0.0; n], vec![0.0; n]);
    nlp.variable_bounds(&mut lo, &mut hi);
    let mut grad = vec![0.0; n];
    if !nlp.gradient(x, &mut grad)
        || lambda.len() != nlp.num_constraints()
        || zl.len() != n
        || zu.len() != n
    {
        return (f64::NAN, f64::NAN);
    }
    let structure = nlp.jacobian_structure().to_vec();
    let mut jac = vec![0.0; structure.len()];
    if !nlp.jacobian_values(x, &mut jac) {
        return (f64::NAN, f64::NAN);
    }
    for (k, &(r, c)) in structure.iter().enumerate() {
        grad[c] += jac[k] * lambda[r];
    }
    let mut stat: f64 = 0.0;
    let mut comp: f64 = 0.0;
    for i in 0..n {
        if lo[i] == hi[i] {
            continue; // fixed: a parameter, not a variable
        }
        stat = stat.max((grad[i] - zl[i] + zu[i]).abs());
        if lo[i].is_finite() {
            comp = comp.max((zl[i] * (x[i] - lo[i])).abs());
        }
        if hi[i].is_finite() {
            comp = comp.max((zu[i] * (hi[i] - x[i])).abs());
        }
    }
    (stat, comp)
}
