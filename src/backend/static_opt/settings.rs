//! Settings of static optimization (the problem file's `solver.static`).

use serde::{Deserialize, Serialize};

use super::nerd::{
    DcNormalisation, NerdDesign, NerdError, NerdFilter, MAX_HALF_LENGTH, MIN_RIPPLE,
};
use crate::choice::SettingError;

/// NERD filter and force-sharing settings (docs/model.md section 7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StaticSettings {
    /// N: half-length of the NERD filter, samples.
    pub nerd_half_length: usize,
    /// B: passband edge, a fraction of Nyquist.
    pub nerd_passband: f64,
    /// delta: ripple.
    pub nerd_ripple: f64,
    /// Exponent of the stress criterion (3: Crowninshield-Brand; 2: squares).
    pub exponent: f64,
    /// Subtract the passive joint moments before sharing (the paper does not).
    pub subtract_passive: bool,
    /// DC normalisation of the NERD coefficients: `cubic` (default, the more
    /// accurate on the flagship's re-integration check), `linear` or `raw`.
    #[serde(default = "default_normalisation")]
    pub nerd_normalisation: DcNormalisation,
}

impl Default for StaticSettings {
    fn default() -> Self {
        StaticSettings {
            nerd_half_length: 30,
            nerd_passband: 0.08,
            nerd_ripple: 0.01,
            exponent: 3.0,
            subtract_passive: false,
            nerd_normalisation: default_normalisation(),
        }
    }
}

impl StaticSettings {
    /// Checks the ranges; the error names the field.
    pub fn validate(&self) -> Result<(), SettingError> {
        if self.nerd_half_length == 0 || self.nerd_half_length > MAX_HALF_LENGTH {
            return Err(SettingError::new(
                "nerd_half_length",
                format!(
                    "expected a half-length of 1 to {MAX_HALF_LENGTH} samples, got {}",
                    self.nerd_half_length
                ),
            ));
        }
        if !(self.nerd_passband > 0.0 && self.nerd_passband < 1.0) {
            return Err(SettingError::new(
                "nerd_passband",
                format!(
                    "expected a fraction of Nyquist in (0, 1), got {}",
                    self.nerd_passband
                ),
            ));
        }
        if !(self.nerd_ripple >= MIN_RIPPLE && self.nerd_ripple < 1.0) {
            return Err(SettingError::new(
                "nerd_ripple",
                format!(
                    "expected a ripple in [{MIN_RIPPLE:e}, 1), got {}",
                    self.nerd_ripple
                ),
            ));
        }
        if self.exponent.is_nan() || self.exponent <= 1.0 {
            return Err(SettingError::new(
                "exponent",
                format!("expected an exponent above 1, got {}", self.exponent),
            ));
        }
        Ok(())
    }

    /// The NERD filter these settings describe.
    pub fn design_filter(&self) -> Result<NerdFilter, NerdError> {
        NerdFilter::design_with(
            &NerdDesign {
                half_length: self.nerd_half_length,
                passband: self.nerd_passband,
                ripple: self.nerd_ripple,
                transition: None,
            },
            self.nerd_normalisation,
        )
    }
}

/// The DC normalisation the static back-end uses unless the problem file
/// says otherwise (`solver.static.nerd_normalisation`).
///
/// Measured on the flagship (`problems/davy_audu_1987.json`, N = 30,
/// delta = 0.01), re-integration deviation RMS (deg) hip / knee / ankle:
/// B = 0.08: linear 0.32 / 1.48 / 1.67, cubic 0.43 / 0.41 / 0.14;
/// B = 0.1: linear 0.62 / 1.11 / 0.10, cubic 0.34 / 0.13 / 0.81;
/// B = 0.05: linear 0.34 / 2.06 / 1.13, cubic 0.65 / 0.31 / 3.02.
/// Cubic is the better at the paper's B = 0.08 (worst joint 0.43 vs 1.67 deg
/// RMS, 0.82 vs 3.03 deg max) and at B = 0.1; at B = 0.05 neither dominates.
pub fn default_normalisation() -> DcNormalisation {
    DcNormalisation::Cubic
}
