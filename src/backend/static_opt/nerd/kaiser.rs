//! Kaiser's window method for the NERD design (see the module
//! documentation of `nerd`, "Design"): the attenuation, Kaiser's transition
//! width and window parameter, the Bessel function of the window, and the
//! integrals of the target response (closed form and Gauss–Legendre).

use std::f64::consts::PI;

/// Gauss–Legendre order used for the transition-band integral.
pub(super) const GL_ORDER: usize = 16;

/// Largest phase `k Δw` (radians) covered by one Gauss–Legendre panel.
const GL_MAX_PHASE_PER_PANEL: f64 = 2.0;

/// Stopband attenuation `L = -20 log10(delta)` in dB.
pub fn attenuation_db(ripple: f64) -> f64 {
    -20.0 * ripple.log10()
}

/// Kaiser's transition width `D_w = K / (2 (N - 0.75))` (fraction of Nyquist),
/// the inverse of `N = ceil(K / (2 D) + 0.75)` with `K = 0.13927 (L - 7.95)` for
/// `L = -20 log10(ripple) > 21`, else `K = 1.8445`.
pub fn kaiser_transition(half_length: usize, ripple: f64) -> f64 {
    let l = attenuation_db(ripple);
    let k = if l > 21.0 {
        0.13927 * (l - 7.95)
    } else {
        1.8445
    };
    k / (2.0 * (half_length as f64 - 0.75))
}

/// Kaiser window shape parameter `α` for the given ripple:
/// `0.1102 (L - 8.7)` for `L > 50`, `0.5842 (L - 21)^0.4 + 0.07886 (L - 21)` for
/// `21 < L <= 50`, else 0 (rectangular window).
pub fn kaiser_alpha(ripple: f64) -> f64 {
    let l = attenuation_db(ripple);
    if l > 50.0 {
        0.1102 * (l - 8.7)
    } else if l > 21.0 {
        0.5842 * (l - 21.0).powf(0.4) + 0.07886 * (l - 21.0)
    } else {
        0.0
    }
}

/// Modified Bessel function of the first kind, order 0, by its power series
/// `Σ ((x/2)^m / m!)²` (all terms positive, so no cancellation; converges for
/// the `|x| <= 40` that ripples down to 1e-15 need).
pub(super) fn bessel_i0(x: f64) -> f64 {
    let q = 0.25 * x * x;
    let mut term = 1.0;
    let mut sum = 1.0;
    let mut m = 1.0;
    while term > 1e-17 * sum {
        term *= q / (m * m);
        sum += term;
        m += 1.0;
    }
    sum
}

/// Gauss–Legendre nodes and weights on [-1, 1] (Newton iteration on `P_n`).
pub(super) fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut nodes = Vec::with_capacity(n);
    let mut weights = Vec::with_capacity(n);
    for i in 1..=n {
        let mut x = (PI * (i as f64 - 0.25) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let kf = k as f64;
                let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        nodes.push(x);
        weights.push(2.0 / ((1.0 - x * x) * dp * dp));
    }
    (nodes, weights)
}

/// `∫_0^a w sin(k w) dw` in closed form.
pub(super) fn flat_integral(k: f64, a: f64) -> f64 {
    (k * a).sin() / (k * k) - a * (k * a).cos() / k
}

/// `∫_a^b w (b - w)/(b - a) sin(k w) dw` (the linear ramp) by composite
/// Gauss–Legendre quadrature.
pub(super) fn ramp_integral(k: f64, a: f64, b: f64, nodes: &[f64], weights: &[f64]) -> f64 {
    let width = b - a;
    if width <= 0.0 {
        return 0.0;
    }
    let panels = ((k * width / GL_MAX_PHASE_PER_PANEL).ceil() as usize).max(1);
    let h = width / panels as f64;
    let mut sum = 0.0;
    for p in 0..panels {
        let mid = a + (p as f64 + 0.5) * h;
        for (&x, &wt) in nodes.iter().zip(weights) {
            let w = mid + 0.5 * h * x;
            sum += wt * w * ((b - w) / width) * (k * w).sin();
        }
    }
    0.5 * h * sum
}
