//! Exact second derivatives of the model by dual numbers run through the
//! hand-derived Jacobian code.

use num_dual::{Dual64, DualSVec64};

use super::super::frames::MAX_JOINTS;
use super::{EvalError, Model, NodeEval};

/// A dual number with three derivative parts: one pass carries the
/// directions of every joint angle, or of every joint velocity (at most
/// [`MAX_JOINTS`] = 3), or of one muscle's calcium, CE length and CE
/// velocity, at once.
type Dual3 = DualSVec64<3>;
const _: () = assert!(MAX_JOINTS <= 3);

/// The derivative part of `v` along its direction `part`.
fn eps3(v: &Dual3, part: usize) -> f64 {
    v.eps.0.as_ref().map_or(0.0, |e| e[part])
}

/// Sets `v`'s derivative part to the unit vector along `part` (`on`), or to 0.
fn seed3(v: &mut Dual3, part: usize, on: bool) {
    *v = if on {
        Dual3::from_re(v.re).derivative(part)
    } else {
        Dual3::from(v.re)
    };
}

/// Seeds (`on`) or clears the derivative parts of the z entries `vars`
/// (indices into z = (x, u)) of the point (`x`, `u`): part i for `vars[i]`.
fn seed_z(x: &mut [Dual3], u: &mut [Dual3], vars: impl Iterator<Item = usize>, on: bool) {
    let nx = x.len();
    for (part, z) in vars.enumerate() {
        let v = if z < nx { &mut x[z] } else { &mut u[z - nx] };
        seed3(v, part, on);
    }
}

/// Exact second derivatives of `sum_r mu_r f_r + sum_k nu_k c_k + sigma E`
/// in z, by running the hand-derived Jacobian on dual numbers. Holds its
/// scratch so no allocation happens per call.
///
/// [`HessianEvaluator::hessian`] needs, for each nonlinear direction d, only
/// the Hessian column d from row d down, i.e. d/dz_d of the Jacobian columns
/// c >= d that the Hessian structure holds (and of the nonlinear rows only),
/// and re-evaluates only what its directions change, on dual numbers with
/// three derivative parts ([`Dual3`]), one pass for several directions:
///
/// - the joint angles change everything: one full evaluation
///   ([`Model::eval`]) along all of them; its real parts are the point
///   itself, the base of the partial passes;
/// - the joint velocities leave the geometry, the muscle forces other than
///   F_DE, the mass matrix and its factor alone, and only the omega columns
///   are needed: one pass along all of them
///   ([`Model::eval_velocity_direction`]);
/// - a muscle's own variables (g_k, eps_k and, in the implicit form, v_k)
///   change only that muscle's state, and only the columns of that
///   muscle's own variables are needed: one pass per muscle
///   ([`Model::eval_muscle_directions`]).
///
/// [`HessianEvaluator::hessian_reference`] does it straightforwardly, one
/// full [`Dual64`] pass per direction. The two agree bit for bit on the
/// shipped models: each derivative part goes through the same operations as
/// the one-direction pass, and the terms a partial pass leaves out are
/// exact zeros (tests/model_derivatives.rs, tests/fidelity.rs).
pub struct HessianEvaluator {
    /// The point itself, with no derivative parts: the base of the partial
    /// passes.
    base: NodeEval<Dual3>,
    /// The current pass.
    pass: NodeEval<Dual3>,
    x3: Vec<Dual3>,
    u3: Vec<Dual3>,
    /// (direction index, joint) of the joint angles and of the joint
    /// velocities among the directions.
    angle_directions: Vec<(usize, usize)>,
    velocity_directions: Vec<(usize, usize)>,
    /// For each muscle: the z indices of its own variables (calcium, CE
    /// length and, in the implicit form, CE velocity), seeded as derivative
    /// parts 0, 1, 2 of its pass, and (direction index, derivative part) of
    /// those among them that are directions.
    muscle_variables: Vec<Vec<usize>>,
    muscle_directions: Vec<Vec<(usize, usize)>>,
    columns: Columns,
    reference: Reference,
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

/// The scratch of [`HessianEvaluator::hessian_reference`].
struct Reference {
    directions: Vec<usize>,
    jac_structure: Vec<(usize, usize)>,
    path_structure: Vec<(usize, usize)>,
    pass: NodeEval<Dual64>,
    xd: Vec<Dual64>,
    ud: Vec<Dual64>,
}

impl Columns {
    /// Adds direction `di`'s column into `values`, from `pass`'s derivative
    /// part `part`.
    #[allow(clippy::too_many_arguments)]
    fn add(
        &mut self,
        di: usize,
        pass: &NodeEval<Dual3>,
        part: usize,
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
            col[cc] += mu[r] * eps3(&pass.jac[p], part);
        }
        for &(p, k, cc) in &self.path_terms[di] {
            col[cc] += nu[k] * eps3(&pass.path_jac[p], part);
        }
        if sigma != 0.0 {
            for &cc in &self.grad_terms[di] {
                col[cc] += sigma * eps3(&pass.energy_grad[cc], part);
            }
        }
        for &(r, idx) in &self.entries[di] {
            values[idx] += col[r];
        }
    }
}

/// (Jacobian entry, f row, z column) of the nonlinear rows, (path-Jacobian
/// entry, muscle, z column) and the energy-gradient columns that each
/// direction's Hessian column (`column_entries`) reads.
type ColumnTerms = (
    Vec<Vec<(usize, usize, usize)>>,
    Vec<Vec<(usize, usize, usize)>>,
    Vec<Vec<usize>>,
);

fn column_terms(
    model: &Model,
    column_entries: &[Vec<(usize, usize)>],
    jac_structure: &[(usize, usize)],
    path_structure: &[(usize, usize)],
) -> ColumnTerms {
    let mut jac_terms = Vec::new();
    let mut path_terms = Vec::new();
    let mut grad_terms = Vec::new();
    let nz = model.layout().num_z();
    for entries in column_entries {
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
        grad_terms.push((0..nz).filter(|&cc| needed(cc)).collect());
    }
    (jac_terms, path_terms, grad_terms)
}

/// The directions by kind: (direction index, joint) of the `n` joint angles
/// and of the joint velocities, and for each muscle (direction index,
/// derivative part) of its own variables (`muscle_variables`).
type Directions = (
    Vec<(usize, usize)>,
    Vec<(usize, usize)>,
    Vec<Vec<(usize, usize)>>,
);

fn split_directions(
    n: usize,
    muscles: usize,
    directions: &[usize],
    muscle_variables: &[Vec<usize>],
) -> Directions {
    let mut angle_directions = Vec::new();
    let mut velocity_directions = Vec::new();
    let mut muscle_directions = vec![Vec::new(); muscles];
    for (di, &d) in directions.iter().enumerate() {
        if d < n {
            angle_directions.push((di, d));
        } else if d < 2 * n {
            velocity_directions.push((di, d - n));
        } else {
            let (k, part) = muscle_variables
                .iter()
                .enumerate()
                .find_map(|(k, vars)| vars.iter().position(|&z| z == d).map(|p| (k, p)))
                .expect("a nonlinear variable is a joint's or a muscle's own");
            muscle_directions[k].push((di, part));
        }
    }
    (angle_directions, velocity_directions, muscle_directions)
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
        let (jac_terms, path_terms, grad_terms) =
            column_terms(model, &column_entries, &jac_structure, &path_structure);
        let muscle_variables: Vec<Vec<usize>> = (0..lay.muscles)
            .map(|k| {
                let mut v = vec![lay.calcium(k), lay.ce_length(k)];
                if lay.implicit {
                    v.push(lay.ce_velocity(k));
                }
                v
            })
            .collect();
        let (angle_directions, velocity_directions, muscle_directions) =
            split_directions(lay.joints, lay.muscles, &directions, &muscle_variables);
        HessianEvaluator {
            base: NodeEval::new(model),
            pass: NodeEval::new(model),
            x3: vec![Dual3::from(0.0); lay.num_states()],
            u3: vec![Dual3::from(0.0); lay.num_controls()],
            angle_directions,
            velocity_directions,
            muscle_variables,
            muscle_directions,
            columns: Columns {
                entries: column_entries,
                jac_terms,
                path_terms,
                grad_terms,
                column: vec![0.0; lay.num_z()],
            },
            reference: Reference {
                directions,
                jac_structure,
                path_structure,
                pass: NodeEval::new(model),
                xd: vec![Dual64::from(0.0); lay.num_states()],
                ud: vec![Dual64::from(0.0); lay.num_controls()],
            },
            structure,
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
        for (d, v) in self.x3.iter_mut().zip(x) {
            *d = Dual3::from(*v);
        }
        for (d, v) in self.u3.iter_mut().zip(u) {
            *d = Dual3::from(*v);
        }
        let n = model.linkage.num_joints();
        let lay = model.layout();
        // The joint angles in one full pass; its real parts are the point
        // itself, the base of the partial passes.
        seed_z(
            &mut self.x3,
            &mut self.u3,
            (0..n).map(|j| lay.angle(j)),
            true,
        );
        let r = model.eval(&self.x3, &self.u3, t, true, &mut self.pass);
        seed_z(
            &mut self.x3,
            &mut self.u3,
            (0..n).map(|j| lay.angle(j)),
            false,
        );
        r?;
        for &(di, j) in &self.angle_directions {
            self.columns.add(di, &self.pass, j, mu, nu, sigma, values);
        }
        self.base
            .set_base_from(&self.pass, |d: Dual3| Dual3::from(d.re));
        // The joint velocities in one partial pass.
        if !self.velocity_directions.is_empty() {
            seed_z(
                &mut self.x3,
                &mut self.u3,
                (0..n).map(|j| lay.velocity(j)),
                true,
            );
            model.eval_velocity_direction(&self.base, &self.x3, t, 0..n, &mut self.pass);
            seed_z(
                &mut self.x3,
                &mut self.u3,
                (0..n).map(|j| lay.velocity(j)),
                false,
            );
            for &(di, j) in &self.velocity_directions {
                self.columns.add(di, &self.pass, j, mu, nu, sigma, values);
            }
        }
        // Each muscle's own variables in one partial pass.
        for k in 0..lay.muscles {
            if self.muscle_directions[k].is_empty() {
                continue;
            }
            let vars = &self.muscle_variables[k];
            seed_z(&mut self.x3, &mut self.u3, vars.iter().copied(), true);
            model.eval_muscle_directions(&self.base, k, &self.x3, &self.u3, &mut self.pass);
            seed_z(&mut self.x3, &mut self.u3, vars.iter().copied(), false);
            for &(di, part) in &self.muscle_directions[k] {
                self.columns
                    .add(di, &self.pass, part, mu, nu, sigma, values);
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
        let r = &mut self.reference;
        for (d, v) in r.xd.iter_mut().zip(x) {
            *d = Dual64::from(*v);
        }
        for (d, v) in r.ud.iter_mut().zip(u) {
            *d = Dual64::from(*v);
        }
        let nx = r.xd.len();
        for di in 0..r.directions.len() {
            let dir = r.directions[di];
            let seed = |r: &mut Reference, eps: f64| {
                if dir < nx {
                    r.xd[dir].eps = eps;
                } else {
                    r.ud[dir - nx].eps = eps;
                }
            };
            seed(r, 1.0);
            let result = model.eval(&r.xd, &r.ud, t, true, &mut r.pass);
            seed(r, 0.0);
            result?;
            let col = &mut self.columns.column;
            col.fill(0.0);
            for (p, &(row, cc)) in r.jac_structure.iter().enumerate() {
                col[cc] += mu[row] * r.pass.jac[p].eps;
            }
            for (p, &(k, cc)) in r.path_structure.iter().enumerate() {
                col[cc] += nu[k] * r.pass.path_jac[p].eps;
            }
            if sigma != 0.0 {
                for (cc, g) in r.pass.energy_grad.iter().enumerate() {
                    col[cc] += sigma * g.eps;
                }
            }
            for &(row, idx) in &self.columns.entries[di] {
                values[idx] += col[row];
            }
        }
        Ok(())
    }
}
