//! A solution as the start of another run.

use super::Solution;
use crate::backend::WarmStart;
use crate::ocp::{Ocp, Trajectory};

impl Solution {
    /// This solution as a warm start for `ocp`: the node trajectory read
    /// back from the series by joint and muscle name (NaN where a series is
    /// missing), the CE velocities, and the NLP's point and multipliers of a
    /// collocation run.
    pub fn warm_start(&self, ocp: &Ocp) -> WarmStart {
        let l = ocp.model.layout();
        let n = self.time.len();
        let mut states = vec![vec![f64::NAN; l.num_states()]; n];
        let mut controls = vec![vec![f64::NAN; l.muscles]; n];
        let mut ce_velocity = vec![vec![f64::NAN; l.muscles]; n];
        let put = |series: Option<&Vec<f64>>, f: &mut dyn FnMut(usize, f64)| {
            if let Some(s) = series.filter(|s| s.len() == n) {
                for (i, v) in s.iter().enumerate() {
                    f(i, *v);
                }
            }
        };
        for (j, name) in ocp.joint_names().iter().enumerate() {
            put(self.angles.get(name), &mut |i, v| states[i][l.angle(j)] = v);
            put(self.velocities.get(name), &mut |i, v| {
                states[i][l.velocity(j)] = v
            });
        }
        for (k, name) in ocp.muscle_names().iter().enumerate() {
            if let Some(m) = self.muscles.get(name) {
                put(m.calcium.as_ref(), &mut |i, v| states[i][l.calcium(k)] = v);
                put(m.ce_length_norm.as_ref(), &mut |i, v| {
                    states[i][l.ce_length(k)] = v
                });
                put(m.ce_velocity.as_ref(), &mut |i, v| ce_velocity[i][k] = v);
            }
            put(
                self.controls.as_ref().and_then(|c| c.get(name)),
                &mut |i, v| controls[i][k] = v,
            );
        }
        WarmStart {
            trajectory: Trajectory {
                time: self.time.clone(),
                states,
                controls,
            },
            ce_velocity: Some(ce_velocity),
            point: self.ipopt().and_then(|r| r.point.clone()),
        }
    }
}
