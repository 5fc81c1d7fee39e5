//! The back-ends: siblings behind one entry point, [`solve`], each taking
//! the same continuous problem ([`Ocp`]) on the same [`Grid`] and returning
//! the same [`Outcome`].
//!
//! - [`collocation`]: the transcription's NLP solved by Ipopt;
//! - [`static_opt`]: the NERD filter, inverse dynamics and per-instant force
//!   sharing (a cone program, `colloc-force-sharing`);
//! - [`shooting`]: the paper's conjugate-gradient shooting method.
//!
//! Each is a [`Backend`]: a name and a `solve`. The three shipped ones are
//! their [`Settings`] (the command line's `--solver` picks one,
//! [`SolverSettings::selected`]); any other type that implements the trait
//! runs through `run`, `bench`, `compare` and `plot` as they are (see
//! docs/architecture.md, "Where a new back-end plugs in", and
//! tests/test_backend.rs). Optimizers that know nothing of muscles live as
//! crates under `solvers/`.

pub mod collocation;
pub mod observer;
pub mod shooting;
pub mod static_opt;

use serde::{Deserialize, Serialize};

use crate::ocp::{Grid, ObjectiveParts, Ocp, Trajectory};
use crate::transcription::Scheme;

pub use observer::{Interruptible, IterationRecord, Observer, Silent};

crate::choice::choice_enum! {
    /// Which back-end solves a problem (the problem file's `solver.name`,
    /// `--solver` on the command line).
    pub enum BackendKind ("solver", "one of: ipopt, static, cg") {
        /// Direct collocation solved by Ipopt.
        Ipopt = "ipopt",
        /// Static optimization.
        Static = "static",
        /// The paper's conjugate-gradient shooting.
        Cg = "cg",
    }
}

/// The problem file's `solver` section, typed: the back-end it names and
/// the settings of every back-end (a run can swap the back-end).
#[derive(Debug, Clone)]
pub struct SolverSettings {
    pub backend: BackendKind,
    pub collocation: collocation::CollocationSettings,
    pub static_opt: static_opt::StaticSettings,
    pub shooting: shooting::ShootingSettings,
    /// The problem file's `solver.warm_start`: a solution.json to start
    /// from, relative to the problem file.
    pub warm_start_file: Option<String>,
}

impl SolverSettings {
    /// The settings of back-end `kind`.
    pub fn for_backend(&self, kind: BackendKind) -> Settings {
        match kind {
            BackendKind::Ipopt => Settings::Collocation(self.collocation.clone()),
            BackendKind::Static => Settings::Static(self.static_opt.clone()),
            BackendKind::Cg => Settings::Shooting(self.shooting.clone()),
        }
    }

    /// The settings of the back-end the file names.
    pub fn selected(&self) -> Settings {
        self.for_backend(self.backend)
    }
}

/// Where a dynamic back-end starts when given a previous solution: its node
/// trajectory (states and stimulations; NaN where the solution did not say)
/// with the implicit form's CE velocities where known and, from a
/// collocation run, the NLP's point and multipliers.
#[derive(Debug, Clone, Default)]
pub struct WarmStart {
    pub trajectory: Trajectory,
    /// CE velocity of each muscle at each node, 1/s.
    pub ce_velocity: Option<Vec<Vec<f64>>>,
    pub point: Option<collocation::NlpPoint>,
}

/// The settings of one run: the chosen back-end's own settings.
#[derive(Debug, Clone)]
pub enum Settings {
    Collocation(collocation::CollocationSettings),
    Static(static_opt::StaticSettings),
    Shooting(shooting::ShootingSettings),
}

impl Settings {
    pub fn kind(&self) -> BackendKind {
        match self {
            Settings::Collocation(_) => BackendKind::Ipopt,
            Settings::Static(_) => BackendKind::Static,
            Settings::Shooting(_) => BackendKind::Cg,
        }
    }
}

/// A back-end: what solves an [`Ocp`] on a [`Grid`] into an [`Outcome`].
/// `run::run_backend` and `run::run_backend_to_solution` run any of them;
/// the three shipped ones are their [`Settings`].
pub trait Backend {
    /// Its name: `solution.json`'s `solver`, the key of its report section
    /// ([`Report::Other`]), its column in the bench's table: a plain
    /// identifier that is not one of a solution's own keys (`time`,
    /// `status`, ..., `crate::solution::KEYS`) nor a shipped back-end's or
    /// `simulate`; a run refuses any other ([`BackendError::Name`]).
    fn name(&self) -> &str;

    /// The shipped back-end it is (default: none; only the shipped
    /// [`Settings`] say so). A back-end that is not shipped may not take a
    /// shipped one's name (`ipopt`, `static`, `cg`).
    fn shipped(&self) -> Option<BackendKind> {
        None
    }

    /// The checks it makes before it solves anything (default: none); a
    /// run makes them before it starts anything beside the solve.
    fn preflight(&self, _ocp: &Ocp, _grid: &Grid) -> Result<(), BackendError> {
        Ok(())
    }

    /// Whether, without a warm start, it starts from static optimization's
    /// solution on the run's grid (the collocation's `solver.start:
    /// static`; default: no). The run hands that start to [`Backend::solve`].
    fn starts_from_static(&self) -> bool {
        false
    }

    /// Solves `ocp` on `grid`, from its own start or from `start`; every
    /// iteration goes to `observer` (which can stop it).
    fn solve(
        &self,
        ocp: &Ocp,
        grid: &Grid,
        start: Option<&WarmStart>,
        observer: &mut dyn Observer,
    ) -> Result<Outcome, BackendError>;
}

/// The shipped back-ends, each by its settings.
impl Backend for Settings {
    fn name(&self) -> &str {
        self.kind().name()
    }

    fn shipped(&self) -> Option<BackendKind> {
        Some(self.kind())
    }

    fn preflight(&self, ocp: &Ocp, grid: &Grid) -> Result<(), BackendError> {
        preflight(ocp, grid, self)
    }

    fn starts_from_static(&self) -> bool {
        match self {
            Settings::Collocation(s) => s.start_point() == collocation::StartPoint::Static,
            Settings::Static(_) | Settings::Shooting(_) => false,
        }
    }

    fn solve(
        &self,
        ocp: &Ocp,
        grid: &Grid,
        start: Option<&WarmStart>,
        observer: &mut dyn Observer,
    ) -> Result<Outcome, BackendError> {
        solve(ocp, grid, self, start, observer)
    }
}

/// How a run ended (a solution file without a status reads as failed).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    Solved,
    #[default]
    Failed,
    Interrupted,
    Simulated,
}

impl Status {
    pub fn as_str(&self) -> &'static str {
        match self {
            Status::Solved => "solved",
            Status::Failed => "failed",
            Status::Interrupted => "interrupted",
            Status::Simulated => "simulated",
        }
    }
}

impl std::str::FromStr for Status {
    type Err = UnknownStatus;

    /// The status `as_str` names.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        [
            Status::Solved,
            Status::Failed,
            Status::Interrupted,
            Status::Simulated,
        ]
        .into_iter()
        .find(|st| st.as_str() == s)
        .ok_or_else(|| UnknownStatus(s.to_string()))
    }
}

/// A status name that is none of `Status`'s.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown status '{0}'")]
pub struct UnknownStatus(pub String);

/// What a back-end produced.
#[derive(Debug, Clone)]
pub enum Produced {
    /// States and stimulations on the grid's nodes (collocation, shooting,
    /// simulation).
    Trajectory(Trajectory),
    /// Kinematics, inverse-dynamics moments and forces per node (static).
    Static(static_opt::StaticResult),
}

/// What every back-end returns.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The back-end's name ([`Backend::name`]).
    pub backend: String,
    pub status: Status,
    /// The solver's own status, or why it failed.
    pub message: String,
    pub scheme: Option<Scheme>,
    pub produced: Produced,
    /// The objective (1) as the back-end scored it; `None` for static
    /// optimization, which minimises a criterion per instant instead.
    pub objective: Option<ObjectiveParts>,
    pub iterations: usize,
    pub solve_time_s: f64,
    pub history: Vec<IterationRecord>,
    pub report: Report,
}

impl Outcome {
    /// The collocation back-end's report.
    pub fn ipopt(&self) -> Option<&collocation::IpoptReport> {
        self.report.ipopt()
    }

    /// The static back-end's result.
    pub fn static_result(&self) -> Option<&static_opt::StaticResult> {
        match &self.produced {
            Produced::Static(r) => Some(r),
            Produced::Trajectory(_) => None,
        }
    }

    /// The trajectory of a dynamic back-end.
    pub fn trajectory(&self) -> Option<&Trajectory> {
        match &self.produced {
            Produced::Trajectory(t) => Some(t),
            Produced::Static(_) => None,
        }
    }
}

/// Back-end specific details of a run: what the back-end tells besides the
/// solution, its section of `solution.json` under its name
/// ([`Report::key`]: `ipopt`, `static`, `cg`, or another back-end's name).
#[derive(Debug, Clone, PartialEq)]
pub enum Report {
    Ipopt(Box<collocation::IpoptReport>),
    Static(Box<static_opt::StaticReport>),
    Shooting(Box<shooting::ShootingReport>),
    /// Another back-end's section, as it is, under its name: its own status
    /// under `status` (a string) and its evaluations under `evaluations`
    /// (a count), if it has them.
    Other {
        name: String,
        section: serde_json::Value,
    },
}

impl Report {
    /// The shipped back-end that wrote it (None for [`Report::Other`]).
    pub fn kind(&self) -> Option<BackendKind> {
        match self {
            Report::Ipopt(_) => Some(BackendKind::Ipopt),
            Report::Static(_) => Some(BackendKind::Static),
            Report::Shooting(_) => Some(BackendKind::Cg),
            Report::Other { .. } => None,
        }
    }

    /// Its key in `solution.json`: the back-end's name.
    pub fn key(&self) -> &str {
        match self {
            Report::Other { name, .. } => name,
            _ => self.kind().map_or("", |k| k.name()),
        }
    }

    /// The optimizer's own status (Ipopt's, e.g. `Solve_Succeeded`; the
    /// conjugate gradients', e.g. `converged` or `time_limit`; another
    /// back-end's `status`); static optimization, which solves each instant
    /// apart, has none.
    pub fn status(&self) -> Option<&str> {
        match self {
            Report::Ipopt(r) => Some(&r.status),
            Report::Shooting(r) => Some(r.status.as_str()),
            Report::Static(_) => None,
            Report::Other { section, .. } => section.get("status")?.as_str(),
        }
    }

    /// Evaluations of the objective: Ipopt's objective evaluations, the
    /// conjugate gradients' objective-and-gradient evaluations, another
    /// back-end's `evaluations`; none for static optimization.
    pub fn evaluations(&self) -> Option<usize> {
        match self {
            Report::Ipopt(r) => Some(r.evaluation_calls.objective),
            Report::Shooting(r) => Some(r.evaluations),
            Report::Static(_) => None,
            Report::Other { section, .. } => {
                usize::try_from(section.get("evaluations")?.as_u64()?).ok()
            }
        }
    }

    /// The collocation back-end's report.
    pub fn ipopt(&self) -> Option<&collocation::IpoptReport> {
        match self {
            Report::Ipopt(r) => Some(r),
            _ => None,
        }
    }

    /// The static back-end's report.
    pub fn static_opt(&self) -> Option<&static_opt::StaticReport> {
        match self {
            Report::Static(r) => Some(r),
            _ => None,
        }
    }

    /// The shooting back-end's report.
    pub fn cg(&self) -> Option<&shooting::ShootingReport> {
        match self {
            Report::Shooting(r) => Some(r),
            _ => None,
        }
    }
}

/// A run that could not start (bad settings), as opposed to a back-end
/// that ran and failed (an [`Outcome`] with status `failed`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BackendError {
    #[error("--nodes: expected at least 3 nodes, got {0}")]
    TooFewNodes(usize),
    #[error("Ipopt did not start: {0}")]
    Ipopt(String),
    /// The NLP would not fit in memory (estimated before allocating it).
    #[error("{0}")]
    TooLarge(String),
    #[error("{0}")]
    Static(#[from] static_opt::StaticError),
    #[error("solver.cg: {0}")]
    CgSettings(colloc_cg::SettingsError),
    #[error("conjugate gradients did not start: {0}")]
    Cg(colloc_cg::CgError),
    /// Shooting cannot integrate the state equations from its start.
    #[error("{0}")]
    Integration(String),
    /// A back-end's name that cannot be its own key of `solution.json`:
    /// the name and why.
    #[error("back-end name `{0}`: {1}")]
    Name(String, String),
}

/// The checks [`solve`] makes before it solves anything: for the
/// collocation, the grid's size and the NLP's memory estimate.
pub fn preflight(ocp: &Ocp, grid: &Grid, settings: &Settings) -> Result<(), BackendError> {
    match settings {
        Settings::Collocation(s) => collocation::check_size(ocp, grid, s),
        Settings::Static(_) | Settings::Shooting(_) => Ok(()),
    }
}

/// Solves `ocp` on `grid` with the back-end `settings` choose, from its
/// own start or warm-started from a previous solution `start` (the dynamic
/// back-ends; static optimization has no start); every iteration goes to
/// `observer`.
pub fn solve(
    ocp: &Ocp,
    grid: &Grid,
    settings: &Settings,
    start: Option<&WarmStart>,
    observer: &mut dyn Observer,
) -> Result<Outcome, BackendError> {
    match settings {
        Settings::Collocation(s) => collocation::solve(ocp, grid, s, start, observer),
        Settings::Static(s) => Ok(static_opt::solve(ocp, grid, s)?),
        Settings::Shooting(s) => {
            let start = start.map(|w| shooting::ShootingStart::from_warm(ocp, grid, w));
            shooting::solve(ocp, grid, s, start.as_ref(), observer)
        }
    }
}
