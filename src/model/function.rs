//! OpenSim's functions of one variable, evaluated exactly as OpenSim 4
//! evaluates them: the curves of a CustomJoint's transform axes, of a
//! MovingPathPoint's coordinates and of a CoordinateCouplerConstraint.
//!
//! A [`Curve`] is built once (the spline coefficients are computed then) and
//! evaluated per node by [`Curve::eval`], which returns the value and the
//! first three derivatives, allocates nothing and is generic over [`Real`]
//! (`f64`, or dual numbers for exact directional derivatives). It keeps its
//! definition ([`Curve::definition`], a [`CurveDef`]: the constructor's
//! inputs), which the OpenSim export writes number for number.
//!
//! The semantics, each from the OpenSim (opensim-org/opensim-core) or
//! Simbody (simbody/simbody) source named where it is used:
//!
//! - `Constant`: `OpenSim/Common/Constant.h` (`SimTK::Function::Constant`,
//!   all derivatives 0).
//! - `LinearFunction`: `OpenSim/Common/LinearFunction.h`, coefficients
//!   `[slope, intercept]`, evaluated by `SimTK::Function::Linear`
//!   (`SimTKcommon/include/SimTKcommon/internal/Function.h`).
//! - `PolynomialFunction`: `OpenSim/Common/PolynomialFunction.h`,
//!   coefficients from the highest power to the constant term, evaluated by
//!   `SimTK::Function::Polynomial` (Horner's scheme; the k-th derivative by
//!   Horner's scheme on the differentiated coefficients).
//! - `SimmSpline`: `OpenSim/Common/SimmSpline.cpp`, see [`Curve::simm_spline`].
//! - `NaturalCubicSpline`: OpenSim 4 has no such class; it reads the element
//!   as a `SimmSpline` (`Object::renameType("NaturalCubicSpline",
//!   "SimmSpline")` in `OpenSim/Common/RegisterTypes_osimCommon.cpp`), so
//!   [`Curve::natural_cubic_spline`] is [`Curve::simm_spline`].
//! - `MultiplierFunction`: `OpenSim/Common/MultiplierFunction.cpp`, the inner
//!   function's value and derivatives each times `scale`.

use super::real::{c, Real};

/// `TINY_NUMBER` of `OpenSim/Common/SimmMacros.h`: SimmSpline's smallest
/// interval width.
const TINY_NUMBER: f64 = 0.0000001;
/// `ROUNDOFF_ERROR` of `OpenSim/Common/SimmMacros.h`: SimmSpline returns the
/// end knot's value within this distance of it (`EQUAL_WITHIN_ERROR`).
const ROUNDOFF_ERROR: f64 = 0.0000000000002;

/// A compiled OpenSim function of one variable, with the definition it was
/// built from (what an OpenSim model writes: [`Curve::definition`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    kind: Kind,
    def: CurveDef,
}

/// A curve as it was defined: the inputs of the constructor that built it,
/// as OpenSim writes the function (`Constant`, `LinearFunction`,
/// `PolynomialFunction`, `SimmSpline`, `NaturalCubicSpline`,
/// `MultiplierFunction`). [`CurveDef::curve`] builds the same curve again.
#[derive(Debug, Clone, PartialEq)]
pub enum CurveDef {
    Constant(f64),
    Linear {
        slope: f64,
        intercept: f64,
    },
    /// Highest power first.
    Polynomial(Vec<f64>),
    SimmSpline {
        x: Vec<f64>,
        y: Vec<f64>,
    },
    /// Evaluated as a SimmSpline (see [`Curve::natural_cubic_spline`]).
    NaturalCubicSpline {
        x: Vec<f64>,
        y: Vec<f64>,
    },
    Multiplier {
        scale: f64,
        inner: Box<CurveDef>,
    },
}

impl CurveDef {
    /// The curve of this definition (the constructor it names).
    pub fn curve(&self) -> Result<Curve, CurveError> {
        Ok(match self {
            CurveDef::Constant(v) => Curve::constant(*v),
            CurveDef::Linear { slope, intercept } => Curve::linear(*slope, *intercept),
            CurveDef::Polynomial(c) => Curve::polynomial(c)?,
            CurveDef::SimmSpline { x, y } => Curve::simm_spline(x, y)?,
            CurveDef::NaturalCubicSpline { x, y } => Curve::natural_cubic_spline(x, y)?,
            CurveDef::Multiplier { scale, inner } => Curve::multiplier(*scale, inner.curve()?),
        })
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Kind {
    Constant(f64),
    Linear {
        slope: f64,
        intercept: f64,
    },
    /// `derivatives[k]`: the coefficients of the k-th derivative, highest
    /// power first, as `SimTK::Function::Polynomial::calcDerivative` forms
    /// them (empty when the degree is below k).
    Polynomial {
        derivatives: [Vec<f64>; 4],
    },
    Spline(Spline),
    Multiplier {
        scale: f64,
        inner: Box<Curve>,
    },
}

/// SimmSpline's knots and coefficients: on knot interval k the value is
/// `y[k] + dx (b[k] + dx (c[k] + dx d[k]))`, dx = x - x[k].
#[derive(Debug, Clone, PartialEq)]
struct Spline {
    x: Vec<f64>,
    y: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    d: Vec<f64>,
}

/// `std::max(a, b)` as the `MAX` macro of `SimmMacros.h` does it.
fn cmax(a: f64, b: f64) -> f64 {
    if a < b {
        b
    } else {
        a
    }
}

/// Why a curve's definition is not one: what, and which value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CurveError {
    #[error("a polynomial needs at least one coefficient")]
    NoCoefficients,
    #[error("coefficient {index} = {value} is not a finite number")]
    Coefficient { index: usize, value: f64 },
    #[error("x has {x} values and y {y}; they must have as many")]
    Lengths { x: usize, y: usize },
    #[error("a spline needs at least 2 points, got {0}")]
    TooFewPoints(usize),
    /// `axis` is x or y.
    #[error("{axis}[{index}] = {value} is not a finite number")]
    NotFinite {
        axis: char,
        index: usize,
        value: f64,
    },
    #[error("x is not strictly increasing: x[{index}] = {value} is not above x[{previous_index}] = {previous}")]
    NotIncreasing {
        index: usize,
        value: f64,
        previous_index: usize,
        previous: f64,
    },
}

fn check_points(x: &[f64], y: &[f64]) -> Result<(), CurveError> {
    if x.len() != y.len() {
        return Err(CurveError::Lengths {
            x: x.len(),
            y: y.len(),
        });
    }
    if x.len() < 2 {
        return Err(CurveError::TooFewPoints(x.len()));
    }
    for (i, (&xi, &yi)) in x.iter().zip(y).enumerate() {
        if !xi.is_finite() {
            return Err(CurveError::NotFinite {
                axis: 'x',
                index: i,
                value: xi,
            });
        }
        if !yi.is_finite() {
            return Err(CurveError::NotFinite {
                axis: 'y',
                index: i,
                value: yi,
            });
        }
    }
    for i in 1..x.len() {
        if x[i] <= x[i - 1] {
            return Err(CurveError::NotIncreasing {
                index: i,
                value: x[i],
                previous_index: i - 1,
                previous: x[i - 1],
            });
        }
    }
    Ok(())
}

impl Spline {
    /// `SimmSpline::calcCoefficients()` of `OpenSim/Common/SimmSpline.cpp`,
    /// line for line (Forsythe, Malcolm and Moler's SPLINE): a cubic spline
    /// whose third derivative on the first and last interval equals that of
    /// the cubic through the first (last) four points, from divided
    /// differences; with 3 points the end conditions make the third
    /// derivative zero, so the spline is the parabola through them; with 2
    /// points it is the line through them.
    fn new(x: &[f64], y: &[f64]) -> Spline {
        let n = x.len();
        let (x, y) = (x.to_vec(), y.to_vec());
        let mut b = vec![0.0; n];
        let mut c = vec![0.0; n];
        let mut d = vec![0.0; n];
        if n == 2 {
            let t = cmax(TINY_NUMBER, x[1] - x[0]);
            b[0] = (y[1] - y[0]) / t;
            b[1] = b[0];
            return Spline { x, y, b, c, d };
        }
        let nm1 = n - 1;
        let nm2 = n - 2;
        // Tridiagonal system: b diagonal, d off-diagonal, c right-hand side.
        d[0] = cmax(TINY_NUMBER, x[1] - x[0]);
        c[1] = (y[1] - y[0]) / d[0];
        for i in 1..nm1 {
            d[i] = cmax(TINY_NUMBER, x[i + 1] - x[i]);
            b[i] = 2.0 * (d[i - 1] + d[i]);
            c[i + 1] = (y[i + 1] - y[i]) / d[i];
            c[i] = c[i + 1] - c[i];
        }
        // End conditions: third derivatives at x[0] and x[n-1] from divided
        // differences.
        b[0] = -d[0];
        b[nm1] = -d[nm2];
        c[0] = 0.0;
        c[nm1] = 0.0;
        if n > 3 {
            let d31 = cmax(TINY_NUMBER, x[3] - x[1]);
            let d20 = cmax(TINY_NUMBER, x[2] - x[0]);
            let d1 = cmax(TINY_NUMBER, x[nm1] - x[n - 3]);
            let d2 = cmax(TINY_NUMBER, x[nm2] - x[n - 4]);
            let d30 = cmax(TINY_NUMBER, x[3] - x[0]);
            let d3 = cmax(TINY_NUMBER, x[nm1] - x[n - 4]);
            c[0] = c[2] / d31 - c[1] / d20;
            c[nm1] = c[nm2] / d1 - c[n - 3] / d2;
            c[0] = c[0] * d[0] * d[0] / d30;
            c[nm1] = -c[nm1] * d[nm2] * d[nm2] / d3;
        }
        // Forward elimination.
        for i in 1..n {
            let t = d[i - 1] / b[i - 1];
            b[i] -= t * d[i - 1];
            c[i] -= t * c[i - 1];
        }
        // Back substitution.
        c[nm1] /= b[nm1];
        for j in 0..nm1 {
            let i = nm2 - j;
            c[i] = (c[i] - d[i] * c[i + 1]) / b[i];
        }
        // Polynomial coefficients.
        b[nm1] = (y[nm1] - y[nm2]) / d[nm2] + d[nm2] * (c[nm2] + 2.0 * c[nm1]);
        for i in 0..nm1 {
            b[i] = (y[i + 1] - y[i]) / d[i] - d[i] * (c[i + 1] + 2.0 * c[i]);
            d[i] = (c[i + 1] - c[i]) / d[i];
            c[i] *= 3.0;
        }
        c[nm1] *= 3.0;
        d[nm1] = d[nm2];
        Spline { x, y, b, c, d }
    }

    /// `SimmSpline::calcValue` and `calcDerivative`.
    #[inline]
    fn eval<T: Real>(&self, x: T) -> [T; 4] {
        let s = self;
        let n = s.x.len();
        let xr = x.re();
        // Outside the knots: the line through the end knot with the end
        // slope (second and third derivatives 0).
        if xr < s.x[0] {
            return [(x - s.x[0]) * s.b[0] + s.y[0], c(s.b[0]), c(0.0), c(0.0)];
        }
        if xr > s.x[n - 1] {
            return [
                (x - s.x[n - 1]) * s.b[n - 1] + s.y[n - 1],
                c(s.b[n - 1]),
                c(0.0),
                c(0.0),
            ];
        }
        // Within ROUNDOFF_ERROR of an end knot: that knot's y, b and 2c
        // (the third derivative, which OpenSim does not give, is the end
        // interval's). `h` is zero in the f64 value and carries the dual
        // part, so the derivatives stay consistent.
        let end = if (xr - s.x[0]).abs() <= ROUNDOFF_ERROR {
            Some(0)
        } else if (xr - s.x[n - 1]).abs() <= ROUNDOFF_ERROR {
            Some(n - 1)
        } else {
            None
        };
        if let Some(k) = end {
            let h = x - xr;
            return [
                h * s.b[k] + s.y[k],
                h * (2.0 * s.c[k]) + s.b[k],
                h * (6.0 * s.d[k]) + 2.0 * s.c[k],
                c(6.0 * s.d[k]),
            ];
        }
        // SimmSpline's binary search for the interval [x[k], x[k+1]].
        let mut k = 0;
        if n >= 3 {
            let (mut i, mut j) = (0, n);
            loop {
                k = (i + j) / 2;
                if k + 1 >= n {
                    // Not reached for xr inside the knots; a guard, no panic.
                    k = n - 2;
                    break;
                }
                if xr < s.x[k] {
                    j = k;
                } else if xr > s.x[k + 1] {
                    i = k;
                } else {
                    break;
                }
            }
        }
        let dx = x - s.x[k];
        let (b, cc, d) = (s.b[k], s.c[k], s.d[k]);
        [
            dx * (dx * (dx * d + cc) + b) + s.y[k],
            dx * (dx * 3.0 * d + 2.0 * cc) + b,
            dx * 6.0 * d + 2.0 * cc,
            c(6.0 * d),
        ]
    }
}

impl Curve {
    /// OpenSim `Constant` (`OpenSim/Common/Constant.h`): `value`, all
    /// derivatives zero.
    pub fn constant(value: f64) -> Curve {
        Curve {
            kind: Kind::Constant(value),
            def: CurveDef::Constant(value),
        }
    }

    /// OpenSim `LinearFunction` (`OpenSim/Common/LinearFunction.h`), whose
    /// `coefficients` property is `[slope, intercept]`:
    /// `slope x + intercept` (`SimTK::Function::Linear`).
    pub fn linear(slope: f64, intercept: f64) -> Curve {
        Curve {
            kind: Kind::Linear { slope, intercept },
            def: CurveDef::Linear { slope, intercept },
        }
    }

    /// OpenSim `PolynomialFunction` (`OpenSim/Common/PolynomialFunction.h`):
    /// `coefficients` from the highest power down to the constant term,
    /// `f(x) = a x^n + b x^(n-1) + ... + c` with n = len - 1. Evaluated as
    /// `SimTK::Function::Polynomial` does (Horner's scheme from 0; the k-th
    /// derivative by Horner's scheme on `a_i (n-i)(n-i-1)...(n-i-k+1)`).
    /// At least one coefficient, all finite.
    pub fn polynomial(coefficients: &[f64]) -> Result<Curve, CurveError> {
        if coefficients.is_empty() {
            return Err(CurveError::NoCoefficients);
        }
        if let Some((i, v)) = coefficients
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite())
        {
            return Err(CurveError::Coefficient {
                index: i,
                value: *v,
            });
        }
        let order = coefficients.len() as i64 - 1;
        let derivative = |k: i64| -> Vec<f64> {
            let mut out = Vec::new();
            let mut i = 0i64;
            while i <= order - k {
                let mut coeff = coefficients[i as usize];
                for j in 0..k {
                    coeff *= (order - i - j) as f64;
                }
                out.push(coeff);
                i += 1;
            }
            out
        };
        Ok(Curve {
            kind: Kind::Polynomial {
                derivatives: [derivative(0), derivative(1), derivative(2), derivative(3)],
            },
            def: CurveDef::Polynomial(coefficients.to_vec()),
        })
    }

    /// OpenSim `SimmSpline` (`OpenSim/Common/SimmSpline.cpp`), exactly:
    ///
    /// - coefficients by `SimmSpline::calcCoefficients` (Forsythe, Malcolm
    ///   and Moler's SPLINE): interpolating cubic spline, twice continuously
    ///   differentiable, whose end conditions match the third derivative on
    ///   the first (last) interval to that of the cubic through the first
    ///   (last) four points; 3 points give the parabola through them, 2 the
    ///   line; interval widths below `TINY_NUMBER` = 1e-7 are taken as 1e-7;
    /// - below `x[0]` (above `x[n-1]`): the straight line through the end
    ///   point with the spline's end slope, second derivative 0 (so the
    ///   second derivative jumps at the ends);
    /// - within `ROUNDOFF_ERROR` = 2e-13 of an end knot (and not outside):
    ///   the knot's y, end slope and end second derivative;
    /// - inside: the cubic of the interval SimmSpline's binary search picks.
    ///
    /// OpenSim gives derivatives of order 1 and 2 only; the third derivative
    /// here is the interval cubic's (0 outside the knots).
    ///
    /// x and y as many, at least 2 points, all finite, x strictly increasing.
    pub fn simm_spline(x: &[f64], y: &[f64]) -> Result<Curve, CurveError> {
        check_points(x, y)?;
        Ok(Curve {
            kind: Kind::Spline(Spline::new(x, y)),
            def: CurveDef::SimmSpline {
                x: x.to_vec(),
                y: y.to_vec(),
            },
        })
    }

    /// OpenSim 4's `NaturalCubicSpline`, which is a [`Curve::simm_spline`]:
    /// OpenSim has no natural-cubic-spline class and reads the element as a
    /// SimmSpline (`Object::renameType("NaturalCubicSpline", "SimmSpline")`
    /// in `OpenSim/Common/RegisterTypes_osimCommon.cpp`; the comment there
    /// and in `OpenSim/Common/Test/testNCSpline.cpp` says it "wasn't a
    /// natural cubic spline"). Its end conditions are SimmSpline's, not
    /// zero second derivatives.
    pub fn natural_cubic_spline(x: &[f64], y: &[f64]) -> Result<Curve, CurveError> {
        let mut c = Curve::simm_spline(x, y)?;
        c.def = CurveDef::NaturalCubicSpline {
            x: x.to_vec(),
            y: y.to_vec(),
        };
        Ok(c)
    }

    /// OpenSim `MultiplierFunction` (`OpenSim/Common/MultiplierFunction.cpp`):
    /// the inner function's value and each derivative times `scale`.
    pub fn multiplier(scale: f64, inner: Curve) -> Curve {
        Curve {
            def: CurveDef::Multiplier {
                scale,
                inner: Box::new(inner.def.clone()),
            },
            kind: Kind::Multiplier {
                scale,
                inner: Box::new(inner),
            },
        }
    }

    /// The definition the curve was built from: what an OpenSim model
    /// writes for it, number for number.
    pub fn definition(&self) -> &CurveDef {
        &self.def
    }

    /// Value, first, second and third derivative at `x`, with OpenSim's
    /// extrapolation outside a spline's knots (see [`Curve::simm_spline`]).
    /// Allocates nothing.
    #[inline]
    pub fn eval<T: Real>(&self, x: T) -> [T; 4] {
        match &self.kind {
            Kind::Constant(v) => [c(*v), c(0.0), c(0.0), c(0.0)],
            Kind::Linear { slope, intercept } => {
                [x * *slope + *intercept, c(*slope), c(0.0), c(0.0)]
            }
            Kind::Polynomial { derivatives } => {
                let mut out = [c(0.0); 4];
                for (o, coefficients) in out.iter_mut().zip(derivatives) {
                    let mut value: T = c(0.0);
                    for &a in coefficients {
                        value = value * x + a;
                    }
                    *o = value;
                }
                out
            }
            Kind::Spline(s) => s.eval(x),
            Kind::Multiplier { scale, inner } => {
                let v = inner.eval(x);
                [v[0] * *scale, v[1] * *scale, v[2] * *scale, v[3] * *scale]
            }
        }
    }

    /// Whether the value does not depend on x: a constant, a line of slope
    /// 0, a polynomial whose non-constant coefficients are all 0, a spline
    /// whose y are all equal, or a multiplier of scale 0 or of such a
    /// curve.
    pub fn is_constant(&self) -> bool {
        match &self.kind {
            Kind::Constant(_) => true,
            Kind::Linear { slope, .. } => *slope == 0.0,
            Kind::Polynomial { derivatives } => derivatives[1].iter().all(|&a| a == 0.0),
            Kind::Spline(s) => s.y.iter().all(|&v| v == s.y[0]),
            Kind::Multiplier { scale, inner } => *scale == 0.0 || inner.is_constant(),
        }
    }
}

#[cfg(test)]
mod tests {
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
        -0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227, -0.005435,
        -0.005574, -0.005435, -0.005250,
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
        .unwrap_err().to_string();
        assert!(e.contains("at least 2 points"), "{e}");
    }

    #[test]
    fn bad_points_are_errors() {
        let e = Curve::simm_spline(&[0.0], &[1.0]).unwrap_err().to_string();
        assert!(e.contains("at least 2 points"), "{e}");
        let e = Curve::simm_spline(&[0.0, 1.0], &[1.0]).unwrap_err().to_string();
        assert!(e.contains("2 values and y 1"), "{e}");
        let e = Curve::simm_spline(&[0.0, 1.0, 1.0], &[1.0, 2.0, 3.0]).unwrap_err().to_string();
        assert!(
            e.contains("not strictly increasing") && e.contains("x[2]"),
            "{e}"
        );
        let e = Curve::natural_cubic_spline(&[0.0, 2.0, 1.0], &[1.0, 2.0, 3.0]).unwrap_err().to_string();
        assert!(e.contains("not strictly increasing"), "{e}");
        let e = Curve::simm_spline(&[0.0, f64::NAN], &[1.0, 2.0]).unwrap_err().to_string();
        assert!(e.contains("x[1]") && e.contains("finite"), "{e}");
        let e = Curve::simm_spline(&[0.0, 1.0], &[1.0, f64::INFINITY]).unwrap_err().to_string();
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
}
