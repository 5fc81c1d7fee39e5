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
use super::linkage::{cholesky, cholesky_solve, Linkage, MAX_JOINTS};
use super::muscle::{ce_velocity, isometric_force, length_tension, active_state, parallel_force, tendon_force, MuscleParams, Smoothing};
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
    pub length_tension: T,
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
    // scratch for the link Jacobian
    dtau_dq: [[T; MAX_JOINTS]; MAX_JOINTS],
    dtau_dw: [[T; MAX_JOINTS]; MAX_JOINTS],
}

impl<T: Real> NodeEval<T> {
    pub fn new(model: &Model) -> Self {
        let lay = model.layout();
        let zero = c::<T>(0.0);
        let ms = MuscleState {
            path: PathState { length: zero, dlength: [zero; MAX_JOINTS], d2length: [[zero; MAX_JOINTS]; MAX_JOINTS] },
            length_velocity: zero,
            dlength_velocity_dq: [zero; MAX_JOINTS],
            active_state: zero,
            length_tension: zero,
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
        };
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
            dtau_dq: [[zero; MAX_JOINTS]; MAX_JOINTS],
            dtau_dw: [[zero; MAX_JOINTS]; MAX_JOINTS],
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

    /// One muscle's quantities at a configuration.
    pub fn muscle_state<T: Real>(
        &self,
        k: usize,
        kin: &super::linkage::Kinematics<T>,
        qd: &[T],
        calcium: T,
        ce: T,
    ) -> MuscleState<T> {
        let n = self.linkage.num_joints();
        let mus = &self.muscles[k];
        let m = &mus.params;
        let sm = &self.smoothing;
        let path = mus.path.evaluate(kin);
        let lv = path.velocity(qd, n);
        let zero = c::<T>(0.0);
        let mut dlv = [zero; MAX_JOINTS];
        for j in 0..n {
            for l in 0..n {
                dlv[j] += path.d2length[l][j] * qd[l];
            }
        }
        let (q, _) = active_state(m, calcium);
        let (kk, _) = length_tension(m, ce);
        let (fi, fi_g, fi_e) = isometric_force(m, calcium, ce);
        let (fse, fse_l, fse_e) = tendon_force(m, sm, path.length, ce);
        let (fpe, fpe_l) = parallel_force(m, sm, path.length);
        let fde = lv * m.damping;
        let rho = fse / fi;
        let (v, dv) = ce_velocity(m, sm, rho);
        MuscleState {
            path,
            length_velocity: lv,
            dlength_velocity_dq: dlv,
            active_state: q,
            length_tension: kk,
            isometric_force: fi,
            disometric_dg: fi_g,
            disometric_de: fi_e,
            tendon_force: fse,
            dtendon_dl: fse_l,
            dtendon_de: fse_e,
            parallel_force: fpe,
            dparallel_dl: fpe_l,
            damper_force: fde,
            force: fse + fpe + fde,
            ce_velocity: v,
            dcev_dl: dv * fse_l / fi,
            dcev_dg: -(dv * rho * fi_g / fi),
            dcev_de: dv * (fse_e - rho * fi_e) / fi,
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
        let zero = c::<T>(0.0);
        let q = &x[0..n];
        let qd = &x[n..2 * n];
        let kin = self.linkage.kinematics(q);
        // Muscles.
        for k in 0..lay.muscles {
            out.muscles[k] = self.muscle_state(k, &kin, qd, x[lay.calcium(k)], x[lay.ce_length(k)]);
        }
        if lay.implicit {
            // The CE velocity is given; the force-velocity relation becomes
            // the residual (F_SE - F_I rho(v)) / P.
            let mut p = 0;
            for k in 0..lay.muscles {
                let m = &self.muscles[k].params;
                let v = u[lay.muscles + k];
                let (rho, drho) = super::muscle::force_velocity_ratio(m, &self.smoothing, v);
                let ms = &mut out.muscles[k];
                ms.ce_velocity = v;
                ms.dcev_dl = zero;
                ms.dcev_dg = zero;
                ms.dcev_de = zero;
                let ip = 1.0 / m.max_isometric_force;
                out.path[k] = (ms.tendon_force - ms.isometric_force * rho) * ip;
                if jacobian {
                    for j in 0..n {
                        if self.muscles[k].path.crosses(j) {
                            out.path_jac[p] = ms.dtendon_dl * ms.path.dlength[j] * ip;
                            p += 1;
                        }
                    }
                    out.path_jac[p] = -(ms.disometric_dg * rho) * ip;
                    out.path_jac[p + 1] = (ms.dtendon_de - ms.disometric_de * rho) * ip;
                    out.path_jac[p + 2] = -(ms.isometric_force * drho) * ip;
                    p += 3;
                }
            }
        }
        // Joint moments tau and their derivatives.
        let mut tau = [zero; MAX_JOINTS];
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
            tau[l] = mm + mp + md;
            if jacobian {
                for j in 0..n {
                    let mut dq = if j == l { dmp } else { zero };
                    let mut dw = if j == l { c(-pj.damping) } else { zero };
                    for (k, ms) in out.muscles.iter().enumerate() {
                        let dm = self.muscles[k].params.damping;
                        let df_dq = (ms.dtendon_dl + ms.dparallel_dl) * ms.path.dlength[j]
                            + ms.dlength_velocity_dq[j] * dm;
                        dq += ms.path.moment_arm(l) * df_dq - ms.path.d2length[l][j] * ms.force;
                        dw += ms.path.moment_arm(l) * ms.path.dlength[j] * dm;
                    }
                    out.dtau_dq[l][j] = dq;
                    out.dtau_dw[l][j] = dw;
                }
            }
        }
        // Forward dynamics.
        let terms = self.linkage.terms(&kin, qd, t);
        let chol = cholesky(&terms.mass_matrix, n).ok_or(EvalError::MassMatrix)?;
        let mut qdd = [zero; MAX_JOINTS];
        for l in 0..n {
            qdd[l] = tau[l] - terms.bias[l];
        }
        cholesky_solve(&chol, n, &mut qdd);
        for j in 0..n {
            out.f[lay.angle(j)] = qd[j];
            out.f[lay.velocity(j)] = qdd[j];
        }
        for k in 0..lay.muscles {
            let m = &self.muscles[k].params;
            out.f[lay.calcium(k)] = (u[k] - x[lay.calcium(k)]) * m.excitation_rate;
            out.f[lay.ce_length(k)] = out.muscles[k].ce_velocity;
        }
        // Energy.
        out.energy = zero;
        for k in 0..lay.muscles {
            let ms = &out.muscles[k];
            let e = energy_terms(
                &self.muscles[k].params,
                u[k],
                ms.active_state,
                ms.length_tension,
                ms.isometric_force,
                ms.tendon_force,
                ms.ce_velocity,
                ms.length_velocity,
                self.lengthening,
            );
            out.energy += e.total();
            out.energy_terms[k] = e;
        }
        if !jacobian {
            return Ok(());
        }
        // Jacobian of q'' : columns q_j, omega_j, eps_k.
        // d qdd / d z = A^-1 (dtau/dz - db/dz - dA/dz qdd)
        let mut col_q = [[zero; MAX_JOINTS]; MAX_JOINTS]; // [j][row]
        let mut col_w = [[zero; MAX_JOINTS]; MAX_JOINTS];
        for j in 0..n {
            let mut rq = [zero; MAX_JOINTS];
            let mut rw = [zero; MAX_JOINTS];
            for r in 0..n {
                let mut aq = zero;
                for s in 0..n {
                    aq += terms.dmass_dq[j][r][s] * qdd[s];
                }
                rq[r] = out.dtau_dq[r][j] - terms.dbias_dq[j][r] - aq;
                rw[r] = out.dtau_dw[r][j] - terms.dbias_dqd[j][r];
            }
            cholesky_solve(&chol, n, &mut rq);
            cholesky_solve(&chol, n, &mut rw);
            col_q[j] = rq;
            col_w[j] = rw;
        }
        let mut p = 0;
        for _ in 0..n {
            out.jac[p] = c(1.0);
            p += 1;
        }
        // Rows of omega': q columns, omega columns, then one eps column per muscle.
        let stride = 2 * n + lay.muscles;
        for r in 0..n {
            for j in 0..n {
                out.jac[p + r * stride + j] = col_q[j][r];
                out.jac[p + r * stride + n + j] = col_w[j][r];
            }
        }
        for k in 0..lay.muscles {
            let ms = &out.muscles[k];
            let mut col = [zero; MAX_JOINTS];
            for l in 0..n {
                col[l] = ms.path.moment_arm(l) * ms.dtendon_de;
            }
            cholesky_solve(&chol, n, &mut col);
            for r in 0..n {
                out.jac[p + r * stride + 2 * n + k] = col[r];
            }
        }
        p += n * stride;
        for k in 0..lay.muscles {
            let b9 = self.muscles[k].params.excitation_rate;
            out.jac[p] = c(-b9);
            out.jac[p + 1] = c(b9);
            p += 2;
        }
        for k in 0..lay.muscles {
            if lay.implicit {
                out.jac[p] = c(1.0);
                p += 1;
                continue;
            }
            let ms = &out.muscles[k];
            for j in 0..n {
                if self.muscles[k].path.crosses(j) {
                    out.jac[p] = ms.dcev_dl * ms.path.dlength[j];
                    p += 1;
                }
            }
            out.jac[p] = ms.dcev_dg;
            out.jac[p + 1] = ms.dcev_de;
            p += 2;
        }
        debug_assert_eq!(p, out.jac.len());
        // Energy gradient.
        for v in out.energy_grad.iter_mut() {
            *v = zero;
        }
        for k in 0..lay.muscles {
            let m = &self.muscles[k].params;
            let ms = &out.muscles[k];
            let b5 = m.optimal_ce_length;
            let (_, dq) = active_state(m, x[lay.calcium(k)]);
            let (_, dk) = length_tension(m, x[lay.ce_length(k)]);
            let wm_fm = m.mass * m.maintenance_heat_rate;
            // S + W = -b5 eps' G, G = b13 F_I + F_SE.
            let g = ms.isometric_force * m.hill_a + ms.tendon_force;
            let g_l = ms.dtendon_dl;
            let g_g = ms.disometric_dg * m.hill_a;
            let g_e = ms.disometric_de * m.hill_a + ms.dtendon_de;
            let ns = out.energy_terms[k].net_slope; // d(net)/d(S+W)
            let d_l = -(ms.dcev_dl * g + ms.ce_velocity * g_l) * b5 * ns; // d(S+W)/dL
            for j in 0..n {
                out.energy_grad[lay.angle(j)] += d_l * ms.path.dlength[j]
                    + ms.length_velocity * ms.dlength_velocity_dq[j] * (2.0 * m.damping);
                out.energy_grad[lay.velocity(j)] +=
                    ms.length_velocity * ms.path.dlength[j] * (2.0 * m.damping);
            }
            out.energy_grad[lay.calcium(k)] +=
                ms.length_tension * dq * wm_fm - (ms.dcev_dg * g + ms.ce_velocity * g_g) * b5 * ns;
            out.energy_grad[lay.ce_length(k)] +=
                dk * ms.active_state * wm_fm - (ms.dcev_de * g + ms.ce_velocity * g_e) * b5 * ns;
            out.energy_grad[lay.stimulation(k)] += c::<T>(m.mass * m.activation_heat_rate);
            if lay.implicit {
                out.energy_grad[lay.ce_velocity(k)] += -(g * b5 * ns);
            }
        }
        Ok(())
    }

    /// Inverse dynamics (32): joint moments that produce accelerations `qdd`
    /// at angles `q`, velocities `qd`, time `t`: tau = A q'' + b.
    pub fn inverse_dynamics(&self, q: &[f64], qd: &[f64], qdd: &[f64], t: f64) -> [f64; MAX_JOINTS] {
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

/// Exact second derivatives of `sum_r mu_r f_r + sigma E` in z, by running
/// the hand-derived Jacobian on dual numbers, one pass per nonlinear
/// variable. Holds its scratch so no allocation happens per call.
pub struct HessianEvaluator {
    dual: NodeEval<Dual64>,
    xd: Vec<Dual64>,
    ud: Vec<Dual64>,
    jac_structure: Vec<(usize, usize)>,
    path_structure: Vec<(usize, usize)>,
    directions: Vec<usize>,
    /// For each direction index: (z row, Hessian value index) of its column.
    column_entries: Vec<Vec<(usize, usize)>>,
    column: Vec<f64>,
    pub structure: Vec<(usize, usize)>,
}

impl HessianEvaluator {
    pub fn new(model: &Model) -> Self {
        let lay = model.layout();
        let structure = model.hessian_structure();
        let directions = model.nonlinear_variables();
        let column_entries = directions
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
        HessianEvaluator {
            dual: NodeEval::new(model),
            xd: vec![Dual64::from(0.0); lay.num_states()],
            ud: vec![Dual64::from(0.0); lay.num_controls()],
            jac_structure: model.jacobian_structure(),
            path_structure: model.path_jacobian_structure(),
            directions,
            column_entries,
            column: vec![0.0; lay.num_z()],
            structure,
        }
    }

    /// Adds the lower-triangle Hessian of `sum_r mu[r] f_r + sum_k nu[k] c_k
    /// + sigma E` at (x, u, t) into `values` (in the order of `structure`);
    /// c are the implicit form's force-velocity residuals (`nu` empty for
    /// the explicit form).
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
        for (d, v) in self.xd.iter_mut().zip(x) {
            *d = Dual64::from(*v);
        }
        for (d, v) in self.ud.iter_mut().zip(u) {
            *d = Dual64::from(*v);
        }
        let nx = x.len();
        for (di, &dir) in self.directions.iter().enumerate() {
            if dir < nx {
                self.xd[dir].eps = 1.0;
            } else {
                self.ud[dir - nx].eps = 1.0;
            }
            model.eval(&self.xd, &self.ud, t, true, &mut self.dual)?;
            if dir < nx {
                self.xd[dir].eps = 0.0;
            } else {
                self.ud[dir - nx].eps = 0.0;
            }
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
