//! colloc: direct-collocation optimal control of the swing phase of gait
//! (Davy & Audu 1987).
//!
//! Data flows one way (docs/architecture.md):
//! problem file -> model -> continuous problem ([`ocp`]) -> transcription ->
//! NLP -> back-end -> [`solution`] -> writers, compare, bench.

mod console;

pub mod backend;
pub(crate) mod choice;
pub mod cli;
pub mod commands;
pub mod import;
pub mod interop;
pub(crate) mod json;
pub mod model;
pub mod ocp;
pub mod output;
pub mod plot;
pub mod problem;
pub mod report;
pub mod run;
pub mod simulate;
pub mod solution;
pub mod sweep;
pub mod transcription;

pub use choice::{SettingError, UnknownChoice};
