//! One muscle's quantities at an instant, piece by piece, so the partial
//! passes of the Hessian recompute only the pieces a direction changes.

use super::super::frames::{Kinematics, MAX_JOINTS};
use super::super::geometry::PathState;
use super::super::muscle::{
    active_state, ce_velocity, force_velocity_ratio, isometric_force_of, length_tension,
    parallel_force, tendon_force,
};
use super::super::real::{c, Real};
use super::state::set_muscle_force;
use super::{CeDynamics, Model, MuscleState};

impl Model {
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
    pub(super) fn set_muscle_activation<T: Real>(
        &self,
        k: usize,
        ms: &mut MuscleState<T>,
        calcium: T,
    ) {
        (ms.active_state, ms.dactive_dg) = active_state(&self.muscles[k].params, calcium);
    }

    /// The parts of a muscle's state that depend on its CE length eps (and
    /// on L): k(eps), dk/deps and the SE force F_SE with its derivatives.
    /// ([`set_muscle_force`] and [`Model::set_muscle_contraction`] complete
    /// F_M, F_I and eps'.)
    pub(super) fn set_muscle_ce_length<T: Real>(&self, k: usize, ms: &mut MuscleState<T>, ce: T) {
        let m = &self.muscles[k].params;
        (ms.length_tension, ms.dlength_tension_de) = length_tension(m, ce);
        (ms.tendon_force, ms.dtendon_dl, ms.dtendon_de) =
            tendon_force(m, &self.smoothing, ms.path.length, ce);
    }

    /// The parts of a muscle's state that depend on the joint velocities:
    /// L', dL'/dq and the damper force F_DE = c L'. ([`set_muscle_force`]
    /// completes F_M.)
    pub(super) fn set_muscle_motion<T: Real>(&self, k: usize, ms: &mut MuscleState<T>, qd: &[T]) {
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
    pub(super) fn set_muscle_contraction<T: Real>(&self, k: usize, ms: &mut MuscleState<T>) {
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
    pub(super) fn implicit_ce<T: Real>(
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
}
