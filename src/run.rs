//! Running a back-end on a problem: the one place that knows every
//! back-end and turns its result into a [`Solution`].

use std::time::Instant;

use serde_json::{json, Value};

use colloc_ipopt::{OptionValue, Options};

use crate::model::system::CeDynamics;
use crate::ocp::Ocp;
use crate::problem::Problem;
use crate::solution::{Solution, Status};
use crate::transcription::{Scheme, Transcription};

/// What a run is asked to do (the problem file's `solver` section, with the
/// command line's overrides applied).
#[derive(Debug, Clone)]
pub struct RunSettings {
    pub solver: String,
    pub scheme: Scheme,
    pub nodes: usize,
    /// Ipopt options on top of the problem file's.
    pub ipopt_overrides: Vec<(String, OptionValue)>,
}

impl RunSettings {
    /// The problem file's settings.
    pub fn from_problem(problem: &Problem) -> RunSettings {
        let s = &problem.file.solver;
        RunSettings {
            solver: s.name.clone(),
            scheme: Scheme::parse(&s.scheme).unwrap_or(Scheme::Trapezoidal),
            nodes: problem.file.grid.nodes,
            ipopt_overrides: Vec::new(),
        }
    }
}

/// A run that could not start (bad settings), as opposed to a solver that
/// ran and failed (a [`Solution`] with status `failed`).
#[derive(Debug, Clone, PartialEq)]
pub struct RunError(pub String);

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// Ipopt options of a problem: colloc's defaults, the file's `solver.ipopt`
/// map, then overrides. colloc's defaults on top of the wrapper's: the
/// constraint violation must fall below 1e-8 (unscaled), and the returned
/// point is not pushed back onto the original bounds after the last
/// evaluation (Ipopt's `honor_original_bounds yes` moves variables that
/// sit on a bound by ~1e-8 and so reopens the defects by ~1e-7).
pub fn ipopt_options(problem: &Problem, overrides: &[(String, OptionValue)]) -> Options {
    let mut o = Options::new();
    o.set("constr_viol_tol", 1e-8);
    o.set("honor_original_bounds", "no");
    for (k, v) in &problem.file.solver.ipopt {
        match v {
            Value::String(s) => {
                o.set(k, s.as_str());
            }
            Value::Number(n) => {
                o.set_number(k, n.as_f64().unwrap_or(f64::NAN));
            }
            _ => {}
        }
    }
    for (k, v) in overrides {
        o.set(k, v.clone());
    }
    o
}

/// Solves the problem with the chosen back-end.
pub fn run(problem: &Problem, settings: &RunSettings) -> Result<Solution, RunError> {
    match settings.solver.as_str() {
        "ipopt" => run_ipopt(problem, settings),
        "static" => {
            // The static back-end works on the problem's grid: --nodes resamples it.
            let mut p = problem.clone();
            p.file.grid.nodes = settings.nodes;
            crate::static_opt::run_static(&p).map_err(RunError)
        }
        "cg" => Err(RunError(
            "solver `cg` (the paper's conjugate-gradient shooting method) is not available in this version; \
             use `ipopt` or `static`"
                .into(),
        )),
        other => Err(RunError(format!("unknown solver `{other}`; expected one of: ipopt, static, cg"))),
    }
}

/// Direct collocation solved by Ipopt.
pub fn run_ipopt(problem: &Problem, settings: &RunSettings) -> Result<Solution, RunError> {
    if settings.nodes < 3 {
        return Err(RunError(format!(
            "--nodes: expected at least 3 nodes, got {}",
            settings.nodes
        )));
    }
    let ocp = Ocp::new(problem);
    let started = Instant::now();
    let ce = if problem.file.solver.muscle_dynamics == "explicit" {
        CeDynamics::Explicit
    } else {
        CeDynamics::Implicit
    };
    let mut nlp = Transcription::new(
        &ocp,
        settings.scheme,
        settings.nodes,
        problem.file.solver.start_stimulation,
        ce,
    );
    nlp.nominal_scaling = problem.file.solver.nlp_scaling == "nominal";
    let options = ipopt_options(problem, &settings.ipopt_overrides);
    let res = colloc_ipopt::solve(&mut nlp, &options)
        .map_err(|e| RunError(format!("Ipopt did not start: {e}")))?;
    let wall = started.elapsed().as_secs_f64();
    let x = res.x.clone();
    let parts = nlp.objective_parts(&x).unwrap_or_default();
    let max_defect = nlp.max_defect(&x);
    let kkt = kkt_residuals(&mut nlp, &x, &res.lambda, &res.z_lower, &res.z_upper);
    let (time, states, controls) = nlp.node_trajectory(&x);
    let status = if res.status.is_success() {
        Status::Solved
    } else if res.status.name() == "User_Requested_Stop" && res.callback_panic.is_none() {
        Status::Interrupted
    } else {
        Status::Failed
    };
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
    if nlp.failed_evaluations > 0 {
        message.push_str(&format!(
            "; {} evaluations failed (non-finite values)",
            nlp.failed_evaluations
        ));
    }
    let mut sol = Solution::new("ipopt", status, message);
    sol.scheme = Some(settings.scheme.name().into());
    sol.time = time;
    sol.states = states;
    sol.controls = controls;
    sol.objective = parts;
    sol.iterations = res.iterations;
    sol.solve_time_s = res.solve_time_s;
    sol.history = res.history.clone();
    let et = res.eval_times;
    let opts: serde_json::Map<String, Value> = options
        .effective()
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
    sol.extra.insert(
        "ipopt".into(),
        json!({
            "status": res.status.name(),
            "status_code": res.status.code(),
            "final_inf_pr": res.final_inf_pr,
            "final_inf_du": res.final_inf_du,
            "kkt": {
                "stationarity": kkt.0,
                "complementarity": kkt.1,
                "primal": max_defect,
                "note": "unscaled, at the returned point: max |grad f + J' lambda - z_L + z_U| over free variables; max |z (x - bound)|",
            },
            "max_defect": max_defect,
            "max_defect_note": "largest |constraint| at the returned point: collocation defects and, in the implicit form, the force-velocity residuals (divided by P)",
            "num_variables": colloc_nlp::Nlp::num_variables(&nlp),
            "num_constraints": colloc_nlp::Nlp::num_constraints(&nlp),
            "jacobian_nonzeros": colloc_nlp::Nlp::jacobian_structure(&nlp).len(),
            "hessian_nonzeros": colloc_nlp::Nlp::hessian_structure(&nlp).len(),
            "wall_time_s": wall,
            "evaluation_time_s": {
                "objective": et.objective_s, "gradient": et.gradient_s, "constraints": et.constraints_s,
                "jacobian": et.jacobian_s, "hessian": et.hessian_s, "total": et.total_s(),
            },
            "evaluation_calls": {
                "objective": et.objective_calls, "gradient": et.gradient_calls, "constraints": et.constraints_calls,
                "jacobian": et.jacobian_calls, "hessian": et.hessian_calls,
            },
            "evaluation_share": if res.solve_time_s > 0.0 { et.total_s() / res.solve_time_s } else { 0.0 },
            "options": opts,
        }),
    );
    Ok(sol)
}

/// Unscaled KKT residuals at x with Ipopt's multipliers: stationarity of
/// the Lagrangian over the free variables, and complementarity of the bounds.
fn kkt_residuals<P: colloc_nlp::Nlp>(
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
