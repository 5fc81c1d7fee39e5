//! The general linkage (translating joints, a prescribed pelvis) and the
//! general muscle paths (moving and conditional points), checked three ways:
//! against the pin linkage's own formulas where both apply, against finite
//! differences of its own values, and against an independent D'Alembert
//! sum built from finite differences of the segments' positions in time.

// The knee splines are the model file's numbers (-1.0472 is its rounded -pi/3).
#![allow(clippy::approx_constant)]

mod common;

use colloc::interop::opensim::osim::monomial_exponents;
use colloc::model::frames::{Kinematics, MAX_JOINTS};
use colloc::model::function::Curve;
use colloc::model::geometry::{
    ActiveRange, MovingLocation, MusclePath, PathPoint, PolynomialLength,
};
use colloc::model::linkage::{LinkTerms, Linkage, PelvisMotion};
use num_dual::Dual64;
use rand::Rng;

fn flagship_linkage() -> Linkage {
    common::flagship().ocp.model.linkage.clone()
}

/// The subject01 knee of OpenSim's Gait10dof18musc: the tibia's origin in
/// the femur frame as splines of the knee angle (scaled by 1.14724).
fn knee_translation() -> [Curve; 2] {
    let x = Curve::multiplier(
        1.14724,
        Curve::simm_spline(
            &[
                -2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066, -0.174533, 0.197344,
                0.337395, 0.490178, 1.52146, 2.0944,
            ],
            &[
                -0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227, -0.005435,
                -0.005574, -0.005435, -0.00525,
            ],
        )
        .unwrap(),
    );
    let y = Curve::multiplier(
        1.14724,
        Curve::simm_spline(
            &[
                -2.0944, -1.22173, -0.523599, -0.349066, -0.174533, 0.159149, 2.0944,
            ],
            &[
                -0.4226, -0.4082, -0.399, -0.3976, -0.3966, -0.395264, -0.396,
            ],
        )
        .unwrap(),
    );
    [x, y]
}

/// The flagship's linkage with the subject01 knee (the femur's distal
/// joint then 0: the translation is the whole offset) and a pelvis that
/// tilts, sways forward and bobs.
fn general_linkage() -> Linkage {
    let mut l = flagship_linkage();
    l.segments[0].distal_joint = [0.0, 0.0];
    l.joint_translation = vec![None, Some(knee_translation()), None];
    let ts: Vec<f64> = (0..12).map(|i| -0.1 + 0.07 * i as f64).collect();
    let tilt: Vec<f64> = ts.iter().map(|t| 0.12 + 0.05 * (7.0 * t).sin()).collect();
    let ox: Vec<f64> = ts
        .iter()
        .map(|t| 1.2 * t + 0.01 * (9.0 * t).cos())
        .collect();
    let oy: Vec<f64> = ts.iter().map(|t| 0.93 + 0.02 * (13.0 * t).sin()).collect();
    l.pelvis_motion = Some(PelvisMotion {
        tilt: Curve::natural_cubic_spline(&ts, &tilt).unwrap(),
        origin_x: Curve::natural_cubic_spline(&ts, &ox).unwrap(),
        origin_y: Curve::natural_cubic_spline(&ts, &oy).unwrap(),
        hip_in_pelvis: [-0.0707, -0.0661],
    });
    l
}

fn random_state(rng: &mut impl Rng, n: usize) -> ([f64; MAX_JOINTS], [f64; MAX_JOINTS], f64) {
    let mut q = [0.0; MAX_JOINTS];
    let mut qd = [0.0; MAX_JOINTS];
    let lo = [-0.4, -1.3, -0.4];
    let hi = [0.7, 0.0, 0.3];
    for j in 0..n {
        q[j] = rng.random_range(lo[j]..hi[j]);
        qd[j] = rng.random_range(-6.0..6.0);
    }
    (q, qd, rng.random_range(0.0..0.6))
}

fn terms(l: &Linkage, q: &[f64], qd: &[f64], t: f64) -> LinkTerms<f64> {
    let kin = l.kinematics(q);
    l.terms(&kin, qd, t)
}

fn close(a: f64, b: f64, scale: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (scale + a.abs().max(b.abs()))
}

#[test]
fn general_route_equals_the_pin_formulas_on_a_pin_linkage() {
    let l = flagship_linkage();
    assert!(!l.is_general());
    let n = l.num_joints();
    let mut rng = common::rng(11);
    let mut worst = 0.0f64;
    for _ in 0..200 {
        let (q, qd, t) = random_state(&mut rng, n);
        let kin = l.kinematics(&q[..n]);
        let pin = l.terms(&kin, &qd[..n], t);
        let mut gen = pin;
        l.general_terms(&kin, &qd[..n], t, &mut gen);
        for r in 0..n {
            let d = (pin.bias[r] - gen.bias[r]).abs();
            worst = worst.max(d);
            assert!(close(pin.bias[r], gen.bias[r], 1.0, 1e-12), "b[{r}]");
            for s in 0..n {
                assert!(close(
                    pin.mass_matrix[r][s],
                    gen.mass_matrix[r][s],
                    1.0,
                    1e-12
                ));
            }
            for cc in 0..n {
                assert!(
                    close(pin.dbias_dq[cc][r], gen.dbias_dq[cc][r], 1.0, 1e-12),
                    "db/dq"
                );
                assert!(
                    close(pin.dbias_dqd[cc][r], gen.dbias_dqd[cc][r], 1.0, 1e-12),
                    "db/dqd"
                );
                for s in 0..n {
                    assert!(close(
                        pin.dmass_dq[cc][r][s],
                        gen.dmass_dq[cc][r][s],
                        1.0,
                        1e-12
                    ));
                }
            }
        }
    }
    assert!(worst < 1e-10, "{worst}");
}

#[test]
fn general_derivatives_match_finite_differences() {
    let l = general_linkage();
    assert!(l.is_general());
    let n = l.num_joints();
    let mut rng = common::rng(12);
    let h = 1e-6;
    for _ in 0..200 {
        let (q, qd, t) = random_state(&mut rng, n);
        let base = terms(&l, &q[..n], &qd[..n], t);
        for cc in 0..n {
            let (mut qp, mut qm) = (q, q);
            qp[cc] += h;
            qm[cc] -= h;
            let p = terms(&l, &qp[..n], &qd[..n], t);
            let m = terms(&l, &qm[..n], &qd[..n], t);
            let (mut vp, mut vm) = (qd, qd);
            vp[cc] += h;
            vm[cc] -= h;
            let pv = terms(&l, &q[..n], &vp[..n], t);
            let mv = terms(&l, &q[..n], &vm[..n], t);
            for r in 0..n {
                let fd = (p.bias[r] - m.bias[r]) / (2.0 * h);
                assert!(
                    close(base.dbias_dq[cc][r], fd, 1.0, 1e-6),
                    "db{r}/dq{cc}: {} vs {fd} at q {q:?} qd {qd:?} t {t}",
                    base.dbias_dq[cc][r]
                );
                let fd = (pv.bias[r] - mv.bias[r]) / (2.0 * h);
                assert!(close(base.dbias_dqd[cc][r], fd, 1.0, 1e-6), "db{r}/dqd{cc}");
                for s in 0..n {
                    let fd = (p.mass_matrix[r][s] - m.mass_matrix[r][s]) / (2.0 * h);
                    assert!(
                        close(base.dmass_dq[cc][r][s], fd, 0.1, 1e-6),
                        "dA{r}{s}/dq{cc}"
                    );
                }
            }
        }
    }
}

/// Each segment's centre of mass and angle in the ground frame at (q, t).
fn ground_coms(l: &Linkage, q: &[f64], t: f64) -> Vec<([f64; 2], f64)> {
    let kin: Kinematics<f64> = l.kinematics(q);
    let pelvis = l.pelvis_at(t);
    let delta = pelvis.tilt[0] - l.pelvis_tilt;
    let (sd, cd) = delta.sin_cos();
    (0..l.num_joints())
        .map(|i| {
            let s = &l.segments[i];
            let o = kin.joint[i];
            let p = [
                o[0] + kin.cos[i] * s.com[0] - kin.sin[i] * s.com[1],
                o[1] + kin.sin[i] * s.com[0] + kin.cos[i] * s.com[1],
            ];
            let phi = kin.sin[i].atan2(kin.cos[i]) + delta;
            (
                [
                    pelvis.hip[0][0] + cd * p[0] - sd * p[1],
                    pelvis.hip[0][1] + sd * p[0] + cd * p[1],
                ],
                phi,
            )
        })
        .collect()
}

#[test]
fn general_equations_of_motion_match_dalembert_from_positions() {
    // tau_m = sum_i m_i dp_i/dq_m . (p_i'' + (0, g)) + I_i dphi_i/dq_m phi_i'',
    // with p_i'' and phi_i'' by finite differences in time along
    // q(s) = q + qd s + qdd s^2 / 2, and dp_i/dq_m by differences in q.
    let l = general_linkage();
    let n = l.num_joints();
    let mut rng = common::rng(13);
    for _ in 0..50 {
        let (q, qd, t) = random_state(&mut rng, n);
        let mut qdd = [0.0; MAX_JOINTS];
        for j in 0..n {
            qdd[j] = rng.random_range(-40.0..40.0);
        }
        let at = |s: f64| -> Vec<([f64; 2], f64)> {
            let qs: Vec<f64> = (0..n)
                .map(|j| q[j] + qd[j] * s + 0.5 * qdd[j] * s * s)
                .collect();
            ground_coms(&l, &qs, t + s)
        };
        // Small enough that few stencils straddle a spline knot (where the
        // third derivative jumps and the difference loses its order).
        let h = 3e-4;
        let pts: Vec<_> = [-2.0, -1.0, 0.0, 1.0, 2.0]
            .iter()
            .map(|k| at(k * h))
            .collect();
        // Fourth-order second difference.
        let d2 = |f: &dyn Fn(usize) -> f64| {
            (-f(0) + 16.0 * f(1) - 30.0 * f(2) + 16.0 * f(3) - f(4)) / (12.0 * h * h)
        };
        let hq = 1e-6;
        let base = terms(&l, &q[..n], &qd[..n], t);
        for m in 0..n {
            let (mut qp, mut qm) = (q, q);
            qp[m] += hq;
            qm[m] -= hq;
            let gp = ground_coms(&l, &qp[..n], t);
            let gm = ground_coms(&l, &qm[..n], t);
            let mut tau = 0.0;
            for i in 0..n {
                let s = &l.segments[i];
                let acc = [d2(&|k| pts[k][i].0[0]), d2(&|k| pts[k][i].0[1]) + l.gravity];
                let dp = [
                    (gp[i].0[0] - gm[i].0[0]) / (2.0 * hq),
                    (gp[i].0[1] - gm[i].0[1]) / (2.0 * hq),
                ];
                let phidd = d2(&|k| pts[k][i].1);
                let dphi = if m <= i { 1.0 } else { 0.0 };
                tau += s.mass * (dp[0] * acc[0] + dp[1] * acc[1]) + s.inertia * dphi * phidd;
            }
            let mut ours = base.bias[m];
            for k in 0..n {
                ours += base.mass_matrix[m][k] * qdd[k];
            }
            assert!(
                close(ours, tau, 1.0, 1e-5),
                "joint {m}: A q'' + b = {ours}, D'Alembert from positions {tau}"
            );
        }
    }
}

fn knee_muscle(moving: bool, conditional: bool) -> MusclePath {
    // A rectus-femoris-like path: pelvis, femur, then a point in the tibia
    // that moves with the knee angle (or is fixed), and a conditional one.
    let mut points = vec![
        PathPoint::fixed(0, [0.0412, -0.0311]),
        PathPoint::fixed(1, [0.0334, -0.403]),
    ];
    if conditional {
        let mut p = PathPoint::fixed(1, [0.04, -0.42]);
        p.active_when = Some(ActiveRange {
            joint: 1,
            range: [-2.618, -0.6],
        });
        points.push(p);
    }
    let mut p = PathPoint::fixed(2, [0.0629, 0.0039]);
    if moving {
        p.moving = Some(MovingLocation {
            range: None,
            joint: 1,
            x: Curve::natural_cubic_spline(
                &[-2.0944, -1.0472, -0.2, 0.1745],
                &[0.0155, 0.0458, 0.0621, 0.0652],
            )
            .unwrap(),
            y: Curve::natural_cubic_spline(
                &[-2.0944, -1.0472, -0.2, 0.1745],
                &[0.0234, 0.0301, 0.0259, 0.0233],
            )
            .unwrap(),
        });
    }
    points.push(p);
    points.push(PathPoint::fixed(3, [0.1, -0.02]));
    MusclePath {
        points,
        polynomial: None,
    }
}

#[test]
fn general_path_equals_the_plain_path_on_a_pin_linkage() {
    let l = flagship_linkage();
    let n = l.num_joints();
    let path = knee_muscle(false, false);
    assert!(path.is_plain());
    let mut rng = common::rng(14);
    for _ in 0..200 {
        let (q, _, _) = random_state(&mut rng, n);
        let kin = l.kinematics(&q[..n]);
        let a = path.evaluate(&kin);
        let b = path.evaluate_general(&kin);
        assert!(close(a.length, b.length, 0.0, 1e-14));
        for j in 0..n {
            assert!(close(a.dlength[j], b.dlength[j], 1e-3, 1e-13));
            for k in 0..n {
                assert!(close(a.d2length[j][k], b.d2length[j][k], 1e-3, 1e-12));
            }
        }
    }
}

/// The path's dL/dq and d2L/dq2 at `q` against central differences
/// (h = 1e-6) of its length and of its dL/dq.
#[track_caller]
fn assert_path_derivatives(path: &MusclePath, l: &Linkage, q: &[f64; MAX_JOINTS]) {
    let n = l.num_joints();
    let h = 1e-6;
    let len = |qq: &[f64; MAX_JOINTS]| path.evaluate(&l.kinematics(&qq[..n]));
    let base = len(q);
    for j in 0..n {
        let (mut qp, mut qm) = (*q, *q);
        qp[j] += h;
        qm[j] -= h;
        let (p, m) = (len(&qp), len(&qm));
        let fd = (p.length - m.length) / (2.0 * h);
        assert!(
            close(base.dlength[j], fd, 1e-3, 1e-7),
            "dL/dq{j} at {q:?}: {} vs {fd}",
            base.dlength[j]
        );
        for k in 0..n {
            let fd = (p.dlength[k] - m.dlength[k]) / (2.0 * h);
            assert!(
                close(base.d2length[j][k], fd, 1e-3, 1e-6),
                "d2L/dq{j}dq{k} at {q:?}: {} vs {fd}",
                base.d2length[j][k]
            );
        }
    }
}

#[test]
fn general_path_derivatives_match_finite_differences() {
    let l = general_linkage();
    let n = l.num_joints();
    let path = knee_muscle(true, true);
    let mut rng = common::rng(15);
    let mut checked = 0;
    for _ in 0..300 {
        let (q, _, _) = random_state(&mut rng, n);
        // Differences that straddle the conditional point's switch are not
        // derivatives: skip those points.
        if (q[1] - -0.6).abs() < 1e-4 {
            continue;
        }
        checked += 1;
        assert_path_derivatives(&path, &l, &q);
    }
    assert!(checked > 250);
}

/// The knee muscle with its moving point clamped to `range` (OpenSim's
/// MovingPathPoint at its coordinate clamped to the coordinate's range).
fn clamped_knee_muscle(range: [f64; 2]) -> MusclePath {
    let mut path = knee_muscle(true, true);
    for p in &mut path.points {
        if let Some(m) = &mut p.moving {
            m.range = Some(range);
        }
    }
    path
}

#[test]
fn a_clamped_moving_point_matches_finite_differences_and_stands_still_outside_its_range() {
    let l = general_linkage();
    let n = l.num_joints();
    // The knee's random angles (-1.3..0 rad) fall on both sides of both bounds.
    let range = [-1.0, -0.4];
    let path = clamped_knee_muscle(range);
    let free = knee_muscle(true, true);
    let mut rng = common::rng(21);
    let (mut below, mut inside, mut above) = (0, 0, 0);
    for _ in 0..1000 {
        let (q, _, _) = random_state(&mut rng, n);
        // Differences across a bound or the conditional point's switch are
        // not derivatives.
        if [-0.6, range[0], range[1]]
            .iter()
            .any(|b| (q[1] - b).abs() < 1e-4)
        {
            continue;
        }
        assert_path_derivatives(&path, &l, &q);
        let base = path.evaluate(&l.kinematics(&q[..n]));
        // Inside the range the clamp changes nothing; outside, the point is
        // where it is at the bound: the free path with the knee's moving
        // point evaluated there, i.e. the same length as a fixed point at
        // (x(b), y(b)).
        let kin = l.kinematics(&q[..n]);
        let unclamped = free.evaluate(&kin);
        if q[1] < range[0] || q[1] > range[1] {
            let b = if q[1] < range[0] { range[0] } else { range[1] };
            let mut fixed = free.clone();
            for p in &mut fixed.points {
                if let Some(m) = p.moving.take() {
                    p.local = [m.x.eval(b)[0], m.y.eval(b)[0]];
                }
            }
            let want = fixed.evaluate(&kin);
            assert!(close(base.length, want.length, 0.0, 1e-14), "{q:?}");
            for j in 0..n {
                assert!(
                    close(base.dlength[j], want.dlength[j], 1e-3, 1e-12),
                    "{q:?}"
                );
            }
            assert!((base.length - unclamped.length).abs() > 1e-9, "{q:?}");
            if q[1] < range[0] {
                below += 1;
            } else {
                above += 1;
            }
        } else {
            assert_eq!(base.length, unclamped.length);
            assert_eq!(base.dlength, unclamped.dlength);
            inside += 1;
        }
    }
    assert!(
        below > 100 && inside > 300 && above > 200,
        "{below} {inside} {above}"
    );
}

#[test]
fn a_conditional_point_joins_the_path_inside_its_range_only() {
    let l = general_linkage();
    let n = l.num_joints();
    let with = knee_muscle(true, true);
    let without = knee_muscle(true, false);
    // Knee at -1.0 rad: inside [-2.618, -0.6], the point counts.
    let q = [0.3, -1.0, 0.1];
    let kin = l.kinematics(&q[..n]);
    assert!(with.evaluate(&kin).length > without.evaluate(&kin).length + 1e-6);
    // Knee at -0.3 rad: outside, the paths are the same.
    let q = [0.3, -0.3, 0.1];
    let kin = l.kinematics(&q[..n]);
    assert_eq!(with.evaluate(&kin).length, without.evaluate(&kin).length);
}

/// The polynomial's value summed monomial by monomial from `powi`, apart
/// from the code under test.
fn polynomial_value(p: &PolynomialLength, q: &[f64]) -> f64 {
    p.exponents
        .iter()
        .zip(&p.coefficients)
        .map(|(e, c)| {
            c * p
                .joints
                .iter()
                .zip(e)
                .map(|(&j, &k)| q[j].powi(k as i32))
                .product::<f64>()
        })
        .sum()
}

#[test]
fn polynomial_path_derivatives_match_finite_differences() {
    let l = flagship_linkage();
    let n = l.num_joints();
    let mut rng = common::rng(21);
    // Three joints of order 4 in the model's order, and two out of order
    // (the knee before the hip) of order 5, as OpenSim's fitter writes them.
    for (joints, order) in [(vec![0, 1, 2], 4), (vec![1, 0], 5), (vec![2], 3)] {
        let exponents = monomial_exponents(joints.len(), order);
        let coefficients = (0..exponents.len())
            .map(|_| rng.random_range(-0.05..0.05))
            .collect();
        let poly = PolynomialLength {
            joints: joints.clone(),
            exponents,
            coefficients,
        };
        let path = MusclePath {
            points: Vec::new(),
            polynomial: Some(poly.clone()),
        };
        assert!(!path.is_plain());
        for j in 0..n {
            assert_eq!(path.crosses(j), joints.contains(&j), "crosses({j})");
        }
        let h = 1e-5;
        for _ in 0..500 {
            let (q, _, _) = random_state(&mut rng, n);
            let len = |qq: &[f64; MAX_JOINTS]| path.evaluate(&l.kinematics(&qq[..n]));
            let base = len(&q);
            let direct = polynomial_value(&poly, &q);
            assert!(
                (base.length - direct).abs() <= 1e-14 * (1.0 + direct.abs()),
                "L {} vs {direct}",
                base.length
            );
            for j in 0..n {
                let (mut qp, mut qm) = (q, q);
                qp[j] += h;
                qm[j] -= h;
                let (p, m) = (len(&qp), len(&qm));
                let fd = (p.length - m.length) / (2.0 * h);
                assert!(
                    close(base.dlength[j], fd, 1.0, 1e-9),
                    "dL/dq{j}: {} vs {fd}",
                    base.dlength[j]
                );
                for k in 0..n {
                    let fd = (p.dlength[k] - m.dlength[k]) / (2.0 * h);
                    assert!(
                        close(base.d2length[j][k], fd, 1.0, 1e-9),
                        "d2L/dq{j}dq{k}: {} vs {fd}",
                        base.d2length[j][k]
                    );
                }
            }
            // Over dual numbers: the length's derivative along a direction
            // is the gradient's projection (the same code, generic).
            let dir: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let qd: Vec<Dual64> = (0..n).map(|j| Dual64::new(q[j], dir[j])).collect();
            let dual = path.evaluate(&l.kinematics(&qd[..]));
            let proj: f64 = (0..n).map(|j| base.dlength[j] * dir[j]).sum();
            assert!((dual.length.re - base.length).abs() <= 1e-15);
            assert!(
                (dual.length.eps - proj).abs() <= 1e-13,
                "dual {} vs {proj}",
                dual.length.eps
            );
        }
    }
}
