//! The shooting objective: the controls (and the free initial muscle states)
//! integrated to the node states, scored by eq. (1) with Simpson's rule on
//! the grid as in the paper, and its exact gradient by the discrete adjoint.
//!
//! Decision vector: the stimulation of every muscle at every node (node
//! major), then the free initial calcium and CE lengths of the muscles
//! whose initial state the problem leaves free.

use super::dynamics::{Dynamics, ModelDynamics};
use super::tape::{IntegrationError, Integrator, Tape};
use crate::ocp::{ObjectiveParts, Ocp, Trajectory};

/// Simpson's rule weights on `n` equally spaced nodes `h` apart: composite
/// Simpson over an even number of intervals; with an odd number (at least
/// 3), Simpson's 3/8 rule over the last three; the trapezoid for one.
pub fn simpson_weights(n: usize, h: f64) -> Vec<f64> {
    let intervals = n.saturating_sub(1);
    let mut w = vec![0.0; n];
    if intervals == 0 {
        return w;
    }
    if intervals == 1 {
        w[0] = 0.5 * h;
        w[1] = 0.5 * h;
        return w;
    }
    let simpson = if intervals.is_multiple_of(2) {
        intervals
    } else {
        intervals - 3
    };
    for i in (0..simpson).step_by(2) {
        w[i] += h / 3.0;
        w[i + 1] += 4.0 * h / 3.0;
        w[i + 2] += h / 3.0;
    }
    if simpson < intervals {
        let s = simpson;
        for (k, c) in [1.0, 3.0, 3.0, 1.0].iter().enumerate() {
            w[s + k] += 3.0 * h / 8.0 * c;
        }
    }
    w
}

/// Which initial muscle states are decision variables.
#[derive(Debug, Clone)]
struct FreeStart {
    /// (state index, lower bound, upper bound) of each free initial state.
    states: Vec<(usize, f64, f64)>,
}

/// The shooting problem: integrate, score, differentiate.
pub struct ShootingObjective<'a> {
    ocp: &'a Ocp,
    time: Vec<f64>,
    substeps: usize,
    method: Integrator,
    dynamics: ModelDynamics,
    tape: Tape,
    weights: Vec<f64>,
    free: FreeStart,
    /// The initial state with the fixed parts set (angles, velocities, fixed muscle states).
    x0: Vec<f64>,
    refs: Vec<Vec<f64>>,
    // Scratch.
    controls: Vec<Vec<f64>>,
    seed: Vec<Vec<f64>>,
    grad_controls: Vec<Vec<f64>>,
    grad_x0: Vec<f64>,
    /// Model evaluations so far (integration and scoring).
    pub evaluations: usize,
    /// The last integration's error, if it failed.
    pub last_error: Option<IntegrationError>,
}

impl<'a> ShootingObjective<'a> {
    /// The problem on the node times `time`, with `substeps` integration
    /// steps per interval; the free initial muscle states start at
    /// `start_calcium` and the isometric equilibrium.
    pub fn new(
        ocp: &'a Ocp,
        time: Vec<f64>,
        substeps: usize,
        method: Integrator,
        start_calcium: f64,
    ) -> Self {
        let dynamics = ModelDynamics::new(&ocp.model);
        let l = ocp.model.layout();
        let n = time.len();
        let h = (time[n - 1] - time[0]) / (n - 1) as f64;
        let mut states = Vec::new();
        for k in 0..l.muscles {
            if ocp.initial.fixed_calcium(k).is_none() {
                states.push((l.calcium(k), ocp.bounds.calcium[0], ocp.bounds.calcium[1]));
            }
        }
        for k in 0..l.muscles {
            if ocp.initial.fixed_ce_length(k).is_none() {
                let b = ocp.bounds.ce_length_norm;
                states.push((l.ce_length(k), b[0], b[1]));
            }
        }
        let refs = time
            .iter()
            .map(|&t| {
                let mut r = vec![0.0; l.num_states()];
                ocp.reference.state_at(t, &mut r);
                r
            })
            .collect();
        ShootingObjective {
            ocp,
            weights: simpson_weights(n, h),
            x0: ocp.initial_state(start_calcium),
            substeps,
            method,
            dynamics,
            tape: Tape::new(),
            free: FreeStart { states },
            refs,
            controls: vec![vec![0.0; l.muscles]; n],
            seed: vec![vec![0.0; l.num_states()]; n],
            grad_controls: vec![vec![0.0; l.muscles]; n],
            grad_x0: vec![0.0; l.num_states()],
            time,
            evaluations: 0,
            last_error: None,
        }
    }

    /// Number of decision variables.
    pub fn dimension(&self) -> usize {
        self.time.len() * self.ocp.model.layout().muscles + self.free.states.len()
    }

    /// Bounds of the decision variables.
    pub fn bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
        let nm = self.ocp.model.layout().muscles;
        let s = self.ocp.bounds.stimulation;
        let nc = self.time.len() * nm;
        lo[..nc].fill(s[0]);
        hi[..nc].fill(s[1]);
        for (i, &(_, a, b)) in self.free.states.iter().enumerate() {
            lo[nc + i] = a;
            hi[nc + i] = b;
        }
    }

    /// The decision vector of node stimulations and an initial state.
    pub fn pack(&self, controls: &[Vec<f64>], x0: &[f64]) -> Vec<f64> {
        let mut p: Vec<f64> = controls.iter().flatten().copied().collect();
        p.extend(self.free.states.iter().map(|&(i, _, _)| x0[i]));
        p
    }

    /// A start: constant stimulation `s`, and the free initial states as
    /// [`ShootingObjective::new`] set them.
    pub fn constant_start(&self, s: f64) -> Vec<f64> {
        let nm = self.ocp.model.layout().muscles;
        self.pack(&vec![vec![s; nm]; self.time.len()], &self.x0)
    }

    fn unpack(&mut self, p: &[f64]) -> Vec<f64> {
        let nm = self.ocp.model.layout().muscles;
        for (i, c) in self.controls.iter_mut().enumerate() {
            c.copy_from_slice(&p[i * nm..(i + 1) * nm]);
        }
        let mut x0 = self.x0.clone();
        let nc = self.time.len() * nm;
        for (j, &(i, _, _)) in self.free.states.iter().enumerate() {
            x0[i] = p[nc + j];
        }
        x0
    }

    /// Integrates the controls in `p`; the node trajectory.
    pub fn trajectory(&mut self, p: &[f64]) -> Result<Trajectory, IntegrationError> {
        let x0 = self.unpack(p);
        self.tape.integrate(
            &mut self.dynamics,
            self.method,
            &self.time,
            self.substeps,
            &x0,
            &self.controls,
        )?;
        self.evaluations += self.tape.evaluations;
        Ok(Trajectory {
            time: self.time.clone(),
            states: (0..self.time.len())
                .map(|i| self.tape.grid_state(i).to_vec())
                .collect(),
            controls: self.controls.clone(),
        })
    }

    /// The objective's parts at `p` (Simpson's rule) and, with `grad`, its
    /// gradient; `None` where the integration or the model fails.
    pub fn evaluate(&mut self, p: &[f64], grad: Option<&mut [f64]>) -> Option<ObjectiveParts> {
        let x0 = self.unpack(p);
        if let Err(e) = self.tape.integrate(
            &mut self.dynamics,
            self.method,
            &self.time,
            self.substeps,
            &x0,
            &self.controls,
        ) {
            self.evaluations += self.tape.evaluations;
            self.last_error = Some(e);
            return None;
        }
        self.evaluations += self.tape.evaluations;
        let parts = self.score()?;
        if let Some(g) = grad {
            self.gradient(g);
        }
        Some(parts)
    }

    /// Scores the tape's node states; fills `seed` (dJ/dx_i) and the direct
    /// dJ/ds_i into `grad_controls`.
    fn score(&mut self) -> Option<ObjectiveParts> {
        let ocp = self.ocp;
        let w = &ocp.weights;
        let l = ocp.model.layout();
        let (nx, nm) = (l.num_states(), l.muscles);
        let n = self.time.len();
        let mut parts = ObjectiveParts::default();
        for i in 0..n {
            self.seed[i].fill(0.0);
            self.grad_controls[i].fill(0.0);
            let x = self.tape.grid_state(i).to_vec();
            let wi = self.weights[i];
            parts.tracking += wi * w.tracking(&x, &self.refs[i], wi, Some(&mut self.seed[i]));
            let ev = match self.dynamics.eval_at(self.time[i], &x, &self.controls[i]) {
                Ok(ev) => ev,
                Err(e) => {
                    self.last_error = Some(IntegrationError::Model {
                        t: self.time[i],
                        source: e,
                    });
                    return None;
                }
            };
            self.evaluations += 1;
            if !ev.energy.is_finite() {
                self.last_error = Some(IntegrationError::NotFinite { t: self.time[i] });
                return None;
            }
            parts.energy += wi * w.energy * ev.energy;
            for r in 0..nx {
                self.seed[i][r] += wi * w.energy * ev.energy_grad[r];
            }
            for k in 0..nm {
                self.grad_controls[i][k] += wi * w.energy * ev.energy_grad[nx + k];
            }
            if i == 0 {
                parts.initial_state = ocp.initial.cost(l, &x);
                ocp.initial.add_cost_gradient(l, &mut self.seed[0]);
            }
            if i == n - 1 {
                parts.terminal = w.terminal(&x, &self.refs[i], Some(&mut self.seed[i]));
            }
        }
        if w.tracks_acceleration() {
            for i in 0..n - 1 {
                let (xa, xb) = (self.tape.grid_state(i), self.tape.grid_state(i + 1));
                let (seed_a, seed_b) = self.seed.split_at_mut(i + 1);
                parts.tracking +=
                    ocp.acceleration_tracking(self.time[i], self.time[i + 1], xa, xb, |r, d| {
                        seed_b[0][r] += d;
                        seed_a[i][r] -= d;
                    });
            }
        }
        if w.stimulation_rate > 0.0 {
            for i in 0..n - 1 {
                let h = self.time[i + 1] - self.time[i];
                for k in 0..nm {
                    let (a, b) = (self.controls[i][k], self.controls[i + 1][k]);
                    parts.stimulation_rate += w.stimulation_rate(a, b, h);
                    let d = w.stimulation_rate_slope(a, b, h);
                    self.grad_controls[i + 1][k] += d;
                    self.grad_controls[i][k] -= d;
                }
            }
        }
        Some(parts.summed())
    }

    /// The gradient of the last scored point: the adjoint sweep from `seed`.
    fn gradient(&mut self, g: &mut [f64]) {
        let nm = self.ocp.model.layout().muscles;
        self.grad_x0.fill(0.0);
        self.tape.adjoint(
            &self.dynamics as &dyn Dynamics,
            &self.seed,
            &mut self.grad_controls,
            &mut self.grad_x0,
        );
        for (i, gc) in self.grad_controls.iter().enumerate() {
            g[i * nm..(i + 1) * nm].copy_from_slice(gc);
        }
        let nc = self.time.len() * nm;
        for (j, &(i, _, _)) in self.free.states.iter().enumerate() {
            g[nc + j] = self.grad_x0[i];
        }
    }
}
