//! The `static` section of `solution.json`: the filter as designed, the
//! re-integration check, where the sharing failed, and timing.

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

use super::nerd::NerdFilter;
use super::{end_affected_nodes, Kinematics, StaticResult, StaticSettings, Tally};

/// The NERD filter as designed.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FilterReport {
    pub name: String,
    pub half_length: usize,
    pub passband: f64,
    pub ripple: f64,
    pub transition: f64,
    pub normalisation: String,
    pub raw_dc_gain: f64,
    pub passband_hz: f64,
    pub stopband_hz: f64,
    pub sampling_interval_s: f64,
    pub padding_samples: [usize; 2],
    pub end_affected_nodes: [usize; 2],
    pub end_handling: String,
}

/// RMS and largest deviation of the re-integrated angles, degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Deviation {
    pub rms_deg: f64,
    pub max_deg: f64,
}

/// An instant Clarabel did not solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FailedInstant {
    pub node: usize,
    pub status: String,
}

/// Median and slowest time of one instant's force sharing, s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TimePerInstant {
    pub median: f64,
    pub max: f64,
}

/// The `static` section of `solution.json`.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StaticReport {
    pub filter: FilterReport,
    pub exponent: f64,
    pub subtract_passive: bool,
    pub reintegration_deviation: IndexMap<String, Deviation>,
    pub infeasible_nodes: Vec<usize>,
    pub failed_nodes: Vec<FailedInstant>,
    pub largest_moment_residual_N_m: f64,
    pub largest_relative_moment_residual: f64,
    pub polished_instants: usize,
    /// The criterion J at each instant (null where the sharing failed).
    pub criterion: Vec<Option<f64>>,
    pub time_per_instant_s: TimePerInstant,
    /// Smoothed accelerations per joint, rad/s^2.
    pub accelerations: IndexMap<String, Vec<f64>>,
}

#[allow(clippy::too_many_arguments)]
pub(super) fn static_report(
    tally: &Tally,
    filter: &NerdFilter,
    spec: &StaticSettings,
    joints: &[String],
    deviation: &[(f64, f64)],
    kin: &Kinematics,
    dt: f64,
    result: &StaticResult,
) -> StaticReport {
    let mut sorted = tally.instant_times.clone();
    sorted.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    let median = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
    let affected = end_affected_nodes(filter.half_length(), kin.padding, result.solved.len());
    StaticReport {
        filter: FilterReport {
            name: "NERD (Kaiser & Reed 1977)".into(),
            half_length: filter.half_length(),
            passband: filter.passband(),
            ripple: spec.nerd_ripple,
            transition: filter.transition(),
            normalisation: filter.normalisation().name().into(),
            raw_dc_gain: filter.raw_dc_gain(),
            passband_hz: filter.passband_hz(dt),
            stopband_hz: filter.stopband_hz(dt),
            sampling_interval_s: dt,
            padding_samples: [kin.padding.0, kin.padding.1],
            end_affected_nodes: [affected.0, affected.1],
            end_handling: "odd reflection about the end samples of the padded window, at each of the two passes; \
                           accelerations at end_affected_nodes depend on it (the reference does not reach 2N samples beyond the grid)".into(),
        },
        exponent: spec.exponent,
        subtract_passive: spec.subtract_passive,
        reintegration_deviation: joints
            .iter()
            .zip(deviation)
            .map(|(n, &(rms_deg, max_deg))| (n.clone(), Deviation { rms_deg, max_deg }))
            .collect(),
        infeasible_nodes: tally.infeasible.clone(),
        failed_nodes: tally
            .failed
            .iter()
            .map(|(i, n)| FailedInstant {
                node: *i,
                status: n.clone(),
            })
            .collect(),
        largest_moment_residual_N_m: tally.worst_residual,
        largest_relative_moment_residual: tally.worst_relative,
        polished_instants: tally.polished,
        criterion: tally.criterion.clone(),
        time_per_instant_s: TimePerInstant {
            median,
            max: sorted.last().copied().unwrap_or(0.0),
        },
        accelerations: joints
            .iter()
            .enumerate()
            .map(|(j, n)| (n.clone(), result.accelerations.iter().map(|a| a[j]).collect()))
            .collect(),
    }
}
