//! The continuous optimal control problem of eq. (1), the one contract every
//! back-end consumes:
//!
//! ```text
//!   minimise  z(tf)' B z(tf) + int_t0^tf [ z' H z + G E(x, u, t) ] dt + W_s int |s'|^2 dt
//!   subject to x' = f(x, u, t), bounds on x and u, x(t0) given (angles, velocities)
//! ```
//!
//! with z = x_d - x the tracking error of the joint angles and velocities.
//! It holds the model, the reference, the weights, the bounds and the
//! initial state, and knows nothing of the problem file or of how it is
//! discretised. The dynamics f with their sparse Jacobians, and E with its
//! gradient, are the model's ([`Model::eval`]); the cost terms and their
//! derivatives are in [`cost`].

pub mod bounds;
pub mod cost;
pub mod evaluate;
pub mod grid;
pub mod initial;
pub mod reference;
pub mod trajectory;

pub use bounds::{Bounds, PointBounds};
pub use cost::{ObjectiveParts, Weights};
pub use evaluate::{evaluate_along, NodeQuantities};
pub use grid::Grid;
pub use initial::InitialState;
pub use reference::Reference;
pub use trajectory::Trajectory;

use crate::model::Model;

/// The continuous problem.
#[derive(Debug, Clone)]
pub struct Ocp {
    pub model: Model,
    /// x_d(t): the measured joint angles.
    pub reference: Reference,
    pub weights: Weights,
    pub bounds: Bounds,
    pub initial: InitialState,
    /// The interval [t0, tf], s.
    pub t0: f64,
    pub tf: f64,
}

impl Ocp {
    /// Joint names, in order.
    pub fn joint_names(&self) -> &[String] {
        &self.model.joint_names
    }

    /// Muscle names, in order.
    pub fn muscle_names(&self) -> Vec<String> {
        self.model.muscle_names()
    }

    /// The state at t0: angles and velocities from the reference; calcium
    /// and CE length as the initial state fixes them, else `free_calcium`
    /// and the isometric equilibrium at the initial posture.
    pub fn initial_state(&self, free_calcium: f64) -> Vec<f64> {
        let model = &self.model;
        let l = model.layout();
        let mut x = vec![0.0; l.num_states()];
        self.reference.state_at(self.t0, &mut x);
        let kin = model.linkage.kinematics(&x[..l.joints]);
        for k in 0..l.muscles {
            let g = self.initial.fixed_calcium(k).unwrap_or(free_calcium);
            x[l.calcium(k)] = g;
            x[l.ce_length(k)] = match self.initial.fixed_ce_length(k) {
                Some(e) => e,
                None => {
                    model.equilibrium_ce_length(k, model.muscles[k].path.evaluate(&kin).length, g)
                }
            };
        }
        x
    }
}
