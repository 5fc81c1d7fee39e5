//! `colloc bench PROBLEM.json [--solvers ipopt,cg,static]
//! [--schemes trapezoidal,hermite-simpson] [--nodes 26,51,101,201]
//! [--repeats K] [--out DIR] [--cg-time-limit S] [--cg-max-iter N]
//! [--ipopt NAME=VALUE]... [-q]`: every combination of back-end, scheme and
//! node count (static and cg have no scheme: once per node count), each
//! solved `K` times.
//!
//! Prints a Markdown table (back-end, scheme, nodes, status, iterations,
//! evaluations, wall time median [min, max] of the K solves, share of the
//! solve time in colloc's evaluations, the objective (1) and its parts, the
//! largest defect, the tracking RMS per joint, and the distance of each
//! solution's muscle forces to the finest-mesh Ipopt solution's) and writes
//! to DIR: `bench.csv` (the same rows, every column unrounded, and the
//! distance per muscle), `bench.md` (the table and its notes), `history.csv`
//! (objective and infeasibilities against iteration and seconds, one block
//! per run) and each run's outputs under `runs/<run>/` (`solution.json` and
//! the CSVs of `colloc run`), from which `colloc plot` draws.
//!
//! The wall time is the back-end's whole run (transcription set-up
//! included), measured around `backend::solve`, with a static start's
//! solve time (`solver.start: static`) added; building the solution file
//! and its findings is not timed. Static optimization on a node count is
//! solved once for every case on it ([`crate::run::Statics`]: the static
//! starts and the findings); the static back-end's own solves are its
//! case's measurement. The force distance is the RMS over every
//! muscle and node of the difference of the forces, the run's interpolated
//! linearly onto the reference's grid ([`crate::report::compare`]).
//!
//! A progress bar on stderr shows which run is going and how many remain
//! (not when stderr is not a terminal; `-q` hides it).
//!
//! Exit codes: 0 every solve succeeded; 1 one ran and did not succeed (a cg
//! run stopped by the time limit included; every output is still written);
//! 2 bad input.

mod csv;
mod format;
mod markdown;
mod matrix;
mod settings;

use std::path::PathBuf;

use crate::backend::Status;
use crate::solution::{Solution, Solver};
use crate::transcription::Scheme;

pub use csv::{csv, history_csv};
use format::num;
pub use format::{machine, median};
pub use markdown::markdown;
pub use matrix::{jump_notes, matrix, solve_case, solve_case_with, tabulate};
pub(crate) use settings::base_settings;
pub use settings::{cases, nodes, schemes};

/// Arguments of `colloc bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// The problem file (JSON).
    pub problem: PathBuf,
    /// Back-ends, comma separated: ipopt, cg, static (default: ipopt).
    #[arg(long, alias = "solver", value_delimiter = ',', num_args = 1..)]
    pub solvers: Vec<String>,
    /// Collocation schemes of the ipopt runs: trapezoidal, hermite-simpson
    /// (default: the problem file's).
    #[arg(long, alias = "scheme", value_delimiter = ',', num_args = 1..)]
    pub schemes: Vec<String>,
    /// Node counts, e.g. 26,51,101,201 (default: the problem file's).
    #[arg(long, alias = "mesh", value_delimiter = ',', num_args = 1..)]
    pub nodes: Vec<usize>,
    /// Solves of each combination; the table gives the median, min and max
    /// wall time.
    #[arg(long, default_value_t = 1)]
    pub repeats: usize,
    /// Output directory (default: colloc-out/<problem>-bench).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Wall-clock limit of each cg run, s (solver.cg.time_limit_s).
    #[arg(long, value_name = "SECONDS")]
    pub cg_time_limit: Option<f64>,
    /// Iteration limit of each cg run (solver.cg.max_iter).
    #[arg(long, value_name = "N")]
    pub cg_max_iter: Option<usize>,
    /// Extra Ipopt option NAME=VALUE for the ipopt runs (repeatable).
    #[arg(long = "ipopt", value_name = "NAME=VALUE")]
    pub ipopt: Vec<String>,
    /// Quiet: no progress bar.
    #[arg(long, short)]
    pub quiet: bool,
    /// A study instead of the matrix: `mesh`, the collocation back-end on
    /// refined meshes (default nodes 26,51,101,201,401, both schemes), each
    /// warm-started from the next coarser one, with the state error against
    /// the finest mesh and the observed orders (src/report/mesh_study/).
    #[arg(long, value_name = "STUDY")]
    pub study: Option<String>,
    /// Mesh study: also solve every mesh from its cold (default) start.
    #[arg(long)]
    pub cold: bool,
    /// Relative change of the objective between neighbouring meshes above
    /// which they are flagged as a jump (default 0.05).
    #[arg(long, value_name = "REL")]
    pub jump_tol: Option<f64>,
    /// Local optima: K starts per scheme and mesh (the default start and
    /// K-1 perturbed ones), the distinct optima with how often each was
    /// found (src/report/multistart.rs).
    #[arg(long, value_name = "K")]
    pub multistart: Option<usize>,
    /// Seed of --multistart's perturbed starts (default 1).
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
}

/// The default `--jump-tol`: a relative change of the objective between
/// neighbouring meshes (or parameter values, in `sweep collect`) above 5 %
/// is flagged.
pub const DEFAULT_JUMP_TOL: f64 = 0.05;

/// The files `colloc bench` writes at the top of its output directory.
pub const BENCH_FILES: [&str; 3] = ["bench.csv", "bench.md", "history.csv"];

/// One combination of the matrix: a run's row of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// The back-end, by name ([`crate::backend::Backend::name`]).
    pub backend: Solver,
    /// The collocation scheme (ipopt only).
    pub scheme: Option<Scheme>,
    pub nodes: usize,
}

impl Case {
    /// The run's name: `ipopt-trapezoidal-101`, `static-101`, `cg-101`.
    pub fn id(&self) -> String {
        match self.scheme {
            Some(s) => format!("{}-{}-{}", self.backend.name(), s.name(), self.nodes),
            None => format!("{}-{}", self.backend.name(), self.nodes),
        }
    }

    /// The run as the progress and the errors name it:
    /// `ipopt trapezoidal, 101 nodes`.
    pub fn describe(&self) -> String {
        match self.scheme {
            Some(s) => format!("{} {}, {} nodes", self.backend.name(), s.name(), self.nodes),
            None => format!("{}, {} nodes", self.backend.name(), self.nodes),
        }
    }
}

/// The distance of a run's forces to the reference run's.
#[derive(Debug, Clone, PartialEq)]
pub struct Distance {
    /// The reference run's id.
    pub reference: String,
    /// RMS over every muscle and node, N.
    pub overall: f64,
    /// RMS per muscle, N.
    pub per_muscle: Vec<(String, f64)>,
}

/// One combination's result: the first solve's solution and every solve's time.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub case: Case,
    pub sol: Solution,
    pub walls: Vec<f64>,
    pub iterations: Vec<usize>,
    pub distance: Option<Distance>,
}

impl RunResult {
    /// Whether a cg run stopped on its time limit.
    pub fn hit_time_limit(&self) -> bool {
        self.sol
            .cg()
            .is_some_and(|c| c.status == crate::backend::shooting::CgStatus::TimeLimit)
    }

    /// The status as the table shows it: `solved`, or what stopped the
    /// run (the back-end's own status).
    pub fn status_cell(&self, cg_limit: f64) -> String {
        if self.hit_time_limit() {
            return format!("time limit ({} s)", num(cg_limit));
        }
        let own = self.sol.backend_status();
        match (self.sol.status, own) {
            (Status::Solved, _) => "solved".into(),
            (s, Some(o)) => format!("{} ({o})", s.as_str()),
            (s, None) => s.as_str().into(),
        }
    }

    /// Evaluations: Ipopt's objective evaluations, cg's
    /// objective-and-gradient evaluations; none for static.
    pub fn evaluations(&self) -> Option<usize> {
        self.sol.evaluations()
    }

    /// Share of the solve time in colloc's evaluations (Ipopt only: the cg
    /// report does not time its evaluations).
    pub fn evaluation_share(&self) -> Option<f64> {
        self.sol.ipopt().map(|r| r.evaluation_share)
    }

    pub fn max_defect(&self) -> Option<f64> {
        self.sol.ipopt().map(|r| r.max_defect)
    }
}

/// The joints, in the first solution's order.
fn joints(results: &[RunResult]) -> Vec<String> {
    results
        .first()
        .map(|r| r.sol.joint_names())
        .unwrap_or_default()
}

/// The muscles, in the first solution's order.
fn muscles(results: &[RunResult]) -> Vec<String> {
    results
        .first()
        .map(|r| r.sol.muscle_names())
        .unwrap_or_default()
}
