//! The time grid a problem is solved on: equally spaced nodes from t0 to tf
//! (the paper: 101 nodes, 0.0045 s apart over a 0.45 s swing).

use serde::{Deserialize, Serialize};

/// Equally spaced nodes over [t0, tf].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    pub t0: f64,
    pub tf: f64,
    pub nodes: usize,
}

impl Grid {
    pub fn new(t0: f64, tf: f64, nodes: usize) -> Self {
        Grid { t0, tf, nodes }
    }

    /// The node times (at least two: t0 and tf).
    pub fn times(&self) -> Vec<f64> {
        let n = self.nodes.max(2);
        (0..n)
            .map(|i| self.t0 + (self.tf - self.t0) * i as f64 / (n - 1) as f64)
            .collect()
    }

    /// The same interval with another number of nodes.
    pub fn with_nodes(&self, nodes: usize) -> Self {
        Grid { nodes, ..*self }
    }

    /// Interval between nodes, s.
    pub fn step(&self) -> f64 {
        (self.tf - self.t0) / (self.nodes.max(2) - 1) as f64
    }
}
