//! The cost of eq. (1), term by term, each with its derivatives:
//!
//! ```text
//!   I = z(tf)' B z(tf) + int_t0^tf [ z' H z + G E(x, u, t) ] dt + W_s int sum_k (ds_k/dt)^2 dt
//!       + int sum_j W_a,j (theta_j'' - a_j)^2 dt
//! ```
//!
//! with z = x_d - x the tracking error of the joint angles and velocities,
//! B and H diagonal. The energy rate E is the model's
//! ([`crate::model::Model::eval`]); the stimulation-rate penalty (not in the
//! paper) removes the node-to-node chatter of the controls that the linear
//! dynamics leave free. The acceleration-tracking term (not in the paper
//! either; W_a = 0 by default) pulls the joint accelerations theta'' towards
//! a_j(t), the measured angles' accelerations through static optimization's
//! NERD filter, the ones its inverse dynamics uses: on each interval
//! [t_a, t_b] of length h it scores the mean acceleration (v_b - v_a)/h
//! against the mean of a_j at the two ends, W_a h ((v_b - v_a)/h - a)^2,
//! and it is counted in the tracking part.

/// Weights of the objective (diagonal B and H, G, W_s).
#[derive(Debug, Clone, PartialEq)]
pub struct Weights {
    /// H on angle errors, per joint, 1/(rad^2 s).
    pub angle: Vec<f64>,
    /// H on velocity errors, per joint, s/rad^2.
    pub velocity: Vec<f64>,
    /// B on terminal angle errors, per joint, 1/rad^2.
    pub terminal_angle: Vec<f64>,
    /// B on terminal velocity errors, per joint, s^2/rad^2.
    pub terminal_velocity: Vec<f64>,
    /// G, per joule.
    pub energy: f64,
    /// W_s, s.
    pub stimulation_rate: f64,
    /// W_a on joint acceleration errors, per joint, s^3/rad^2 (all 0: off).
    pub acceleration: Vec<f64>,
}

/// The parts of the objective (1) of one trajectory.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ObjectiveParts {
    pub total: f64,
    pub tracking: f64,
    pub terminal: f64,
    pub energy: f64,
    pub stimulation_rate: f64,
    /// The cost of a free initial muscle state ([`crate::ocp::InitialState::cost`]).
    pub initial_state: f64,
}

impl ObjectiveParts {
    /// Sets `total` to the sum of the parts.
    pub fn summed(mut self) -> Self {
        self.total = self.tracking + self.energy + self.terminal + self.stimulation_rate;
        if self.initial_state != 0.0 {
            self.total += self.initial_state;
        }
        self
    }
}

impl Weights {
    /// Tracking integrand z' H z at state x against reference x_ref, and its
    /// gradient in the angles and velocities (added into `grad`, scaled by `scale`).
    pub fn tracking(&self, x: &[f64], x_ref: &[f64], scale: f64, grad: Option<&mut [f64]>) -> f64 {
        quadratic(x, x_ref, &self.angle, &self.velocity, scale, grad)
    }

    /// Terminal cost z(tf)' B z(tf), gradient added into `grad`.
    pub fn terminal(&self, x: &[f64], x_ref: &[f64], grad: Option<&mut [f64]>) -> f64 {
        quadratic(
            x,
            x_ref,
            &self.terminal_angle,
            &self.terminal_velocity,
            1.0,
            grad,
        )
    }

    /// Second derivative, times `sigma`, of the tracking integrand weighted
    /// by `weight` (a quadrature weight) and, if `terminal`, of the terminal
    /// cost, in the diagonal entry `a` of the angle-velocity block (a < n:
    /// angle a; else velocity a - n).
    pub fn curvature(&self, a: usize, sigma: f64, weight: f64, terminal: bool) -> f64 {
        let n = self.angle.len();
        let (wa, wt) = if a < n {
            (self.angle[a], self.terminal_angle[a])
        } else {
            (self.velocity[a - n], self.terminal_velocity[a - n])
        };
        let mut add = 2.0 * sigma * weight * wa;
        if terminal {
            add += 2.0 * sigma * wt;
        }
        add
    }

    /// The stimulation-rate penalty of one muscle over one interval of
    /// length h, with the stimulation linear in between: W_s (s_b - s_a)^2 / h.
    #[inline]
    pub fn stimulation_rate(&self, s_a: f64, s_b: f64, h: f64) -> f64 {
        let d = s_b - s_a;
        self.stimulation_rate * d * d / h
    }

    /// d/ds_b of [`Weights::stimulation_rate`] (d/ds_a is its negative):
    /// 2 W_s (s_b - s_a) / h.
    #[inline]
    pub fn stimulation_rate_slope(&self, s_a: f64, s_b: f64, h: f64) -> f64 {
        2.0 * self.stimulation_rate * (s_b - s_a) / h
    }

    /// Second derivative of [`Weights::stimulation_rate`] in s_a or s_b
    /// (the mixed one is its negative), times `sigma`: 2 sigma W_s / h.
    #[inline]
    pub fn stimulation_rate_curvature(&self, sigma: f64, h: f64) -> f64 {
        2.0 * sigma * self.stimulation_rate / h
    }
}

impl Weights {
    /// Whether any joint's acceleration is tracked (W_a,j > 0).
    pub fn tracks_acceleration(&self) -> bool {
        self.acceleration.iter().any(|&w| w > 0.0)
    }

    /// The acceleration-tracking penalty of joint j over one interval of
    /// length h: W_a,j h ((v_b - v_a)/h - a)^2 = W_a,j (v_b - v_a - h a)^2 / h,
    /// v the joint's angular velocity at the ends, a the mean of the
    /// filtered acceleration at the ends (rad/s^2).
    #[inline]
    pub fn acceleration_error(&self, j: usize, v_a: f64, v_b: f64, a: f64, h: f64) -> f64 {
        let d = v_b - v_a - h * a;
        self.acceleration[j] * d * d / h
    }

    /// d/dv_b of [`Weights::acceleration_error`] (d/dv_a is its negative):
    /// 2 W_a,j (v_b - v_a - h a) / h.
    #[inline]
    pub fn acceleration_error_slope(&self, j: usize, v_a: f64, v_b: f64, a: f64, h: f64) -> f64 {
        2.0 * self.acceleration[j] * (v_b - v_a - h * a) / h
    }

    /// Second derivative of [`Weights::acceleration_error`] in v_a or v_b
    /// (the mixed one is its negative), times `sigma`: 2 sigma W_a,j / h.
    #[inline]
    pub fn acceleration_error_curvature(&self, j: usize, sigma: f64, h: f64) -> f64 {
        2.0 * sigma * self.acceleration[j] / h
    }
}

fn quadratic(
    x: &[f64],
    x_ref: &[f64],
    wa: &[f64],
    wv: &[f64],
    scale: f64,
    grad: Option<&mut [f64]>,
) -> f64 {
    let n = wa.len();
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
