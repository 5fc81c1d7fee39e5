//! What colloc reports about solutions: the paper's findings, side-by-side
//! comparison, and benchmarks.

pub mod bench;
pub mod compare;
pub mod mesh_study;
pub mod multistart;

pub use crate::solution::findings::{findings, lag_by_correlation, Findings};
