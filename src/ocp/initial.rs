//! The state at t0 (eq. (5)): the joint angles and velocities are the
//! reference's; each muscle's calcium and CE length are fixed by the
//! problem or left free for the optimizer, a free calcium at a cost.

use crate::model::Layout;

/// How the muscles start.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct InitialState {
    /// Calcium g of each muscle at t0, or free.
    pub calcium: Option<Vec<f64>>,
    /// Normalized CE length of each muscle at t0, or free.
    pub ce_length_norm: Option<Vec<f64>>,
    /// Cost per unit of each muscle's free initial calcium, in objective
    /// units (0 where the calcium is fixed): the weighted activation heat
    /// of holding that calcium for one excitation time constant,
    /// `penalty G W_m f_A / b9`, the least the stance phase must have
    /// spent to raise it.
    pub free_calcium_cost: Vec<f64>,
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

    /// The cost of the initial state `x0` (its free calcium), objective units.
    pub fn cost(&self, layout: Layout, x0: &[f64]) -> f64 {
        self.free_calcium_cost
            .iter()
            .enumerate()
            .map(|(k, c)| c * x0[layout.calcium(k)])
            .sum()
    }

    /// Adds the gradient of [`InitialState::cost`] into `grad` (over the state).
    pub fn add_cost_gradient(&self, layout: Layout, grad: &mut [f64]) {
        for (k, c) in self.free_calcium_cost.iter().enumerate() {
            grad[layout.calcium(k)] += c;
        }
    }
}
