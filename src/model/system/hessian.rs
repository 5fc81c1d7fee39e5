//! Exact second derivatives of the model by dual numbers run through the
//! hand-derived Jacobian code.

use num_dual::Dual64;

use super::{EvalError, Model, MuscleVariable, NodeEval};

/// How one second-derivative direction is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pass {
    /// A joint angle: everything changes, full dual evaluation.
    Full,
    /// Joint velocity j: [`Model::eval_velocity_direction`].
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
///   ([`Model::eval`]); the real parts of the last such pass are the point
///   itself, the base of the partial passes;
/// - a joint velocity leaves the geometry, the muscle forces other than
///   F_DE, the mass matrix and its factor alone, and only the omega columns
///   are needed ([`Model::eval_velocity_direction`]);
/// - a muscle's own variable (g_k, eps_k, v_k) changes only that muscle's
///   state, and only the columns of that muscle's own variables are needed
///   ([`Model::eval_muscle_direction`]).
///
/// The values are those of the straightforward full pass per direction,
/// [`HessianEvaluator::hessian_reference`] (bit for bit: the partial passes
/// do the same dual-number operations on the same inputs, and leave out
/// only terms whose derivative is exactly zero).
pub struct HessianEvaluator {
    /// The point itself, on dual numbers with eps = 0.
    base: NodeEval<Dual64>,
    dual: NodeEval<Dual64>,
    xd: Vec<Dual64>,
    ud: Vec<Dual64>,
    jac_structure: Vec<(usize, usize)>,
    path_structure: Vec<(usize, usize)>,
    directions: Vec<usize>,
    passes: Vec<Pass>,
    /// For each direction index: (z row, Hessian value index) of its column.
    column_entries: Vec<Vec<(usize, usize)>>,
    /// For each direction index, what its column reads: (Jacobian entry,
    /// f row, z column) of the nonlinear rows, (path-Jacobian entry, muscle,
    /// z column), and energy-gradient columns.
    jac_terms: Vec<Vec<(usize, usize, usize)>>,
    path_terms: Vec<Vec<(usize, usize, usize)>>,
    grad_terms: Vec<Vec<usize>>,
    column: Vec<f64>,
    pub structure: Vec<(usize, usize)>,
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
                    Pass::Full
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
            jac_structure,
            path_structure,
            directions,
            passes,
            column_entries,
            jac_terms,
            path_terms,
            grad_terms,
            column: vec![0.0; lay.num_z()],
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
        // The full passes (joint angles) first: the real parts of the last
        // one are the point itself, the base of the partial passes.
        for di in 0..self.directions.len() {
            if self.passes[di] == Pass::Full {
                let dir = self.directions[di];
                self.seed(dir, 1.0);
                let r = model.eval(&self.xd, &self.ud, t, true, &mut self.dual);
                self.seed(dir, 0.0);
                r?;
                self.add_column(di, mu, nu, sigma, values);
            }
        }
        self.base
            .set_base_from(&self.dual, |d: Dual64| Dual64::from(d.re));
        for di in 0..self.directions.len() {
            let (dir, pass) = (self.directions[di], self.passes[di]);
            if pass == Pass::Full {
                continue;
            }
            self.seed(dir, 1.0);
            match pass {
                Pass::Velocity(j) => {
                    model.eval_velocity_direction(&self.base, &self.xd, t, j..n, &mut self.dual)
                }
                Pass::Muscle(k, var) => model.eval_muscle_direction(
                    &self.base,
                    k,
                    var,
                    &self.xd,
                    &self.ud,
                    &mut self.dual,
                ),
                Pass::Full => unreachable!(),
            }
            self.seed(dir, 0.0);
            self.add_column(di, mu, nu, sigma, values);
        }
        Ok(())
    }

    /// Adds the column of direction `di` (from the pass in `self.dual`) into `values`.
    fn add_column(&mut self, di: usize, mu: &[f64], nu: &[f64], sigma: f64, values: &mut [f64]) {
        let col = &mut self.column;
        for &(r, _) in &self.column_entries[di] {
            col[r] = 0.0;
        }
        for &(p, r, cc) in &self.jac_terms[di] {
            col[cc] += mu[r] * self.dual.jac[p].eps;
        }
        for &(p, k, cc) in &self.path_terms[di] {
            col[cc] += nu[k] * self.dual.path_jac[p].eps;
        }
        if sigma != 0.0 {
            for &cc in &self.grad_terms[di] {
                col[cc] += sigma * self.dual.energy_grad[cc].eps;
            }
        }
        for &(r, idx) in &self.column_entries[di] {
            values[idx] += col[r];
        }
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
            self.column.fill(0.0);
            for (p, &(r, cc)) in self.jac_structure.iter().enumerate() {
                self.column[cc] += mu[r] * self.dual.jac[p].eps;
            }
            for (p, &(k, cc)) in self.path_structure.iter().enumerate() {
                self.column[cc] += nu[k] * self.dual.path_jac[p].eps;
            }
            if sigma != 0.0 {
                for (cc, g) in self.dual.energy_grad.iter().enumerate() {
                    self.column[cc] += sigma * g.eps;
                }
            }
            for &(r, idx) in &self.column_entries[di] {
                values[idx] += self.column[r];
            }
        }
        Ok(())
    }
}
