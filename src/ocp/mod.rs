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
    /// The acceleration-tracking penalty (see [`cost`]) over the interval
    /// [t_a, t_b] between the states x_a and x_b, summed over the joints;
    /// `slope(r, d)` receives, for each tracked joint, its velocity's index
    /// r in the state and d, the penalty's derivative in x_b[r] (in x_a[r]
    /// it is -d). 0 when no acceleration is tracked.
    pub fn acceleration_tracking(
        &self,
        t_a: f64,
        t_b: f64,
        x_a: &[f64],
        x_b: &[f64],
        mut slope: impl FnMut(usize, f64),
    ) -> f64 {
        let w = &self.weights;
        let n = w.acceleration.len();
        let h = t_b - t_a;
        let mut v = 0.0;
        for j in 0..n {
            if w.acceleration[j] <= 0.0 {
                continue;
            }
            let a = 0.5
                * (self.reference.filtered_acceleration(j, t_a)
                    + self.reference.filtered_acceleration(j, t_b));
            let (va, vb) = (x_a[n + j], x_b[n + j]);
            v += w.acceleration_error(j, va, vb, a, h);
            slope(n + j, w.acceleration_error_slope(j, va, vb, a, h));
        }
        v
    }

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
