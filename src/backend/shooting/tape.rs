//! Integration of x' = f(t, x, u(t)) on a grid, recorded as a tape so the
//! exact gradient of anything computed from the node states follows by the
//! discrete adjoint (reverse sweep) of the same arithmetic.
//!
//! The controls are the stimulation at each grid node, linear in between.
//! Each grid interval is split into `substeps` equal steps. The integrator
//! is Hamming's modified predictor-corrector (the paper's), started by three
//! classical Runge-Kutta steps, or classical Runge-Kutta throughout:
//!
//! ```text
//!   predictor  p = y_{n-3} + 4h/3 (2 f_n - f_{n-1} + 2 f_{n-2})
//!   modifier   m = p - 112/121 (p_n - c_n)                  (0 at the first step)
//!   corrector  c = [9 y_n - y_{n-2} + 3h (f(m) + 2 f_n - f_{n-1})] / 8
//!   final      y_{n+1} = c + 9/121 (p - c),   f_{n+1} = f(y_{n+1})
//! ```
//!
//! Every vector the integrator forms is a node of the tape: an evaluation
//! F = f(t, z, u(t)) of an earlier node z (with its Jacobian), or a linear
//! combination of earlier nodes. The reverse sweep distributes each node's
//! adjoint to the nodes it was formed from: by the coefficients for a
//! combination, by J_x' for an evaluation (and J_u' to the two grid nodes
//! whose stimulations u(t) interpolates).

use std::ops::Range;

use sprs::prod::mul_acc_mat_vec_csc;

use super::dynamics::Dynamics;
use crate::model::system::EvalError;

crate::choice::choice_enum! {
    /// The integration method.
    pub enum Integrator ("integrator", "`hamming` or `rk4`") {
        /// Hamming's modified predictor-corrector, started by Runge-Kutta (the paper's).
        Hamming = "hamming",
        /// Classical fourth-order Runge-Kutta.
        Rk4 = "rk4",
    }
}

/// Where u(t) sits between the grid nodes: u = (1 - w) s_i + w s_{i+1}.
#[derive(Debug, Clone, Copy)]
struct ControlAt {
    interval: usize,
    weight: f64,
}

#[derive(Debug, Clone)]
enum Node {
    /// The initial state.
    Start,
    /// A linear combination of earlier nodes (terms in `Tape::terms`).
    Combination(Range<usize>),
    /// f(t, z, u(t)) of node `input`; Jacobian values at `jac` in `Tape::jac`.
    Eval {
        input: usize,
        control: ControlAt,
        jac: Range<usize>,
    },
}

/// The substeps of an integration: `per_interval` equal steps of length
/// `h` in each of the `intervals` grid intervals from `t0`.
#[derive(Debug, Clone, Copy)]
struct Substeps {
    t0: f64,
    h: f64,
    per_interval: usize,
    intervals: usize,
}

impl Substeps {
    /// `substeps` (at least 1) per interval of the uniform grid `time`.
    fn new(time: &[f64], substeps: usize) -> Self {
        let m = substeps.max(1);
        let intervals = time.len() - 1;
        Substeps {
            t0: time[0],
            h: (time[intervals] - time[0]) / (intervals * m) as f64,
            per_interval: m,
            intervals,
        }
    }

    /// Substeps in all.
    fn count(&self) -> usize {
        self.intervals * self.per_interval
    }

    /// Time of substep `step` + `frac`, and where u sits there.
    fn at(&self, step: usize, frac: f64) -> (f64, ControlAt) {
        let m = self.per_interval;
        let s = step as f64 + frac;
        let interval = (step / m).min(self.intervals - 1);
        let weight = (s - (interval * m) as f64) / m as f64;
        (self.t0 + s * self.h, ControlAt { interval, weight })
    }
}

/// What Hamming's method looks back on: the y node of each step so far,
/// the f node of each (where evaluated), and the predictor and corrector of
/// the last Hamming step (for the modifier).
struct History {
    ys: Vec<usize>,
    fs: Vec<usize>,
    pc: Option<(usize, usize)>,
}

/// A failed integration: the model could not be evaluated, or the state
/// stopped being finite.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntegrationError {
    #[error("at t = {t:.4} s: {source}")]
    Model { t: f64, source: EvalError },
    #[error("the state stopped being finite at t = {t:.4} s")]
    NotFinite { t: f64 },
}

/// The recorded integration: every node's value, and how it was formed.
#[derive(Debug, Clone, Default)]
pub struct Tape {
    nx: usize,
    nu: usize,
    nodes: Vec<Node>,
    /// Node values, `nx` each.
    values: Vec<f64>,
    terms: Vec<(usize, f64)>,
    jac: Vec<f64>,
    /// The node holding the state at each grid node.
    grid_nodes: Vec<usize>,
    /// Model evaluations of the last integration.
    pub evaluations: usize,
    /// Scratch.
    u: Vec<f64>,
    adjoint: Vec<f64>,
    adj_z: Vec<f64>,
}

impl Tape {
    pub fn new() -> Self {
        Tape::default()
    }

    fn value(&self, node: usize) -> &[f64] {
        &self.values[node * self.nx..(node + 1) * self.nx]
    }

    /// The state at grid node i of the last integration.
    pub fn grid_state(&self, i: usize) -> &[f64] {
        self.value(self.grid_nodes[i])
    }

    /// Number of grid nodes of the last integration.
    pub fn grid_len(&self) -> usize {
        self.grid_nodes.len()
    }

    fn push_combination(&mut self, terms: &[(usize, f64)]) -> usize {
        let start = self.terms.len();
        self.terms.extend_from_slice(terms);
        let id = self.nodes.len();
        self.nodes.push(Node::Combination(start..self.terms.len()));
        let nx = self.nx;
        self.values.resize((id + 1) * nx, 0.0);
        for &(n, c) in terms {
            for r in 0..nx {
                self.values[id * nx + r] += c * self.values[n * nx + r];
            }
        }
        id
    }

    fn push_eval(
        &mut self,
        dynamics: &mut dyn Dynamics,
        input: usize,
        t: f64,
        control: ControlAt,
        controls: &[Vec<f64>],
    ) -> Result<usize, IntegrationError> {
        let (nx, nu) = (self.nx, self.nu);
        let (i, w) = (control.interval, control.weight);
        for k in 0..nu {
            self.u[k] = (1.0 - w) * controls[i][k] + w * controls[i + 1][k];
        }
        let id = self.nodes.len();
        let jac = self.jac.len()..self.jac.len() + dynamics.jacobian_len();
        self.jac.resize(jac.end, 0.0);
        self.values.resize((id + 1) * nx, 0.0);
        let (before, out) = self.values.split_at_mut(id * nx);
        let z = &before[input * nx..(input + 1) * nx];
        dynamics
            .rates(t, z, &self.u, out, Some(&mut self.jac[jac.clone()]))
            .map_err(|source| IntegrationError::Model { t, source })?;
        self.evaluations += 1;
        if out.iter().any(|v| !v.is_finite()) {
            return Err(IntegrationError::NotFinite { t });
        }
        self.nodes.push(Node::Eval {
            input,
            control,
            jac,
        });
        Ok(id)
    }

    /// Integrates from `x0` over the grid `time` (uniform) with the node
    /// stimulations `controls`, `substeps` steps per interval.
    pub fn integrate(
        &mut self,
        dynamics: &mut dyn Dynamics,
        method: Integrator,
        time: &[f64],
        substeps: usize,
        x0: &[f64],
        controls: &[Vec<f64>],
    ) -> Result<(), IntegrationError> {
        self.start(dynamics, x0);
        let steps = Substeps::new(time, substeps);
        let mut history = History {
            ys: vec![0usize],
            fs: Vec::new(),
            pc: None,
        };
        for step in 0..steps.count() {
            let y = *history.ys.last().unwrap();
            let next = if method == Integrator::Rk4 || step < 3 {
                let (t, c) = steps.at(step, 0.0);
                let k1 = self.push_eval(dynamics, y, t, c, controls)?;
                history.fs.push(k1);
                self.rk4_step(dynamics, y, k1, step, &steps, controls)?
            } else {
                self.hamming_step(dynamics, &mut history, step, &steps, controls)?
            };
            if self.value(next).iter().any(|v| !v.is_finite()) {
                return Err(IntegrationError::NotFinite {
                    t: steps.at(step + 1, 0.0).0,
                });
            }
            history.ys.push(next);
            if (step + 1) % steps.per_interval == 0 {
                self.grid_nodes.push(next);
            }
        }
        Ok(())
    }

    /// Clears the tape and records the initial state `x0` as node 0 (grid
    /// node 0).
    fn start(&mut self, dynamics: &dyn Dynamics, x0: &[f64]) {
        self.nx = dynamics.states();
        self.nu = dynamics.controls();
        self.nodes.clear();
        self.values.clear();
        self.terms.clear();
        self.jac.clear();
        self.grid_nodes.clear();
        self.evaluations = 0;
        self.u.resize(self.nu, 0.0);
        self.nodes.push(Node::Start);
        self.values.extend_from_slice(x0);
        self.grid_nodes.push(0);
    }

    /// One classical Runge-Kutta step from node `y` (whose f is `k1`).
    fn rk4_step(
        &mut self,
        dynamics: &mut dyn Dynamics,
        y: usize,
        k1: usize,
        step: usize,
        steps: &Substeps,
        controls: &[Vec<f64>],
    ) -> Result<usize, IntegrationError> {
        let h = steps.h;
        let (tm, cm) = steps.at(step, 0.5);
        let z2 = self.push_combination(&[(y, 1.0), (k1, 0.5 * h)]);
        let k2 = self.push_eval(dynamics, z2, tm, cm, controls)?;
        let z3 = self.push_combination(&[(y, 1.0), (k2, 0.5 * h)]);
        let k3 = self.push_eval(dynamics, z3, tm, cm, controls)?;
        let z4 = self.push_combination(&[(y, 1.0), (k3, h)]);
        let (t1, c1) = steps.at(step + 1, 0.0);
        let k4 = self.push_eval(dynamics, z4, t1, c1, controls)?;
        Ok(self.push_combination(&[
            (y, 1.0),
            (k1, h / 6.0),
            (k2, h / 3.0),
            (k3, h / 3.0),
            (k4, h / 6.0),
        ]))
    }

    /// One step of Hamming's modified predictor-corrector (see the module
    /// docs) from the last node of `history`: predictor, modifier (from the
    /// previous step's predictor and corrector), corrector, final value, and
    /// its f unless it is the last step.
    fn hamming_step(
        &mut self,
        dynamics: &mut dyn Dynamics,
        history: &mut History,
        step: usize,
        steps: &Substeps,
        controls: &[Vec<f64>],
    ) -> Result<usize, IntegrationError> {
        let h = steps.h;
        let History { ys, fs, pc } = history;
        let y = *ys.last().unwrap();
        if fs.len() == step {
            let (t, c) = steps.at(step, 0.0);
            fs.push(self.push_eval(dynamics, y, t, c, controls)?);
        }
        let n = step;
        let (fn0, fn1, fn2) = (fs[n], fs[n - 1], fs[n - 2]);
        let p = self.push_combination(&[
            (ys[n - 3], 1.0),
            (fn0, 8.0 * h / 3.0),
            (fn1, -4.0 * h / 3.0),
            (fn2, 8.0 * h / 3.0),
        ]);
        let mnode = match *pc {
            Some((pp, cp)) => {
                self.push_combination(&[(p, 1.0), (pp, -112.0 / 121.0), (cp, 112.0 / 121.0)])
            }
            None => p,
        };
        let (t, c) = steps.at(step + 1, 0.0);
        let fm = self.push_eval(dynamics, mnode, t, c, controls)?;
        let corr = self.push_combination(&[
            (ys[n], 9.0 / 8.0),
            (ys[n - 2], -1.0 / 8.0),
            (fm, 3.0 * h / 8.0),
            (fn0, 6.0 * h / 8.0),
            (fn1, -3.0 * h / 8.0),
        ]);
        *pc = Some((p, corr));
        let y1 = self.push_combination(&[(corr, 1.0 - 9.0 / 121.0), (p, 9.0 / 121.0)]);
        if step + 1 < steps.count() {
            fs.push(self.push_eval(dynamics, y1, t, c, controls)?);
        }
        Ok(y1)
    }

    /// The discrete adjoint: given dJ/dx_i at every grid node (`seed`, one
    /// vector of `nx` per node), adds dJ/ds_i (per node and control) into
    /// `grad_controls` and dJ/dx_0 into `grad_x0`.
    pub fn adjoint(
        &mut self,
        dynamics: &dyn Dynamics,
        seed: &[Vec<f64>],
        grad_controls: &mut [Vec<f64>],
        grad_x0: &mut [f64],
    ) {
        let (nx, nu) = (self.nx, self.nu);
        self.adjoint.clear();
        self.adjoint.resize(self.nodes.len() * nx, 0.0);
        for (i, &node) in self.grid_nodes.iter().enumerate() {
            for r in 0..nx {
                self.adjoint[node * nx + r] += seed[i][r];
            }
        }
        self.adj_z.resize(nx + nu, 0.0);
        for id in (0..self.nodes.len()).rev() {
            let a = id * nx;
            if self.adjoint[a..a + nx].iter().all(|&v| v == 0.0) {
                continue;
            }
            match &self.nodes[id] {
                Node::Start => {}
                Node::Combination(range) => {
                    for &(n, c) in &self.terms[range.clone()] {
                        for r in 0..nx {
                            let v = c * self.adjoint[a + r];
                            self.adjoint[n * nx + r] += v;
                        }
                    }
                }
                Node::Eval {
                    input,
                    control,
                    jac,
                    ..
                } => {
                    let j = dynamics.jacobian(&self.jac[jac.clone()]);
                    self.adj_z.fill(0.0);
                    mul_acc_mat_vec_csc(
                        j.transpose_view(),
                        &self.adjoint[a..a + nx],
                        &mut self.adj_z[..],
                    );
                    for r in 0..nx {
                        self.adjoint[input * nx + r] += self.adj_z[r];
                    }
                    let (i, w) = (control.interval, control.weight);
                    for k in 0..nu {
                        let g = self.adj_z[nx + k];
                        grad_controls[i][k] += (1.0 - w) * g;
                        grad_controls[i + 1][k] += w * g;
                    }
                }
            }
        }
        for r in 0..nx {
            grad_x0[r] += self.adjoint[r];
        }
    }
}
