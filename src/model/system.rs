//! The state equations x' = f(x, u, t) and the energy rate E(x, u, t) of the
//! whole model, with hand-derived sparse Jacobians, and exact second
//! derivatives obtained by running the same Jacobian code on dual numbers.
//!
//! State (the paper's x1..x24; time, its x25, is passed explicitly):
//! `[q (joint angles), q' (angular velocities), g (calcium, per muscle),
//! eps (normalized CE length, per muscle)]`; control u = s (stimulation).
//!
//! ```text
//!   q'   = omega
//!   omega' = A(q)^-1 (tau(q, omega, eps) - b(q, omega, t))        (31)
//!   g'   = b9 (s - g)                                            (8)/(A7)
//!   eps' = v(F_SE(L(q), eps) / F_I(g, eps))                      (10)/(A8)
//!   tau_j = sum_k r_kj F_M,k + M_p,j(q_j) - c1_j omega_j          (15)-(17)
//!   F_M = F_SE + F_PE + c L'
//! ```

use num_dual::Dual64;

use super::energy::{energy_terms, EnergyTerms, Lengthening};
use super::geometry::{MusclePath, PathState};
use super::linkage::{cholesky, cholesky_solve, Kinematics, LinkTerms, Linkage, MAX_JOINTS};
use super::muscle::{
    active_state, ce_velocity, force_velocity_ratio, isometric_force_of, length_tension,
    parallel_force, tendon_force, MuscleParams, Smoothing,
};
use super::passive::PassiveJoint;
use super::real::{c, Real};

/// How the CE length enters the equations.
///
/// - `Explicit`: eps' = v(F_SE / F_I), the paper's form (10)/(A8).
/// - `Implicit`: the CE velocity v is an extra control and the force-velocity
///   relation an algebraic (path) constraint F_SE - F_I rho(v) = 0, scaled
///   by 1/P; eps' = v. The same relation, without the division by F_I that
///   makes the explicit form violently nonlinear when a muscle is inactive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CeDynamics {
    Explicit,
    Implicit,
}

/// One of a muscle's own variables in z.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MuscleVariable {
    /// Calcium g (a state).
    Calcium,
    /// Normalized CE length eps (a state).
    CeLength,
    /// CE velocity v (a control of the implicit form).
    CeVelocity,
}

/// A muscle: constants and path.
#[derive(Debug, Clone, PartialEq)]
pub struct Muscle {
    pub params: MuscleParams,
    pub path: MusclePath,
}

/// The whole model: linkage, passive joints, muscles.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub linkage: Linkage,
    pub joints: Vec<PassiveJoint>,
    pub joint_names: Vec<String>,
    pub muscles: Vec<Muscle>,
    pub smoothing: Smoothing,
    /// How the energy rate counts negative work.
    pub lengthening: Lengthening,
    /// Explicit or implicit CE dynamics.
    pub ce_dynamics: CeDynamics,
}

/// Where each quantity sits in the state x and in z = (x, u).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    pub joints: usize,
    pub muscles: usize,
    /// Implicit CE dynamics: the CE velocities follow the stimulations in u.
    pub implicit: bool,
}

impl Layout {
    pub fn angle(&self, j: usize) -> usize {
        j
    }
    pub fn velocity(&self, j: usize) -> usize {
        self.joints + j
    }
    pub fn calcium(&self, k: usize) -> usize {
        2 * self.joints + k
    }
    pub fn ce_length(&self, k: usize) -> usize {
        2 * self.joints + self.muscles + k
    }
    /// Stimulation of muscle k, as an index into z = (x, u).
    pub fn stimulation(&self, k: usize) -> usize {
        self.num_states() + k
    }
    pub fn num_states(&self) -> usize {
        2 * (self.joints + self.muscles)
    }
    /// CE velocity of muscle k (implicit form), as an index into z.
    pub fn ce_velocity(&self, k: usize) -> usize {
        self.num_states() + self.muscles + k
    }
    pub fn num_controls(&self) -> usize {
        if self.implicit {
            2 * self.muscles
        } else {
            self.muscles
        }
    }
    /// Length of z = (x, u).
    pub fn num_z(&self) -> usize {
        self.num_states() + self.num_controls()
    }
}

/// Everything computed for one muscle at one instant.
#[derive(Debug, Clone, Copy)]
pub struct MuscleState<T> {
    pub path: PathState<T>,
    /// L', m/s.
    pub length_velocity: T,
    /// dL'/dq_j.
    pub dlength_velocity_dq: [T; MAX_JOINTS],
    pub active_state: T,
    /// dq/dg.
    pub dactive_dg: T,
    pub length_tension: T,
    /// dk/deps.
    pub dlength_tension_de: T,
    pub isometric_force: T,
    pub disometric_dg: T,
    pub disometric_de: T,
    pub tendon_force: T,
    pub dtendon_dl: T,
    pub dtendon_de: T,
    pub parallel_force: T,
    pub dparallel_dl: T,
    pub damper_force: T,
    /// F_M = F_SE + F_PE + F_DE.
    pub force: T,
    /// eps'.
    pub ce_velocity: T,
    pub dcev_dl: T,
    pub dcev_dg: T,
    pub dcev_de: T,
}

impl<T: Copy> MuscleState<T> {
    /// The same quantities converted one by one (e.g. lifted to dual numbers).
    pub fn map<U>(&self, f: impl Fn(T) -> U + Copy) -> MuscleState<U> {
        MuscleState {
            path: self.path.map(f),
            length_velocity: f(self.length_velocity),
            dlength_velocity_dq: self.dlength_velocity_dq.map(f),
            active_state: f(self.active_state),
            dactive_dg: f(self.dactive_dg),
            length_tension: f(self.length_tension),
            dlength_tension_de: f(self.dlength_tension_de),
            isometric_force: f(self.isometric_force),
            disometric_dg: f(self.disometric_dg),
            disometric_de: f(self.disometric_de),
            tendon_force: f(self.tendon_force),
            dtendon_dl: f(self.dtendon_dl),
            dtendon_de: f(self.dtendon_de),
            parallel_force: f(self.parallel_force),
            dparallel_dl: f(self.dparallel_dl),
            damper_force: f(self.damper_force),
            force: f(self.force),
            ce_velocity: f(self.ce_velocity),
            dcev_dl: f(self.dcev_dl),
            dcev_dg: f(self.dcev_dg),
            dcev_de: f(self.dcev_de),
        }
    }
}

/// F_M = F_SE + F_PE + F_DE from a muscle state's parts.
#[inline]
fn set_muscle_force<T: Real>(ms: &mut MuscleState<T>) {
    ms.force = ms.tendon_force + ms.parallel_force + ms.damper_force;
}

/// Where the entries of the Jacobians sit, in the order of
/// [`Model::jacobian_structure`] and [`Model::path_jacobian_structure`].
#[derive(Debug, Clone)]
struct JacobianLayout {
    joints: usize,
    muscles: usize,
    /// Start of muscle k's CE-length row in the Jacobian of f.
    ce_row: Vec<usize>,
    /// Start of muscle k's entries in the path Jacobian.
    path_row: Vec<usize>,
}

impl JacobianLayout {
    fn new(model: &Model) -> Self {
        let l = model.layout();
        let mut ce_row = Vec::with_capacity(l.muscles);
        let mut path_row = Vec::with_capacity(l.muscles);
        let mut p = l.joints + l.joints * (2 * l.joints + l.muscles) + 2 * l.muscles;
        let mut pp = 0;
        for k in 0..l.muscles {
            let crossed = model.crossed_joints(k).count();
            ce_row.push(p);
            path_row.push(pp);
            if l.implicit {
                p += 1;
                pp += crossed + 3;
            } else {
                p += crossed + 2;
            }
        }
        debug_assert_eq!(p, model.jacobian_structure().len());
        debug_assert_eq!(pp, model.path_jacobian_structure().len());
        JacobianLayout {
            joints: l.joints,
            muscles: l.muscles,
            ce_row,
            path_row,
        }
    }
    /// Row r of omega' (its q, omega and eps columns follow each other).
    fn omega_row(&self, r: usize) -> usize {
        self.joints + r * (2 * self.joints + self.muscles)
    }
    /// Entry (omega'_r, q_j).
    fn omega_q(&self, r: usize, j: usize) -> usize {
        self.omega_row(r) + j
    }
    /// Entry (omega'_r, omega_j).
    fn omega_w(&self, r: usize, j: usize) -> usize {
        self.omega_row(r) + self.joints + j
    }
    /// Entry (omega'_r, eps_k).
    fn omega_e(&self, r: usize, k: usize) -> usize {
        self.omega_row(r) + 2 * self.joints + k
    }
    /// Entries (g'_k, g_k), (g'_k, s_k).
    fn calcium_row(&self, k: usize) -> usize {
        self.omega_row(self.joints) + 2 * k
    }
}

impl<T: Real> MuscleState<T> {
    /// Every quantity zero, on the given path state.
    pub fn zeroed(path: PathState<T>) -> Self {
        let zero = c::<T>(0.0);
        MuscleState {
            path,
            length_velocity: zero,
            dlength_velocity_dq: [zero; MAX_JOINTS],
            active_state: zero,
            dactive_dg: zero,
            length_tension: zero,
            dlength_tension_de: zero,
            isometric_force: zero,
            disometric_dg: zero,
            disometric_de: zero,
            tendon_force: zero,
            dtendon_dl: zero,
            dtendon_de: zero,
            parallel_force: zero,
            dparallel_dl: zero,
            damper_force: zero,
            force: zero,
            ce_velocity: zero,
            dcev_dl: zero,
            dcev_dg: zero,
            dcev_de: zero,
        }
    }
}

/// Values and derivatives of f and E at one instant.
#[derive(Debug, Clone)]
pub struct NodeEval<T> {
    /// f(x, u, t), length `num_states`.
    pub f: Vec<T>,
    /// Jacobian of f in z, in the order of [`Model::jacobian_structure`].
    pub jac: Vec<T>,
    /// E(x, u, t), W.
    pub energy: T,
    /// dE/dz, dense over z.
    pub energy_grad: Vec<T>,
    pub muscles: Vec<MuscleState<T>>,
    /// Joint moments: from muscles, passive elastic, damping.
    pub muscle_moment: [T; MAX_JOINTS],
    pub passive_moment: [T; MAX_JOINTS],
    pub damping_moment: [T; MAX_JOINTS],
    /// Per-muscle energy terms.
    pub energy_terms: Vec<EnergyTerms<T>>,
    /// Implicit form: force-velocity residuals (F_SE - F_I rho(v)) / P.
    pub path: Vec<T>,
    /// Their Jacobian in z, in the order of [`Model::path_jacobian_structure`].
    pub path_jac: Vec<T>,
    // Intermediate results, kept for the partial passes of the Hessian.
    kin: Kinematics<T>,
    terms: LinkTerms<T>,
    /// Cholesky factor of the mass matrix.
    chol: [[T; MAX_JOINTS]; MAX_JOINTS],
    /// Total joint moments tau and q''.
    tau: [T; MAX_JOINTS],
    qdd: [T; MAX_JOINTS],
    dtau_dq: [[T; MAX_JOINTS]; MAX_JOINTS],
    dtau_dw: [[T; MAX_JOINTS]; MAX_JOINTS],
    offsets: JacobianLayout,
}

impl<T: Real> NodeEval<T> {
    pub fn new(model: &Model) -> Self {
        let lay = model.layout();
        let zero = c::<T>(0.0);
        let ms = MuscleState::zeroed(PathState {
            length: zero,
            dlength: [zero; MAX_JOINTS],
            d2length: [[zero; MAX_JOINTS]; MAX_JOINTS],
        });
        let zeros = [zero; MAX_JOINTS];
        let kin = model.linkage.kinematics(&zeros[..lay.joints]);
        let terms = model.linkage.terms(&kin, &zeros[..lay.joints], 0.0);
        NodeEval {
            f: vec![zero; lay.num_states()],
            jac: vec![zero; model.jacobian_structure().len()],
            energy: zero,
            energy_grad: vec![zero; lay.num_z()],
            muscles: vec![ms; lay.muscles],
            muscle_moment: [zero; MAX_JOINTS],
            passive_moment: [zero; MAX_JOINTS],
            damping_moment: [zero; MAX_JOINTS],
            energy_terms: vec![EnergyTerms::zero(); lay.muscles],
            path: vec![zero; if lay.implicit { lay.muscles } else { 0 }],
            path_jac: vec![zero; model.path_jacobian_structure().len()],
            kin,
            terms,
            chol: [[zero; MAX_JOINTS]; MAX_JOINTS],
            tau: [zero; MAX_JOINTS],
            qdd: [zero; MAX_JOINTS],
            dtau_dq: [[zero; MAX_JOINTS]; MAX_JOINTS],
            dtau_dw: [[zero; MAX_JOINTS]; MAX_JOINTS],
            offsets: JacobianLayout::new(model),
        }
    }
}

impl<T: Copy> NodeEval<T> {
    /// Sets what [`Model::eval_velocity_direction`] and
    /// [`Model::eval_muscle_direction`] read from their base evaluation —
    /// kinematics, linkage terms and mass-matrix factor, muscle states and
    /// energy terms — from `src`, converted one by one (e.g. a dual-number
    /// evaluation with its derivative parts dropped).
    pub fn set_base_from<S: Copy>(&mut self, src: &NodeEval<S>, f: impl Fn(S) -> T + Copy) {
        self.kin = src.kin.map(f);
        self.terms = src.terms.map(f);
        self.chol = src.chol.map(|r| r.map(f));
        for (d, s) in self.muscles.iter_mut().zip(&src.muscles) {
            *d = s.map(f);
        }
        for (d, s) in self.energy_terms.iter_mut().zip(&src.energy_terms) {
            *d = s.map(f);
        }
    }
}

/// Error of an evaluation: the mass matrix was not positive definite, or a
/// value was not finite.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvalError {
    #[error("the mass matrix is not positive definite")]
    MassMatrix,
}

impl Model {
    pub fn layout(&self) -> Layout {
        Layout {
            joints: self.linkage.num_joints(),
            muscles: self.muscles.len(),
            implicit: self.ce_dynamics == CeDynamics::Implicit,
        }
    }

    /// Joints crossed by muscle k.
    pub fn crossed_joints(&self, k: usize) -> impl Iterator<Item = usize> + '_ {
        (0..self.linkage.num_joints()).filter(move |&j| self.muscles[k].path.crosses(j))
    }

    /// Structure of df/dz: (state row, z column), in the order values are written.
    pub fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let l = self.layout();
        let mut s = Vec::new();
        for j in 0..l.joints {
            s.push((l.angle(j), l.velocity(j)));
        }
        for r in 0..l.joints {
            for j in 0..l.joints {
                s.push((l.velocity(r), l.angle(j)));
            }
            for j in 0..l.joints {
                s.push((l.velocity(r), l.velocity(j)));
            }
            for k in 0..l.muscles {
                s.push((l.velocity(r), l.ce_length(k)));
            }
        }
        for k in 0..l.muscles {
            s.push((l.calcium(k), l.calcium(k)));
            s.push((l.calcium(k), l.stimulation(k)));
        }
        for k in 0..l.muscles {
            if l.implicit {
                s.push((l.ce_length(k), l.ce_velocity(k)));
                continue;
            }
            for j in self.crossed_joints(k) {
                s.push((l.ce_length(k), l.angle(j)));
            }
            s.push((l.ce_length(k), l.calcium(k)));
            s.push((l.ce_length(k), l.ce_length(k)));
        }
        s
    }

    /// Whether state equation `row` is linear in z (its Jacobian row is
    /// constant): q' = omega, g' = b9 (s - g) and, in the implicit form, eps' = v.
    pub fn is_linear_row(&self, row: usize) -> bool {
        let l = self.layout();
        row < l.joints || (row >= 2 * l.joints && (row < l.ce_length(0) || l.implicit))
    }

    /// Structure of the Jacobian of the implicit form's force-velocity
    /// residuals: (muscle, z column). Empty for the explicit form.
    pub fn path_jacobian_structure(&self) -> Vec<(usize, usize)> {
        let l = self.layout();
        let mut s = Vec::new();
        if !l.implicit {
            return s;
        }
        for k in 0..l.muscles {
            for j in self.crossed_joints(k) {
                s.push((k, l.angle(j)));
            }
            s.push((k, l.calcium(k)));
            s.push((k, l.ce_length(k)));
            s.push((k, l.ce_velocity(k)));
        }
        s
    }

    /// Structure of the Hessian of any weighted sum of f and E in z, lower
    /// triangle (row >= column): the joint angles and velocities couple with
    /// each other; a muscle's calcium and CE length couple only with the
    /// joint angles and with themselves; the stimulation enters linearly.
    pub fn hessian_structure(&self) -> Vec<(usize, usize)> {
        let l = self.layout();
        let mut s = Vec::new();
        for a in 0..2 * l.joints {
            for b in 0..=a {
                s.push((a, b));
            }
        }
        for k in 0..l.muscles {
            for j in self.crossed_joints(k) {
                s.push((l.calcium(k), l.angle(j)));
            }
            s.push((l.calcium(k), l.calcium(k)));
        }
        for k in 0..l.muscles {
            for j in 0..l.joints {
                s.push((l.ce_length(k), l.angle(j)));
            }
            s.push((l.ce_length(k), l.calcium(k)));
            s.push((l.ce_length(k), l.ce_length(k)));
        }
        if l.implicit {
            for k in 0..l.muscles {
                for j in self.crossed_joints(k) {
                    s.push((l.ce_velocity(k), l.angle(j)));
                }
                s.push((l.ce_velocity(k), l.calcium(k)));
                s.push((l.ce_velocity(k), l.ce_length(k)));
                s.push((l.ce_velocity(k), l.ce_velocity(k)));
            }
        }
        s
    }

    /// Variables of z in which f or E is nonlinear (directions of the
    /// second-derivative passes).
    pub fn nonlinear_variables(&self) -> Vec<usize> {
        let l = self.layout();
        let mut v: Vec<usize> = (0..l.num_states()).collect();
        if l.implicit {
            v.extend((0..l.muscles).map(|k| l.ce_velocity(k)));
        }
        v
    }

    /// One muscle's quantities at a configuration. In the implicit form the
    /// CE velocity (a control) is left at zero here; [`Model::eval`] sets it.
    pub fn muscle_state<T: Real>(
        &self,
        k: usize,
        kin: &Kinematics<T>,
        qd: &[T],
        calcium: T,
        ce: T,
    ) -> MuscleState<T> {
        self.muscle_state_on_path(k, self.muscles[k].path.evaluate(kin), qd, calcium, ce)
    }

    /// One muscle's quantities, its path state (which depends on q only)
    /// being given.
    pub fn muscle_state_on_path<T: Real>(
        &self,
        k: usize,
        path: PathState<T>,
        qd: &[T],
        calcium: T,
        ce: T,
    ) -> MuscleState<T> {
        let (fpe, fpe_l) = parallel_force(&self.muscles[k].params, &self.smoothing, path.length);
        let mut ms = MuscleState {
            parallel_force: fpe,
            dparallel_dl: fpe_l,
            ..MuscleState::zeroed(path)
        };
        self.set_muscle_activation(k, &mut ms, calcium);
        self.set_muscle_ce_length(k, &mut ms, ce);
        self.set_muscle_motion(k, &mut ms, qd);
        set_muscle_force(&mut ms);
        self.set_muscle_contraction(k, &mut ms);
        ms
    }

    /// The parts of a muscle's state that depend on its calcium g: the
    /// active state q(g) and dq/dg. ([`Model::set_muscle_contraction`]
    /// completes F_I and eps'.)
    fn set_muscle_activation<T: Real>(&self, k: usize, ms: &mut MuscleState<T>, calcium: T) {
        (ms.active_state, ms.dactive_dg) = active_state(&self.muscles[k].params, calcium);
    }

    /// The parts of a muscle's state that depend on its CE length eps (and
    /// on L): k(eps), dk/deps and the SE force F_SE with its derivatives.
    /// ([`set_muscle_force`] and [`Model::set_muscle_contraction`] complete
    /// F_M, F_I and eps'.)
    fn set_muscle_ce_length<T: Real>(&self, k: usize, ms: &mut MuscleState<T>, ce: T) {
        let m = &self.muscles[k].params;
        (ms.length_tension, ms.dlength_tension_de) = length_tension(m, ce);
        (ms.tendon_force, ms.dtendon_dl, ms.dtendon_de) =
            tendon_force(m, &self.smoothing, ms.path.length, ce);
    }

    /// The parts of a muscle's state that depend on the joint velocities:
    /// L', dL'/dq and the damper force F_DE = c L'. ([`set_muscle_force`]
    /// completes F_M.)
    fn set_muscle_motion<T: Real>(&self, k: usize, ms: &mut MuscleState<T>, qd: &[T]) {
        let n = self.linkage.num_joints();
        let lv = ms.path.velocity(qd, n);
        let mut dlv = [c::<T>(0.0); MAX_JOINTS];
        for j in 0..n {
            for l in 0..n {
                dlv[j] += ms.path.d2length[l][j] * qd[l];
            }
        }
        ms.length_velocity = lv;
        ms.dlength_velocity_dq = dlv;
        ms.damper_force = lv * self.muscles[k].params.damping;
    }

    /// From q(g), k(eps) and F_SE: the isometric force F_I and its
    /// derivatives and, in the explicit form, eps' = v(F_SE / F_I) (10) with
    /// its derivatives (the implicit form sets eps' = v in
    /// [`Model::implicit_ce`]).
    fn set_muscle_contraction<T: Real>(&self, k: usize, ms: &mut MuscleState<T>) {
        let m = &self.muscles[k].params;
        let (fi, fi_g, fi_e) = isometric_force_of(
            m,
            (ms.active_state, ms.dactive_dg),
            (ms.length_tension, ms.dlength_tension_de),
        );
        ms.isometric_force = fi;
        ms.disometric_dg = fi_g;
        ms.disometric_de = fi_e;
        if self.ce_dynamics == CeDynamics::Implicit {
            return;
        }
        let rho = ms.tendon_force / fi;
        let (v, dv) = ce_velocity(m, &self.smoothing, rho);
        ms.ce_velocity = v;
        ms.dcev_dl = dv * ms.dtendon_dl / fi;
        ms.dcev_dg = -(dv * rho * fi_g / fi);
        ms.dcev_de = dv * (ms.dtendon_de - rho * fi_e) / fi;
    }

    /// Implicit form: sets muscle k's CE velocity to the control `v` and
    /// returns the force-velocity residual (F_SE - F_I rho(v)) / P; with
    /// `jacobian`, writes its Jacobian row into `path_jac` (from the start,
    /// in the order of [`Model::path_jacobian_structure`]).
    fn implicit_ce<T: Real>(
        &self,
        k: usize,
        v: T,
        jacobian: bool,
        ms: &mut MuscleState<T>,
        path_jac: &mut [T],
    ) -> T {
        let n = self.linkage.num_joints();
        let zero = c::<T>(0.0);
        let m = &self.muscles[k].params;
        let (rho, drho) = force_velocity_ratio(m, &self.smoothing, v);
        ms.ce_velocity = v;
        ms.dcev_dl = zero;
        ms.dcev_dg = zero;
        ms.dcev_de = zero;
        let ip = 1.0 / m.max_isometric_force;
        if jacobian {
            let mut p = 0;
            for j in 0..n {
                if self.muscles[k].path.crosses(j) {
                    path_jac[p] = ms.dtendon_dl * ms.path.dlength[j] * ip;
                    p += 1;
                }
            }
            path_jac[p] = -(ms.disometric_dg * rho) * ip;
            path_jac[p + 1] = (ms.dtendon_de - ms.disometric_de * rho) * ip;
            path_jac[p + 2] = -(ms.isometric_force * drho) * ip;
        }
        (ms.tendon_force - ms.isometric_force * rho) * ip
    }

    /// Joint moments tau (15)-(17) from the muscle states in `out` and, with
    /// `jacobian`, dtau/dq and dtau/domega.
    fn joint_moments<T: Real>(&self, q: &[T], qd: &[T], jacobian: bool, out: &mut NodeEval<T>) {
        let n = self.linkage.num_joints();
        let zero = c::<T>(0.0);
        for l in 0..n {
            let pj = &self.joints[l];
            let (mp, dmp) = pj.elastic_moment(q[l]);
            let md = pj.damping_moment(qd[l]);
            let mut mm = zero;
            for ms in &out.muscles {
                mm += ms.path.moment_arm(l) * ms.force;
            }
            out.muscle_moment[l] = mm;
            out.passive_moment[l] = mp;
            out.damping_moment[l] = md;
            out.tau[l] = mm + mp + md;
            if jacobian {
                for j in 0..n {
                    let mut dq = if j == l { dmp } else { zero };
                    for (k, ms) in out.muscles.iter().enumerate() {
                        let dm = self.muscles[k].params.damping;
                        let df_dq = (ms.dtendon_dl + ms.dparallel_dl) * ms.path.dlength[j]
                            + ms.dlength_velocity_dq[j] * dm;
                        dq += ms.path.moment_arm(l) * df_dq - ms.path.d2length[l][j] * ms.force;
                    }
                    out.dtau_dq[l][j] = dq;
                }
            }
        }
        if jacobian {
            self.moment_velocity_derivatives(out);
        }
    }

    /// dtau/domega from the muscle states in `out`.
    fn moment_velocity_derivatives<T: Real>(&self, out: &mut NodeEval<T>) {
        let n = self.linkage.num_joints();
        let zero = c::<T>(0.0);
        for l in 0..n {
            for j in 0..n {
                let mut dw = if j == l {
                    c(-self.joints[l].damping)
                } else {
                    zero
                };
                for (k, ms) in out.muscles.iter().enumerate() {
                    dw +=
                        ms.path.moment_arm(l) * ms.path.dlength[j] * self.muscles[k].params.damping;
                }
                out.dtau_dw[l][j] = dw;
            }
        }
    }

    /// Forward dynamics q'' = A^-1 (tau - b) and the state rates f.
    fn state_rates<T: Real>(&self, x: &[T], u: &[T], out: &mut NodeEval<T>) {
        let lay = self.layout();
        let n = lay.joints;
        for l in 0..n {
            out.qdd[l] = out.tau[l] - out.terms.bias[l];
        }
        cholesky_solve(&out.chol, n, &mut out.qdd);
        for j in 0..n {
            out.f[lay.angle(j)] = x[lay.velocity(j)];
            out.f[lay.velocity(j)] = out.qdd[j];
        }
        for k in 0..lay.muscles {
            let m = &self.muscles[k].params;
            out.f[lay.calcium(k)] = (u[k] - x[lay.calcium(k)]) * m.excitation_rate;
            out.f[lay.ce_length(k)] = out.muscles[k].ce_velocity;
        }
    }

    /// Energy terms of muscle k at stimulation s.
    fn muscle_energy<T: Real>(
        &self,
        k: usize,
        stimulation: T,
        ms: &MuscleState<T>,
    ) -> EnergyTerms<T> {
        energy_terms(
            &self.muscles[k].params,
            stimulation,
            ms.active_state,
            ms.length_tension,
            ms.isometric_force,
            ms.tendon_force,
            ms.ce_velocity,
            ms.length_velocity,
            self.lengthening,
        )
    }

    /// Every muscle's energy terms and the energy rate E.
    fn energy<T: Real>(&self, u: &[T], out: &mut NodeEval<T>) {
        out.energy = c(0.0);
        for k in 0..self.muscles.len() {
            let e = self.muscle_energy(k, u[k], &out.muscles[k]);
            out.energy += e.total();
            out.energy_terms[k] = e;
        }
    }

    /// The q columns `q_cols` and the omega columns `w_cols` of the omega'
    /// rows: d q''/dz = A^-1 (dtau/dz - db/dz - dA/dz q''). The q columns
    /// need q'' in `out`.
    fn link_columns<T: Real>(
        &self,
        q_cols: std::ops::Range<usize>,
        w_cols: std::ops::Range<usize>,
        out: &mut NodeEval<T>,
    ) {
        let n = self.linkage.num_joints();
        let zero = c::<T>(0.0);
        for j in q_cols {
            let mut rq = [zero; MAX_JOINTS];
            for r in 0..n {
                let mut aq = zero;
                for s in 0..n {
                    aq += out.terms.dmass_dq[j][r][s] * out.qdd[s];
                }
                rq[r] = out.dtau_dq[r][j] - out.terms.dbias_dq[j][r] - aq;
            }
            cholesky_solve(&out.chol, n, &mut rq);
            for r in 0..n {
                out.jac[out.offsets.omega_q(r, j)] = rq[r];
            }
        }
        for j in w_cols {
            let mut rw = [zero; MAX_JOINTS];
            for r in 0..n {
                rw[r] = out.dtau_dw[r][j] - out.terms.dbias_dqd[j][r];
            }
            cholesky_solve(&out.chol, n, &mut rw);
            for r in 0..n {
                out.jac[out.offsets.omega_w(r, j)] = rw[r];
            }
        }
    }

    /// The eps_k column of the omega' rows, A^-1 r_k dF_SE/deps, into `jac`.
    fn ce_length_column<T: Real>(
        &self,
        ms: &MuscleState<T>,
        k: usize,
        chol: &[[T; MAX_JOINTS]; MAX_JOINTS],
        offsets: &JacobianLayout,
        jac: &mut [T],
    ) {
        let n = self.linkage.num_joints();
        let mut col = [c::<T>(0.0); MAX_JOINTS];
        for l in 0..n {
            col[l] = ms.path.moment_arm(l) * ms.dtendon_de;
        }
        cholesky_solve(chol, n, &mut col);
        for r in 0..n {
            jac[offsets.omega_e(r, k)] = col[r];
        }
    }

    /// Muscle k's rows g' and eps' of the Jacobian of f, into `jac`.
    fn muscle_rows<T: Real>(
        &self,
        ms: &MuscleState<T>,
        k: usize,
        offsets: &JacobianLayout,
        jac: &mut [T],
    ) {
        let b9 = self.muscles[k].params.excitation_rate;
        let p = offsets.calcium_row(k);
        jac[p] = c(-b9);
        jac[p + 1] = c(b9);
        let mut p = offsets.ce_row[k];
        if self.ce_dynamics == CeDynamics::Implicit {
            jac[p] = c(1.0);
            return;
        }
        for j in 0..self.linkage.num_joints() {
            if self.muscles[k].path.crosses(j) {
                jac[p] = ms.dcev_dl * ms.path.dlength[j];
                p += 1;
            }
        }
        jac[p] = ms.dcev_dg;
        jac[p + 1] = ms.dcev_de;
    }

    /// Adds muscle k's share of dE/dz into `grad`.
    fn add_energy_gradient<T: Real>(
        &self,
        ms: &MuscleState<T>,
        e: &EnergyTerms<T>,
        k: usize,
        grad: &mut [T],
    ) {
        let lay = self.layout();
        let m = &self.muscles[k].params;
        let b5 = m.optimal_ce_length;
        let dq = ms.dactive_dg;
        let dk = ms.dlength_tension_de;
        let wm_fm = m.mass * m.maintenance_heat_rate;
        // S + W = -b5 eps' G, G = b13 F_I + F_SE.
        let g = ms.isometric_force * m.hill_a + ms.tendon_force;
        let g_l = ms.dtendon_dl;
        let g_g = ms.disometric_dg * m.hill_a;
        let g_e = ms.disometric_de * m.hill_a + ms.dtendon_de;
        let ns = e.net_slope; // d(net)/d(S+W)
        let d_l = -(ms.dcev_dl * g + ms.ce_velocity * g_l) * b5 * ns; // d(S+W)/dL
        for j in 0..lay.joints {
            grad[lay.angle(j)] += d_l * ms.path.dlength[j]
                + ms.length_velocity * ms.dlength_velocity_dq[j] * (2.0 * m.damping);
            grad[lay.velocity(j)] += ms.length_velocity * ms.path.dlength[j] * (2.0 * m.damping);
        }
        grad[lay.calcium(k)] +=
            ms.length_tension * dq * wm_fm - (ms.dcev_dg * g + ms.ce_velocity * g_g) * b5 * ns;
        grad[lay.ce_length(k)] +=
            dk * ms.active_state * wm_fm - (ms.dcev_de * g + ms.ce_velocity * g_e) * b5 * ns;
        grad[lay.stimulation(k)] += c::<T>(m.mass * m.activation_heat_rate);
        if lay.implicit {
            grad[lay.ce_velocity(k)] += -(g * b5 * ns);
        }
    }

    /// dE/dz from the muscle states and energy terms in `out`.
    fn energy_gradient<T: Real>(&self, out: &mut NodeEval<T>) {
        for v in out.energy_grad.iter_mut() {
            *v = c(0.0);
        }
        for k in 0..self.muscles.len() {
            self.add_energy_gradient(
                &out.muscles[k],
                &out.energy_terms[k],
                k,
                &mut out.energy_grad,
            );
        }
    }

    /// f, its Jacobian (if `jacobian`), E and dE/dz at (x, u, t).
    pub fn eval<T: Real>(
        &self,
        x: &[T],
        u: &[T],
        t: f64,
        jacobian: bool,
        out: &mut NodeEval<T>,
    ) -> Result<(), EvalError> {
        let lay = self.layout();
        let n = lay.joints;
        let q = &x[0..n];
        let qd = &x[n..2 * n];
        out.kin = self.linkage.kinematics(q);
        // Muscles.
        for k in 0..lay.muscles {
            let path = self.muscles[k].path.evaluate(&out.kin);
            out.muscles[k] =
                self.muscle_state_on_path(k, path, qd, x[lay.calcium(k)], x[lay.ce_length(k)]);
        }
        if lay.implicit {
            // The CE velocity is given; the force-velocity relation becomes
            // the residual (F_SE - F_I rho(v)) / P.
            for k in 0..lay.muscles {
                let p = out.offsets.path_row[k];
                out.path[k] = self.implicit_ce(
                    k,
                    u[lay.muscles + k],
                    jacobian,
                    &mut out.muscles[k],
                    &mut out.path_jac[p..],
                );
            }
        }
        self.joint_moments(q, qd, jacobian, out);
        // Forward dynamics.
        out.terms = self.linkage.terms(&out.kin, qd, t);
        out.chol = cholesky(&out.terms.mass_matrix, n).ok_or(EvalError::MassMatrix)?;
        self.state_rates(x, u, out);
        self.energy(u, out);
        if !jacobian {
            return Ok(());
        }
        for j in 0..n {
            out.jac[j] = c(1.0);
        }
        self.link_columns(0..n, 0..n, out);
        for k in 0..lay.muscles {
            self.ce_length_column(&out.muscles[k], k, &out.chol, &out.offsets, &mut out.jac);
            self.muscle_rows(&out.muscles[k], k, &out.offsets, &mut out.jac);
        }
        self.energy_gradient(out);
        Ok(())
    }

    /// Partial re-evaluation for a derivative along the joint velocities
    /// only: `base` holds an evaluation at the same q, g, eps (and v); from
    /// it, recomputes what depends on omega — L' and F_M of every muscle,
    /// dtau/domega, b(q, omega, t) and its derivatives — and writes into
    /// `out` the omega columns `w_cols` of the omega' rows and dE/dz. Nothing
    /// else in `out` is meaningful afterwards.
    pub fn eval_velocity_direction<T: Real>(
        &self,
        base: &NodeEval<T>,
        x: &[T],
        t: f64,
        w_cols: std::ops::Range<usize>,
        out: &mut NodeEval<T>,
    ) {
        let n = self.linkage.num_joints();
        let qd = &x[n..2 * n];
        out.kin = base.kin;
        out.chol = base.chol;
        out.terms = base.terms;
        for k in 0..self.muscles.len() {
            let ms = &mut out.muscles[k];
            *ms = base.muscles[k];
            self.set_muscle_motion(k, ms, qd);
            set_muscle_force(ms);
        }
        self.moment_velocity_derivatives(out);
        self.linkage.update_bias(&out.kin, qd, t, &mut out.terms);
        self.link_columns(0..0, w_cols, out);
        // The energy terms' slopes (all dE/dz uses of them) do not depend on omega.
        out.energy_terms.copy_from_slice(&base.energy_terms);
        self.energy_gradient(out);
    }

    /// Partial re-evaluation for a derivative along one of muscle k's own
    /// variables (`var`: g_k, eps_k or, in the implicit form, v_k) only:
    /// `base` holds an evaluation at the same point; recomputes from it the
    /// parts of muscle k's state that depend on `var`, and writes into `out`
    /// muscle k's rows of the Jacobians (g'_k, eps'_k, its path residual), the
    /// eps_k column of the omega' rows (with the mass matrix factor of
    /// `base`) and, in `energy_grad`, muscle k's share of dE/dz only. Nothing
    /// else in `out` (not even muscle k's state) is meaningful afterwards.
    pub fn eval_muscle_direction<T: Real>(
        &self,
        base: &NodeEval<T>,
        k: usize,
        var: MuscleVariable,
        x: &[T],
        u: &[T],
        out: &mut NodeEval<T>,
    ) {
        let lay = self.layout();
        let mut ms = base.muscles[k];
        match var {
            MuscleVariable::Calcium => {
                self.set_muscle_activation(k, &mut ms, x[lay.calcium(k)]);
                self.set_muscle_contraction(k, &mut ms);
            }
            MuscleVariable::CeLength => {
                self.set_muscle_ce_length(k, &mut ms, x[lay.ce_length(k)]);
                set_muscle_force(&mut ms);
                self.set_muscle_contraction(k, &mut ms);
            }
            MuscleVariable::CeVelocity => {}
        }
        if lay.implicit {
            let p = out.offsets.path_row[k];
            out.path[k] =
                self.implicit_ce(k, u[lay.muscles + k], true, &mut ms, &mut out.path_jac[p..]);
        }
        self.ce_length_column(&ms, k, &base.chol, &out.offsets, &mut out.jac);
        self.muscle_rows(&ms, k, &out.offsets, &mut out.jac);
        let energy = self.muscle_energy(k, u[k], &ms);
        for v in out.energy_grad.iter_mut() {
            *v = c(0.0);
        }
        self.add_energy_gradient(&ms, &energy, k, &mut out.energy_grad);
    }

    /// Inverse dynamics (32): joint moments that produce accelerations `qdd`
    /// at angles `q`, velocities `qd`, time `t`: tau = A q'' + b.
    pub fn inverse_dynamics(
        &self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        t: f64,
    ) -> [f64; MAX_JOINTS] {
        let n = self.linkage.num_joints();
        let kin = self.linkage.kinematics(q);
        let terms = self.linkage.terms(&kin, qd, t);
        let mut tau = [0.0; MAX_JOINTS];
        for r in 0..n {
            tau[r] = terms.bias[r];
            for s in 0..n {
                tau[r] += terms.mass_matrix[r][s] * qdd[s];
            }
        }
        tau
    }

    /// Moment arms of every muscle at angles q, [muscle][joint], m.
    pub fn moment_arms(&self, q: &[f64]) -> Vec<[f64; MAX_JOINTS]> {
        let kin = self.linkage.kinematics(q);
        self.muscles
            .iter()
            .map(|m| {
                let p = m.path.evaluate(&kin);
                let mut r = [0.0; MAX_JOINTS];
                for j in 0..kin.n {
                    r[j] = p.moment_arm(j);
                }
                r
            })
            .collect()
    }
}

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
