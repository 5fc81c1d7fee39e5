//! The planar linkage: pelvis of constant orientation whose hip centre moves
//! on a prescribed path (18), and up to three hinged segments (thigh, shank,
//! foot). Equations of motion by D'Alembert's principle,
//!
//! ```text
//!     A(q) q'' + b(q, q', t) = tau                                   (31)-(32)
//! ```
//!
//! with q the joint angles (hip, knee, ankle), tau the joint moments, A the
//! mass matrix and b the velocity, gravity and hip-acceleration terms. The
//! same A and b give forward dynamics (q'' from tau) and inverse dynamics
//! (tau from q''), and come with their derivatives in q and q'.
//!
//! Derivation (absolute segment angles phi_j = tilt + q_0 + ... + q_j, so
//! q = S^-1 (phi - tilt) with S lower-triangular ones): the centre of mass of
//! segment i is p_i = H(t) + sum_{j<i} e_ij + e_ii, with e_ij = R(phi_j) d_j
//! (d_j the distal joint in segment j's frame) and e_ii = R(phi_i) c_i. With
//! (J a).b = a x b,
//!
//! ```text
//!     M_kl = sum_{i>=max(k,l)} m_i e_ik.e_il + delta_kl I_k
//!     h_k  = sum_{i>=k} m_i [ -sum_{j<=i} (e_ik x e_ij) phi_j'^2 + e_ik x (0, g + y_H'') ]
//!     A = S' M S,  b = S' h.
//! ```

use super::frames::{Kinematics, MAX_JOINTS, V2};
use super::function::Curve;
use super::real::{c, Real};

mod general;

#[inline(always)]
fn cross<T: Real>(a: V2<T>, b: V2<T>) -> T {
    a[0] * b[1] - a[1] * b[0]
}
#[inline(always)]
fn dot<T: Real>(a: V2<T>, b: V2<T>) -> T {
    a[0] * b[0] + a[1] * b[1]
}

/// One rigid segment, in its own frame (x anterior, y superior when the
/// joint angles and tilt are zero); origin at its proximal joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub mass: f64,
    /// Centre of mass, m.
    pub com: [f64; 2],
    /// Moment of inertia about the centre of mass (sagittal axis), kg m^2.
    pub inertia: f64,
    /// Position of the distal joint, m (unused for the last segment).
    pub distal_joint: [f64; 2],
}

/// Prescribed hip-centre path (18): constant forward speed (no inertial
/// load) and y(t) = h sin(4 pi f t + b).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HipPath {
    pub amplitude: f64,
    pub stride_frequency: f64,
    pub phase: f64,
    pub forward_speed: f64,
}

impl HipPath {
    /// Angular frequency of the vertical motion, 4 pi f, rad/s.
    pub fn omega(&self) -> f64 {
        4.0 * std::f64::consts::PI * self.stride_frequency
    }
    /// Forward position of the hip centre, m (0 at t = 0).
    pub fn forward(&self, t: f64) -> f64 {
        self.forward_speed * t
    }
    /// Vertical position of the hip centre, m.
    pub fn height(&self, t: f64) -> f64 {
        self.amplitude * (self.omega() * t + self.phase).sin()
    }
    /// Vertical velocity, m/s.
    pub fn vertical_velocity(&self, t: f64) -> f64 {
        self.amplitude * self.omega() * (self.omega() * t + self.phase).cos()
    }
    /// Vertical acceleration, m/s^2.
    pub fn vertical_acceleration(&self, t: f64) -> f64 {
        let w = self.omega();
        -self.amplitude * w * w * (w * t + self.phase).sin()
    }
}

/// A pelvis whose motion is prescribed as functions of time (an imported
/// trial's own pelvis_tilt, pelvis_tx and pelvis_ty), instead of the
/// constant tilt and the paper's sine (18).
#[derive(Debug, Clone, PartialEq)]
pub struct PelvisMotion {
    /// Pelvis tilt alpha(t) about the lateral axis, rad.
    pub tilt: Curve,
    /// Pelvis origin in the ground frame, m.
    pub origin_x: Curve,
    pub origin_y: Curve,
    /// The hip centre in the pelvis frame, m.
    pub hip_in_pelvis: [f64; 2],
}

/// The pelvis at one instant: tilt alpha and the hip centre H, each with
/// its first and second time derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PelvisState {
    pub tilt: [f64; 3],
    pub hip: [[f64; 2]; 3],
}

impl PelvisMotion {
    /// H = O(t) + R(alpha(t)) h, H' = O' + J R h alpha', H'' = O'' + J R h alpha'' - R h alpha'^2.
    pub fn at(&self, t: f64) -> PelvisState {
        let a = self.tilt.eval(t);
        let x = self.origin_x.eval(t);
        let y = self.origin_y.eval(t);
        let (sn, cs) = a[0].sin_cos();
        let h = self.hip_in_pelvis;
        let rh = [cs * h[0] - sn * h[1], sn * h[0] + cs * h[1]];
        let jrh = [-rh[1], rh[0]];
        PelvisState {
            tilt: [a[0], a[1], a[2]],
            hip: [
                [x[0] + rh[0], y[0] + rh[1]],
                [x[1] + jrh[0] * a[1], y[1] + jrh[1] * a[1]],
                [
                    x[2] + jrh[0] * a[2] - rh[0] * a[1] * a[1],
                    y[2] + jrh[1] * a[2] - rh[1] * a[1] * a[1],
                ],
            ],
        }
    }
}

/// The linkage.
#[derive(Debug, Clone, PartialEq)]
pub struct Linkage {
    /// Moving segments, proximal first; segment j hangs on joint j.
    pub segments: Vec<Segment>,
    /// Constant pelvis orientation (rotation about the lateral axis), rad.
    /// With a prescribed `pelvis_motion` it is the reference tilt at which
    /// positions are drawn (lengths and moment arms do not depend on it).
    pub pelvis_tilt: f64,
    /// Gravitational acceleration, m/s^2 (positive, acting downwards).
    pub gravity: f64,
    pub hip: HipPath,
    /// A prescribed pelvis (tilt and hip centre as functions of time); the
    /// constant tilt and `hip` are then not used by the dynamics.
    pub pelvis_motion: Option<PelvisMotion>,
    /// Per joint j >= 1: the translation of segment j's origin (joint j's
    /// centre) in segment j-1's frame as functions of joint j's angle,
    /// added to segment j-1's `distal_joint` (OpenSim's CustomJoint knee,
    /// whose tibia slides with the knee angle). Empty or None: a pin.
    pub joint_translation: Vec<Option<[Curve; 2]>>,
}

/// A and b of (31)-(32) and their derivatives.
#[derive(Debug, Clone, Copy)]
pub struct LinkTerms<T> {
    pub n: usize,
    pub mass_matrix: [[T; MAX_JOINTS]; MAX_JOINTS],
    pub bias: [T; MAX_JOINTS],
    /// d A / d q_c, indexed [c][row][col].
    pub dmass_dq: [[[T; MAX_JOINTS]; MAX_JOINTS]; MAX_JOINTS],
    /// d b / d q_c, indexed [c][row].
    pub dbias_dq: [[T; MAX_JOINTS]; MAX_JOINTS],
    /// d b / d q'_c, indexed [c][row].
    pub dbias_dqd: [[T; MAX_JOINTS]; MAX_JOINTS],
}

impl<T: Copy> LinkTerms<T> {
    /// The same quantities converted one by one (e.g. lifted to dual numbers).
    pub fn map<U>(&self, f: impl Fn(T) -> U + Copy) -> LinkTerms<U> {
        LinkTerms {
            n: self.n,
            mass_matrix: self.mass_matrix.map(|r| r.map(f)),
            bias: self.bias.map(f),
            dmass_dq: self.dmass_dq.map(|m| m.map(|r| r.map(f))),
            dbias_dq: self.dbias_dq.map(|r| r.map(f)),
            dbias_dqd: self.dbias_dqd.map(|r| r.map(f)),
        }
    }
}

impl Linkage {
    pub fn num_joints(&self) -> usize {
        self.segments.len()
    }

    /// Segment angles and joint centres at joint angles `q`.
    pub fn kinematics<T: Real>(&self, q: &[T]) -> Kinematics<T> {
        let n = self.num_joints();
        let zero = c::<T>(0.0);
        let mut k = Kinematics {
            n,
            cos: [zero; MAX_JOINTS],
            sin: [zero; MAX_JOINTS],
            joint: [[zero; 2]; MAX_JOINTS],
            pelvis_cos: self.pelvis_tilt.cos(),
            pelvis_sin: self.pelvis_tilt.sin(),
            joint_offset: [[[zero; 2]; 4]; MAX_JOINTS],
            translates: [false; MAX_JOINTS],
            general: false,
            angle: [zero; MAX_JOINTS],
        };
        let mut phi = c::<T>(self.pelvis_tilt);
        for j in 0..n {
            k.angle[j] = q[j];
            phi += q[j];
            let (s, cs) = phi.sin_cos();
            k.sin[j] = s;
            k.cos[j] = cs;
            if j > 0 {
                let d = self.segments[j - 1].distal_joint;
                let o = k.joint[j - 1];
                if let Some(Some([tx, ty])) = self.joint_translation.get(j) {
                    let (x, y) = (tx.eval(q[j]), ty.eval(q[j]));
                    k.joint_offset[j] = [
                        [x[0] + d[0], y[0] + d[1]],
                        [x[1], y[1]],
                        [x[2], y[2]],
                        [x[3], y[3]],
                    ];
                    k.translates[j] = true;
                    k.general = true;
                    let w = k.joint_offset[j][0];
                    k.joint[j] = [
                        o[0] + k.cos[j - 1] * w[0] - k.sin[j - 1] * w[1],
                        o[1] + k.sin[j - 1] * w[0] + k.cos[j - 1] * w[1],
                    ];
                } else {
                    k.joint_offset[j][0] = [c(d[0]), c(d[1])];
                    k.joint[j] = [
                        o[0] + k.cos[j - 1] * d[0] - k.sin[j - 1] * d[1],
                        o[1] + k.sin[j - 1] * d[0] + k.cos[j - 1] * d[1],
                    ];
                }
            }
        }
        k
    }

    /// Whether the dynamics take the general route ([`Self::general_terms`]):
    /// a translating joint or a prescribed pelvis.
    pub fn is_general(&self) -> bool {
        self.pelvis_motion.is_some() || self.joint_translation.iter().any(|t| t.is_some())
    }

    /// The pelvis at time t: the prescribed motion, or the constant tilt
    /// and the hip path (18).
    pub fn pelvis_at(&self, t: f64) -> PelvisState {
        match &self.pelvis_motion {
            Some(m) => m.at(t),
            None => PelvisState {
                tilt: [self.pelvis_tilt, 0.0, 0.0],
                hip: [
                    [self.hip.forward(t), self.hip.height(t)],
                    [self.hip.forward_speed, self.hip.vertical_velocity(t)],
                    [0.0, self.hip.vertical_acceleration(t)],
                ],
            },
        }
    }

    /// The vectors e_ij (see the module comment), [i][j] for j <= i.
    fn arms<T: Real>(&self, kin: &Kinematics<T>) -> [[V2<T>; MAX_JOINTS]; MAX_JOINTS] {
        let n = self.num_joints();
        let zero = c::<T>(0.0);
        let mut e = [[[zero; 2]; MAX_JOINTS]; MAX_JOINTS];
        let rot = |j: usize, v: [f64; 2]| -> V2<T> {
            [
                kin.cos[j] * v[0] - kin.sin[j] * v[1],
                kin.sin[j] * v[0] + kin.cos[j] * v[1],
            ]
        };
        for i in 0..n {
            for j in 0..i {
                e[i][j] = rot(j, self.segments[j].distal_joint);
            }
            e[i][i] = rot(i, self.segments[i].com);
        }
        e
    }

    /// A(q), b(q, q', t) and their derivatives.
    pub fn terms<T: Real>(&self, kin: &Kinematics<T>, qd: &[T], t: f64) -> LinkTerms<T> {
        let n = self.num_joints();
        let zero = c::<T>(0.0);
        let mut out = LinkTerms {
            n,
            mass_matrix: [[zero; MAX_JOINTS]; MAX_JOINTS],
            bias: [zero; MAX_JOINTS],
            dmass_dq: [[[zero; MAX_JOINTS]; MAX_JOINTS]; MAX_JOINTS],
            dbias_dq: [[zero; MAX_JOINTS]; MAX_JOINTS],
            dbias_dqd: [[zero; MAX_JOINTS]; MAX_JOINTS],
        };
        if self.is_general() {
            self.general_terms(kin, qd, t, &mut out);
            return out;
        }
        let e = self.arms(kin);
        self.mass_terms(&e, &mut out);
        self.bias_terms(&e, qd, t, &mut out);
        out
    }

    /// Replaces b and its derivatives in `terms` by their values at joint
    /// velocities `qd` and time `t` (A, which depends on q only, is kept).
    pub fn update_bias<T: Real>(
        &self,
        kin: &Kinematics<T>,
        qd: &[T],
        t: f64,
        terms: &mut LinkTerms<T>,
    ) {
        if self.is_general() {
            self.general_terms(kin, qd, t, terms);
            return;
        }
        let e = self.arms(kin);
        self.bias_terms(&e, qd, t, terms);
    }

    /// A and dA/dq into `out`.
    fn mass_terms<T: Real>(&self, e: &[[V2<T>; MAX_JOINTS]; MAX_JOINTS], out: &mut LinkTerms<T>) {
        let n = self.num_joints();
        let zero = c::<T>(0.0);
        // Terms in absolute angles.
        let mut mm = [[zero; MAX_JOINTS]; MAX_JOINTS];
        let mut dmm = [[[zero; MAX_JOINTS]; MAX_JOINTS]; MAX_JOINTS]; // [m][k][l]
        for k in 0..n {
            mm[k][k] += self.segments[k].inertia;
            for l in 0..n {
                for i in k.max(l)..n {
                    let mi = self.segments[i].mass;
                    mm[k][l] += dot(e[i][k], e[i][l]) * mi;
                    let x = cross(e[i][k], e[i][l]) * mi;
                    // d/dphi_k of e_ik.e_il is e_ik x e_il; d/dphi_l is e_il x e_ik.
                    dmm[k][k][l] += x;
                    dmm[l][k][l] -= x;
                }
            }
        }
        // To joint coordinates: A = S' M S, d/dq_c = sum_{m>=c} d/dphi_m.
        out.mass_matrix = to_joint_matrix(&mm, n);
        // Cumulate derivatives from the distal end: D_c = sum_{m>=c} d/dphi_m.
        for cc in (0..n).rev() {
            let mut dm = to_joint_matrix(&dmm[cc], n);
            if cc + 1 < n {
                for r in 0..n {
                    for s in 0..n {
                        dm[r][s] += out.dmass_dq[cc + 1][r][s];
                    }
                }
            }
            out.dmass_dq[cc] = dm;
        }
    }

    /// b, db/dq and db/dq' into `out`.
    fn bias_terms<T: Real>(
        &self,
        e: &[[V2<T>; MAX_JOINTS]; MAX_JOINTS],
        qd: &[T],
        t: f64,
        out: &mut LinkTerms<T>,
    ) {
        let n = self.num_joints();
        let zero = c::<T>(0.0);
        // Absolute angular velocities.
        let mut phid = [zero; MAX_JOINTS];
        let mut acc = zero;
        for j in 0..n {
            acc += qd[j];
            phid[j] = acc;
        }
        let a_vec: V2<T> = [zero, c(self.gravity + self.hip.vertical_acceleration(t))];
        // Terms in absolute angles.
        let mut h = [zero; MAX_JOINTS];
        let mut dh = [[zero; MAX_JOINTS]; MAX_JOINTS]; // [m][k]
        let mut dhd = [[zero; MAX_JOINTS]; MAX_JOINTS]; // [m][k]
        for k in 0..n {
            for i in k..n {
                let mi = self.segments[i].mass;
                for j in 0..=i {
                    let w2 = phid[j] * phid[j];
                    h[k] -= cross(e[i][k], e[i][j]) * w2 * mi;
                    let dd = dot(e[i][k], e[i][j]) * w2 * mi;
                    // d(e_ik x e_ij)/dphi_m = (delta_jm - delta_km) e_ik.e_ij
                    dh[j][k] -= dd;
                    dh[k][k] += dd;
                    dhd[j][k] -= cross(e[i][k], e[i][j]) * phid[j] * (2.0 * mi);
                }
                h[k] += cross(e[i][k], a_vec) * mi;
                dh[k][k] -= dot(e[i][k], a_vec) * mi;
            }
        }
        // To joint coordinates: b = S' h, d/dq_c = sum_{m>=c} d/dphi_m.
        out.bias = to_joint_vector(&h, n);
        // Cumulate derivatives from the distal end: D_c = sum_{m>=c} d/dphi_m.
        for cc in (0..n).rev() {
            let mut db = to_joint_vector(&dh[cc], n);
            let mut dbd = to_joint_vector(&dhd[cc], n);
            if cc + 1 < n {
                for r in 0..n {
                    db[r] += out.dbias_dq[cc + 1][r];
                    dbd[r] += out.dbias_dqd[cc + 1][r];
                }
            }
            out.dbias_dq[cc] = db;
            out.dbias_dqd[cc] = dbd;
        }
    }

    /// Mechanical energy (kinetic plus gravitational, hip fixed at the origin), J.
    pub fn mechanical_energy(&self, q: &[f64], qd: &[f64]) -> f64 {
        let n = self.num_joints();
        let kin = self.kinematics(q);
        let terms = self.terms(&kin, qd, 0.0);
        let mut ke = 0.0;
        for r in 0..n {
            for s in 0..n {
                ke += 0.5 * qd[r] * terms.mass_matrix[r][s] * qd[s];
            }
        }
        let e = self.arms(&kin);
        let mut pe = 0.0;
        for i in 0..n {
            let y: f64 = (0..=i).map(|j| e[i][j][1]).sum();
            pe += self.segments[i].mass * self.gravity * y;
        }
        ke + pe
    }
}

/// S' X S for a matrix in absolute angles (S lower-triangular ones).
fn to_joint_matrix<T: Real>(
    src: &[[T; MAX_JOINTS]; MAX_JOINTS],
    n: usize,
) -> [[T; MAX_JOINTS]; MAX_JOINTS] {
    let zero = c::<T>(0.0);
    let mut a = [[zero; MAX_JOINTS]; MAX_JOINTS];
    for r in 0..n {
        for cc in 0..n {
            let mut s = zero;
            for k in r..n {
                for l in cc..n {
                    s += src[k][l];
                }
            }
            a[r][cc] = s;
        }
    }
    a
}

/// S' x for a vector in absolute angles.
fn to_joint_vector<T: Real>(src: &[T; MAX_JOINTS], n: usize) -> [T; MAX_JOINTS] {
    let mut a = [c::<T>(0.0); MAX_JOINTS];
    for r in 0..n {
        for k in r..n {
            a[r] += src[k];
        }
    }
    a
}

/// Cholesky factor (lower) of a symmetric positive definite n x n matrix,
/// n <= 3, or None if it is not positive definite.
pub fn cholesky<T: Real>(
    a: &[[T; MAX_JOINTS]; MAX_JOINTS],
    n: usize,
) -> Option<[[T; MAX_JOINTS]; MAX_JOINTS]> {
    let zero = c::<T>(0.0);
    let mut l = [[zero; MAX_JOINTS]; MAX_JOINTS];
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                if s.re() <= 0.0 {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    Some(l)
}

/// Solves L L' x = b in place.
pub fn cholesky_solve<T: Real>(
    l: &[[T; MAX_JOINTS]; MAX_JOINTS],
    n: usize,
    b: &mut [T; MAX_JOINTS],
) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * b[k];
        }
        b[i] = s / l[i][i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k][i] * b[k];
        }
        b[i] = s / l[i][i];
    }
}
