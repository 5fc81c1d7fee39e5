//! colloc: direct-collocation optimal control of the swing phase of gait
//! (Davy & Audu 1987).
//!
//! Data flows one way: problem file -> model -> transcription -> NLP ->
//! back-end -> solution -> writers.

pub mod model;
pub mod ocp;
pub mod problem;
pub mod reference;
pub mod report;
pub mod run;
pub mod simulate;
pub mod solution;
pub mod static_opt;
pub mod transcription;
