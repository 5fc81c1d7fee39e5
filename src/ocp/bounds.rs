//! Bounds on the states and controls (the same at every point of the grid).

use crate::model::Layout;

/// Lower and upper bounds of each kind of variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Normalized bound calcium g, [0, 1] at most.
    pub calcium: [f64; 2],
    /// Normalized CE length eps = L_CE / L_CE0, positive.
    pub ce_length_norm: [f64; 2],
    /// Stimulation s, within [0, 1].
    pub stimulation: [f64; 2],
    /// Joint angular velocity, rad/s.
    pub velocity: [f64; 2],
}

impl Default for Bounds {
    fn default() -> Self {
        Bounds {
            calcium: [0.0, 1.0],
            ce_length_norm: [0.3, 2.0],
            stimulation: [0.0, 1.0],
            velocity: [-50.0, 50.0],
        }
    }
}

/// Lower and upper bounds of one point's states and stimulations.
#[derive(Debug, Clone)]
pub struct PointBounds {
    pub x_lo: Vec<f64>,
    pub x_hi: Vec<f64>,
    pub u_lo: Vec<f64>,
    pub u_hi: Vec<f64>,
}

impl Bounds {
    /// Bounds of the states and stimulations of one point in the layout `l`
    /// (joint angles within +-pi).
    pub fn point(&self, l: Layout) -> PointBounds {
        let mut x_lo = vec![0.0; l.num_states()];
        let mut x_hi = vec![0.0; l.num_states()];
        for j in 0..l.joints {
            x_lo[l.angle(j)] = -std::f64::consts::PI;
            x_hi[l.angle(j)] = std::f64::consts::PI;
            x_lo[l.velocity(j)] = self.velocity[0];
            x_hi[l.velocity(j)] = self.velocity[1];
        }
        for k in 0..l.muscles {
            x_lo[l.calcium(k)] = self.calcium[0];
            x_hi[l.calcium(k)] = self.calcium[1];
            x_lo[l.ce_length(k)] = self.ce_length_norm[0];
            x_hi[l.ce_length(k)] = self.ce_length_norm[1];
        }
        PointBounds {
            x_lo,
            x_hi,
            u_lo: vec![self.stimulation[0]; l.muscles],
            u_hi: vec![self.stimulation[1]; l.muscles],
        }
    }
}
