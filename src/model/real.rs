//! The scalar type the model is written over, and smooth helpers.
//!
//! Every model equation is generic over [`Real`], so the same code runs on
//! `f64` (values and the hand-derived Jacobians) and on forward-mode dual
//! numbers (`num_dual::Dual64`, or `DualSVec64<3>` for three directions at
//! once), which turns a hand-derived Jacobian into exact directional second
//! derivatives without a second derivation.

use num_dual::DualNum;

/// A real scalar: `f64`, or a dual number over `f64`.
pub trait Real: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> Real for T {}

/// A constant as a scalar.
#[inline(always)]
pub fn c<T: Real>(v: f64) -> T {
    T::from(v)
}

/// Smooth ramp `w ln(1 + exp(x / w))` (softplus of width `w`) and its slope.
///
/// It tends to `max(x, 0)` as `w -> 0`, is C-infinity, and is evaluated
/// without overflow for large `|x| / w`.
#[inline]
pub fn softplus<T: Real>(x: T, width: f64) -> (T, T) {
    let z = x / width;
    if z.re() > 0.0 {
        // x + w ln(1 + exp(-z))
        let e = (-z).exp();
        (x + (e + 1.0).ln() * width, (e + 1.0).recip())
    } else {
        let e = z.exp();
        ((e + 1.0).ln() * width, e / (e + 1.0))
    }
}

/// Quintic smoothstep from 0 at `lo` to 1 at `hi` (C2: value, first and
/// second derivatives continuous at both ends), and its slope.
#[inline]
pub fn smoothstep<T: Real>(x: T, lo: f64, hi: f64) -> (T, T) {
    let w = hi - lo;
    let u = (x - lo) / w;
    if u.re() <= 0.0 {
        (c(0.0), c(0.0))
    } else if u.re() >= 1.0 {
        (c(1.0), c(0.0))
    } else {
        let u2 = u * u;
        let u3 = u2 * u;
        // 6u^5 - 15u^4 + 10u^3, slope 30 u^2 (u - 1)^2 / w
        let v = u3 * (u * (u * 6.0 - 15.0) + 10.0);
        let du = u2 * (u - 1.0) * (u - 1.0) * (30.0 / w);
        (v, du)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn softplus_and_smoothstep_slopes_match_finite_differences() {
        for &x in &[-3.0f64, -0.1, -1e-3, 0.0, 1e-3, 0.05, 2.0] {
            let h = 1e-7;
            let (_, d): (f64, f64) = softplus(x, 0.02);
            let fd = (softplus(x + h, 0.02).0 - softplus(x - h, 0.02).0) / (2.0 * h);
            assert!((d - fd).abs() < 1e-6, "softplus at {x}: {d} vs {fd}");
            let (_, d): (f64, f64) = smoothstep(x, -0.5, 0.5);
            let fd = (smoothstep(x + h, -0.5, 0.5).0 - smoothstep(x - h, -0.5, 0.5).0) / (2.0 * h);
            assert!((d - fd).abs() < 1e-6, "smoothstep at {x}: {d} vs {fd}");
        }
        assert!((softplus(10.0f64, 0.01).0 - 10.0).abs() < 1e-12);
        assert!(softplus(-10.0f64, 0.01).0 < 1e-12);
    }
}
