//! The transcription as an NLP: sizes, bounds, objective, gradient,
//! constraints, and sparse Jacobian and Hessian values written in place.

use colloc_nlp::{Nlp, Scaling};

use super::Transcription;

impl Nlp for Transcription<'_> {
    fn num_variables(&self) -> usize {
        self.num_vars
    }

    fn num_constraints(&self) -> usize {
        self.defects.len() * self.layout.num_states() + self.path_rows()
    }

    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.copy_from_slice(&self.x_lo);
        upper.copy_from_slice(&self.x_hi);
    }

    fn constraint_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(0.0);
        upper.fill(0.0);
    }

    fn initial_point(&self, x: &mut [f64]) {
        x.copy_from_slice(&self.start);
    }

    fn objective(&mut self, x: &[f64]) -> Option<f64> {
        self.objective_parts(x).map(|p| p.total)
    }

    fn gradient(&mut self, x: &[f64], grad: &mut [f64]) -> bool {
        if !self.ensure(x, true) {
            return false;
        }
        grad.fill(0.0);
        let nx = self.layout.num_states();
        let nz = self.nz();
        let w = &self.ocp.weights;
        for (p, ev) in self.points.iter().zip(&self.evals) {
            let o = p.offset;
            w.tracking(
                &x[o..o + nx],
                &p.x_ref,
                p.weight,
                Some(&mut grad[o..o + nx]),
            );
            for c in 0..nz {
                grad[o + c] += p.weight * w.energy * ev.energy_grad[c];
            }
        }
        let last = self.points.last().unwrap();
        let o = last.offset;
        w.terminal(&x[o..o + nx], &last.x_ref, Some(&mut grad[o..o + nx]));
        self.ocp
            .initial
            .add_cost_gradient(self.layout, &mut grad[..nx]);
        if w.stimulation_rate > 0.0 {
            for pair in self.points.windows(2) {
                let h = pair[1].time - pair[0].time;
                for k in 0..self.layout.muscles {
                    let (a, b) = (pair[0].offset + nx + k, pair[1].offset + nx + k);
                    let d = w.stimulation_rate_slope(x[a], x[b], h);
                    grad[b] += d;
                    grad[a] -= d;
                }
            }
        }
        if w.tracks_acceleration() {
            for pair in self.points.windows(2) {
                let (a, b) = (pair[0].offset, pair[1].offset);
                self.ocp.acceleration_tracking(
                    pair[0].time,
                    pair[1].time,
                    &x[a..a + nx],
                    &x[b..b + nx],
                    |r, d| {
                        grad[b + r] += d;
                        grad[a + r] -= d;
                    },
                );
            }
        }
        true
    }

    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> bool {
        if !self.ensure(x, false) {
            return false;
        }
        let nx = self.layout.num_states();
        for (d, def) in self.defects.iter().enumerate() {
            let row = &mut g[d * nx..(d + 1) * nx];
            row.fill(0.0);
            for &(p, a) in &def.x_terms {
                let o = self.points[p].offset;
                for r in 0..nx {
                    row[r] += a * x[o + r];
                }
            }
            for &(p, b) in &def.f_terms {
                let f = &self.evals[p].f;
                for r in 0..nx {
                    row[r] += b * f[r];
                }
            }
        }
        if self.layout.implicit {
            let nm = self.layout.muscles;
            let base = self.defects.len() * nx;
            for (pi, ev) in self.evals.iter().enumerate() {
                g[base + pi * nm..base + (pi + 1) * nm].copy_from_slice(&ev.path);
            }
        }
        true
    }

    fn jacobian_structure(&self) -> &[(usize, usize)] {
        &self.jac_structure
    }

    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> bool {
        if !self.ensure(x, true) {
            return false;
        }
        let nx = self.layout.num_states();
        let mut i = 0;
        for def in &self.defects {
            for &(_, a) in &def.x_terms {
                values[i..i + nx].fill(a);
                i += nx;
            }
            for &(p, b) in &def.f_terms {
                let jac = &self.evals[p].jac;
                for (v, j) in values[i..i + jac.len()].iter_mut().zip(jac) {
                    *v = b * j;
                }
                i += jac.len();
            }
        }
        for ev in &self.evals {
            values[i..i + ev.path_jac.len()].copy_from_slice(&ev.path_jac);
            i += ev.path_jac.len();
        }
        debug_assert_eq!(i, values.len());
        debug_assert_eq!(self.node_jac.len(), self.evals[0].jac.len());
        debug_assert_eq!(self.node_path.len(), self.evals[0].path_jac.len());
        true
    }

    fn hessian_structure(&self) -> &[(usize, usize)] {
        &self.hess_structure
    }

    fn hessian_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> bool {
        values.fill(0.0);
        if !self.point_hessians(x, sigma, lambda, values) {
            return false;
        }
        self.add_stimulation_rate_hessian(sigma, values);
        self.add_acceleration_hessian(sigma, values);
        true
    }

    fn scaling(&self) -> Option<Scaling> {
        self.nominal_scaling()
    }
}

impl Transcription<'_> {
    /// Each point's block: the model's Hessian with the point's
    /// multipliers of f (mu_p = sum over defects of b * lambda) and of the
    /// implicit form's residuals, and the tracking curvature on the
    /// angle/velocity diagonal. False if the model cannot be evaluated.
    fn point_hessians(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> bool {
        let nx = self.layout.num_states();
        let nu = self.layout.num_controls();
        let n = self.layout.joints;
        let w = &self.ocp.weights;
        let block = self.node_hess_len + nu;
        let last = self.points.len() - 1;
        // Multipliers of each point's f: mu_p = sum over defects of b * lambda.
        for (pi, p) in self.points.iter().enumerate() {
            self.mu.fill(0.0);
            for &(d, b) in &self.point_f_terms[pi] {
                for r in 0..nx {
                    self.mu[r] += b * lambda[d * nx + r];
                }
            }
            if self.layout.implicit {
                let nm = self.layout.muscles;
                let base = self.defects.len() * nx + pi * nm;
                self.nu.copy_from_slice(&lambda[base..base + nm]);
            }
            let o = p.offset;
            let vals = &mut values[pi * block..pi * block + self.node_hess_len];
            if self
                .hessian
                .hessian(
                    &self.model,
                    &x[o..o + nx],
                    &x[o + nx..o + nx + nu],
                    p.time,
                    &self.mu,
                    &self.nu,
                    sigma * p.weight * w.energy,
                    vals,
                )
                .is_err()
            {
                return false;
            }
            // Tracking: the (a, a) diagonal entries of the angle/velocity block.
            for a in 0..2 * n {
                let idx = a * (a + 1) / 2 + a; // lower-triangle position of (a, a)
                vals[idx] += w.curvature(a, sigma, p.weight, pi == last);
            }
        }
        true
    }

    /// Stimulation rate: diagonal per point, coupling per consecutive pair.
    fn add_stimulation_rate_hessian(&self, sigma: f64, values: &mut [f64]) {
        let nu = self.layout.num_controls();
        let block = self.node_hess_len + nu;
        let w = &self.ocp.weights;
        if w.stimulation_rate > 0.0 {
            let pairs_base = self.points.len() * block;
            for (pi, pair) in self.points.windows(2).enumerate() {
                let c = w.stimulation_rate_curvature(sigma, pair[1].time - pair[0].time);
                for k in 0..self.layout.muscles {
                    values[pi * block + self.node_hess_len + k] += c;
                    values[(pi + 1) * block + self.node_hess_len + k] += c;
                    values[pairs_base + pi * nu + k] -= c;
                }
            }
        }
    }

    /// Acceleration tracking: the velocity diagonals of each point (in its
    /// model block) and the velocity couplings of consecutive points (after
    /// the control couplings, in `hessian_structure`'s order).
    fn add_acceleration_hessian(&self, sigma: f64, values: &mut [f64]) {
        let nu = self.layout.num_controls();
        let block = self.node_hess_len + nu;
        let w = &self.ocp.weights;
        if w.tracks_acceleration() {
            let n = w.acceleration.len();
            let tracked: Vec<usize> = (0..n).filter(|&j| w.acceleration[j] > 0.0).collect();
            let couplings_base = self.points.len() * block + (self.points.len() - 1) * nu;
            for (pi, pair) in self.points.windows(2).enumerate() {
                let h = pair[1].time - pair[0].time;
                for (t, &j) in tracked.iter().enumerate() {
                    let c = w.acceleration_error_curvature(j, sigma, h);
                    let a = n + j;
                    let diag = a * (a + 1) / 2 + a;
                    values[pi * block + diag] += c;
                    values[(pi + 1) * block + diag] += c;
                    values[couplings_base + pi * tracked.len() + t] -= c;
                }
            }
        }
    }
}
