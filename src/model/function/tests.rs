//! The curves against OpenSim's definitions, their derivatives against
//! finite differences, and the errors of bad definitions.

use super::*;
use num_dual::Dual64;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The knee's tibia translation spline of subject01.osim
/// (knee_r/SpatialTransform/translation1, x in rad; -1.0472 is the
/// file's rounded -pi/3).
#[allow(clippy::approx_constant)]
const KNEE_X: [f64; 12] = [
    -2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066, -0.174533, 0.197344, 0.337395,
    0.490178, 1.52146, 2.0944,
];
const KNEE_TX: [f64; 12] = [
    -0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227, -0.005435, -0.005574,
    -0.005435, -0.005250,
];

fn random_spline(rng: &mut ChaCha8Rng, n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![rng.random_range(-2.0..0.0)];
    for _ in 1..n {
        let last = *x.last().unwrap();
        x.push(last + rng.random_range(0.05..1.0));
    }
    let y = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    (x, y)
}

fn curves(rng: &mut ChaCha8Rng) -> Vec<(String, Curve)> {
    let mut out = vec![
        ("constant".to_string(), Curve::constant(0.7)),
        ("linear".to_string(), Curve::linear(-1.5, 0.25)),
        (
            "polynomial".to_string(),
            Curve::polynomial(&[0.3, -1.2, 0.5, 2.0, -0.1]).unwrap(),
        ),
        (
            "knee".to_string(),
            Curve::simm_spline(&KNEE_X, &KNEE_TX).unwrap(),
        ),
        (
            "multiplier".to_string(),
            Curve::multiplier(0.96, Curve::simm_spline(&KNEE_X, &KNEE_TX).unwrap()),
        ),
    ];
    for n in [2, 3, 4, 5, 9] {
        let (x, y) = random_spline(rng, n);
        out.push((format!("spline{n}"), Curve::simm_spline(&x, &y).unwrap()));
    }
    out
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn derivatives_match_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    for (name, f) in curves(&mut rng) {
        for _ in 0..400 {
            let x: f64 = rng.random_range(-3.5..3.5);
            let v = f.eval(x);
            let h = 1e-6;
            let (p, m) = (f.eval(x + h), f.eval(x - h));
            for k in 0..3 {
                let fd = (p[k] - m[k]) / (2.0 * h);
                // Piecewise cubic: the central difference is exact up to
                // rounding unless x +- h straddles a knot.
                assert!(
                    close(v[k + 1], fd, 1e-7) || near_knot(&f, x, h),
                    "{name} at {x}: derivative {} = {} but finite difference {fd}",
                    k + 1,
                    v[k + 1]
                );
            }
        }
    }
}

fn near_knot(f: &Curve, x: f64, h: f64) -> bool {
    match &f.kind {
        Kind::Spline(s) => s.x.iter().any(|&k| (k - x).abs() <= h),
        Kind::Multiplier { inner, .. } => near_knot(inner, x, h),
        _ => false,
    }
}

#[test]
fn dual_parts_are_the_next_derivative() {
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    for (name, f) in curves(&mut rng) {
        let mut points: Vec<f64> = (0..400).map(|_| rng.random_range(-3.5..3.5)).collect();
        if let Kind::Spline(s) = &f.kind {
            points.extend(&s.x); // the knots themselves, ends included
        }
        for x in points {
            let v = f.eval(x);
            let d = f.eval(Dual64::new(x, 1.0));
            for k in 0..4 {
                assert_eq!(d[k].re, v[k], "{name} at {x}: real part of {k}");
            }
            for k in 0..3 {
                assert!(
                    close(d[k].eps, v[k + 1], 1e-13),
                    "{name} at {x}: dual part of derivative {k} = {} but derivative {} = {}",
                    d[k].eps,
                    k + 1,
                    v[k + 1]
                );
            }
            if name != "polynomial" {
                // Piecewise cubic: the third derivative is piecewise constant.
                assert_eq!(d[3].eps, 0.0, "{name} at {x}");
            }
        }
    }
}

#[test]
fn spline_interpolates_is_c2_and_has_simm_end_conditions() {
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    for n in [4, 5, 7, 12] {
        let (x, y) = random_spline(&mut rng, n);
        let f = Curve::simm_spline(&x, &y).unwrap();
        let Kind::Spline(s) = &f.kind else { panic!() };
        for i in 0..n {
            assert!(close(f.eval(x[i])[0], y[i], 1e-14), "knot {i}");
        }
        // C2 at the interior knots: interval i-1's cubic at its right end.
        for i in 1..n - 1 {
            let h = x[i] - x[i - 1];
            let left = [
                s.y[i - 1] + h * (s.b[i - 1] + h * (s.c[i - 1] + h * s.d[i - 1])),
                s.b[i - 1] + h * (2.0 * s.c[i - 1] + 3.0 * h * s.d[i - 1]),
                2.0 * s.c[i - 1] + 6.0 * h * s.d[i - 1],
            ];
            let right = [s.y[i], s.b[i], 2.0 * s.c[i]];
            for k in 0..3 {
                assert!(close(left[k], right[k], 1e-10), "n {n} knot {i} order {k}");
            }
        }
        // End conditions: third derivative of the end interval equals
        // that of the cubic through the four end points (6 times their
        // third divided difference).
        let dd3 = |p: &[f64], q: &[f64]| {
            let dd1: Vec<f64> = (0..3)
                .map(|i| (q[i + 1] - q[i]) / (p[i + 1] - p[i]))
                .collect();
            let dd2: Vec<f64> = (0..2)
                .map(|i| (dd1[i + 1] - dd1[i]) / (p[i + 2] - p[i]))
                .collect();
            (dd2[1] - dd2[0]) / (p[3] - p[0])
        };
        let first = 6.0 * dd3(&x[..4], &y[..4]);
        let last = 6.0 * dd3(&x[n - 4..], &y[n - 4..]);
        let mid0 = 0.5 * (x[0] + x[1]);
        let mid1 = 0.5 * (x[n - 2] + x[n - 1]);
        assert!(close(f.eval(mid0)[3], first, 1e-9), "n {n} left end");
        assert!(close(f.eval(mid1)[3], last, 1e-9), "n {n} right end");
    }
}

#[test]
fn small_splines_are_the_line_and_the_parabola() {
    let f = Curve::simm_spline(&[1.0, 3.0], &[2.0, -2.0]).unwrap();
    assert_eq!(f.eval(2.0), [0.0, -2.0, 0.0, 0.0]);
    assert_eq!(f.eval(5.0), [-6.0, -2.0, 0.0, 0.0]);
    // y = x^2 through three points is reproduced exactly.
    let f = Curve::simm_spline(&[-1.0, 0.5, 2.0], &[1.0, 0.25, 4.0]).unwrap();
    for x in [-0.7, 0.0, 0.5, 1.3, 1.9] {
        let v = f.eval(x);
        assert!(close(v[0], x * x, 1e-14), "{x}: {v:?}");
        assert!(close(v[1], 2.0 * x, 1e-14), "{x}: {v:?}");
        assert!(close(v[2], 2.0, 1e-13), "{x}: {v:?}");
        assert!(v[3].abs() < 1e-12, "{x}: {v:?}");
    }
    // Outside: the tangent line at the end, second derivative 0.
    let v = f.eval(3.0);
    assert!(close(v[0], 4.0 + 4.0, 1e-14) && close(v[1], 4.0, 1e-14) && v[2] == 0.0);
    let v = f.eval(-2.0);
    assert!(close(v[0], 1.0 + 2.0, 1e-14) && close(v[1], -2.0, 1e-14) && v[2] == 0.0);
    // A cubic through 4+ points is reproduced (the end conditions are exact for cubics).
    let x = [-1.0, -0.2, 0.4, 1.1, 2.0, 2.5];
    let p = |t: f64| 0.5 * t * t * t - t * t + 0.3 * t + 2.0;
    let y: Vec<f64> = x.iter().map(|&t| p(t)).collect();
    let f = Curve::simm_spline(&x, &y).unwrap();
    for t in [-0.9, 0.0, 0.7, 1.5, 2.4] {
        assert!(close(f.eval(t)[0], p(t), 1e-12), "{t}");
        assert!(close(f.eval(t)[3], 3.0, 1e-10), "{t}");
    }
}

#[test]
fn spline_ends_within_roundoff_return_the_knot() {
    let f = Curve::simm_spline(&KNEE_X, &KNEE_TX).unwrap();
    let Kind::Spline(s) = &f.kind else { panic!() };
    let v = f.eval(KNEE_X[0] + 1e-13);
    assert_eq!(v[0], KNEE_TX[0]);
    assert_eq!(v[1], s.b[0]);
    assert_eq!(v[2], 2.0 * s.c[0]);
    let v = f.eval(KNEE_X[11] - 1e-13);
    assert_eq!(v[0], KNEE_TX[11]);
    // Just outside: extrapolated, second derivative 0.
    let v = f.eval(KNEE_X[11] + 1e-13);
    assert_eq!(v[2], 0.0);
    assert!(s.c[11] != 0.0);
}

#[test]
fn polynomial_order_is_highest_power_first() {
    let f = Curve::polynomial(&[2.0, -3.0, 0.5]).unwrap(); // 2x^2 - 3x + 0.5
    assert_eq!(f.eval(2.0), [8.0 - 6.0 + 0.5, 8.0 - 3.0, 4.0, 0.0]);
    let f = Curve::polynomial(&[1.5]).unwrap();
    assert_eq!(f.eval(3.0), [1.5, 0.0, 0.0, 0.0]);
    assert!(f.is_constant());
    let f = Curve::polynomial(&[1.0, 0.0, 0.0, 0.0]).unwrap(); // x^3
    assert_eq!(f.eval(2.0), [8.0, 12.0, 12.0, 6.0]);
    assert!(!f.is_constant());
    let m = Curve::multiplier(-2.0, f);
    assert_eq!(m.eval(2.0), [-16.0, -24.0, -24.0, -12.0]);
    assert_eq!(Curve::linear(2.0, 1.0).eval(3.0), [7.0, 2.0, 0.0, 0.0]);
}

#[test]
fn is_constant() {
    assert!(Curve::constant(1.0).is_constant());
    assert!(Curve::linear(0.0, 1.0).is_constant());
    assert!(!Curve::linear(1.0, 1.0).is_constant());
    assert!(Curve::polynomial(&[0.0, 0.0, 3.0]).unwrap().is_constant());
    assert!(Curve::simm_spline(&[0.0, 1.0, 2.0], &[4.0; 3])
        .unwrap()
        .is_constant());
    let s = Curve::simm_spline(&KNEE_X, &KNEE_TX).unwrap();
    assert!(!s.is_constant());
    assert!(Curve::multiplier(0.0, s.clone()).is_constant());
    assert!(!Curve::multiplier(2.0, s).is_constant());
    assert!(Curve::multiplier(2.0, Curve::constant(1.0)).is_constant());
}

#[test]
fn natural_cubic_spline_is_simm_spline() {
    let n = Curve::natural_cubic_spline(&KNEE_X, &KNEE_TX).unwrap();
    let s = Curve::simm_spline(&KNEE_X, &KNEE_TX).unwrap();
    assert_eq!(n.kind, s.kind);
    // Its definition stays a natural cubic spline (OpenSim reads the
    // element as a SimmSpline).
    assert!(matches!(
        n.definition(),
        CurveDef::NaturalCubicSpline { .. }
    ));
    assert!(matches!(s.definition(), CurveDef::SimmSpline { .. }));
}

#[test]
fn definitions_are_the_constructors_inputs_and_rebuild_the_curve() {
    let mut rng = ChaCha8Rng::seed_from_u64(24);
    let mut all = curves(&mut rng);
    all.push((
        "natural".into(),
        Curve::natural_cubic_spline(&KNEE_X, &KNEE_TX).unwrap(),
    ));
    for (name, f) in &all {
        let again = f.definition().curve().unwrap();
        assert_eq!(&again, f, "{name}");
    }
    assert_eq!(Curve::constant(0.7).definition(), &CurveDef::Constant(0.7));
    assert_eq!(
        Curve::linear(-1.5, 0.25).definition(),
        &CurveDef::Linear {
            slope: -1.5,
            intercept: 0.25
        }
    );
    assert_eq!(
        Curve::polynomial(&[0.3, -1.2]).unwrap().definition(),
        &CurveDef::Polynomial(vec![0.3, -1.2])
    );
    assert_eq!(
        Curve::multiplier(0.96, Curve::simm_spline(&KNEE_X, &KNEE_TX).unwrap()).definition(),
        &CurveDef::Multiplier {
            scale: 0.96,
            inner: Box::new(CurveDef::SimmSpline {
                x: KNEE_X.to_vec(),
                y: KNEE_TX.to_vec()
            })
        }
    );
    // A definition that cannot be built says why.
    let e = CurveDef::SimmSpline {
        x: vec![0.0],
        y: vec![1.0],
    }
    .curve()
    .unwrap_err()
    .to_string();
    assert!(e.contains("at least 2 points"), "{e}");
}

#[test]
fn bad_points_are_errors() {
    let e = Curve::simm_spline(&[0.0], &[1.0]).unwrap_err().to_string();
    assert!(e.contains("at least 2 points"), "{e}");
    let e = Curve::simm_spline(&[0.0, 1.0], &[1.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("2 values and y 1"), "{e}");
    let e = Curve::simm_spline(&[0.0, 1.0, 1.0], &[1.0, 2.0, 3.0])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("not strictly increasing") && e.contains("x[2]"),
        "{e}"
    );
    let e = Curve::natural_cubic_spline(&[0.0, 2.0, 1.0], &[1.0, 2.0, 3.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("not strictly increasing"), "{e}");
    let e = Curve::simm_spline(&[0.0, f64::NAN], &[1.0, 2.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("x[1]") && e.contains("finite"), "{e}");
    let e = Curve::simm_spline(&[0.0, 1.0], &[1.0, f64::INFINITY])
        .unwrap_err()
        .to_string();
    assert!(e.contains("y[1]") && e.contains("finite"), "{e}");
    let e = Curve::polynomial(&[]).unwrap_err().to_string();
    assert!(e.contains("at least one coefficient"), "{e}");
    let e = Curve::polynomial(&[1.0, f64::NAN]).unwrap_err().to_string();
    assert!(e.contains("coefficient 1"), "{e}");
}

#[test]
fn nan_input_gives_nan_without_panic() {
    let f = Curve::simm_spline(&KNEE_X, &KNEE_TX).unwrap();
    assert!(f.eval(f64::NAN)[0].is_nan());
    let f = Curve::simm_spline(&[0.0, 1.0, 2.0], &[0.0, 1.0, 0.0]).unwrap();
    assert!(f.eval(f64::NAN)[0].is_nan());
}
