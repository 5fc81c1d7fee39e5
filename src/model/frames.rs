//! Vectors carried by the linkage's segments and their derivatives in the
//! joint angles (and the pelvis tilt), to third order, for linkages whose
//! joints translate with their angle (OpenSim's `CustomJoint` knee) and for
//! path points that move along functions of a joint angle (OpenSim's
//! `MovingPathPoint`).
//!
//! A term is v = R(phi_s) w(q_k): phi_s = tilt + q_0 + ... + q_s is the
//! absolute angle of moving segment s, and w is a vector in that segment's
//! frame, constant or a function of one joint angle q_k. A derivative d/dq_m
//! acts on a term as a_m J + b_m D, with J the rotation by +90 deg
//! (dR/dphi = J R), a_m = [m <= s] (always 1 for the tilt), D the
//! derivative of w and b_m = [m == k]. J and D commute, so a derivative of
//! any order is the sum, over which factors take D, of J^(#J) R w^(#D).
//! A position in the linkage is a sum of such terms: the hip-to-joint
//! vectors of the segments above it, then its own vector.
//!
//! [`Kinematics`] (one configuration's angles and joint centres, which the
//! linkage computes and the paths read) lives here, below both.

use super::real::{c, Real};

/// Most joints the linkage has (hip, knee, ankle).
pub const MAX_JOINTS: usize = 3;

/// 2-vector.
pub type V2<T> = [T; 2];

/// Positions and orientations at one configuration, relative to the hip
/// centre, in the ground frame.
#[derive(Debug, Clone, Copy)]
pub struct Kinematics<T> {
    pub n: usize,
    /// cos and sin of the absolute angle of each moving segment.
    pub cos: [T; MAX_JOINTS],
    pub sin: [T; MAX_JOINTS],
    /// Joint centres (hip = origin), m.
    pub joint: [V2<T>; MAX_JOINTS],
    pub pelvis_cos: f64,
    pub pelvis_sin: f64,
    /// For segment j >= 1: the vector from joint j-1 to joint j in segment
    /// j-1's frame and its first three derivatives in q_j (nonzero only
    /// where the joint translates).
    pub joint_offset: [[V2<T>; 4]; MAX_JOINTS],
    /// Whether joint j translates with its angle.
    pub translates: [bool; MAX_JOINTS],
    /// Whether any joint translates (paths then use this module's terms).
    pub general: bool,
    /// The joint angles, rad.
    pub angle: [T; MAX_JOINTS],
}

impl<T: Real> Kinematics<T> {
    /// A point fixed in a segment frame, in the ground frame relative to
    /// the hip. `segment` 0 is the pelvis (point relative to the hip
    /// centre), 1.. the moving segments.
    #[inline]
    pub fn point(&self, segment: usize, local: [f64; 2]) -> V2<T> {
        if segment == 0 {
            let (cs, sn) = (self.pelvis_cos, self.pelvis_sin);
            [
                c(cs * local[0] - sn * local[1]),
                c(sn * local[0] + cs * local[1]),
            ]
        } else {
            let j = segment - 1;
            let o = self.joint[j];
            [
                o[0] + self.cos[j] * local[0] - self.sin[j] * local[1],
                o[1] + self.sin[j] * local[0] + self.cos[j] * local[1],
            ]
        }
    }
}

impl<T: Copy> Kinematics<T> {
    /// The same quantities converted one by one (e.g. lifted to dual numbers).
    pub fn map<U>(&self, f: impl Fn(T) -> U + Copy) -> Kinematics<U> {
        Kinematics {
            n: self.n,
            cos: self.cos.map(f),
            sin: self.sin.map(f),
            joint: self.joint.map(|p| p.map(f)),
            pelvis_cos: self.pelvis_cos,
            pelvis_sin: self.pelvis_sin,
            joint_offset: self.joint_offset.map(|w| w.map(|v| v.map(f))),
            translates: self.translates,
            general: self.general,
            angle: self.angle.map(f),
        }
    }
}

/// The index that stands for the pelvis tilt in a list of derivative
/// directions (joint angles are 0..n).
pub const TILT: usize = usize::MAX;

/// R(phi_s) w(q_k): segment `seg`'s rotation, `coord` the joint angle w
/// depends on (None: constant), `w` its value and first three derivatives
/// in that angle, in the segment's frame.
#[derive(Debug, Clone, Copy)]
pub struct Term<T> {
    pub seg: usize,
    pub coord: Option<usize>,
    pub w: [V2<T>; 4],
}

#[inline(always)]
fn rotate<T: Real>(cs: T, sn: T, w: V2<T>) -> V2<T> {
    [cs * w[0] - sn * w[1], sn * w[0] + cs * w[1]]
}

/// J^p v, J the rotation by +90 deg.
#[inline(always)]
fn j_power<T: Real>(v: V2<T>, p: usize) -> V2<T> {
    match p % 4 {
        0 => v,
        1 => [-v[1], v[0]],
        2 => [-v[0], -v[1]],
        _ => [v[1], -v[0]],
    }
}

impl<T: Real> Term<T> {
    /// A vector fixed in segment `seg`'s frame.
    pub fn fixed(seg: usize, w: V2<T>) -> Term<T> {
        let z = c::<T>(0.0);
        Term {
            seg,
            coord: None,
            w: [w, [z, z], [z, z], [z, z]],
        }
    }

    /// The term in the ground frame of `kin` (relative to the hip centre)
    /// with its rotated derivatives R w^(r), ready for [`Rotated::derivative`].
    pub fn rotated(&self, kin: &Kinematics<T>) -> Rotated<T> {
        let (cs, sn) = (kin.cos[self.seg], kin.sin[self.seg]);
        Rotated {
            seg: self.seg,
            coord: self.coord,
            rw: self.w.map(|w| rotate(cs, sn, w)),
        }
    }
}

/// A [`Term`] turned into the ground frame: R w^(r) for r = 0..3.
#[derive(Debug, Clone, Copy)]
pub struct Rotated<T> {
    pub seg: usize,
    pub coord: Option<usize>,
    pub rw: [V2<T>; 4],
}

impl<T: Real> Rotated<T> {
    /// The derivative along the directions `idx` (joint indices or
    /// [`TILT`], any order, at most 3 of them; see the module comment): with a
    /// directions that only turn R, b that only differentiate w and c that
    /// may do either (the joint w depends on, when R turns with it too), it is
    /// sum_k C(c, k) J^(a + c - k) R w^(b + k), and 0 if a direction does
    /// neither.
    #[inline]
    pub fn derivative(&self, idx: &[usize]) -> V2<T> {
        let (mut a, mut b, mut cc) = (0usize, 0usize, 0usize);
        for &m in idx {
            let turns = m == TILT || m <= self.seg;
            let moves = self.coord == Some(m);
            match (turns, moves) {
                (true, true) => cc += 1,
                (true, false) => a += 1,
                (false, true) => b += 1,
                (false, false) => return [c(0.0), c(0.0)],
            }
        }
        const BINOMIAL: [[f64; 4]; 4] = [
            [1.0, 0.0, 0.0, 0.0],
            [1.0, 1.0, 0.0, 0.0],
            [1.0, 2.0, 1.0, 0.0],
            [1.0, 3.0, 3.0, 1.0],
        ];
        if cc == 0 {
            return j_power(self.rw[b], a);
        }
        let zero = c::<T>(0.0);
        let mut acc = [zero, zero];
        for k in 0..=cc {
            let v = j_power(self.rw[b + k], a + cc - k);
            let w = BINOMIAL[cc][k];
            acc[0] += v[0] * w;
            acc[1] += v[1] * w;
        }
        acc
    }
}

/// The terms whose sum is the origin of moving segment `seg` (its proximal
/// joint) relative to the hip centre: R(phi_j) w_j(q_(j+1)) for j < seg,
/// w_j the vector from joint j to joint j+1 in segment j's frame. Written
/// into `out`, their number returned.
pub fn origin_terms<T: Real>(kin: &Kinematics<T>, seg: usize, out: &mut [Term<T>]) -> usize {
    for j in 0..seg {
        out[j] = Term {
            seg: j,
            coord: kin.translates[j + 1].then_some(j + 1),
            w: kin.joint_offset[j + 1],
        };
    }
    seg
}

/// Position, first and second derivatives in the joint angles of a point
/// of moving segment `seg` at `w` (and its derivatives in `coord`), in the
/// ground frame relative to the hip.
pub struct PointJet<T> {
    pub p: V2<T>,
    pub d1: [V2<T>; MAX_JOINTS],
    pub d2: [[V2<T>; MAX_JOINTS]; MAX_JOINTS],
}

pub fn point_jet<T: Real>(kin: &Kinematics<T>, seg: usize, own: Term<T>) -> PointJet<T> {
    let n = kin.n;
    let zero = c::<T>(0.0);
    let mut terms = [Term::fixed(0, [zero, zero]); MAX_JOINTS + 1];
    let k = origin_terms(kin, seg, &mut terms);
    terms[k] = own;
    let mut rotated = [terms[0].rotated(kin); MAX_JOINTS + 1];
    for (r, t) in rotated.iter_mut().zip(&terms[..=k]) {
        *r = t.rotated(kin);
    }
    let rotated = &rotated[..=k];
    let sum = |idx: &[usize]| -> V2<T> {
        let mut a = [zero, zero];
        for t in rotated {
            let v = t.derivative(idx);
            a[0] += v[0];
            a[1] += v[1];
        }
        a
    };
    let mut out = PointJet {
        p: sum(&[]),
        d1: [[zero; 2]; MAX_JOINTS],
        d2: [[[zero; 2]; MAX_JOINTS]; MAX_JOINTS],
    };
    for m in 0..n {
        out.d1[m] = sum(&[m]);
        for l in 0..=m {
            let v = sum(&[m, l]);
            out.d2[m][l] = v;
            out.d2[l][m] = v;
        }
    }
    out
}
