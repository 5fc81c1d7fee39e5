//! A state-control trajectory on a grid: what a dynamic back-end returns,
//! what a simulation produces, and what the solution is derived from.

/// States and stimulations at the nodes of a grid.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trajectory {
    /// Node times, s.
    pub time: Vec<f64>,
    /// State at each node, in the model's [`crate::model::Layout`].
    pub states: Vec<Vec<f64>>,
    /// Stimulation of every muscle at each node.
    pub controls: Vec<Vec<f64>>,
}

impl Trajectory {
    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Series of state component `i` over the nodes.
    pub fn state_series(&self, i: usize) -> Vec<f64> {
        self.states.iter().map(|x| x[i]).collect()
    }

    /// Series of control `k` over the nodes.
    pub fn control_series(&self, k: usize) -> Vec<f64> {
        self.controls.iter().map(|u| u[k]).collect()
    }
}

/// Linear interpolation of the series (tb, vb) at t (`tb` increasing, at
/// least two values); linear extrapolation outside.
pub fn interpolate(tb: &[f64], vb: &[f64], t: f64) -> f64 {
    let i = match tb.binary_search_by(|x| x.partial_cmp(&t).unwrap_or(std::cmp::Ordering::Less)) {
        Ok(i) => return vb[i],
        Err(i) => i.clamp(1, tb.len() - 1),
    };
    let w = (t - tb[i - 1]) / (tb[i] - tb[i - 1]);
    vb[i - 1] + w * (vb[i] - vb[i - 1])
}
