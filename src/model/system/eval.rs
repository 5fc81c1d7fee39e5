//! The state equations f, the energy rate E and their Jacobians at one
//! instant; the partial re-evaluations the Hessian uses; inverse dynamics.

use super::super::energy::{energy_terms, EnergyTerms};
use super::super::frames::MAX_JOINTS;
use super::super::linkage::{cholesky, cholesky_solve};
use super::super::real::{c, Real};
use super::state::{set_muscle_force, JacobianLayout};
use super::{CeDynamics, EvalError, Model, MuscleState, NodeEval};

impl Model {
    /// Joint moments tau (15)-(17) from the muscle states in `out` and, with
    /// `jacobian`, dtau/dq and dtau/domega.
    fn joint_moments<T: Real>(&self, q: &[T], qd: &[T], jacobian: bool, out: &mut NodeEval<T>) {
        let n = self.linkage.num_joints();
        let zero = c::<T>(0.0);
        for l in 0..n {
            let pj = &self.joints[l];
            let (mp, dmp) = pj.elastic_moment(q[l]);
            let md = pj.damping_moment(self.damping_velocity.of(qd, l));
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
                let slope = self.damping_velocity.slope(l, j);
                let mut dw = if slope != 0.0 {
                    c(-self.joints[l].damping * slope)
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

    /// Partial re-evaluation for derivatives along muscle k's own
    /// variables only (g_k, eps_k and, in the implicit form, v_k: the caller
    /// seeds any of them, one pass for all): `base` holds an evaluation at
    /// the same point; recomputes from it muscle k's state, and writes into
    /// `out` muscle k's rows of the Jacobians (g'_k, eps'_k, its path
    /// residual), the eps_k column of the omega' rows (with the mass matrix
    /// factor of `base`) and, in `energy_grad`, muscle k's share of dE/dz
    /// only. Nothing else in `out` (not even muscle k's state) is meaningful
    /// afterwards.
    pub fn eval_muscle_directions<T: Real>(
        &self,
        base: &NodeEval<T>,
        k: usize,
        x: &[T],
        u: &[T],
        out: &mut NodeEval<T>,
    ) {
        let lay = self.layout();
        let mut ms = base.muscles[k];
        self.set_muscle_activation(k, &mut ms, x[lay.calcium(k)]);
        self.set_muscle_ce_length(k, &mut ms, x[lay.ce_length(k)]);
        set_muscle_force(&mut ms);
        self.set_muscle_contraction(k, &mut ms);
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
