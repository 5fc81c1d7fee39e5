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
mod tests;
