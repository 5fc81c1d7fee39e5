//! Nominal-value scaling of the NLP (`solver.nlp_scaling: nominal`).

use colloc_nlp::Scaling;

use super::{NlpScaling, Transcription};

impl Transcription<'_> {
    /// Nominal magnitudes: angles 1 rad, angular velocities 5 rad/s,
    /// calcium, CE length and stimulation 1, CE velocity its bound b11/b13.
    /// Variables and the defects of each state are divided by the state's
    /// nominal value; the force-velocity rows are already per P. `None`
    /// leaves scaling to the solver.
    pub(super) fn nominal_scaling(&self) -> Option<Scaling> {
        if self.scaling != NlpScaling::Nominal {
            return None;
        }
        let l = self.layout;
        let nx = l.num_states();
        let nz = self.nz();
        let mut nominal = vec![1.0; nz];
        for j in 0..l.joints {
            nominal[l.velocity(j)] = 5.0;
        }
        if l.implicit {
            for k in 0..l.muscles {
                let m = &self.model.muscles[k].params;
                nominal[l.ce_velocity(k)] = m.shortening_rate / m.hill_a;
            }
        }
        let mut variables = Vec::with_capacity(self.num_vars);
        for _ in &self.points {
            variables.extend(nominal.iter().map(|v| 1.0 / v));
        }
        let n_con = self.defects.len() * nx + self.path_rows();
        let mut constraints = Vec::with_capacity(n_con);
        for _ in &self.defects {
            constraints.extend(nominal[..nx].iter().map(|v| 1.0 / v));
        }
        constraints.resize(n_con, 1.0);
        Some(Scaling {
            objective: 1.0,
            variables,
            constraints,
        })
    }
}
