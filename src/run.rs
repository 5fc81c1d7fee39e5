//! One run of a problem: the problem file's settings with the command
//! line's overrides, solved by the chosen back-end, turned into a
//! [`Solution`] with its findings.

use colloc_ipopt::OptionValue;

use crate::backend::collocation::StartPoint;
use crate::backend::{
    self, static_opt, BackendError, BackendKind, Observer, Outcome, Settings, SolverSettings,
};
use crate::ocp::Grid;
use crate::problem::Problem;
use crate::solution::{self, Solution};

/// What a run is asked to do: the problem file's `solver` section and grid,
/// with the command line's overrides applied.
#[derive(Debug, Clone)]
pub struct RunSettings {
    /// Every back-end's settings, and the one to run.
    pub solver: SolverSettings,
    pub grid: Grid,
    /// A previous solution to start from (`--warm-start`).
    pub warm_start: Option<backend::WarmStart>,
}

impl RunSettings {
    /// The problem file's settings.
    pub fn from_problem(problem: &Problem) -> RunSettings {
        RunSettings {
            solver: problem.solver.clone(),
            grid: problem.grid,
            warm_start: None,
        }
    }

    /// The back-end this run uses.
    pub fn backend(&self) -> BackendKind {
        self.solver.backend
    }

    /// The chosen back-end's settings.
    pub fn settings(&self) -> Settings {
        self.solver.selected()
    }

    /// Adds an Ipopt option for the collocation back-end.
    pub fn set_ipopt(&mut self, name: &str, value: OptionValue) {
        self.solver.collocation.set_ipopt(name, value);
    }

    /// A name for the output directory: `ipopt-<scheme>` or the back-end's name.
    pub fn tag(&self) -> String {
        match self.backend() {
            BackendKind::Ipopt => format!("ipopt-{}", self.solver.collocation.scheme.name()),
            other => other.name().to_string(),
        }
    }
}

/// What a solution records of `problem` (its `Ocp`, name, file digest and
/// the subject's body mass), for [`solution::from_outcome`] and
/// [`solution::simulated`].
pub fn subject(problem: &Problem) -> solution::Subject<'_> {
    solution::Subject {
        ocp: &problem.ocp,
        name: &problem.name,
        file_sha256: problem.file_sha256.as_deref(),
        body_mass_kg: problem.body_mass_kg,
    }
}

/// Solves the problem with the chosen back-end: from the warm start if
/// there is one, else, for the collocation with `solver.start: static`,
/// from static optimization's solution on the run's grid.
pub fn run(
    problem: &Problem,
    settings: &RunSettings,
    observer: &mut dyn Observer,
) -> Result<Outcome, BackendError> {
    let from_static = match (&settings.warm_start, settings.backend()) {
        (None, BackendKind::Ipopt)
            if settings.solver.collocation.start_point() == StartPoint::Static =>
        {
            let o = static_opt::solve(&problem.ocp, &settings.grid, &settings.solver.static_opt)?;
            let r = o
                .static_result()
                .expect("static optimization gives a static result");
            Some(static_opt::start::start_from_static(&problem.ocp, r))
        }
        _ => None,
    };
    backend::solve(
        &problem.ocp,
        &settings.grid,
        &settings.settings(),
        settings.warm_start.as_ref().or(from_static.as_ref()),
        observer,
    )
}

/// `colloc check`'s evaluation of the model: at the collocation NLP's start
/// point (every collocation point, the problem file's scheme, CE dynamics and
/// start stimulation), then along the reference with every muscle off and
/// fully on (stimulation and calcium at their lower, then upper bound). The
/// first value that is not finite is the error, with where, what and the
/// state there.
pub fn check_evaluations(problem: &Problem) -> Result<(), String> {
    use crate::transcription::{memory_limit, NlpSize, Transcription};
    let c = &problem.solver.collocation;
    NlpSize::of(
        &problem.ocp,
        c.scheme,
        problem.grid.nodes,
        c.muscle_dynamics,
    )
    .check_memory(memory_limit())
    .map_err(|e| format!("grid.nodes: {e}"))?;
    let mut nlp = Transcription::new(
        &problem.ocp,
        c.scheme,
        &problem.grid,
        c.start_stimulation,
        c.muscle_dynamics,
    );
    let b = problem.ocp.bounds;
    let start = nlp.start_point();
    let cases = [
        ("at the NLP's start point".to_string(), start),
        (
            format!(
                "along the reference with the muscles off (stimulation {}, calcium {})",
                b.stimulation[0], b.calcium[0]
            ),
            nlp.reference_point(b.stimulation[0].max(b.calcium[0])),
        ),
        (
            format!(
                "along the reference with the muscles fully on (stimulation {}, calcium {})",
                b.stimulation[1], b.calcium[1]
            ),
            nlp.reference_point(b.stimulation[1].min(b.calcium[1])),
        ),
    ];
    for (what, x) in cases {
        if let Some(f) = nlp.diagnose(&x) {
            return Err(format!("the model cannot be evaluated {what}: {f}"));
        }
    }
    Ok(())
}

/// The solution of an outcome, with the paper's findings for a dynamic one.
pub fn solution(problem: &Problem, outcome: &Outcome) -> Solution {
    solution_with(problem, outcome, None)
}

/// [`run`], then [`solution`]. A dynamic back-end's findings compare with
/// static optimization on the run's grid, which does not depend on the
/// dynamic solve: it runs on a second thread meanwhile (Ipopt with MUMPS,
/// and the shooting, use one core), once the back-end's own checks
/// ([`backend::preflight`]) have passed. The numbers are those of `run`
/// then `solution`.
pub fn run_to_solution(
    problem: &Problem,
    settings: &RunSettings,
    observer: &mut dyn Observer,
) -> Result<(Outcome, Solution), BackendError> {
    if settings.backend() == BackendKind::Static {
        let outcome = run(problem, settings, observer)?;
        let sol = solution(problem, &outcome);
        return Ok((outcome, sol));
    }
    backend::preflight(&problem.ocp, &settings.grid, &settings.settings())?;
    let nodes = settings.grid.nodes;
    let (outcome, statics) = std::thread::scope(|s| {
        let statics = s.spawn(|| static_solution(problem, nodes));
        let outcome = run(problem, settings, observer);
        let statics = statics
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        (outcome, statics)
    });
    let outcome = outcome?;
    let sol = solution_with(problem, &outcome, Some((nodes, statics)));
    Ok((outcome, sol))
}

/// Static optimization of `problem` on `nodes` nodes over its horizon, as a
/// solution (None if it cannot run).
fn static_solution(problem: &Problem, nodes: usize) -> Option<Solution> {
    let grid = Grid::new(problem.ocp.t0, problem.ocp.tf, nodes);
    let st = backend::static_opt::solve(&problem.ocp, &grid, &problem.solver.static_opt).ok()?;
    Some(solution::from_outcome(&subject(problem), &st))
}

/// [`solution`], with static optimization on some number of nodes already
/// solved (`statics`), used if the solution has that many.
fn solution_with(
    problem: &Problem,
    outcome: &Outcome,
    statics: Option<(usize, Option<Solution>)>,
) -> Solution {
    let mut sol = solution::from_outcome(&subject(problem), outcome);
    // The paper compares with static optimization on the same grid.
    let statics = sol.controls.as_ref().and_then(|_| match statics {
        Some((nodes, st)) if nodes == sol.time.len() => st,
        _ => static_solution(problem, sol.time.len()),
    });
    let f = problem.ocp.model.linkage.hip.stride_frequency;
    let stride_period_s = (f > 0.0).then(|| 1.0 / f);
    sol.findings = crate::solution::findings::findings(&sol, statics.as_ref(), stride_period_s);
    sol
}
