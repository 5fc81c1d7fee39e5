//! The general route of [`Linkage::terms`]: joints that translate with
//! their angle and a prescribed pelvis, by D'Alembert's principle in
//! generalized coordinates on the jets of [`crate::model::frames`].

use super::{LinkTerms, Linkage, Segment};
use crate::model::frames::{origin_terms, Kinematics, Rotated, Term, MAX_JOINTS, TILT, V2};
use crate::model::real::{c, Real};

impl Linkage {
    /// A(q), b(q, q', t) and their derivatives for a linkage with
    /// translating joints or a prescribed pelvis, by D'Alembert's principle
    /// in generalized coordinates. With xi = (alpha, q) (alpha the
    /// prescribed tilt), p_i the centre of mass of segment i relative to
    /// the hip, J_i = dp_i/dxi, H_i and K_i its second and third
    /// derivatives ([`crate::model::frames`]) and phi_i = alpha + q_0 + ... + q_i:
    ///
    /// ```text
    ///     A_mk = sum_i m_i J_im.J_ik + I_i [m <= i][k <= i]
    ///     b_m  = sum_i m_i J_im.a_i + I_i [m <= i] alpha''
    ///     a_i  = R (H'' + (0, g)) + J_i,alpha alpha'' + sum_ef H_i,ef xi'_e xi'_f
    /// ```
    ///
    /// R turns the ground frame into the frame of `kin`, whose pelvis tilt
    /// is the reference `pelvis_tilt` (lengths, dot products and the shape
    /// of the linkage do not depend on it).
    pub fn general_terms<T: Real>(
        &self,
        kin: &Kinematics<T>,
        qd: &[T],
        t: f64,
        out: &mut LinkTerms<T>,
    ) {
        let n = self.num_joints();
        let ne = n + 1;
        let zero = c::<T>(0.0);
        let pelvis = self.pelvis_at(t);
        let [alpha, alpha_d, alpha_dd] = pelvis.tilt;
        // The external acceleration H'' + (0, g), turned into kin's frame.
        let delta = self.pelvis_tilt - alpha;
        let (sd, cd) = delta.sin_cos();
        let g = [pelvis.hip[2][0], pelvis.hip[2][1] + self.gravity];
        let a_ext: V2<T> = [c(cd * g[0] - sd * g[1]), c(sd * g[0] + cd * g[1])];
        // xi' in the extended directions: 0 the tilt, 1 + m joint m.
        let mut xid = [zero; EXT];
        xid[0] = c(alpha_d);
        xid[1..=n].copy_from_slice(&qd[..n]);
        out.n = n;
        out.mass_matrix = [[zero; MAX_JOINTS]; MAX_JOINTS];
        out.bias = [zero; MAX_JOINTS];
        out.dmass_dq = [[[zero; MAX_JOINTS]; MAX_JOINTS]; MAX_JOINTS];
        out.dbias_dq = [[zero; MAX_JOINTS]; MAX_JOINTS];
        out.dbias_dqd = [[zero; MAX_JOINTS]; MAX_JOINTS];
        let mut terms = [Term::fixed(0, [zero, zero]); MAX_JOINTS + 1];
        for i in 0..n {
            let seg = &self.segments[i];
            let k = origin_terms(kin, i, &mut terms);
            terms[k] = Term::fixed(i, [c(seg.com[0]), c(seg.com[1])]);
            let mut rotated = [terms[0].rotated(kin); MAX_JOINTS + 1];
            for (r, t) in rotated.iter_mut().zip(&terms[..=k]) {
                *r = t.rotated(kin);
            }
            let d = ComDerivatives::of(&rotated[..=k], ne);
            let a = d.acceleration(a_ext, alpha_dd, &xid, n);
            add_segment(out, seg, i, n, &d, &a, alpha_dd);
        }
    }
}

/// The extended directions xi = (alpha, q) of [`Linkage::general_terms`].
const EXT: usize = MAX_JOINTS + 1;

fn dotp<T: Real>(a: V2<T>, b: V2<T>) -> T {
    a[0] * b[0] + a[1] * b[1]
}

/// A segment's centre of mass p_i: J_i, H_i and K_i, its first, second
/// and third derivatives in the extended directions (0 the tilt, 1 + m
/// joint m).
struct ComDerivatives<T> {
    jac: [V2<T>; EXT],
    hes: [[V2<T>; EXT]; EXT],
    third: [[[V2<T>; EXT]; EXT]; EXT],
}

/// a_i and its derivatives in q (`dacc`) and in q' (`dacc_d`).
struct ComAcceleration<T> {
    acc: V2<T>,
    dacc: [V2<T>; MAX_JOINTS],
    dacc_d: [V2<T>; MAX_JOINTS],
}

impl<T: Real> ComDerivatives<T> {
    /// The derivatives of the point whose rotated terms are `ts`, in the
    /// first `ne` extended directions.
    fn of(ts: &[Rotated<T>], ne: usize) -> Self {
        let zero = c::<T>(0.0);
        let dir = |e: usize| if e == 0 { TILT } else { e - 1 };
        let sum = |idx: &[usize]| -> V2<T> {
            let mut a = [zero, zero];
            for tm in ts {
                let v = tm.derivative(idx);
                a[0] += v[0];
                a[1] += v[1];
            }
            a
        };
        let mut jac = [[zero; 2]; EXT];
        let mut hes = [[[zero; 2]; EXT]; EXT];
        let mut third = [[[[zero; 2]; EXT]; EXT]; EXT];
        for e in 0..ne {
            jac[e] = sum(&[dir(e)]);
            for f in 0..=e {
                let v = sum(&[dir(e), dir(f)]);
                hes[e][f] = v;
                hes[f][e] = v;
                for h in 0..=f {
                    let v = sum(&[dir(e), dir(f), dir(h)]);
                    for (a, b, cc) in [
                        (e, f, h),
                        (e, h, f),
                        (f, e, h),
                        (f, h, e),
                        (h, e, f),
                        (h, f, e),
                    ] {
                        third[a][b][cc] = v;
                    }
                }
            }
        }
        ComDerivatives { jac, hes, third }
    }

    /// a_i = a_ext + J_i,alpha alpha'' + sum_ef H_i,ef xi'_e xi'_f and its
    /// derivatives in q_c and q'_c (`n` joints).
    fn acceleration(
        &self,
        a_ext: V2<T>,
        alpha_dd: f64,
        xid: &[T; EXT],
        n: usize,
    ) -> ComAcceleration<T> {
        let zero = c::<T>(0.0);
        let ne = n + 1;
        let (jac, hes, third) = (&self.jac, &self.hes, &self.third);
        let mut acc = [
            a_ext[0] + jac[0][0] * alpha_dd,
            a_ext[1] + jac[0][1] * alpha_dd,
        ];
        let mut dacc = [[zero; 2]; MAX_JOINTS];
        let mut dacc_d = [[zero; 2]; MAX_JOINTS];
        for e in 0..ne {
            for f in 0..ne {
                let w = xid[e] * xid[f];
                acc[0] += hes[e][f][0] * w;
                acc[1] += hes[e][f][1] * w;
                for cc in 0..n {
                    dacc[cc][0] += third[e][f][cc + 1][0] * w;
                    dacc[cc][1] += third[e][f][cc + 1][1] * w;
                }
            }
        }
        for cc in 0..n {
            dacc[cc][0] += hes[0][cc + 1][0] * alpha_dd;
            dacc[cc][1] += hes[0][cc + 1][1] * alpha_dd;
            for e in 0..ne {
                dacc_d[cc][0] += hes[cc + 1][e][0] * xid[e] * 2.0;
                dacc_d[cc][1] += hes[cc + 1][e][1] * xid[e] * 2.0;
            }
        }
        ComAcceleration { acc, dacc, dacc_d }
    }
}

/// Segment i's part of A, b and their derivatives (`n` joints).
fn add_segment<T: Real>(
    out: &mut LinkTerms<T>,
    seg: &Segment,
    i: usize,
    n: usize,
    d: &ComDerivatives<T>,
    a: &ComAcceleration<T>,
    alpha_dd: f64,
) {
    let (jac, hes) = (&d.jac, &d.hes);
    let mi = seg.mass;
    for m in 0..n {
        let jm = jac[m + 1];
        let rot = if m <= i { seg.inertia } else { 0.0 };
        for kk in 0..n {
            let rk = if kk <= i { rot } else { 0.0 };
            out.mass_matrix[m][kk] += dotp(jm, jac[kk + 1]) * mi + rk;
            for cc in 0..n {
                out.dmass_dq[cc][m][kk] +=
                    (dotp(hes[m + 1][cc + 1], jac[kk + 1]) + dotp(jm, hes[kk + 1][cc + 1])) * mi;
            }
        }
        out.bias[m] += dotp(jm, a.acc) * mi + rot * alpha_dd;
        for cc in 0..n {
            out.dbias_dq[cc][m] += (dotp(hes[m + 1][cc + 1], a.acc) + dotp(jm, a.dacc[cc])) * mi;
            out.dbias_dqd[cc][m] += dotp(jm, a.dacc_d[cc]) * mi;
        }
    }
}
