//! The state equations as the shooting integrator sees them: f(t, x, u)
//! and its Jacobian in z = (x, u) as a sparse matrix (sprs, rows = states),
//! whose transpose the adjoint multiplies.

use sprs::{CompressedStorage, CsMat, CsMatView};

use crate::model::system::{CeDynamics, EvalError};
use crate::model::{Model, NodeEval};

/// A system x' = f(t, x, u) with a sparse Jacobian in z = (x, u).
pub trait Dynamics {
    /// Number of states.
    fn states(&self) -> usize;
    /// Number of controls.
    fn controls(&self) -> usize;
    /// Number of Jacobian values (the matrix's nonzeros).
    fn jacobian_len(&self) -> usize;
    /// f(t, x, u) into `f` and, if given, the Jacobian's values into `jac`
    /// (in the order of [`Dynamics::jacobian`]).
    fn rates(
        &mut self,
        t: f64,
        x: &[f64],
        u: &[f64],
        f: &mut [f64],
        jac: Option<&mut [f64]>,
    ) -> Result<(), EvalError>;
    /// The Jacobian df/dz (states by states + controls) with the given values.
    fn jacobian<'a>(&'a self, values: &'a [f64]) -> CsMatView<'a, f64>;
}

/// The model's explicit state equations (10): eps' = v(F_SE / F_I).
pub struct ModelDynamics {
    model: Model,
    eval: NodeEval<f64>,
    /// The Jacobian's shape and CSR pattern (checked by `CsMat::new`).
    shape: (usize, usize),
    indptr: Vec<usize>,
    indices: Vec<usize>,
    /// Position in the CSR values of each of the model's Jacobian values.
    position: Vec<usize>,
}

impl ModelDynamics {
    /// The model's explicit CE dynamics (whatever form `model` is in).
    pub fn new(model: &Model) -> Self {
        let mut model = model.clone();
        model.ce_dynamics = CeDynamics::Explicit;
        let l = model.layout();
        let structure = model.jacobian_structure();
        let mut order: Vec<usize> = (0..structure.len()).collect();
        order.sort_by_key(|&i| structure[i]);
        let mut indptr = vec![0usize; l.num_states() + 1];
        let mut indices = Vec::with_capacity(structure.len());
        let mut position = vec![0usize; structure.len()];
        for (p, &i) in order.iter().enumerate() {
            let (r, c) = structure[i];
            indptr[r + 1] += 1;
            indices.push(c);
            position[i] = p;
        }
        for r in 0..l.num_states() {
            indptr[r + 1] += indptr[r];
        }
        let shape = (l.num_states(), l.num_z());
        // Checks the pattern (sorted, in range) once; views reuse it.
        let checked = CsMat::new(shape, indptr, indices, vec![1.0; structure.len()]);
        let (indptr, indices, _) = checked.into_raw_storage();
        ModelDynamics {
            eval: NodeEval::new(&model),
            model,
            shape,
            indptr,
            indices,
            position,
        }
    }

    /// The model in the form integrated (explicit CE dynamics).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The evaluation of the last [`Dynamics::rates`] call.
    pub fn last_eval(&self) -> &NodeEval<f64> {
        &self.eval
    }

    /// Evaluates the model at (x, u, t) with Jacobians, keeping the result
    /// ([`ModelDynamics::last_eval`]): for the running cost's energy term.
    pub fn eval_at(&mut self, t: f64, x: &[f64], u: &[f64]) -> Result<&NodeEval<f64>, EvalError> {
        self.model.eval(x, u, t, true, &mut self.eval)?;
        Ok(&self.eval)
    }
}

impl Dynamics for ModelDynamics {
    fn states(&self) -> usize {
        self.model.layout().num_states()
    }

    fn controls(&self) -> usize {
        self.model.layout().num_controls()
    }

    fn jacobian_len(&self) -> usize {
        self.position.len()
    }

    fn rates(
        &mut self,
        t: f64,
        x: &[f64],
        u: &[f64],
        f: &mut [f64],
        jac: Option<&mut [f64]>,
    ) -> Result<(), EvalError> {
        let with_jac = jac.is_some();
        self.model.eval(x, u, t, with_jac, &mut self.eval)?;
        f.copy_from_slice(&self.eval.f);
        if let Some(jac) = jac {
            for (v, &p) in self.eval.jac.iter().zip(&self.position) {
                jac[p] = *v;
            }
        }
        Ok(())
    }

    fn jacobian<'a>(&'a self, values: &'a [f64]) -> CsMatView<'a, f64> {
        // SAFETY: the pattern was checked when built (CsMat::new checks
        // it) and `values` has its length (asserted), so the view is a
        // valid CSR matrix.
        assert_eq!(values.len(), self.position.len());
        unsafe {
            CsMatView::new_unchecked(
                CompressedStorage::CSR,
                self.shape,
                &self.indptr[..],
                &self.indices[..],
                values,
            )
        }
    }
}

/// An estimate of the fastest decay rate of the CE dynamics the integration
/// can meet, 1/s: the largest -d eps'/d eps of any muscle over its
/// muscle-tendon lengths along the reference (1 cm either side), CE lengths
/// 0.3 to 2 and calcium from 0 to 0.2 (the CE dynamics are stiffest in an
/// inactive muscle whose CE yields). Explicit integration is stable only
/// for steps below a multiple of its inverse.
pub fn stiffness_bound(ocp: &crate::ocp::Ocp, time: &[f64]) -> f64 {
    use crate::model::frames::MAX_JOINTS;
    use crate::model::geometry::PathState;
    let mut model = ocp.model.clone();
    model.ce_dynamics = CeDynamics::Explicit;
    let l = model.layout();
    let mut x = vec![0.0; l.num_states()];
    let (mut lo, mut hi) = (
        vec![f64::INFINITY; l.muscles],
        vec![f64::NEG_INFINITY; l.muscles],
    );
    for &t in time {
        ocp.reference.state_at(t, &mut x);
        let kin = model.linkage.kinematics(&x[..l.joints]);
        for k in 0..l.muscles {
            let len = model.muscles[k].path.evaluate(&kin).length;
            lo[k] = lo[k].min(len);
            hi[k] = hi[k].max(len);
        }
    }
    let qd = [0.0; MAX_JOINTS];
    let mut worst = 0.0f64;
    for k in 0..l.muscles {
        for a in 0..=20 {
            let length = lo[k] - 0.01 + (hi[k] - lo[k] + 0.02) * a as f64 / 20.0;
            let path = PathState {
                length,
                dlength: [0.0; MAX_JOINTS],
                d2length: [[0.0; MAX_JOINTS]; MAX_JOINTS],
            };
            for g in [0.0, 1e-4, 1e-3, 1e-2, 0.05, 0.2] {
                for e in 0..=340 {
                    let ce = 0.3 + 0.005 * e as f64;
                    let ms = model.muscle_state_on_path(k, path, &qd[..l.joints], g, ce);
                    if ms.dcev_de.is_finite() {
                        worst = worst.max(-ms.dcev_de);
                    }
                }
            }
        }
    }
    worst
}
