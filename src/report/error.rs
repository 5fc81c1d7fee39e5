//! What can stop `colloc bench` (the matrix, the mesh study and the
//! multistart) before or while it writes its outputs. Every message names
//! the flag, the setting or the file, as the command line shows it after
//! `error: `; all of them are bad input (exit code 2).

use std::path::PathBuf;

use crate::backend::BackendError;
use crate::choice::{SettingError, UnknownChoice};
use crate::output::OutputError;
use crate::problem::ProblemError;

/// An error of `colloc bench`.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The problem file could not be loaded.
    #[error("{}: {source}", path.display())]
    Problem { path: PathBuf, source: ProblemError },
    #[error("--solvers: {0}")]
    Solvers(UnknownChoice),
    #[error("--schemes: {0}")]
    Schemes(UnknownChoice),
    /// A node count out of range (the problem layer's message).
    #[error("--nodes (--mesh): {0}")]
    Nodes(crate::problem::NodesError),
    #[error("--ipopt: expected NAME=VALUE, got `{0}`")]
    IpoptOption(String),
    #[error("--cg-time-limit: expected a positive time in s, got {0}")]
    CgTimeLimit(f64),
    #[error("--cg-max-iter: expected at least 1 iteration")]
    CgMaxIter,
    #[error("solver.cg: {0}")]
    CgSettings(SettingError),
    #[error("--repeats: expected at least 1")]
    Repeats,
    #[error("--jump-tol {0}: expected a positive relative tolerance (e.g. 0.05)")]
    JumpTol(f64),
    #[error("--cold: only with --study mesh")]
    ColdWithoutStudy,
    #[error("--multistart: not with --study")]
    MultistartWithStudy,
    #[error("--seed: only with --multistart")]
    SeedWithoutMultistart,
    #[error("--study {0}: unknown study; expected `mesh`")]
    UnknownStudy(String),
    #[error("--solvers {0}: a mesh study (--study mesh) studies the collocation back-end; give --solvers ipopt or leave it out")]
    StudySolvers(String),
    #[error("--repeats {0}: a mesh study solves each mesh once (its times are single runs)")]
    StudyRepeats(usize),
    #[error("--nodes {0}: a mesh study needs at least two meshes")]
    StudyMeshes(usize),
    #[error("--multistart {0}: expected 2 to 1000 starts (start 0 is the default one)")]
    Starts(usize),
    #[error("--solvers {0}: --multistart starts the collocation back-end; give --solvers ipopt or leave it out")]
    MultistartSolvers(String),
    /// The output directory (or a run's directory in it) cannot be used.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// A run that could not start; `run` says which (`ipopt
    /// trapezoidal, 26 nodes`, `trapezoidal 26 nodes, start 2`).
    #[error("{run}: {source}")]
    Run { run: String, source: BackendError },
    #[error("cannot write {}: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The mesh study's figure (the figures layer's error, handed up).
    #[error(transparent)]
    Figure(Box<dyn std::error::Error + Send + Sync>),
}

impl BenchError {
    /// A failed write of `path`.
    pub fn write(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> BenchError {
        let path = path.into();
        move |source| BenchError::Write { path, source }
    }
}
