//! One run of a problem: the problem file's settings with the command
//! line's overrides, solved by the chosen back-end, turned into a
//! [`Solution`] with its findings.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;

use colloc_ipopt::OptionValue;

use crate::backend::{
    self, static_opt, Backend, BackendError, BackendKind, Observer, Outcome, Settings,
    SolverSettings,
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

/// Static optimization on a run's grid, solved at most once per run and
/// shared by everything of the run that needs it: the collocation's start
/// (`solver.start: static`), the findings and the figures (`--plot`). The
/// first to ask solves it; one asking meanwhile, on another thread, waits
/// for that result.
pub struct Statics<'a> {
    problem: &'a Problem,
    grid: Grid,
    settings: static_opt::StaticSettings,
    outcome: OnceLock<Result<Outcome, BackendError>>,
    solution: OnceLock<Option<Solution>>,
    solves: AtomicUsize,
}

impl<'a> Statics<'a> {
    /// Static optimization of `problem` on `grid` with `settings`, not yet
    /// solved.
    pub fn new(problem: &'a Problem, grid: Grid, settings: &static_opt::StaticSettings) -> Self {
        Statics {
            problem,
            grid,
            settings: settings.clone(),
            outcome: OnceLock::new(),
            solution: OnceLock::new(),
            solves: AtomicUsize::new(0),
        }
    }

    /// That of a run: on its grid, with its static settings.
    pub fn of_run(problem: &'a Problem, settings: &RunSettings) -> Self {
        Statics::new(problem, settings.grid, &settings.solver.static_opt)
    }

    /// The grid it is solved on.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// Static optimization's outcome, solved on the first call.
    pub fn outcome(&self) -> Result<&Outcome, &BackendError> {
        self.outcome
            .get_or_init(|| {
                self.solves.fetch_add(1, Ordering::Relaxed);
                static_opt::solve(&self.problem.ocp, &self.grid, &self.settings)
                    .map_err(BackendError::from)
            })
            .as_ref()
    }

    /// Its solution (None if it could not run).
    pub fn solution(&self) -> Option<&Solution> {
        self.solution
            .get_or_init(|| {
                let o = self.outcome().ok()?;
                Some(solution::from_outcome(&subject(self.problem), o))
            })
            .as_ref()
    }

    /// How many times static optimization was solved here: 0 or 1.
    pub fn solves(&self) -> usize {
        self.solves.load(Ordering::Relaxed)
    }

    /// Its solution, if it was asked for (without solving it now).
    pub fn into_solution(self) -> Option<Solution> {
        self.solution.into_inner().flatten()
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
    run_with(
        problem,
        settings,
        &Statics::of_run(problem, settings),
        observer,
    )
}

/// [`run`], with static optimization on the run's grid from `statics` (for
/// `solver.start: static`).
pub fn run_with(
    problem: &Problem,
    settings: &RunSettings,
    statics: &Statics,
    observer: &mut dyn Observer,
) -> Result<Outcome, BackendError> {
    run_backend_with(problem, settings, &settings.settings(), statics, observer)
}

/// Solves the problem with `backend` (any [`Backend`]) on the run's grid,
/// from the run's warm start if there is one, else, if the back-end asks
/// for it ([`Backend::starts_from_static`]), from static optimization's
/// solution on the run's grid. [`run`] is this with the back-end the
/// settings choose.
pub fn run_backend(
    problem: &Problem,
    settings: &RunSettings,
    backend: &dyn Backend,
    observer: &mut dyn Observer,
) -> Result<Outcome, BackendError> {
    run_backend_with(
        problem,
        settings,
        backend,
        &Statics::of_run(problem, settings),
        observer,
    )
}

/// Refuses a back-end whose name would not be its own key of
/// `solution.json` ([`solution::check_backend_name`]).
fn check_name(backend: &dyn Backend) -> Result<(), BackendError> {
    solution::check_backend_name(backend.name(), backend.shipped())
        .map_err(|why| BackendError::Name(backend.name().to_string(), why.to_string()))
}

/// [`run_backend`], with static optimization on the run's grid from
/// `statics` (for [`Backend::starts_from_static`]), which can be shared
/// with other runs on the same grid (the bench's cases on one node count).
pub fn run_backend_with(
    problem: &Problem,
    settings: &RunSettings,
    backend: &dyn Backend,
    statics: &Statics,
    observer: &mut dyn Observer,
) -> Result<Outcome, BackendError> {
    check_name(backend)?;
    let from_static = match &settings.warm_start {
        None if backend.starts_from_static() => {
            let o = statics.outcome().map_err(BackendError::clone)?;
            let r = o
                .static_result()
                .expect("static optimization gives a static result");
            Some(static_opt::start::start_from_static(&problem.ocp, r))
        }
        _ => None,
    };
    backend.solve(
        &problem.ocp,
        &settings.grid,
        settings.warm_start.as_ref().or(from_static.as_ref()),
        observer,
    )
}

/// Why `colloc check`'s evaluation of the model failed.
#[derive(Debug, thiserror::Error)]
pub enum EvaluationError {
    /// The collocation NLP would not fit in memory.
    #[error("grid.nodes: {0}")]
    TooLarge(#[from] crate::transcription::TooLarge),
    /// A value that is not finite: where, what and the state there.
    #[error("the model cannot be evaluated {what}: {failure}")]
    Fails {
        what: String,
        failure: crate::transcription::EvalFailure,
    },
}

/// `colloc check`'s evaluation of the model: at the collocation NLP's start
/// point (every collocation point, the problem file's scheme, CE dynamics and
/// start stimulation), then along the reference with every muscle off and
/// fully on (stimulation and calcium at their lower, then upper bound). The
/// first value that is not finite is the error, with where, what and the
/// state there.
pub fn check_evaluations(problem: &Problem) -> Result<(), EvaluationError> {
    use crate::transcription::{memory_limit, NlpSize, Transcription};
    let c = &problem.solver.collocation;
    NlpSize::of(
        &problem.ocp,
        c.scheme,
        problem.grid.nodes,
        c.muscle_dynamics,
    )
    .check_memory(memory_limit())?;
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
            return Err(EvaluationError::Fails { what, failure: f });
        }
    }
    Ok(())
}

/// The solution of an outcome, with the paper's findings for a dynamic one.
pub fn solution(problem: &Problem, outcome: &Outcome) -> Solution {
    solution_with(problem, outcome, None)
}

/// What one run produced: the back-end's outcome, its solution with the
/// findings, and static optimization's solution on the run's grid where
/// the run solved it (the findings' comparison, which `--plot` draws the
/// moments against), solved at most once ([`Statics`]).
#[derive(Debug, Clone)]
pub struct Products {
    pub outcome: Outcome,
    pub solution: Solution,
    pub statics: Option<Solution>,
    /// How many times the run solved static optimization on its grid (at
    /// most 1; a `from_static` initial state's force sharing at t0, when the
    /// problem loads, is apart).
    pub static_solves: usize,
}

/// [`run`], then [`solution`]. A dynamic back-end's findings compare with
/// static optimization on the run's grid, which does not depend on the
/// dynamic solve: it runs on a second thread meanwhile (Ipopt with MUMPS,
/// and the shooting, use one core), once the back-end's own checks
/// ([`backend::preflight`]) have passed; the collocation's static start
/// (`solver.start: static`) waits for the same result. The numbers are
/// those of `run` then `solution`.
pub fn run_to_solution(
    problem: &Problem,
    settings: &RunSettings,
    observer: &mut dyn Observer,
) -> Result<Products, BackendError> {
    let statics = Statics::of_run(problem, settings);
    if settings.backend() == BackendKind::Static {
        // The back-end is static optimization on the run's grid itself.
        let outcome = statics.outcome().map_err(BackendError::clone)?.clone();
        let solution = solution(problem, &outcome);
        return Ok(Products {
            outcome,
            solution,
            statics: None,
            static_solves: statics.solves(),
        });
    }
    products(problem, settings, &settings.settings(), statics, observer)
}

/// [`run_to_solution`] with `backend` (any [`Backend`]; [`run_backend`]):
/// its outcome, its solution with the findings, and static optimization's
/// solution on the run's grid.
pub fn run_backend_to_solution(
    problem: &Problem,
    settings: &RunSettings,
    backend: &dyn Backend,
    observer: &mut dyn Observer,
) -> Result<Products, BackendError> {
    products(
        problem,
        settings,
        backend,
        Statics::of_run(problem, settings),
        observer,
    )
}

/// A dynamic back-end's run: its checks, then its solve beside static
/// optimization on a second thread, then the solution.
fn products(
    problem: &Problem,
    settings: &RunSettings,
    backend: &dyn Backend,
    statics: Statics,
    observer: &mut dyn Observer,
) -> Result<Products, BackendError> {
    check_name(backend)?;
    backend.preflight(&problem.ocp, &settings.grid)?;
    let outcome = std::thread::scope(|s| {
        let solved = s.spawn(|| {
            statics.solution();
        });
        let outcome = run_backend_with(problem, settings, backend, &statics, observer);
        solved
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        outcome
    });
    let outcome = outcome?;
    let solution = solution_with(problem, &outcome, Some(&statics));
    Ok(Products {
        outcome,
        solution,
        static_solves: statics.solves(),
        statics: statics.into_solution(),
    })
}

/// Static optimization of `problem` on `nodes` nodes over its horizon, as a
/// solution (None if it cannot run).
fn static_solution(problem: &Problem, nodes: usize) -> Option<Solution> {
    let grid = Grid::new(problem.ocp.t0, problem.ocp.tf, nodes);
    Statics::new(problem, grid, &problem.solver.static_opt)
        .solution()
        .cloned()
}

/// [`solution`], with the findings' static optimization from `statics`
/// (solved there on first use, or already) if it is on the solution's
/// grid, else solved apart.
pub fn solution_from(problem: &Problem, outcome: &Outcome, statics: &Statics) -> Solution {
    solution_with(problem, outcome, Some(statics))
}

/// [`solution`], with static optimization on a grid (`statics`), used if
/// the solution has as many nodes.
fn solution_with(problem: &Problem, outcome: &Outcome, statics: Option<&Statics>) -> Solution {
    let mut sol = solution::from_outcome(&subject(problem), outcome);
    // The paper compares with static optimization on the same grid.
    let own;
    let statics = match sol.controls {
        None => None,
        Some(_) => match statics {
            Some(st) if st.grid().nodes == sol.time.len() => st.solution(),
            _ => {
                own = static_solution(problem, sol.time.len());
                own.as_ref()
            }
        },
    };
    let f = problem.ocp.model.linkage.hip.stride_frequency;
    let stride_period_s = (f > 0.0).then(|| 1.0 / f);
    sol.findings = crate::solution::findings::findings(&sol, statics, stride_period_s);
    sol
}
