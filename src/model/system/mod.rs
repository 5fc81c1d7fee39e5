//! The state equations x' = f(x, u, t) and the energy rate E(x, u, t) of the
//! whole model, with hand-derived sparse Jacobians, and exact second
//! derivatives obtained by running the same Jacobian code on dual numbers.
//!
//! State (the paper's x1..x24; time, its x25, is passed explicitly):
//! `[q (joint angles), q' (angular velocities), g (calcium, per muscle),
//! eps (normalized CE length, per muscle)]`; control u = s (stimulation).
//!
//! ```text
//!   q'   = omega
//!   omega' = A(q)^-1 (tau(q, omega, eps) - b(q, omega, t))        (31)
//!   g'   = b9 (s - g)                                            (8)/(A7)
//!   eps' = v(F_SE(L(q), eps) / F_I(g, eps))                      (10)/(A8)
//!   tau_j = sum_k r_kj F_M,k + M_p,j(q_j) - c1_j omega_j          (15)-(17)
//!   F_M = F_SE + F_PE + c L'
//! ```

mod eval;
mod hessian;
mod muscles;
mod state;
mod structure;

pub use hessian::HessianEvaluator;
pub use state::{MuscleState, NodeEval, NonFinite, Quantity};

use super::energy::Lengthening;
use super::frames::MAX_JOINTS;
use super::geometry::MusclePath;
use super::linkage::Linkage;
use super::muscle::{MuscleParams, Smoothing};
use super::passive::{DampingVelocity, PassiveJoint};

crate::choice::choice_enum! {
    /// How the CE length enters the equations.
    ///
    /// - `Explicit`: eps' = v(F_SE / F_I), the paper's form (10)/(A8).
    /// - `Implicit`: the CE velocity v is an extra control and the force-velocity
    ///   relation an algebraic (path) constraint F_SE - F_I rho(v) = 0, scaled
    ///   by 1/P; eps' = v. The same relation, without the division by F_I that
    ///   makes the explicit form violently nonlinear when a muscle is inactive.
    pub enum CeDynamics ("value", "`implicit` or `explicit`") {
        Explicit = "explicit",
        Implicit = "implicit",
    }
}

/// A muscle: constants and path.
#[derive(Debug, Clone, PartialEq)]
pub struct Muscle {
    pub params: MuscleParams,
    pub path: MusclePath,
}

/// The whole model: linkage, passive joints, muscles.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub linkage: Linkage,
    pub joints: Vec<PassiveJoint>,
    pub joint_names: Vec<String>,
    pub muscles: Vec<Muscle>,
    pub smoothing: Smoothing,
    /// How the energy rate counts negative work.
    pub lengthening: Lengthening,
    /// Explicit or implicit CE dynamics.
    pub ce_dynamics: CeDynamics,
    /// The velocity each joint's damping (16) acts on.
    pub damping_velocity: DampingVelocity,
}

/// Where each quantity sits in the state x and in z = (x, u).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    pub joints: usize,
    pub muscles: usize,
    /// Implicit CE dynamics: the CE velocities follow the stimulations in u.
    pub implicit: bool,
}

impl Layout {
    pub fn angle(&self, j: usize) -> usize {
        j
    }
    pub fn velocity(&self, j: usize) -> usize {
        self.joints + j
    }
    pub fn calcium(&self, k: usize) -> usize {
        2 * self.joints + k
    }
    pub fn ce_length(&self, k: usize) -> usize {
        2 * self.joints + self.muscles + k
    }
    /// Stimulation of muscle k, as an index into z = (x, u).
    pub fn stimulation(&self, k: usize) -> usize {
        self.num_states() + k
    }
    pub fn num_states(&self) -> usize {
        2 * (self.joints + self.muscles)
    }
    /// CE velocity of muscle k (implicit form), as an index into z.
    pub fn ce_velocity(&self, k: usize) -> usize {
        self.num_states() + self.muscles + k
    }
    pub fn num_controls(&self) -> usize {
        if self.implicit {
            2 * self.muscles
        } else {
            self.muscles
        }
    }
    /// Length of z = (x, u).
    pub fn num_z(&self) -> usize {
        self.num_states() + self.num_controls()
    }
}

/// Error of an evaluation: the mass matrix was not positive definite, or a
/// value was not finite.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvalError {
    #[error("the mass matrix is not positive definite")]
    MassMatrix,
}

impl Model {
    pub fn layout(&self) -> Layout {
        Layout {
            joints: self.linkage.num_joints(),
            muscles: self.muscles.len(),
            implicit: self.ce_dynamics == CeDynamics::Implicit,
        }
    }

    /// Joints crossed by muscle k.
    pub fn crossed_joints(&self, k: usize) -> impl Iterator<Item = usize> + '_ {
        (0..self.linkage.num_joints()).filter(move |&j| self.muscles[k].path.crosses(j))
    }

    /// Passive joint moments at angles q and velocities qd: the elastic
    /// moment (15) and the damping (16) of each joint, N m.
    pub fn passive_moments(&self, q: &[f64], qd: &[f64]) -> [(f64, f64); MAX_JOINTS] {
        let mut out = [(0.0, 0.0); MAX_JOINTS];
        for (l, pj) in self.joints.iter().enumerate() {
            out[l] = (
                pj.elastic_moment(q[l]).0,
                pj.damping_moment(self.damping_velocity.of(qd, l)),
            );
        }
        out
    }

    /// Muscle names, in order.
    pub fn muscle_names(&self) -> Vec<String> {
        self.muscles.iter().map(|m| m.params.name.clone()).collect()
    }
}
