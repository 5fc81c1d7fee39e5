//! Exact second derivatives of the model by dual numbers run through the
//! hand-derived Jacobian code.

use num_dual::{Dual64, DualSVec64};

use super::super::linkage::MAX_JOINTS;
use super::{EvalError, Model, MuscleVariable, NodeEval};

/// A dual number with three derivative parts: one pass carries the
/// directions of every joint angle, or of every joint velocity (at most
/// [`MAX_JOINTS`] = 3), or of one muscle's calcium, CE length and CE
/// velocity, at once.
type Dual3 = DualSVec64<3>;
const _: () = assert!(MAX_JOINTS <= 3);

/// The derivative part of `v` along its direction `j`.
fn eps3(v: &Dual3, j: usize) -> f64 {
    v.eps.0.as_ref().map_or(0.0, |e| e[j])
}

/// Sets `v`'s derivative part to the unit vector along `j` (`on`), or to 0.
fn seed3(v: &mut Dual3, j: usize, on: bool) {
    *v = if on {
        Dual3::from_re(v.re).derivative(j)
    } else {
        Dual3::from(v.re)
    };
}

/// Which derivative part of a muscle pass carries `var`.
fn muscle_part(var: MuscleVariable) -> usize {
    match var {
        MuscleVariable::Calcium => 0,
        MuscleVariable::CeLength => 1,
        MuscleVariable::CeVelocity => 2,
    }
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
    /// One of muscle k's own variables: [`Model::eval_muscle_directions`]
    /// (one pass for the muscle's variables).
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
///   with a derivative part per joint ([`Dual3`]); its real parts are
///   the point itself, the base of the partial passes;
/// - a joint velocity leaves the geometry, the muscle forces other than
///   F_DE, the mass matrix and its factor alone, and only the omega columns
///   are needed ([`Model::eval_velocity_direction`], again one pass for
///   every velocity);
/// - a muscle's own variables (g_k, eps_k, v_k) change only that muscle's
///   state, and only the columns of that muscle's own variables are needed
///   ([`Model::eval_muscle_directions`], one pass per muscle).
///
/// The values are those of the straightforward full pass per direction,
/// [`HessianEvaluator::hessian_reference`], to rounding: the partial passes
/// do the same operations on the same inputs and leave out only terms whose
/// derivative is exactly zero, and a pass along several directions does,
/// per direction, what a pass along one does.
pub struct HessianEvaluator {
    /// The reference's pass, one direction at a time.
    dual: NodeEval<Dual64>,
    xd: Vec<Dual64>,
    ud: Vec<Dual64>,
    /// The point itself, with no derivative parts: the base of the partial
    /// passes.
    base: NodeEval<Dual3>,
    /// The passes along several directions at once.
    multi: NodeEval<Dual3>,
    xj: Vec<Dual3>,
    uj: Vec<Dual3>,
    /// The muscle directions: for each muscle, (direction index, derivative
    /// part) of its variables that are directions.
    muscle_directions: Vec<Vec<(usize, usize)>>,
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
        let passes: Vec<Pass> = directions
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
        let mut muscle_directions = vec![Vec::new(); lay.muscles];
        for (di, pass) in passes.iter().enumerate() {
            if let Pass::Muscle(k, var) = *pass {
                muscle_directions[k].push((di, muscle_part(var)));
            }
        }
        HessianEvaluator {
            dual: NodeEval::new(model),
            xd: vec![Dual64::from(0.0); lay.num_states()],
            ud: vec![Dual64::from(0.0); lay.num_controls()],
            base: NodeEval::new(model),
            multi: NodeEval::new(model),
            muscle_directions,
            xj: vec![Dual3::from(0.0); lay.num_states()],
            uj: vec![Dual3::from(0.0); lay.num_controls()],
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
    }

    /// The point (x, u) for the passes along several directions, with no
    /// derivative parts.
    fn lift3(&mut self, x: &[f64], u: &[f64]) {
        for (d, v) in self.xj.iter_mut().zip(x) {
            *d = Dual3::from(*v);
        }
        for (d, v) in self.uj.iter_mut().zip(u) {
            *d = Dual3::from(*v);
        }
    }

    /// Seeds (`on`) or clears the derivative parts of the states
    /// `first..first + n` of the passes along several directions, one per
    /// joint: the angles (`first` 0) or the velocities (`first` n).
    fn seed_joints(&mut self, first: usize, n: usize, on: bool) {
        for j in 0..n {
            seed3(&mut self.xj[first + j], j, on);
        }
    }

    /// Seeds (`on`) or clears the derivative parts of the z entries `vars`
    /// (indices into z = (x, u)) of the passes along several directions,
    /// part i for `vars[i]`.
    fn seed_z(&mut self, vars: &[usize], on: bool) {
        let nx = self.xj.len();
        for (i, &z) in vars.iter().enumerate() {
            let v = if z < nx {
                &mut self.xj[z]
            } else {
                &mut self.uj[z - nx]
            };
            seed3(v, i, on);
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
        self.lift3(x, u);
        let n = model.linkage.num_joints();
        debug_assert!(n <= MAX_JOINTS);
        // Every joint angle in one full pass; its real parts are the point
        // itself, the base of the partial passes.
        self.seed_joints(0, n, true);
        let r = model.eval(&self.xj, &self.uj, t, true, &mut self.multi);
        self.seed_joints(0, n, false);
        r?;
        for di in 0..self.directions.len() {
            if let Pass::Full(j) = self.passes[di] {
                let src = &self.multi;
                self.columns
                    .add(di, src, |v| eps3(v, j), mu, nu, sigma, values);
            }
        }
        self.base
            .set_base_from(&self.multi, |d: Dual3| Dual3::from(d.re));
        // Every joint velocity in one partial pass.
        if self.passes.iter().any(|p| matches!(p, Pass::Velocity(_))) {
            self.seed_joints(n, n, true);
            model.eval_velocity_direction(&self.base, &self.xj, t, 0..n, &mut self.multi);
            self.seed_joints(n, n, false);
            for di in 0..self.directions.len() {
                if let Pass::Velocity(j) = self.passes[di] {
                    let src = &self.multi;
                    self.columns
                        .add(di, src, |v| eps3(v, j), mu, nu, sigma, values);
                }
            }
        }
        // Each muscle's own variables in one pass.
        let lay = model.layout();
        for k in 0..lay.muscles {
            if self.muscle_directions[k].is_empty() {
                continue;
            }
            let vars = [lay.calcium(k), lay.ce_length(k), lay.ce_velocity(k)];
            let vars = &vars[..if lay.implicit { 3 } else { 2 }];
            self.seed_z(vars, true);
            model.eval_muscle_directions(&self.base, k, &self.xj, &self.uj, &mut self.multi);
            self.seed_z(vars, false);
            for &(di, part) in &self.muscle_directions[k] {
                let src = &self.multi;
                self.columns
                    .add(di, src, |v| eps3(v, part), mu, nu, sigma, values);
            }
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
