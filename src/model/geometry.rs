//! Muscle paths: straight lines through points fixed in segment frames.
//! Muscle-tendon length L(q), its first and second derivatives in the joint
//! angles; moment arm r_j = -dL/dq_j; lengthening velocity L' = sum_j dL/dq_j q_j'.
//!
//! A point P fixed in moving segment s (proximal joint s-1) moves with every
//! joint j < s: dP/dq_j = J (P - O_j), d2P/dq_j dq_k = -(P - O_max(j,k)), with
//! O_j the centre of joint j and J the rotation by +90 deg. For a straight
//! piece D = P_b - P_a of length l and direction u,
//! dl = u . dD and d2l = (dD_j . dD_k - (u . dD_j)(u . dD_k)) / l + u . d2D_jk.

use super::frames::{point_jet, PointJet, Term};
use super::frames::{Kinematics, MAX_JOINTS, V2};
use super::function::Curve;
use super::real::{c, Real};

/// A path point: segment index (0 pelvis, 1 thigh, 2 shank, 3 foot) and
/// its position in that segment's frame, m.
#[derive(Debug, Clone, PartialEq)]
pub struct PathPoint {
    pub segment: usize,
    pub local: [f64; 2],
    /// The point's lateral (z) coordinate, m: constant under motion in the
    /// sagittal plane, so a piece between two points is
    /// sqrt(|D_xy|^2 + dz^2) long (an OpenSim path is 3-D).
    pub lateral: f64,
    /// A point that moves in its segment's frame with a joint angle
    /// (OpenSim's `MovingPathPoint`): `local` is then unused.
    pub moving: Option<MovingLocation>,
    /// A point that is part of the path only while a joint angle lies in a
    /// range (OpenSim's `ConditionalPathPoint`; the length has a kink where
    /// it switches).
    pub active_when: Option<ActiveRange>,
}

/// How far beyond its range a conditional point stays active, rad
/// (OpenSim's `ConditionalPathPoint::isActive`).
pub const ACTIVE_RANGE_MARGIN: f64 = 1e-5;

/// The position of a moving point in its segment's frame, x(q_j) and y(q_j), m.
#[derive(Debug, Clone, PartialEq)]
pub struct MovingLocation {
    pub joint: usize,
    pub x: Curve,
    pub y: Curve,
    /// [lo, hi], rad: x and y at the angle clamped to it, their
    /// derivatives zero outside (OpenSim's MovingPathPoint clamps its
    /// coordinate to the coordinate's range); None: never clamped.
    pub range: Option<[f64; 2]>,
}

impl MovingLocation {
    /// x, y and their first three derivatives in the joint angle q, at q
    /// clamped to the range (outside it: the bound's value, derivatives 0).
    pub fn eval<T: Real>(&self, q: T) -> ([T; 4], [T; 4]) {
        let zero = c::<T>(0.0);
        let bound = match self.range {
            Some([lo, _]) if q.re() < lo => Some(lo),
            Some([_, hi]) if q.re() > hi => Some(hi),
            _ => None,
        };
        match bound {
            None => (self.x.eval(q), self.y.eval(q)),
            Some(b) => (
                [self.x.eval(c::<T>(b))[0], zero, zero, zero],
                [self.y.eval(c::<T>(b))[0], zero, zero, zero],
            ),
        }
    }
}

/// A conditional point is active while lo - 1e-5 <= q_joint <= hi + 1e-5
/// (rad): OpenSim's ConditionalPathPoint::isActive widens the range so.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActiveRange {
    pub joint: usize,
    pub range: [f64; 2],
}

impl PathPoint {
    /// A point fixed in its segment's frame.
    pub fn fixed(segment: usize, local: [f64; 2]) -> PathPoint {
        PathPoint {
            segment,
            local,
            lateral: 0.0,
            moving: None,
            active_when: None,
        }
    }

    fn is_active<T: Real>(&self, kin: &Kinematics<T>) -> bool {
        match self.active_when {
            None => true,
            Some(a) => {
                let q = kin.angle[a.joint].re();
                q >= a.range[0] - ACTIVE_RANGE_MARGIN && q <= a.range[1] + ACTIVE_RANGE_MARGIN
            }
        }
    }

    /// Position and its first two derivatives in the joint angles.
    fn jet<T: Real>(&self, kin: &Kinematics<T>) -> PointJet<T> {
        let zero = c::<T>(0.0);
        if self.segment == 0 {
            return PointJet {
                p: kin.point(0, self.local),
                d1: [[zero; 2]; MAX_JOINTS],
                d2: [[[zero; 2]; MAX_JOINTS]; MAX_JOINTS],
            };
        }
        let seg = self.segment - 1;
        let own = match &self.moving {
            None => Term::fixed(seg, [c(self.local[0]), c(self.local[1])]),
            Some(m) => {
                let (x, y) = m.eval(kin.angle[m.joint]);
                Term {
                    seg,
                    coord: Some(m.joint),
                    w: [[x[0], y[0]], [x[1], y[1]], [x[2], y[2]], [x[3], y[3]]],
                }
            }
        };
        point_jet(kin, seg, own)
    }
}

/// A muscle's path from origin to insertion.
#[derive(Debug, Clone, PartialEq)]
pub struct MusclePath {
    pub points: Vec<PathPoint>,
    /// A length given as a polynomial of joint angles (OpenSim's
    /// FunctionBasedPath with a MultivariatePolynomialFunction): when set,
    /// `points` is unused (empty).
    pub polynomial: Option<PolynomialLength>,
}

/// L(q) = sum_i c_i prod_d q_(joints[d])^(exponents[i][d]), m: a
/// polynomial of the angles of some joints.
#[derive(Debug, Clone, PartialEq)]
pub struct PolynomialLength {
    /// The joint each argument is (argument d is the angle of joint
    /// `joints[d]`), distinct.
    pub joints: Vec<usize>,
    /// One exponent tuple per coefficient, each of `joints.len()` entries.
    pub exponents: Vec<Vec<usize>>,
    pub coefficients: Vec<f64>,
}

impl PolynomialLength {
    /// P(q), its gradient and its Hessian, exactly (each monomial and its
    /// derivatives from the powers of the angles).
    pub fn evaluate<T: Real>(&self, kin: &Kinematics<T>) -> PathState<T> {
        let zero = c::<T>(0.0);
        let mut out = PathState {
            length: zero,
            dlength: [zero; MAX_JOINTS],
            d2length: [[zero; MAX_JOINTS]; MAX_JOINTS],
        };
        let d = self.joints.len();
        // pow[a][e] = q_a^e for e up to the largest exponent.
        let top = self.exponents.iter().flatten().copied().max().unwrap_or(0);
        let pow: Vec<Vec<T>> = self
            .joints
            .iter()
            .map(|&j| {
                let x = kin.angle[j];
                let mut v = vec![c::<T>(1.0)];
                for e in 1..=top {
                    v.push(v[e - 1] * x);
                }
                v
            })
            .collect();
        // x^e, (x^e)' = e x^(e-1), (x^e)'' = e (e-1) x^(e-2).
        let p0 = |a: usize, e: usize| pow[a][e];
        let p1 = |a: usize, e: usize| {
            if e == 0 {
                zero
            } else {
                pow[a][e - 1] * (e as f64)
            }
        };
        let p2 = |a: usize, e: usize| {
            if e < 2 {
                zero
            } else {
                pow[a][e - 2] * ((e * (e - 1)) as f64)
            }
        };
        for (ex, &coef) in self.exponents.iter().zip(&self.coefficients) {
            if coef == 0.0 {
                continue;
            }
            let term = |f: &dyn Fn(usize) -> T| {
                let mut t = c::<T>(coef);
                for a in 0..d {
                    t *= f(a);
                }
                t
            };
            out.length += term(&|a| p0(a, ex[a]));
            for a in 0..d {
                let ja = self.joints[a];
                out.dlength[ja] += term(&|b| if b == a { p1(b, ex[b]) } else { p0(b, ex[b]) });
                for b in 0..d {
                    let jb = self.joints[b];
                    out.d2length[ja][jb] += term(&|k| {
                        if a == b && k == a {
                            p2(k, ex[k])
                        } else if k == a || k == b {
                            p1(k, ex[k])
                        } else {
                            p0(k, ex[k])
                        }
                    });
                }
            }
        }
        out
    }

    /// Whether the length depends on joint j's angle (j is an argument
    /// with a nonzero coefficient on a monomial containing it).
    pub fn depends_on(&self, joint: usize) -> bool {
        self.joints.iter().enumerate().any(|(a, &j)| {
            j == joint
                && self
                    .exponents
                    .iter()
                    .zip(&self.coefficients)
                    .any(|(e, &c)| e[a] > 0 && c != 0.0)
        })
    }
}

/// L and its derivatives at one configuration.
#[derive(Debug, Clone, Copy)]
pub struct PathState<T> {
    pub length: T,
    /// dL/dq_j.
    pub dlength: [T; MAX_JOINTS],
    /// d2L/dq_j dq_k.
    pub d2length: [[T; MAX_JOINTS]; MAX_JOINTS],
}

impl<T: Copy> PathState<T> {
    /// The same quantities converted one by one (e.g. lifted to dual numbers).
    pub fn map<U>(&self, f: impl Fn(T) -> U + Copy) -> PathState<U> {
        PathState {
            length: f(self.length),
            dlength: self.dlength.map(f),
            d2length: self.d2length.map(|r| r.map(f)),
        }
    }
}

impl<T: Real> PathState<T> {
    /// Moment arm about joint j, r_j = -dL/dq_j, m.
    #[inline]
    pub fn moment_arm(&self, j: usize) -> T {
        -self.dlength[j]
    }
    /// Lengthening velocity L' = sum_j dL/dq_j q_j', m/s.
    #[inline]
    pub fn velocity(&self, qd: &[T], n: usize) -> T {
        let mut v = c::<T>(0.0);
        for j in 0..n {
            v += self.dlength[j] * qd[j];
        }
        v
    }
}

impl MusclePath {
    /// Joints the path crosses: joint j connects segment j and j+1, so it is
    /// crossed when points lie on both sides.
    pub fn crosses(&self, joint: usize) -> bool {
        if let Some(p) = &self.polynomial {
            return p.depends_on(joint);
        }
        let lo = self.points.iter().map(|p| p.segment).min().unwrap_or(0);
        let hi = self.points.iter().map(|p| p.segment).max().unwrap_or(0);
        lo <= joint && hi > joint
    }

    /// Whether every point is fixed in its segment and always active.
    pub fn is_plain(&self) -> bool {
        self.polynomial.is_none()
            && self
                .points
                .iter()
                .all(|p| p.moving.is_none() && p.active_when.is_none())
    }

    /// Length and its first and second derivatives in q.
    pub fn evaluate<T: Real>(&self, kin: &Kinematics<T>) -> PathState<T> {
        if let Some(p) = &self.polynomial {
            return p.evaluate(kin);
        }
        if kin.general || !self.is_plain() {
            return self.evaluate_general(kin);
        }
        let n = kin.n;
        let zero = c::<T>(0.0);
        let mut out = PathState {
            length: zero,
            dlength: [zero; MAX_JOINTS],
            d2length: [[zero; MAX_JOINTS]; MAX_JOINTS],
        };
        let mut prev = &self.points[0];
        let mut p_prev = kin.point(prev.segment, prev.local);
        for pt in &self.points[1..] {
            let p = kin.point(pt.segment, pt.local);
            let d: V2<T> = [p[0] - p_prev[0], p[1] - p_prev[1]];
            let dz = pt.lateral - prev.lateral;
            let l = (d[0] * d[0] + d[1] * d[1] + dz * dz).sqrt();
            let u = [d[0] / l, d[1] / l];
            out.length += l;
            // dD/dq_j: J (P - O_j) [j < segment] for each end.
            let mut dd = [[zero; 2]; MAX_JOINTS];
            let mut ud = [zero; MAX_JOINTS];
            for j in 0..n {
                let a = point_derivative(kin, pt.segment, p, j);
                let b = point_derivative(kin, prev.segment, p_prev, j);
                dd[j] = [a[0] - b[0], a[1] - b[1]];
                ud[j] = u[0] * dd[j][0] + u[1] * dd[j][1];
                out.dlength[j] += ud[j];
            }
            for j in 0..n {
                for k in 0..=j {
                    let a = point_second_derivative(kin, pt.segment, p, j, k);
                    let b = point_second_derivative(kin, prev.segment, p_prev, j, k);
                    let u2 = u[0] * (a[0] - b[0]) + u[1] * (a[1] - b[1]);
                    let v = (dd[j][0] * dd[k][0] + dd[j][1] * dd[k][1] - ud[j] * ud[k]) / l + u2;
                    out.d2length[j][k] += v;
                    if k != j {
                        out.d2length[k][j] += v;
                    }
                }
            }
            prev = pt;
            p_prev = p;
        }
        out
    }

    /// The same quantities for translating joints, moving points and
    /// conditional points: each point's position and derivatives from
    /// [`super::frames`], through the points active at this configuration.
    pub fn evaluate_general<T: Real>(&self, kin: &Kinematics<T>) -> PathState<T> {
        if let Some(p) = &self.polynomial {
            return p.evaluate(kin);
        }
        let n = kin.n;
        let zero = c::<T>(0.0);
        let mut out = PathState {
            length: zero,
            dlength: [zero; MAX_JOINTS],
            d2length: [[zero; MAX_JOINTS]; MAX_JOINTS],
        };
        let mut prev: Option<(PointJet<T>, f64)> = None;
        for pt in &self.points {
            if !pt.is_active(kin) {
                continue;
            }
            let b = pt.jet(kin);
            if let Some((a, z)) = &prev {
                let d: V2<T> = [b.p[0] - a.p[0], b.p[1] - a.p[1]];
                let dz = pt.lateral - z;
                let l = (d[0] * d[0] + d[1] * d[1] + dz * dz).sqrt();
                let u = [d[0] / l, d[1] / l];
                out.length += l;
                let mut dd = [[zero; 2]; MAX_JOINTS];
                let mut ud = [zero; MAX_JOINTS];
                for j in 0..n {
                    dd[j] = [b.d1[j][0] - a.d1[j][0], b.d1[j][1] - a.d1[j][1]];
                    ud[j] = u[0] * dd[j][0] + u[1] * dd[j][1];
                    out.dlength[j] += ud[j];
                }
                for j in 0..n {
                    for k in 0..=j {
                        let u2 = u[0] * (b.d2[j][k][0] - a.d2[j][k][0])
                            + u[1] * (b.d2[j][k][1] - a.d2[j][k][1]);
                        let v =
                            (dd[j][0] * dd[k][0] + dd[j][1] * dd[k][1] - ud[j] * ud[k]) / l + u2;
                        out.d2length[j][k] += v;
                        if k != j {
                            out.d2length[k][j] += v;
                        }
                    }
                }
            }
            prev = Some((b, pt.lateral));
        }
        out
    }
}

#[inline]
fn point_derivative<T: Real>(kin: &Kinematics<T>, segment: usize, p: V2<T>, j: usize) -> V2<T> {
    if j < segment {
        let o = kin.joint[j];
        // J (P - O) = (-(y), x)
        [-(p[1] - o[1]), p[0] - o[0]]
    } else {
        [c(0.0), c(0.0)]
    }
}

#[inline]
fn point_second_derivative<T: Real>(
    kin: &Kinematics<T>,
    segment: usize,
    p: V2<T>,
    j: usize,
    k: usize,
) -> V2<T> {
    let m = j.max(k);
    if m < segment {
        let o = kin.joint[m];
        [-(p[0] - o[0]), -(p[1] - o[1])]
    } else {
        [c(0.0), c(0.0)]
    }
}
