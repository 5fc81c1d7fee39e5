//! The continuous optimal control problem of eq. (1):
//!
//! ```text
//!   minimise  z(tf)' B z(tf) + int_t0^tf [ z' H z + G E(x, u, t) ] dt + W_s int |s'|^2 dt
//!   subject to x' = f(x, u, t), bounds on x and u, x(t0) given (angles, velocities)
//! ```
//!
//! with z = x_d - x the tracking error of the joint angles and velocities.
//! It knows the model and the reference, nothing of how it is discretised.

use crate::model::{Layout, Model};
use crate::problem::Problem;

/// Weights of the objective (diagonal B and H).
#[derive(Debug, Clone, PartialEq)]
pub struct Weights {
    pub angle: Vec<f64>,
    pub velocity: Vec<f64>,
    pub terminal_angle: Vec<f64>,
    pub terminal_velocity: Vec<f64>,
    pub energy: f64,
    pub stimulation_rate: f64,
}

/// The continuous problem.
pub struct Ocp<'a> {
    pub problem: &'a Problem,
    pub model: &'a Model,
    pub layout: Layout,
    pub weights: Weights,
    pub t0: f64,
    pub tf: f64,
}

/// Lower and upper bounds of one point's states and controls.
#[derive(Debug, Clone)]
pub struct PointBounds {
    pub x_lo: Vec<f64>,
    pub x_hi: Vec<f64>,
    pub u_lo: Vec<f64>,
    pub u_hi: Vec<f64>,
}

impl<'a> Ocp<'a> {
    pub fn new(problem: &'a Problem) -> Self {
        let model = &problem.model;
        let layout = model.layout();
        let n = layout.joints;
        let o = &problem.file.objective;
        let or_zero = |w: &Option<Vec<f64>>| w.clone().unwrap_or_else(|| vec![0.0; n]);
        Ocp {
            problem,
            model,
            layout,
            weights: Weights {
                angle: o.angle_weight.clone(),
                velocity: or_zero(&o.velocity_weight),
                terminal_angle: or_zero(&o.terminal_angle_weight),
                terminal_velocity: or_zero(&o.terminal_velocity_weight),
                energy: o.energy_weight,
                stimulation_rate: o.stimulation_rate_weight,
            },
            t0: problem.file.grid.t0_s,
            tf: problem.file.grid.tf_s,
        }
    }

    /// Reference angles and velocities at t, written into `x_ref` (first 2n entries).
    pub fn reference(&self, t: f64, x_ref: &mut [f64]) {
        let n = self.layout.joints;
        for j in 0..n {
            let (a, v, _) = self.problem.reference_at(j, t);
            x_ref[j] = a;
            x_ref[n + j] = v;
        }
    }

    /// Tracking integrand z' H z at state x against reference x_ref, and its
    /// gradient in the angles and velocities (added into `grad`, scaled by `scale`).
    pub fn tracking(&self, x: &[f64], x_ref: &[f64], scale: f64, grad: Option<&mut [f64]>) -> f64 {
        quadratic(
            x,
            x_ref,
            &self.weights.angle,
            &self.weights.velocity,
            self.layout.joints,
            scale,
            grad,
        )
    }

    /// Terminal cost z(tf)' B z(tf), gradient added into `grad`.
    pub fn terminal(&self, x: &[f64], x_ref: &[f64], grad: Option<&mut [f64]>) -> f64 {
        quadratic(
            x,
            x_ref,
            &self.weights.terminal_angle,
            &self.weights.terminal_velocity,
            self.layout.joints,
            1.0,
            grad,
        )
    }

    /// Bounds of the states and controls (the same at every point; the
    /// initial point's angles and velocities are fixed by the transcription).
    pub fn bounds(&self) -> PointBounds {
        let l = self.layout;
        let b = &self.problem.file.bounds;
        let mut x_lo = vec![0.0; l.num_states()];
        let mut x_hi = vec![0.0; l.num_states()];
        for j in 0..l.joints {
            x_lo[l.angle(j)] = -std::f64::consts::PI;
            x_hi[l.angle(j)] = std::f64::consts::PI;
            x_lo[l.velocity(j)] = b.velocity_rad_per_s[0];
            x_hi[l.velocity(j)] = b.velocity_rad_per_s[1];
        }
        for k in 0..l.muscles {
            x_lo[l.calcium(k)] = b.calcium[0];
            x_hi[l.calcium(k)] = b.calcium[1];
            x_lo[l.ce_length(k)] = b.ce_length_norm[0];
            x_hi[l.ce_length(k)] = b.ce_length_norm[1];
        }
        PointBounds {
            x_lo,
            x_hi,
            u_lo: vec![b.stimulation[0]; l.muscles],
            u_hi: vec![b.stimulation[1]; l.muscles],
        }
    }
}

fn quadratic(
    x: &[f64],
    x_ref: &[f64],
    wa: &[f64],
    wv: &[f64],
    n: usize,
    scale: f64,
    grad: Option<&mut [f64]>,
) -> f64 {
    let mut v = 0.0;
    for j in 0..n {
        let ea = x[j] - x_ref[j];
        let ev = x[n + j] - x_ref[n + j];
        v += wa[j] * ea * ea + wv[j] * ev * ev;
    }
    if let Some(g) = grad {
        for j in 0..n {
            g[j] += scale * 2.0 * wa[j] * (x[j] - x_ref[j]);
            g[n + j] += scale * 2.0 * wv[j] * (x[n + j] - x_ref[n + j]);
        }
    }
    v
}
