//! What one evaluation of the model computes and keeps: every muscle's
//! state, the values and Jacobians of f and E, and the intermediate results
//! the partial passes of the Hessian reuse.

use super::super::energy::EnergyTerms;
use super::super::frames::{Kinematics, MAX_JOINTS};
use super::super::geometry::PathState;
use super::super::linkage::LinkTerms;
use super::super::real::{c, Real};
use super::{Layout, Model};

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
pub(super) fn set_muscle_force<T: Real>(ms: &mut MuscleState<T>) {
    ms.force = ms.tendon_force + ms.parallel_force + ms.damper_force;
}

/// Where the entries of the Jacobians sit, in the order of
/// [`Model::jacobian_structure`] and [`Model::path_jacobian_structure`].
#[derive(Debug, Clone)]
pub(super) struct JacobianLayout {
    pub(super) joints: usize,
    pub(super) muscles: usize,
    /// Start of muscle k's CE-length row in the Jacobian of f.
    pub(super) ce_row: Vec<usize>,
    /// Start of muscle k's entries in the path Jacobian.
    pub(super) path_row: Vec<usize>,
}

impl JacobianLayout {
    pub(super) fn new(model: &Model) -> Self {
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
    pub(super) fn omega_row(&self, r: usize) -> usize {
        self.joints + r * (2 * self.joints + self.muscles)
    }
    /// Entry (omega'_r, q_j).
    pub(super) fn omega_q(&self, r: usize, j: usize) -> usize {
        self.omega_row(r) + j
    }
    /// Entry (omega'_r, omega_j).
    pub(super) fn omega_w(&self, r: usize, j: usize) -> usize {
        self.omega_row(r) + self.joints + j
    }
    /// Entry (omega'_r, eps_k).
    pub(super) fn omega_e(&self, r: usize, k: usize) -> usize {
        self.omega_row(r) + 2 * self.joints + k
    }
    /// Entries (g'_k, g_k), (g'_k, s_k).
    pub(super) fn calcium_row(&self, k: usize) -> usize {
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
    pub(super) kin: Kinematics<T>,
    pub(super) terms: LinkTerms<T>,
    /// Cholesky factor of the mass matrix.
    pub(super) chol: [[T; MAX_JOINTS]; MAX_JOINTS],
    /// Total joint moments tau and q''.
    pub(super) tau: [T; MAX_JOINTS],
    pub(super) qdd: [T; MAX_JOINTS],
    pub(super) dtau_dq: [[T; MAX_JOINTS]; MAX_JOINTS],
    pub(super) dtau_dw: [[T; MAX_JOINTS]; MAX_JOINTS],
    pub(super) offsets: JacobianLayout,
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
    /// [`Model::eval_muscle_directions`] read from their base evaluation —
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

/// A quantity of one evaluation of the model, for naming the first value
/// that is not finite ([`NodeEval::first_non_finite`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// A muscle's muscle-tendon length L.
    Length,
    /// A muscle's moment arm at a joint.
    MomentArm,
    /// A muscle's lengthening velocity L'.
    LengthVelocity,
    ActiveState,
    LengthTension,
    IsometricForce,
    TendonForce,
    ParallelForce,
    DamperForce,
    /// F_M = F_SE + F_PE + F_DE.
    Force,
    CeVelocity,
    /// The implicit form's force-velocity residual.
    ForceVelocityResidual,
    /// A joint's moment from the muscles.
    MuscleMoment,
    /// A joint's passive elastic moment (15).
    PassiveMoment,
    /// A joint's damping moment (16).
    DampingMoment,
    /// A joint's angular acceleration q''.
    AngularAcceleration,
    /// A muscle's calcium rate g'.
    CalciumRate,
    /// A muscle's energy rate.
    EnergyRate,
    /// The energy rate summed over the muscles.
    TotalEnergyRate,
    /// Any other state rate.
    StateRate,
    /// An entry of the Jacobian of the state equations.
    Jacobian,
    /// An entry of the force-velocity residuals' Jacobian.
    PathJacobian,
    /// An entry of the energy rate's gradient.
    EnergyGradient,
}

impl Quantity {
    /// The quantity's name as the solution file spells it.
    pub fn name(&self) -> &'static str {
        match self {
            Quantity::Length => "length",
            Quantity::MomentArm => "moment_arm",
            Quantity::LengthVelocity => "velocity",
            Quantity::ActiveState => "active_state",
            Quantity::LengthTension => "length_tension",
            Quantity::IsometricForce => "isometric_force",
            Quantity::TendonForce => "tendon_force",
            Quantity::ParallelForce => "parallel_force",
            Quantity::DamperForce => "damper_force",
            Quantity::Force => "force",
            Quantity::CeVelocity => "ce_velocity",
            Quantity::ForceVelocityResidual => "force-velocity residual",
            Quantity::MuscleMoment => "muscle moment",
            Quantity::PassiveMoment => "passive moment",
            Quantity::DampingMoment => "damping moment",
            Quantity::AngularAcceleration => "angular acceleration",
            Quantity::CalciumRate => "calcium rate",
            Quantity::EnergyRate => "energy_rate",
            Quantity::TotalEnergyRate => "total energy rate",
            Quantity::StateRate => "a state rate",
            Quantity::Jacobian => "a derivative of the state equations",
            Quantity::PathJacobian => "a derivative of the force-velocity residual",
            Quantity::EnergyGradient => "a derivative of the energy rate",
        }
    }
}

/// The first value of an evaluation that is not finite: which quantity, of
/// which muscle and/or joint, and the value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NonFinite {
    pub quantity: Quantity,
    pub muscle: Option<usize>,
    pub joint: Option<usize>,
    pub value: f64,
}

impl NonFinite {
    /// E.g. `ce_velocity of vasti is NaN`, `angular acceleration of knee is inf`.
    pub fn describe(&self, model: &Model) -> String {
        let mut s = self.quantity.name().to_string();
        if let Some(k) = self.muscle {
            s.push_str(&format!(" of {}", model.muscles[k].params.name));
        }
        if let Some(j) = self.joint {
            let word = if self.muscle.is_some() { " at" } else { " of" };
            s.push_str(&format!("{word} {}", model.joint_names[j]));
        }
        format!("{s} is {}", self.value)
    }
}

/// `value` as the [`NonFinite`] it is, if it is not finite.
fn non_finite(
    quantity: Quantity,
    muscle: Option<usize>,
    joint: Option<usize>,
    value: f64,
) -> Option<NonFinite> {
    (!value.is_finite()).then_some(NonFinite {
        quantity,
        muscle,
        joint,
        value,
    })
}

impl NodeEval<f64> {
    /// The first value of this evaluation (by [`Model::eval`], with or
    /// without Jacobians) that is not finite, in the order the model
    /// computes them: each muscle's path, state and forces, the
    /// force-velocity residuals, the joint moments and accelerations, the
    /// calcium rates, the energy rates and then (`jacobians`) the
    /// derivatives. The first one is the cause; the later ones follow from it.
    pub fn first_non_finite(&self, model: &Model, jacobians: bool) -> Option<NonFinite> {
        let lay = model.layout();
        self.first_non_finite_muscle(lay)
            .or_else(|| self.first_non_finite_residual())
            .or_else(|| self.first_non_finite_moment(lay))
            .or_else(|| self.first_non_finite_rate(lay))
            .or_else(|| {
                jacobians
                    .then(|| self.first_non_finite_derivative())
                    .flatten()
            })
    }

    /// Muscle by muscle: its path (length, moment arms, lengthening
    /// velocity), state and forces, and CE velocity.
    fn first_non_finite_muscle(&self, lay: Layout) -> Option<NonFinite> {
        let hit = non_finite;
        for (k, ms) in self.muscles.iter().enumerate() {
            let m = Some(k);
            let found = hit(Quantity::Length, m, None, ms.path.length)
                .or_else(|| {
                    (0..lay.joints)
                        .find_map(|j| hit(Quantity::MomentArm, m, Some(j), ms.path.moment_arm(j)))
                })
                .or_else(|| hit(Quantity::LengthVelocity, m, None, ms.length_velocity))
                .or_else(|| hit(Quantity::ActiveState, m, None, ms.active_state))
                .or_else(|| hit(Quantity::LengthTension, m, None, ms.length_tension))
                .or_else(|| hit(Quantity::IsometricForce, m, None, ms.isometric_force))
                .or_else(|| hit(Quantity::TendonForce, m, None, ms.tendon_force))
                .or_else(|| hit(Quantity::ParallelForce, m, None, ms.parallel_force))
                .or_else(|| hit(Quantity::DamperForce, m, None, ms.damper_force))
                .or_else(|| hit(Quantity::Force, m, None, ms.force))
                .or_else(|| hit(Quantity::CeVelocity, m, None, ms.ce_velocity));
            if found.is_some() {
                return found;
            }
        }
        None
    }

    /// The force-velocity residuals (implicit CE dynamics).
    fn first_non_finite_residual(&self) -> Option<NonFinite> {
        self.path
            .iter()
            .enumerate()
            .find_map(|(k, v)| non_finite(Quantity::ForceVelocityResidual, Some(k), None, *v))
    }

    /// Joint by joint: the muscle, passive and damping moments.
    fn first_non_finite_moment(&self, lay: Layout) -> Option<NonFinite> {
        (0..lay.joints).find_map(|j| {
            let at = |q, v| non_finite(q, None, Some(j), v);
            at(Quantity::MuscleMoment, self.muscle_moment[j])
                .or_else(|| at(Quantity::PassiveMoment, self.passive_moment[j]))
                .or_else(|| at(Quantity::DampingMoment, self.damping_moment[j]))
        })
    }

    /// The rates: angular accelerations, calcium rates, each muscle's and
    /// the total energy rate, then any other value of the state rate f.
    fn first_non_finite_rate(&self, lay: Layout) -> Option<NonFinite> {
        let hit = non_finite;
        for j in 0..lay.joints {
            if let Some(f) = hit(
                Quantity::AngularAcceleration,
                None,
                Some(j),
                self.f[lay.velocity(j)],
            ) {
                return Some(f);
            }
        }
        for k in 0..lay.muscles {
            if let Some(f) = hit(Quantity::CalciumRate, Some(k), None, self.f[lay.calcium(k)]) {
                return Some(f);
            }
        }
        for (k, e) in self.energy_terms.iter().enumerate() {
            if let Some(f) = hit(Quantity::EnergyRate, Some(k), None, e.total()) {
                return Some(f);
            }
        }
        if let Some(f) = hit(Quantity::TotalEnergyRate, None, None, self.energy) {
            return Some(f);
        }
        // Any other value of f (the angle rates are the velocities, the CE
        // length rates the CE velocities: both checked above).
        if let Some(v) = self.f.iter().find(|v| !v.is_finite()) {
            return hit(Quantity::StateRate, None, None, *v);
        }
        None
    }

    /// The derivatives: the Jacobian of f, of the residuals, the energy
    /// rate's gradient.
    fn first_non_finite_derivative(&self) -> Option<NonFinite> {
        for (q, vals) in [
            (Quantity::Jacobian, &self.jac),
            (Quantity::PathJacobian, &self.path_jac),
            (Quantity::EnergyGradient, &self.energy_grad),
        ] {
            if let Some(v) = vals.iter().find(|v| !v.is_finite()) {
                return non_finite(q, None, None, *v);
            }
        }
        None
    }
}
