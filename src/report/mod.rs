//! What colloc reports about solutions: the paper's findings, side-by-side
//! comparison, and benchmarks.

pub mod bench;
pub mod compare;
mod error;
pub mod mesh_study;
pub mod multistart;

pub use error::BenchError;

pub use crate::solution::findings::{findings, lag_by_correlation, Findings};

use std::process::ExitCode;

use crate::problem::Problem;
use bench::BenchArgs;
use mesh_study::DrawStudy;

/// Entry point of `colloc bench`: the matrix of back-ends, schemes and
/// meshes, a mesh study (`--study mesh`) or a multistart (`--multistart K`).
pub fn bench_main(args: &BenchArgs, draw_mesh_study: DrawStudy) -> ExitCode {
    match bench_any(args, draw_mesh_study) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(msg) => {
            crate::errln!("error: {msg}");
            ExitCode::from(2)
        }
    }
}

/// Ok(false) if a solve did not succeed, Err for bad input.
fn bench_any(args: &BenchArgs, draw_mesh_study: DrawStudy) -> Result<bool, BenchError> {
    let load = || {
        Problem::load(&args.problem).map_err(|source| BenchError::Problem {
            path: args.problem.clone(),
            source,
        })
    };
    if let Some(k) = args.multistart {
        if args.study.is_some() {
            return Err(BenchError::MultistartWithStudy);
        }
        return multistart::study(args, &load()?, k);
    }
    if args.seed.is_some() {
        return Err(BenchError::SeedWithoutMultistart);
    }
    match args.study.as_deref() {
        None => bench::matrix(args),
        Some("mesh") => mesh_study::study(args, &load()?, draw_mesh_study),
        Some(other) => Err(BenchError::UnknownStudy(other.to_string())),
    }
}
