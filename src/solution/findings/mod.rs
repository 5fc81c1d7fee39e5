//! The `findings` section of `solution.json`: the paper's claims (docs/model.md
//! section 10), each with whether this solution bears it out and what was
//! measured; [`compute`] computes them from a solution (and static
//! optimization's on the same grid).

mod compute;

pub use compute::{correlation, findings, lag_by_correlation};

use serde::{Deserialize, Serialize};

use super::Named;
use crate::json::nullable;

/// What one muscle did.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MuscleFindings {
    pub active_fraction: f64,
    pub max_stimulation: f64,
    /// Not finite where the force is not (nodes the model cannot evaluate).
    #[serde(with = "nullable::number")]
    pub peak_force_N: f64,
    pub peak_force_time_s: f64,
    pub peak_stimulation_time_s: f64,
    pub peak_force_after_peak_stimulation_s: f64,
    pub force_lags_stimulation_s: f64,
    pub active_fraction_first_60pct: f64,
    pub active_fraction_last_40pct: f64,
}

/// One claim of the paper and whether this solution bears it out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Claim {
    pub paper: String,
    pub holds: Option<bool>,
    pub measured: String,
}

/// Tracking error of one joint, overall and split at 20 % of swing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackingFindings {
    pub rms_deg: f64,
    pub rms_first_20pct_deg: f64,
    pub rms_rest_deg: f64,
    pub mean_error_first_20pct_deg: f64,
}

/// A muscle whose total force goes negative (the muscle pushes), and why.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NegativeForce {
    pub muscle: String,
    /// The most negative total force, N (-inf where it overflows), and when.
    #[serde(with = "nullable::number")]
    pub min_force_N: f64,
    pub time_s: f64,
    /// Fraction of the nodes with a total force below -1 N.
    pub fraction_below_minus_1N: f64,
    /// Its parts there, N (damper, parallel and series elastic).
    pub damper_force_N: Option<f64>,
    pub parallel_force_N: Option<f64>,
    pub tendon_force_N: Option<f64>,
    /// Which part makes it negative.
    pub cause: String,
}

/// The `findings` section of `solution.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Findings {
    pub active_threshold: f64,
    pub muscles: Named<MuscleFindings>,
    pub claims: Vec<Claim>,
    pub tracking: Named<TrackingFindings>,
    /// How many of the claims hold.
    #[serde(default)]
    pub claims_holding: usize,
    /// Muscles whose total force goes below -1 N.
    #[serde(default)]
    pub negative_forces: Vec<NegativeForce>,
}
