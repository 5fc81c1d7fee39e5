//! The model evaluated along a trajectory: every muscle's state, the joint
//! moments and the energy terms at each node. The one place that does it;
//! the solution, the findings, bench and the plots read its results.

use crate::model::energy::EnergyTerms;
use crate::model::system::MuscleState;
use crate::model::{Model, NodeEval};

use super::{ObjectiveParts, Ocp, Trajectory};

/// What the model says at one node.
#[derive(Debug, Clone)]
pub struct NodeQuantities {
    /// State rates f(x, u, t).
    pub rates: Vec<f64>,
    pub muscles: Vec<MuscleState<f64>>,
    /// Joint moments from the muscles, N m.
    pub muscle_moment: Vec<f64>,
    /// Passive elastic joint moments (15), N m.
    pub passive_moment: Vec<f64>,
    /// Joint damping moments (16), N m.
    pub damping_moment: Vec<f64>,
    /// Each muscle's energy terms (19)-(30), W.
    pub energy_terms: Vec<EnergyTerms<f64>>,
    /// The energy rate E, W.
    pub energy: f64,
}

impl NodeQuantities {
    fn from_eval(ev: &NodeEval<f64>, joints: usize) -> Self {
        NodeQuantities {
            rates: ev.f.clone(),
            muscles: ev.muscles.clone(),
            muscle_moment: ev.muscle_moment[..joints].to_vec(),
            passive_moment: ev.passive_moment[..joints].to_vec(),
            damping_moment: ev.damping_moment[..joints].to_vec(),
            energy_terms: ev.energy_terms.clone(),
            energy: ev.energy,
        }
    }
}

/// Evaluates `model` at every node of `traj`; `None` where the model
/// cannot be evaluated (a mass matrix that is not positive definite).
pub fn evaluate_along(model: &Model, traj: &Trajectory) -> Vec<Option<NodeQuantities>> {
    let mut ev = NodeEval::<f64>::new(model);
    let joints = model.linkage.num_joints();
    (0..traj.len())
        .map(|i| {
            model
                .eval(
                    &traj.states[i],
                    &traj.controls[i],
                    traj.time[i],
                    false,
                    &mut ev,
                )
                .ok()
                .map(|_| NodeQuantities::from_eval(&ev, joints))
        })
        .collect()
}

impl Ocp {
    /// The model along `traj` (see [`evaluate_along`]).
    pub fn evaluate(&self, traj: &Trajectory) -> Vec<Option<NodeQuantities>> {
        evaluate_along(&self.model, traj)
    }

    /// Objective parts of a trajectory on its nodes, by the trapezoidal
    /// rule (for trajectories no transcription scored: simulations, and
    /// any back-end's result scored the same way). The energy part is NaN
    /// where the model cannot be evaluated.
    pub fn objective_on_nodes(&self, traj: &Trajectory) -> ObjectiveParts {
        let evals = self.evaluate(traj);
        let time = &traj.time;
        let l = self.model.layout();
        let w = &self.weights;
        let mut xr = vec![0.0; l.num_states()];
        let mut run = Vec::with_capacity(time.len());
        for i in 0..time.len() {
            self.reference.state_at(time[i], &mut xr);
            let tr = w.tracking(&traj.states[i], &xr, 0.0, None);
            let e = evals[i].as_ref().map(|q| q.energy).unwrap_or(f64::NAN);
            run.push((tr, e));
        }
        let mut p = ObjectiveParts::default();
        for i in 0..time.len().saturating_sub(1) {
            let h = time[i + 1] - time[i];
            p.tracking += 0.5 * h * (run[i].0 + run[i + 1].0);
            p.energy += 0.5 * h * w.energy * (run[i].1 + run[i + 1].1);
            for k in 0..l.muscles {
                p.stimulation_rate +=
                    w.stimulation_rate(traj.controls[i][k], traj.controls[i + 1][k], h);
            }
        }
        if w.tracks_acceleration() {
            for i in 0..time.len().saturating_sub(1) {
                p.tracking += self.acceleration_tracking(
                    time[i],
                    time[i + 1],
                    &traj.states[i],
                    &traj.states[i + 1],
                    |_, _| {},
                );
            }
        }
        if let Some(first) = traj.states.first() {
            p.initial_state = self.initial.cost(l, first);
        }
        if let Some(last) = traj.states.last() {
            self.reference.state_at(*time.last().unwrap(), &mut xr);
            p.terminal = w.terminal(last, &xr, None);
        }
        p.summed()
    }
}
