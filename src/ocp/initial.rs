//! The state at t0 (eq. (5)): the joint angles and velocities are the
//! reference's; each muscle's calcium and CE length are fixed by the
//! problem or left free for the optimizer.

/// How the muscles start.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct InitialState {
    /// Calcium g of each muscle at t0, or free.
    pub calcium: Option<Vec<f64>>,
    /// Normalized CE length of each muscle at t0, or free.
    pub ce_length_norm: Option<Vec<f64>>,
}

impl InitialState {
    /// Calcium of muscle k at t0 if the problem fixes it.
    pub fn fixed_calcium(&self, k: usize) -> Option<f64> {
        self.calcium.as_ref().map(|v| v[k])
    }

    /// Normalized CE length of muscle k at t0 if the problem fixes it.
    pub fn fixed_ce_length(&self, k: usize) -> Option<f64> {
        self.ce_length_norm.as_ref().map(|v| v[k])
    }
}
