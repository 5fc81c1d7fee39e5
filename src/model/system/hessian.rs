//! Exact second derivatives of the model by dual numbers run through the
//! hand-derived Jacobian code.

use num_dual::{Dual64, DualSVec64};

use super::super::linkage::MAX_JOINTS;
use super::{EvalError, Model, MuscleVariable, NodeEval};

/// A dual number with one derivative part per joint: one pass carries the
/// directions of every joint angle (or of every joint velocity) at once.
type JointDual = DualSVec64<MAX_JOINTS>;

/// The derivative part of `v` along direction `j`.
fn joint_eps(v: &JointDual, j: usize) -> f64 {
    v.eps.0.as_ref().map_or(0.0, |e| e[j])
}

/// How one second-derivative direction is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pass {
    /// Joint angle j: everything changes, full dual evaluation (one pass
    /// for all the angles).
    Full(usize),
    /// Joint velocity j: [`Model::eval_velocity_direction`] (one pass for
    /// all the velocities).
    Velocity(usize),
    /// One of muscle k's own variables: [`Model::eval_muscle_direction`].
    Muscle(usize, MuscleVariable),
}

/// Exact second derivatives of `sum_r mu_r f_r + sum_k nu_k c_k + sigma E`
/// in z, by running the hand-derived Jacobian on dual numbers, one pass per
/// nonlinear variable. Holds its scratch so no allocation happens per call.
///
/// [`HessianEvaluator::hessian`] needs, for direction d, only the Hessian
/// column d from row d down, i.e. d/dz_d of the Jacobian columns c >= d
/// that the Hessian structure holds (and of the nonlinear rows only), and
/// re-evaluates only what the direction changes:
///
/// - a joint angle changes everything: full dual evaluation
///   ([`Model::eval`]), one pass for every angle at once on dual numbers
///   with a derivative part per joint ([`JointDual`]); its real parts are
///   the point itself, the base of the partial passes;
/// - a joint velocity leaves the geometry, the muscle forces other than
///   F_DE, the mass matrix and its factor alone, and only the omega columns
///   are needed ([`Model::eval_velocity_direction`], again one pass for
///   every velocity);
/// - a muscle's own variable (g_k, eps_k, v_k) changes only that muscle's
///   state, and only the columns of that muscle's own variables are needed
///   ([`Model::eval_muscle_direction`]).
///
/// The values are those of the straightforward full pass per direction,
/// [`HessianEvaluator::hessian_reference`], to rounding: the partial passes
/// do the same operations on the same inputs and leave out only terms whose
/// derivative is exactly zero, and a pass along several directions does,
/// per direction, what a pass along one does.
pub struct HessianEvaluator {
    /// The point itself, on dual numbers with eps = 0.
    base: NodeEval<Dual64>,
    dual: NodeEval<Dual64>,
    xd: Vec<Dual64>,
    ud: Vec<Dual64>,
    /// The same for the passes along all joints at once.
    joint_base: NodeEval<JointDual>,
    joint_dual: NodeEval<JointDual>,
    xj: Vec<JointDual>,
    uj: Vec<JointDual>,
    jac_structure: Vec<(usize, usize)>,
    path_structure: Vec<(usize, usize)>,
    directions: Vec<usize>,
    passes: Vec<Pass>,
    columns: Columns,
    pub structure: Vec<(usize, usize)>,
}

/// What each direction's Hessian column reads and where it goes.
struct Columns {
    /// For each direction index: (z row, Hessian value index) of its column.
    entries: Vec<Vec<(usize, usize)>>,
    /// For each direction index, what its column reads: (Jacobian entry,
    /// f row, z column) of the nonlinear rows, (path-Jacobian entry, muscle,
    /// z column), and energy-gradient columns.
    jac_terms: Vec<Vec<(usize, usize, usize)>>,
    path_terms: Vec<Vec<(usize, usize, usize)>>,
    grad_terms: Vec<Vec<usize>>,
    column: Vec<f64>,
}

impl Columns {
    /// Adds direction `di`'s column into `values`, from the pass in `src`,
    /// whose derivative part along that direction `eps` reads.
    #[allow(clippy::too_many_arguments)]
    fn add<T>(
        &mut self,
        di: usize,
        src: &NodeEval<T>,
        eps: impl Fn(&T) -> f64,
        mu: &[f64],
        nu: &[f64],
        sigma: f64,
        values: &mut [f64],
    ) {
        let col = &mut self.column;
        for &(r, _) in &self.entries[di] {
            col[r] = 0.0;
        }
        for &(p, r, cc) in &self.jac_terms[di] {
            col[cc] += mu[r] * eps(&src.jac[p]);
        }
        for &(p, k, cc) in &self.path_terms[di] {
            col[cc] += nu[k] * eps(&src.path_jac[p]);
        }
        if sigma != 0.0 {
            for &cc in &self.grad_terms[di] {
                col[cc] += sigma * eps(&src.energy_grad[cc]);
            }
        }
        for &(r, idx) in &self.entries[di] {
            values[idx] += col[r];
        }
    }
}

impl HessianEvaluator {
    pub fn new(model: &Model) -> Self {
        let lay = model.layout();
        let structure = model.hessian_structure();
        let directions = model.nonlinear_variables();
        let column_entries: Vec<Vec<(usize, usize)>> = directions
            .iter()
            .map(|&d| {
                structure
                    .iter()
                    .enumerate()
                    .filter(|(_, &(r, cc))| cc == d && r >= d)
                    .map(|(i, &(r, _))| (r, i))
                    .collect()
            })
            .collect();
        let jac_structure = model.jacobian_structure();
        let path_structure = model.path_jacobian_structure();
        let n = lay.joints;
        let passes = directions
            .iter()
            .map(|&d| {
                if d < n {
                    Pass::Full(d)
                } else if d < 2 * n {
                    Pass::Velocity(d - n)
                } else if d < lay.ce_length(0) {
                    Pass::Muscle(d - lay.calcium(0), MuscleVariable::Calcium)
                } else if d < lay.num_states() {
                    Pass::Muscle(d - lay.ce_length(0), MuscleVariable::CeLength)
                } else {
                    Pass::Muscle(d - lay.ce_velocity(0), MuscleVariable::CeVelocity)
                }
            })
            .collect();
        let mut jac_terms = Vec::new();
        let mut path_terms = Vec::new();
        let mut grad_terms = Vec::new();
        for entries in &column_entries {
            let needed = |cc: usize| entries.iter().any(|&(r, _)| r == cc);
            jac_terms.push(
                jac_structure
                    .iter()
                    .enumerate()
                    .filter(|&(_, &(r, cc))| needed(cc) && !model.is_linear_row(r))
                    .map(|(p, &(r, cc))| (p, r, cc))
                    .collect(),
            );
            path_terms.push(
                path_structure
                    .iter()
                    .enumerate()
                    .filter(|&(_, &(_, cc))| needed(cc))
                    .map(|(p, &(k, cc))| (p, k, cc))
                    .collect(),
            );
            grad_terms.push((0..lay.num_z()).filter(|&cc| needed(cc)).collect());
        }
        HessianEvaluator {
            base: NodeEval::new(model),
            dual: NodeEval::new(model),
            xd: vec![Dual64::from(0.0); lay.num_states()],
            ud: vec![Dual64::from(0.0); lay.num_controls()],
            joint_base: NodeEval::new(model),
            joint_dual: NodeEval::new(model),
            xj: vec![JointDual::from(0.0); lay.num_states()],
            uj: vec![JointDual::from(0.0); lay.num_controls()],
            jac_structure,
            path_structure,
            directions,
            passes,
            columns: Columns {
                entries: column_entries,
                jac_terms,
                path_terms,
                grad_terms,
                column: vec![0.0; lay.num_z()],
            },
            structure,
        }
    }

    fn lift(&mut self, x: &[f64], u: &[f64]) {
        for (d, v) in self.xd.iter_mut().zip(x) {
            *d = Dual64::from(*v);
        }
        for (d, v) in self.ud.iter_mut().zip(u) {
            *d = Dual64::from(*v);
        }
        for (d, v) in self.xj.iter_mut().zip(x) {
            *d = JointDual::from(*v);
        }
        for (d, v) in self.uj.iter_mut().zip(u) {
            *d = JointDual::from(*v);
        }
    }

    /// Seeds (`on`) or clears the derivative parts of the joint-dual states
    /// `first..first + n`, one per joint: the angles (`first` 0) or the
    /// velocities (`first` n).
    fn seed_joints(&mut self, first: usize, n: usize, on: bool) {
        for j in 0..n {
            let re = self.xj[first + j].re;
            self.xj[first + j] = if on {
                JointDual::from_re(re).derivative(j)
            } else {
                JointDual::from(re)
            };
        }
    }

    fn seed(&mut self, dir: usize, eps: f64) {
        let nx = self.xd.len();
        if dir < nx {
            self.xd[dir].eps = eps;
        } else {
            self.ud[dir - nx].eps = eps;
        }
    }

    /// Adds the lower-triangle Hessian of
    /// `sum_r mu[r] f_r + sum_k nu[k] c_k + sigma E` at (x, u, t) into
    /// `values` (in the order of `structure`); c are the implicit form's
    /// force-velocity residuals (`nu` empty for the explicit form).
    #[allow(clippy::too_many_arguments)]
    pub fn hessian(
        &mut self,
        model: &Model,
        x: &[f64],
        u: &[f64],
        t: f64,
        mu: &[f64],
        nu: &[f64],
        sigma: f64,
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        self.lift(x, u);
        let n = model.linkage.num_joints();
        debug_assert!(n <= MAX_JOINTS);
        // Every joint angle in one full pass; its real parts are the point
        // itself, the base of the partial passes.
        self.seed_joints(0, n, true);
        let r = model.eval(&self.xj, &self.uj, t, true, &mut self.joint_dual);
        self.seed_joints(0, n, false);
        r?;
        for di in 0..self.directions.len() {
            if let Pass::Full(j) = self.passes[di] {
                let src = &self.joint_dual;
                self.columns
                    .add(di, src, |v| joint_eps(v, j), mu, nu, sigma, values);
            }
        }
        self.base
            .set_base_from(&self.joint_dual, |d: JointDual| Dual64::from(d.re));
        // Every joint velocity in one partial pass.
        if self.passes.iter().any(|p| matches!(p, Pass::Velocity(_))) {
            self.joint_base
                .set_base_from(&self.joint_dual, |d: JointDual| JointDual::from(d.re));
            self.seed_joints(n, n, true);
            model.eval_velocity_direction(
                &self.joint_base,
                &self.xj,
                t,
                0..n,
                &mut self.joint_dual,
            );
            self.seed_joints(n, n, false);
            for di in 0..self.directions.len() {
                if let Pass::Velocity(j) = self.passes[di] {
                    let src = &self.joint_dual;
                    self.columns
                        .add(di, src, |v| joint_eps(v, j), mu, nu, sigma, values);
                }
            }
        }
        // Each of the muscles' own variables in a pass of its own.
        for di in 0..self.directions.len() {
            let (dir, pass) = (self.directions[di], self.passes[di]);
            let Pass::Muscle(k, var) = pass else {
                continue;
            };
            self.seed(dir, 1.0);
            model.eval_muscle_direction(&self.base, k, var, &self.xd, &self.ud, &mut self.dual);
            self.seed(dir, 0.0);
            let src = &self.dual;
            self.columns
                .add(di, src, |v: &Dual64| v.eps, mu, nu, sigma, values);
        }
        Ok(())
    }

    /// The same as [`HessianEvaluator::hessian`], straightforwardly: a full
    /// dual evaluation of f's and E's Jacobians per nonlinear direction.
    #[allow(clippy::too_many_arguments)]
    pub fn hessian_reference(
        &mut self,
        model: &Model,
        x: &[f64],
        u: &[f64],
        t: f64,
        mu: &[f64],
        nu: &[f64],
        sigma: f64,
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        self.lift(x, u);
        for di in 0..self.directions.len() {
            let dir = self.directions[di];
            self.seed(dir, 1.0);
            model.eval(&self.xd, &self.ud, t, true, &mut self.dual)?;
            self.seed(dir, 0.0);
            let col = &mut self.columns.column;
            col.fill(0.0);
            for (p, &(r, cc)) in self.jac_structure.iter().enumerate() {
                col[cc] += mu[r] * self.dual.jac[p].eps;
            }
            for (p, &(k, cc)) in self.path_structure.iter().enumerate() {
                col[cc] += nu[k] * self.dual.path_jac[p].eps;
            }
            if sigma != 0.0 {
                for (cc, g) in self.dual.energy_grad.iter().enumerate() {
                    col[cc] += sigma * g.eps;
                }
            }
            for &(r, idx) in &self.columns.entries[di] {
                values[idx] += col[r];
            }
        }
        Ok(())
    }
}
