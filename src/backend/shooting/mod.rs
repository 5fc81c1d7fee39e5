//! The paper's method: conjugate-gradient shooting (docs/model.md section 8).

pub mod dynamics;
pub mod objective;
pub mod tape;

use serde::{Deserialize, Serialize};

use super::{BackendError, Observer, Outcome};
use crate::choice::SettingError;
use crate::ocp::{Grid, Ocp};

/// Conjugate-gradient shooting settings (the problem file's `solver.cg`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShootingSettings {
    pub max_iter: usize,
    pub tol: f64,
}

impl Default for ShootingSettings {
    fn default() -> Self {
        ShootingSettings {
            max_iter: 200,
            tol: 1e-6,
        }
    }
}

impl ShootingSettings {
    /// Checks the ranges; the error names the field.
    pub fn validate(&self) -> Result<(), SettingError> {
        if self.max_iter == 0 {
            return Err(SettingError::new(
                "max_iter",
                "expected at least 1 iteration",
            ));
        }
        if !(self.tol.is_finite() && self.tol > 0.0) {
            return Err(SettingError::new(
                "tol",
                format!("expected a positive tolerance, got {}", self.tol),
            ));
        }
        Ok(())
    }
}

/// The `cg` section of `solution.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShootingReport {}

/// Not available yet: says so.
pub fn solve(
    _ocp: &Ocp,
    _grid: &Grid,
    _settings: &ShootingSettings,
    _observer: &mut dyn Observer,
) -> Result<Outcome, BackendError> {
    Err(BackendError::ShootingUnavailable)
}
