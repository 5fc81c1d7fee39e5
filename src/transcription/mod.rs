//! Direct collocation: the continuous problem ([`crate::ocp::Ocp`]) becomes
//! one sparse NLP over all points of the grid ([`colloc_nlp::Nlp`]). It
//! knows nothing of any solver.
//!
//! Variables, in time order: `[x_p, u_p]` for every collocation point p
//! (the nodes, and for Hermite-Simpson the interval midpoints), so the KKT
//! matrix is banded. Constraints: one block of defects of the state length
//! per defect equation ([`points`]) and, in the implicit form of the CE
//! dynamics, one force-velocity residual per muscle and point. The
//! objective's quadrature matches the scheme (trapezoid, Simpson). The
//! initial angles and velocities (and the muscle states the problem fixes)
//! are fixed through equal bounds.

mod nlp;
pub mod points;
mod scaling;
mod size;

use crate::model::system::{CeDynamics, EvalError};
use crate::model::{HessianEvaluator, Layout, Model, NodeEval};
use crate::ocp::{Grid, ObjectiveParts, Ocp, Trajectory};
use points::{points_and_defects, Defect, Point};
pub use size::{memory_limit, NlpSize, TooLarge};

crate::choice::choice_enum! {
    /// Collocation scheme.
    pub enum Scheme ("scheme", "trapezoidal or hermite-simpson") {
        Trapezoidal = "trapezoidal",
        HermiteSimpson = "hermite-simpson",
    }
}

crate::choice::choice_enum! {
    /// Who scales the NLP.
    pub enum NlpScaling ("value", "`solver` or `nominal`") {
        /// The solver's own (Ipopt's gradient-based): 71 iterations on the flagship.
        Solver = "solver",
        /// Variables and defects divided by nominal state magnitudes
        /// ([`Transcription`]'s `scaling`): 129 iterations on the flagship.
        Nominal = "nominal",
    }
}

/// The NLP of a transcribed problem.
pub struct Transcription<'a> {
    pub ocp: &'a Ocp,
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
    /// The first evaluation that failed, and why.
    pub first_failure: Option<EvalFailure>,
    /// Who scales the NLP.
    pub scaling: NlpScaling,
}

impl<'a> Transcription<'a> {
    /// Transcribes the problem on `grid` with the given scheme and CE
    /// dynamics, started from the stimulation `start_stimulation` everywhere.
    pub fn new(
        ocp: &'a Ocp,
        scheme: Scheme,
        grid: &Grid,
        start_stimulation: f64,
        ce: CeDynamics,
    ) -> Self {
        let mut model = ocp.model.clone();
        model.ce_dynamics = ce;
        let layout = model.layout();
        let nz = layout.num_z();
        let (times, defects) = points_and_defects(scheme, &grid.times());
        let points: Vec<Point> = times
            .into_iter()
            .enumerate()
            .map(|(i, (time, weight, is_node))| {
                let mut x_ref = vec![0.0; layout.num_states()];
                ocp.reference.state_at(time, &mut x_ref);
                Point {
                    time,
                    offset: i * nz,
                    weight,
                    is_node,
                    x_ref,
                }
            })
            .collect();
        let num_vars = points.len() * nz;
        let node_jac = model.jacobian_structure();
        let node_path = model.path_jacobian_structure();
        let jac_structure = jacobian_structure(&layout, &points, &defects, &node_jac, &node_path);
        let hessian = HessianEvaluator::new(&model);
        let node_hess_len = hessian.structure.len();
        let hess_structure = hessian_structure(
            &layout,
            &points,
            &hessian.structure,
            &tracked_velocities(ocp),
        );
        let (x_lo, x_hi, start) = bounds_and_start(ocp, &model, &points, start_stimulation);
        let evals = (0..points.len()).map(|_| NodeEval::new(&model)).collect();
        let mut point_f_terms = vec![Vec::new(); points.len()];
        for (d, def) in defects.iter().enumerate() {
            for &(p, b) in &def.f_terms {
                point_f_terms[p].push((d, b));
            }
        }
        Transcription {
            ocp,
            layout,
            scheme,
            mu: vec![0.0; layout.num_states()],
            nu: vec![0.0; layout.muscles],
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
            first_failure: None,
            scaling: NlpScaling::Solver,
            model,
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
        for (i, (p, ev)) in self.points.iter().zip(self.evals.iter_mut()).enumerate() {
            let z = &x[p.offset..p.offset + nx + self.layout.num_controls()];
            let cause = match self.model.eval(&z[..nx], &z[nx..], p.time, jacobians, ev) {
                Err(EvalError::MassMatrix) => {
                    Some(("the mass matrix is not positive definite".to_string(), None))
                }
                Ok(()) => ev
                    .first_non_finite(&self.model, jacobians)
                    .map(|nf| (nf.describe(&self.model), nf.muscle)),
            };
            if let Some((cause, muscle)) = cause {
                self.failed_evaluations += 1;
                if self.first_failure.is_none() {
                    self.first_failure = Some(EvalFailure::new(
                        &self.model,
                        &self.points,
                        i,
                        cause,
                        muscle,
                        &z[..nx],
                    ));
                }
                return false;
            }
        }
        self.have_values = true;
        self.have_jacobians = jacobians;
        true
    }

    /// Evaluates every point at x afresh (values and Jacobians) and returns
    /// the first failure there, if any (`colloc check` at the start point).
    pub fn diagnose(&mut self, x: &[f64]) -> Option<EvalFailure> {
        self.last_x.fill(f64::NAN);
        self.have_values = false;
        self.have_jacobians = false;
        let before = self.first_failure.take();
        let ok = self.ensure(x, true);
        let found = self.first_failure.take();
        self.first_failure = before;
        if ok {
            None
        } else {
            found
        }
    }

    /// The NLP's start point.
    pub fn start_point(&self) -> Vec<f64> {
        self.start.clone()
    }

    /// The start point built with every muscle's stimulation and calcium
    /// at `activation` (clamped into their bounds) and its CE length at the
    /// isometric equilibrium on the reference: the reference with the
    /// muscles off or fully on, for `colloc check`.
    pub fn reference_point(&self, activation: f64) -> Vec<f64> {
        let b = self.ocp.bounds;
        let mut x = bounds_and_start(self.ocp, &self.model, &self.points, activation).2;
        let (nx, nm) = (self.layout.num_states(), self.layout.muscles);
        for p in &self.points {
            for k in 0..nm {
                let g = &mut x[p.offset + self.layout.calcium(k)];
                *g = g.clamp(b.calcium[0], b.calcium[1]);
                let s = &mut x[p.offset + nx + k];
                *s = s.clamp(b.stimulation[0], b.stimulation[1]);
            }
        }
        x
    }

    /// Objective parts at x (tracking, terminal, energy, stimulation rate).
    pub fn objective_parts(&mut self, x: &[f64]) -> Option<ObjectiveParts> {
        if !self.ensure(x, false) {
            return None;
        }
        let nx = self.layout.num_states();
        let w = &self.ocp.weights;
        let mut parts = ObjectiveParts::default();
        for (p, ev) in self.points.iter().zip(&self.evals) {
            let xp = &x[p.offset..p.offset + nx];
            parts.tracking += p.weight * w.tracking(xp, &p.x_ref, 0.0, None);
            parts.energy += p.weight * w.energy * ev.energy;
        }
        let last = self.points.last().unwrap();
        parts.terminal = w.terminal(&x[last.offset..last.offset + nx], &last.x_ref, None);
        parts.initial_state = self.ocp.initial.cost(self.layout, &x[..nx]);
        if w.tracks_acceleration() {
            for pair in self.points.windows(2) {
                let (a, b) = (pair[0].offset, pair[1].offset);
                parts.tracking += self.ocp.acceleration_tracking(
                    pair[0].time,
                    pair[1].time,
                    &x[a..a + nx],
                    &x[b..b + nx],
                    |_, _| {},
                );
            }
        }
        if w.stimulation_rate > 0.0 {
            for pair in self.points.windows(2) {
                let h = pair[1].time - pair[0].time;
                for k in 0..self.layout.muscles {
                    parts.stimulation_rate += w.stimulation_rate(
                        x[pair[0].offset + nx + k],
                        x[pair[1].offset + nx + k],
                        h,
                    );
                }
            }
        }
        Some(parts.summed())
    }

    /// States and stimulations of the grid nodes (midpoints dropped) from x.
    pub fn node_trajectory(&self, x: &[f64]) -> Trajectory {
        let nx = self.layout.num_states();
        let mut traj = Trajectory::default();
        for p in self.points.iter().filter(|p| p.is_node) {
            traj.time.push(p.time);
            traj.states.push(x[p.offset..p.offset + nx].to_vec());
            traj.controls
                .push(x[p.offset + nx..p.offset + nx + self.layout.muscles].to_vec());
        }
        traj
    }

    /// Number of defect blocks (each of the state's length).
    pub fn defect_count(&self) -> usize {
        self.defects.len()
    }

    /// Mean time of each defect block's points, and its kind: 0 for a
    /// trapezoidal or a Hermite-Simpson interpolation defect, 1 for a
    /// Simpson defect.
    pub fn defect_times_and_kinds(&self) -> (Vec<f64>, Vec<u8>) {
        self.defects
            .iter()
            .enumerate()
            .map(|(d, def)| {
                let t = def
                    .f_terms
                    .iter()
                    .map(|&(p, _)| self.points[p].time)
                    .sum::<f64>()
                    / def.f_terms.len() as f64;
                let kind = match self.scheme {
                    Scheme::Trapezoidal => 0,
                    Scheme::HermiteSimpson => (d % 2) as u8,
                };
                (t, kind)
            })
            .unzip()
    }

    /// The NLP's own start point into `x`.
    pub fn initial_point_into(&self, x: &mut [f64]) {
        x.copy_from_slice(&self.start);
    }

    /// Moves every variable of `x` into its bounds.
    pub fn clamp_into_bounds(&self, x: &mut [f64]) {
        for (i, v) in x.iter_mut().enumerate() {
            *v = v.clamp(self.x_lo[i], self.x_hi[i]);
        }
    }

    /// Largest absolute constraint value at x (scaled by nothing).
    pub fn max_defect(&mut self, x: &[f64]) -> f64 {
        let mut g = vec![0.0; colloc_nlp::Nlp::num_constraints(self)];
        if !colloc_nlp::Nlp::constraints(self, x, &mut g) {
            return f64::NAN;
        }
        g.iter().fold(0.0f64, |a, v| a.max(v.abs()))
    }
}

/// An evaluation of the model that failed: where, why, and the state there.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalFailure {
    /// Index of the collocation point.
    pub point: usize,
    /// `node 12` or `midpoint 3` (between nodes 3 and 4).
    pub at: String,
    pub time: f64,
    /// E.g. `ce_velocity of vasti is NaN`.
    pub cause: String,
    /// Calcium, CE length and angles there, in words.
    pub state: String,
}

impl EvalFailure {
    fn new(
        model: &Model,
        points: &[Point],
        i: usize,
        cause: String,
        muscle: Option<usize>,
        x: &[f64],
    ) -> Self {
        let l = model.layout();
        let nodes_before = points[..i].iter().filter(|p| p.is_node).count();
        let at = if points[i].is_node {
            format!("node {nodes_before}")
        } else {
            format!("midpoint {}", nodes_before - 1)
        };
        let list = |idx: &dyn Fn(usize) -> usize, n: usize, names: &[String], deg: bool| {
            (0..n)
                .map(|k| {
                    let v = x[idx(k)];
                    if deg {
                        format!("{} {:.4}", names[k], v.to_degrees())
                    } else {
                        format!("{} {:.6}", names[k], v)
                    }
                })
                .collect::<Vec<_>>()
                .join(", ")
        };
        let muscles = model.muscle_names();
        let angles = list(&|j| l.angle(j), l.joints, &model.joint_names, true);
        let state = match muscle {
            // The muscle the value belongs to: its own state.
            Some(k) => format!(
                "angles (deg): {angles}; {}: calcium {:.6}, CE length {:.6}",
                muscles[k],
                x[l.calcium(k)],
                x[l.ce_length(k)]
            ),
            None => format!(
                "angles (deg): {angles}; calcium: {}; CE length: {}",
                list(&|k| l.calcium(k), l.muscles, &muscles, false),
                list(&|k| l.ce_length(k), l.muscles, &muscles, false),
            ),
        };
        EvalFailure {
            point: i,
            at,
            time: points[i].time,
            cause,
            state,
        }
    }
}

impl std::fmt::Display for EvalFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "at {} (t = {:.6} s): {} (state there: {})",
            self.at, self.time, self.cause, self.state
        )
    }
}

/// Constraint Jacobian structure, in the order values are written: per
/// defect block its x terms (identity blocks) and its points' f Jacobians,
/// then per point the force-velocity residuals' Jacobian.
fn jacobian_structure(
    layout: &Layout,
    points: &[Point],
    defects: &[Defect],
    node_jac: &[(usize, usize)],
    node_path: &[(usize, usize)],
) -> Vec<(usize, usize)> {
    let nx = layout.num_states();
    let mut s = Vec::new();
    for (d, def) in defects.iter().enumerate() {
        let row0 = d * nx;
        for &(p, _) in &def.x_terms {
            for r in 0..nx {
                s.push((row0 + r, points[p].offset + r));
            }
        }
        for &(p, _) in &def.f_terms {
            for &(r, c) in node_jac {
                s.push((row0 + r, points[p].offset + c));
            }
        }
    }
    let path_row0 = defects.len() * nx;
    for (pi, p) in points.iter().enumerate() {
        for &(k, c) in node_path {
            s.push((
                path_row0 + pi * layout.muscles * (layout.implicit as usize) + k,
                p.offset + c,
            ));
        }
    }
    s
}

/// State indices of the velocities whose acceleration is tracked.
fn tracked_velocities(ocp: &Ocp) -> Vec<usize> {
    let a = &ocp.weights.acceleration;
    (0..a.len())
        .filter(|&j| a[j] > 0.0)
        .map(|j| a.len() + j)
        .collect()
}

/// Hessian structure: per point its model block and control diagonal, then
/// the control couplings of consecutive points (the stimulation-rate penalty).
fn hessian_structure(
    layout: &Layout,
    points: &[Point],
    node_hess: &[(usize, usize)],
    tracked_velocities: &[usize],
) -> Vec<(usize, usize)> {
    let nx = layout.num_states();
    let nu = layout.num_controls();
    let mut s = Vec::new();
    for p in points {
        for &(r, c) in node_hess {
            s.push((p.offset + r, p.offset + c));
        }
        for k in 0..nu {
            s.push((p.offset + nx + k, p.offset + nx + k));
        }
    }
    for w in 0..points.len() - 1 {
        for k in 0..nu {
            s.push((points[w + 1].offset + nx + k, points[w].offset + nx + k));
        }
    }
    // The velocity couplings of consecutive points (the acceleration
    // tracking), only where it is on: the structure otherwise stays as it was.
    for w in 0..points.len() - 1 {
        for &j in tracked_velocities {
            s.push((points[w + 1].offset + j, points[w].offset + j));
        }
    }
    s
}

/// Variable bounds and the start point. Start: reference kinematics, a low
/// constant stimulation, muscles in isometric equilibrium on the reference.
/// The first point's angles and velocities are fixed to the reference, and
/// its muscle states where the initial state fixes them.
fn bounds_and_start(
    ocp: &Ocp,
    model: &Model,
    points: &[Point],
    start_stimulation: f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let layout = model.layout();
    let (nx, nm) = (layout.num_states(), layout.muscles);
    let num_vars = points.len() * layout.num_z();
    let b = ocp.bounds.point(layout);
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
                let (lo, hi) = crate::model::muscle::ce_velocity_bounds(&model.muscles[k].params);
                x_lo[o + layout.ce_velocity(k)] = lo;
                x_hi[o + layout.ce_velocity(k)] = hi;
            }
        }
        start[o..o + 2 * layout.joints].copy_from_slice(&p.x_ref[..2 * layout.joints]);
        let kin = model.linkage.kinematics(&p.x_ref[..layout.joints]);
        for k in 0..layout.muscles {
            start[o + layout.calcium(k)] = start_stimulation;
            let len = model.muscles[k].path.evaluate(&kin).length;
            start[o + layout.ce_length(k)] = model
                .equilibrium_ce_length(k, len, start_stimulation)
                .clamp(b.x_lo[layout.ce_length(k)], b.x_hi[layout.ce_length(k)]);
            start[o + nx + k] = start_stimulation;
        }
        if pi == 0 {
            x_lo[o..o + 2 * layout.joints].copy_from_slice(&p.x_ref[..2 * layout.joints]);
            x_hi[o..o + 2 * layout.joints].copy_from_slice(&p.x_ref[..2 * layout.joints]);
            for k in 0..layout.muscles {
                let fixed = [
                    (layout.calcium(k), ocp.initial.fixed_calcium(k)),
                    (layout.ce_length(k), ocp.initial.fixed_ce_length(k)),
                ];
                for (i, v) in fixed {
                    if let Some(v) = v {
                        x_lo[o + i] = v;
                        x_hi[o + i] = v;
                        start[o + i] = v;
                    }
                }
            }
        }
    }
    (x_lo, x_hi, start)
}
