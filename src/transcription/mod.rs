//! Direct collocation: the continuous problem of [`crate::ocp`] becomes one
//! sparse NLP over all points of the grid ([`colloc_nlp::Nlp`]). It knows
//! nothing of any solver.
//!
//! Variables, in time order: `[x_p, u_p]` for every collocation point p
//! (the nodes, and for Hermite-Simpson the interval midpoints), so the KKT
//! matrix is banded. Constraints: one block of defects of the state length
//! per defect equation,
//!
//! ```text
//!   trapezoidal:      x_{i+1} - x_i - h/2 (f_i + f_{i+1}) = 0
//!   Hermite-Simpson:  x_m - (x_i + x_{i+1})/2 - h/8 (f_i - f_{i+1}) = 0
//!                     x_{i+1} - x_i - h/6 (f_i + 4 f_m + f_{i+1}) = 0
//! ```
//!
//! (separated form, midpoint states and controls as variables). The
//! objective's quadrature matches the scheme (trapezoid, Simpson). The
//! initial angles and velocities are fixed through equal bounds.

use colloc_nlp::{Nlp, Scaling};

use crate::model::system::CeDynamics;
use crate::model::{HessianEvaluator, Layout, Model, NodeEval};
use crate::ocp::Ocp;
use crate::simulate::equilibrium_ce_length;

/// Collocation scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scheme {
    Trapezoidal,
    HermiteSimpson,
}

impl Scheme {
    pub fn parse(s: &str) -> Option<Scheme> {
        match s {
            "trapezoidal" => Some(Scheme::Trapezoidal),
            "hermite-simpson" => Some(Scheme::HermiteSimpson),
            _ => None,
        }
    }
    pub fn name(&self) -> &'static str {
        match self {
            Scheme::Trapezoidal => "trapezoidal",
            Scheme::HermiteSimpson => "hermite-simpson",
        }
    }
}

/// One collocation point.
#[derive(Debug, Clone)]
pub struct Point {
    pub time: f64,
    /// Offset of x_p in the NLP variables; u_p follows it.
    pub offset: usize,
    /// Quadrature weight of the running cost.
    pub weight: f64,
    /// Whether this point is a grid node (not a midpoint).
    pub is_node: bool,
    /// Reference angles and velocities at this point.
    pub x_ref: Vec<f64>,
}

/// A defect block: sum_p a_p x_p + sum_p b_p f(x_p, u_p) = 0.
#[derive(Debug, Clone)]
struct Defect {
    x_terms: Vec<(usize, f64)>,
    f_terms: Vec<(usize, f64)>,
}

/// The NLP of a transcribed problem.
pub struct Transcription<'a> {
    pub ocp: &'a Ocp<'a>,
    /// The model in the form the NLP uses (explicit or implicit CE dynamics).
    pub model: Model,
    pub layout: Layout,
    pub scheme: Scheme,
    pub points: Vec<Point>,
    defects: Vec<Defect>,
    num_vars: usize,
    jac_structure: Vec<(usize, usize)>,
    hess_structure: Vec<(usize, usize)>,
    node_jac: Vec<(usize, usize)>,
    node_path: Vec<(usize, usize)>,
    node_hess_len: usize,
    /// Per-point evaluations and the x they belong to.
    evals: Vec<NodeEval<f64>>,
    last_x: Vec<f64>,
    have_values: bool,
    have_jacobians: bool,
    hessian: HessianEvaluator,
    mu: Vec<f64>,
    nu: Vec<f64>,
    /// For each point, the defects whose f-terms name it: (defect, coefficient).
    point_f_terms: Vec<Vec<(usize, f64)>>,
    x_lo: Vec<f64>,
    x_hi: Vec<f64>,
    start: Vec<f64>,
    pub failed_evaluations: usize,
    /// Offer nominal-value scaling to the solver (else the solver scales;
    /// on the flagship Ipopt's gradient-based scaling took 71 iterations,
    /// these nominal values 129).
    pub nominal_scaling: bool,
}

impl<'a> Transcription<'a> {
    /// Transcribes the problem on `nodes` nodes with the given scheme and
    /// CE dynamics.
    pub fn new(
        ocp: &'a Ocp<'a>,
        scheme: Scheme,
        nodes: usize,
        start_stimulation: f64,
        ce: CeDynamics,
    ) -> Self {
        let mut owned = ocp.model.clone();
        owned.ce_dynamics = ce;
        let model = &owned;
        let layout = model.layout();
        let nm = layout.muscles;
        let nx = layout.num_states();
        let nu = layout.num_controls();
        let nz = nx + nu;
        let grid = crate::problem::grid(ocp.t0, ocp.tf, nodes);
        let mut points = Vec::new();
        let push = |t: f64, w: f64, is_node: bool, points: &mut Vec<Point>| {
            let mut x_ref = vec![0.0; nx];
            ocp.reference(t, &mut x_ref);
            let offset = points.len() * nz;
            points.push(Point {
                time: t,
                offset,
                weight: w,
                is_node,
                x_ref,
            });
        };
        let mut defects = Vec::new();
        match scheme {
            Scheme::Trapezoidal => {
                for i in 0..nodes {
                    let mut w = 0.0;
                    if i > 0 {
                        w += 0.5 * (grid[i] - grid[i - 1]);
                    }
                    if i + 1 < nodes {
                        w += 0.5 * (grid[i + 1] - grid[i]);
                    }
                    push(grid[i], w, true, &mut points);
                }
                for i in 0..nodes - 1 {
                    let h = grid[i + 1] - grid[i];
                    defects.push(Defect {
                        x_terms: vec![(i, -1.0), (i + 1, 1.0)],
                        f_terms: vec![(i, -0.5 * h), (i + 1, -0.5 * h)],
                    });
                }
            }
            Scheme::HermiteSimpson => {
                // points: node 0, mid 0, node 1, mid 1, ..., node N-1
                for i in 0..nodes {
                    let mut w = 0.0;
                    if i > 0 {
                        w += (grid[i] - grid[i - 1]) / 6.0;
                    }
                    if i + 1 < nodes {
                        w += (grid[i + 1] - grid[i]) / 6.0;
                    }
                    push(grid[i], w, true, &mut points);
                    if i + 1 < nodes {
                        let h = grid[i + 1] - grid[i];
                        push(
                            0.5 * (grid[i] + grid[i + 1]),
                            4.0 * h / 6.0,
                            false,
                            &mut points,
                        );
                    }
                }
                for i in 0..nodes - 1 {
                    let h = grid[i + 1] - grid[i];
                    let (a, m, b) = (2 * i, 2 * i + 1, 2 * i + 2);
                    defects.push(Defect {
                        x_terms: vec![(m, 1.0), (a, -0.5), (b, -0.5)],
                        f_terms: vec![(a, -h / 8.0), (b, h / 8.0)],
                    });
                    defects.push(Defect {
                        x_terms: vec![(a, -1.0), (b, 1.0)],
                        f_terms: vec![(a, -h / 6.0), (m, -4.0 * h / 6.0), (b, -h / 6.0)],
                    });
                }
            }
        }
        let num_vars = points.len() * nz;
        let node_jac = model.jacobian_structure();
        // Constraint Jacobian structure, in the order values are written.
        let mut jac_structure = Vec::new();
        for (d, def) in defects.iter().enumerate() {
            let row0 = d * nx;
            for &(p, _) in &def.x_terms {
                for r in 0..nx {
                    jac_structure.push((row0 + r, points[p].offset + r));
                }
            }
            for &(p, _) in &def.f_terms {
                for &(r, c) in &node_jac {
                    jac_structure.push((row0 + r, points[p].offset + c));
                }
            }
        }
        let node_path = model.path_jacobian_structure();
        let path_row0 = defects.len() * nx;
        for (pi, p) in points.iter().enumerate() {
            for &(k, c) in &node_path {
                jac_structure.push((
                    path_row0 + pi * nm * (layout.implicit as usize) + k,
                    p.offset + c,
                ));
            }
        }
        // Hessian structure: per point its model block and control
        // diagonal, then control couplings of consecutive points.
        let hessian = HessianEvaluator::new(model);
        let node_hess_len = hessian.structure.len();
        let mut hess_structure = Vec::new();
        for p in &points {
            for &(r, c) in &hessian.structure {
                hess_structure.push((p.offset + r, p.offset + c));
            }
            for k in 0..nu {
                hess_structure.push((p.offset + nx + k, p.offset + nx + k));
            }
        }
        for w in 0..points.len() - 1 {
            for k in 0..nu {
                hess_structure.push((points[w + 1].offset + nx + k, points[w].offset + nx + k));
            }
        }
        // Bounds and start.
        let b = ocp.bounds();
        let mut x_lo = vec![0.0; num_vars];
        let mut x_hi = vec![0.0; num_vars];
        let mut start = vec![0.0; num_vars];
        for (pi, p) in points.iter().enumerate() {
            let o = p.offset;
            x_lo[o..o + nx].copy_from_slice(&b.x_lo);
            x_hi[o..o + nx].copy_from_slice(&b.x_hi);
            x_lo[o + nx..o + nx + nm].copy_from_slice(&b.u_lo);
            x_hi[o + nx..o + nx + nm].copy_from_slice(&b.u_hi);
            if layout.implicit {
                // CE velocity within the force-velocity relation's range,
                // strictly below its pole.
                for k in 0..nm {
                    let (lo, hi) =
                        crate::model::muscle::ce_velocity_bounds(&model.muscles[k].params);
                    x_lo[o + layout.ce_velocity(k)] = lo;
                    x_hi[o + layout.ce_velocity(k)] = hi;
                }
            }
            // Start: reference kinematics, low constant stimulation, muscles
            // in isometric equilibrium on the reference.
            start[o..o + 2 * layout.joints].copy_from_slice(&p.x_ref[..2 * layout.joints]);
            let kin = model.linkage.kinematics(&p.x_ref[..layout.joints]);
            for k in 0..layout.muscles {
                start[o + layout.calcium(k)] = start_stimulation;
                let len = model.muscles[k].path.evaluate(&kin).length;
                start[o + layout.ce_length(k)] =
                    equilibrium_ce_length(model, k, len, start_stimulation)
                        .clamp(b.x_lo[layout.ce_length(k)], b.x_hi[layout.ce_length(k)]);
                start[o + nx + k] = start_stimulation;
            }
            if pi == 0 {
                for j in 0..2 * layout.joints {
                    x_lo[o + j] = p.x_ref[j];
                    x_hi[o + j] = p.x_ref[j];
                }
                let init = &ocp.problem.file.initial_state;
                for k in 0..layout.muscles {
                    if let Some(g) = &init.calcium {
                        x_lo[o + layout.calcium(k)] = g[k];
                        x_hi[o + layout.calcium(k)] = g[k];
                        start[o + layout.calcium(k)] = g[k];
                    }
                    if let Some(e) = &init.ce_length_norm {
                        x_lo[o + layout.ce_length(k)] = e[k];
                        x_hi[o + layout.ce_length(k)] = e[k];
                        start[o + layout.ce_length(k)] = e[k];
                    }
                }
            }
        }
        let evals = (0..points.len()).map(|_| NodeEval::new(model)).collect();
        let mut point_f_terms = vec![Vec::new(); points.len()];
        for (d, def) in defects.iter().enumerate() {
            for &(p, b) in &def.f_terms {
                point_f_terms[p].push((d, b));
            }
        }
        Transcription {
            ocp,
            model: owned,
            layout,
            scheme,
            mu: vec![0.0; nx],
            nu: vec![0.0; nm],
            point_f_terms,
            points,
            defects,
            num_vars,
            jac_structure,
            hess_structure,
            node_jac,
            node_path,
            node_hess_len,
            evals,
            last_x: vec![f64::NAN; num_vars],
            have_values: false,
            have_jacobians: false,
            hessian,
            x_lo,
            x_hi,
            start,
            failed_evaluations: 0,
            nominal_scaling: false,
        }
    }

    fn nz(&self) -> usize {
        self.layout.num_z()
    }

    /// Rows of the implicit form's force-velocity constraints (one per
    /// muscle and point), after the defects.
    fn path_rows(&self) -> usize {
        if self.layout.implicit {
            self.points.len() * self.layout.muscles
        } else {
            0
        }
    }

    /// Evaluates every point at x (values, and Jacobians if asked), reusing
    /// what was computed at the same x.
    fn ensure(&mut self, x: &[f64], jacobians: bool) -> bool {
        if x != &self.last_x[..] {
            self.last_x.copy_from_slice(x);
            self.have_values = false;
            self.have_jacobians = false;
        }
        if self.have_jacobians || (self.have_values && !jacobians) {
            return true;
        }
        let nx = self.layout.num_states();
        for (p, ev) in self.points.iter().zip(self.evals.iter_mut()) {
            let z = &x[p.offset..p.offset + nx + self.layout.num_controls()];
            if self
                .model
                .eval(&z[..nx], &z[nx..], p.time, jacobians, ev)
                .is_err()
            {
                self.failed_evaluations += 1;
                return false;
            }
            if !ev.energy.is_finite() || ev.f.iter().chain(&ev.path).any(|v| !v.is_finite()) {
                self.failed_evaluations += 1;
                return false;
            }
        }
        self.have_values = true;
        self.have_jacobians = jacobians;
        true
    }

    /// Objective parts at x (tracking, terminal, energy, stimulation rate).
    pub fn objective_parts(&mut self, x: &[f64]) -> Option<crate::solution::ObjectiveParts> {
        if !self.ensure(x, false) {
            return None;
        }
        let nx = self.layout.num_states();
        let w = &self.ocp.weights;
        let mut parts = crate::solution::ObjectiveParts::default();
        for (p, ev) in self.points.iter().zip(&self.evals) {
            let xp = &x[p.offset..p.offset + nx];
            parts.tracking += p.weight * self.ocp.tracking(xp, &p.x_ref, 0.0, None);
            parts.energy += p.weight * w.energy * ev.energy;
        }
        let last = self.points.last().unwrap();
        parts.terminal = self
            .ocp
            .terminal(&x[last.offset..last.offset + nx], &last.x_ref, None);
        if w.stimulation_rate > 0.0 {
            for pair in self.points.windows(2) {
                let h = pair[1].time - pair[0].time;
                for k in 0..self.layout.muscles {
                    let d = x[pair[1].offset + nx + k] - x[pair[0].offset + nx + k];
                    parts.stimulation_rate += w.stimulation_rate * d * d / h;
                }
            }
        }
        parts.total = parts.tracking + parts.energy + parts.terminal + parts.stimulation_rate;
        Some(parts)
    }

    /// States and controls of the grid nodes (midpoints dropped) from x.
    pub fn node_trajectory(&self, x: &[f64]) -> (Vec<f64>, Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let nx = self.layout.num_states();
        let nz = self.nz();
        let mut t = Vec::new();
        let mut xs = Vec::new();
        let mut us = Vec::new();
        for p in self.points.iter().filter(|p| p.is_node) {
            t.push(p.time);
            xs.push(x[p.offset..p.offset + nx].to_vec());
            us.push(x[p.offset + nx..p.offset + nx + self.layout.muscles].to_vec());
            let _ = nz;
        }
        (t, xs, us)
    }

    /// Largest absolute defect at x (scaled by nothing).
    pub fn max_defect(&mut self, x: &[f64]) -> f64 {
        let mut g = vec![0.0; self.num_constraints()];
        if !self.constraints(x, &mut g) {
            return f64::NAN;
        }
        g.iter().fold(0.0f64, |a, v| a.max(v.abs()))
    }
}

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
        let we = self.ocp.weights.energy;
        for (p, ev) in self.points.iter().zip(&self.evals) {
            let o = p.offset;
            self.ocp.tracking(
                &x[o..o + nx],
                &p.x_ref,
                p.weight,
                Some(&mut grad[o..o + nx]),
            );
            for c in 0..nz {
                grad[o + c] += p.weight * we * ev.energy_grad[c];
            }
        }
        let last = self.points.last().unwrap();
        let o = last.offset;
        self.ocp
            .terminal(&x[o..o + nx], &last.x_ref, Some(&mut grad[o..o + nx]));
        let ws = self.ocp.weights.stimulation_rate;
        if ws > 0.0 {
            for pair in self.points.windows(2) {
                let h = pair[1].time - pair[0].time;
                for k in 0..self.layout.muscles {
                    let (a, b) = (pair[0].offset + nx + k, pair[1].offset + nx + k);
                    let d = 2.0 * ws * (x[b] - x[a]) / h;
                    grad[b] += d;
                    grad[a] -= d;
                }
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
        let nx = self.layout.num_states();
        let nu = self.layout.num_controls();
        let n = self.layout.joints;
        let w = &self.ocp.weights;
        values.fill(0.0);
        let block = self.node_hess_len + nu;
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
                let wa = if a < n { w.angle[a] } else { w.velocity[a - n] };
                let mut add = 2.0 * sigma * p.weight * wa;
                if pi == self.points.len() - 1 {
                    let wt = if a < n {
                        w.terminal_angle[a]
                    } else {
                        w.terminal_velocity[a - n]
                    };
                    add += 2.0 * sigma * wt;
                }
                vals[idx] += add;
            }
        }
        // Stimulation rate: diagonal per point, coupling per consecutive pair.
        let ws = w.stimulation_rate;
        if ws > 0.0 {
            let pairs_base = self.points.len() * block;
            for (pi, pair) in self.points.windows(2).enumerate() {
                let c = 2.0 * sigma * ws / (pair[1].time - pair[0].time);
                for k in 0..self.layout.muscles {
                    values[pi * block + self.node_hess_len + k] += c;
                    values[(pi + 1) * block + self.node_hess_len + k] += c;
                    values[pairs_base + pi * nu + k] -= c;
                }
            }
        }
        true
    }

    fn scaling(&self) -> Option<Scaling> {
        if !self.nominal_scaling {
            return None;
        }
        // Nominal magnitudes: angles 1 rad, angular velocities 5 rad/s,
        // calcium, CE length and stimulation 1, CE velocity its bound
        // b11/b13. Variables and the defects of each state are divided by the
        // state's nominal value; the force-velocity rows are already per P.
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
        let mut constraints = Vec::with_capacity(self.num_constraints());
        for _ in &self.defects {
            constraints.extend(nominal[..nx].iter().map(|v| 1.0 / v));
        }
        constraints.resize(self.num_constraints(), 1.0);
        Some(Scaling {
            objective: 1.0,
            variables,
            constraints,
        })
    }
}
