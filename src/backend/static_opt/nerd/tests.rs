//! Tests of the NERD filter design and differentiation.

use super::*;
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const DT: f64 = 0.0045;

fn filter(b: f64) -> NerdFilter {
    NerdFilter::design(&NerdDesign::paper(b)).expect("paper design is valid")
}

/// Worst passband error |H(w) - w| over w in (0, π B], and worst relative error.
fn passband_errors(f: &NerdFilter) -> (f64, f64) {
    let wp = PI * f.passband();
    let m = 4000;
    let mut abs = 0.0f64;
    let mut rel = 0.0f64;
    for i in 1..=m {
        let w = wp * i as f64 / m as f64;
        let e = (f.response(w) - w).abs();
        abs = abs.max(e);
        rel = rel.max(e / w);
    }
    (abs, rel)
}

/// Worst |H(w)| over the stopband [π (B + D), π].
fn stopband_level(f: &NerdFilter) -> f64 {
    let ws = PI * (f.passband() + f.transition());
    let m = 4000;
    (0..=m)
        .map(|i| f.response(ws + (PI - ws) * i as f64 / m as f64).abs())
        .fold(0.0, f64::max)
}

/// Gaussian noise by Box–Muller (rand 0.9 without rand_distr).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

fn rms(e: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = e.fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
    (s / n as f64).sqrt()
}

#[test]
fn kaiser_relations() {
    // docs/model.md section 7: N = 30, delta = 0.01 gives D of about 0.076.
    let d = kaiser_transition(30, 0.01);
    assert!((d - 0.13927 * (40.0 - 7.95) / 58.5).abs() < 1e-15);
    assert!((d - 0.0763).abs() < 1e-4, "D = {d}");
    // Round trip through N = ceil(K/(2D) + 0.75).
    let k = 0.13927 * (40.0 - 7.95);
    assert_eq!((k / (2.0 * d) + 0.75 - 1e-9).ceil() as usize, 30);
    // alpha for 40 dB: 0.5842 * 19^0.4 + 0.07886 * 19 = 3.3953.
    assert!((kaiser_alpha(0.01) - 3.3953).abs() < 1e-4);
    assert_eq!(kaiser_alpha(0.1), 0.0);
    let l = attenuation_db(0.005);
    assert!(l > 21.0 && l <= 50.0);
    let expect = 0.5842 * (l - 21.0).powf(0.4) + 0.07886 * (l - 21.0);
    assert!((kaiser_alpha(0.005) - expect).abs() < 1e-12);
    assert!((kaiser_alpha(1e-6) - 0.1102 * (120.0 - 8.7)).abs() < 1e-9);
    // Large ripple (L <= 21): K = 1.8445 and a rectangular window.
    assert!((kaiser_transition(10, 0.2) - 1.8445 / 18.5).abs() < 1e-15);
    let f = NerdFilter::design(&NerdDesign {
        ripple: 0.2,
        ..NerdDesign::paper(0.08)
    })
    .unwrap();
    assert_eq!(f.kaiser_alpha(), 0.0);
    assert!((f.transition() - 1.8445 / 58.5).abs() < 1e-15);
    assert!((dc_gain(f.coefficients()) - 1.0).abs() < 1e-14);
    // Small ripple (L > 50) designs too; its Kaiser width is wider.
    let f = NerdFilter::design(&NerdDesign {
        ripple: 1e-4,
        ..NerdDesign::paper(0.08)
    })
    .unwrap();
    assert!((f.kaiser_alpha() - 0.1102 * (80.0 - 8.7)).abs() < 1e-9);
    assert!(f.transition() > 0.1);
    assert!((dc_gain(f.coefficients()) - 1.0).abs() < 1e-14);
    assert!(passband_errors(&f).0 < 2.0 * 1e-4 * PI * (0.08 + 0.5 * f.transition()));
}

#[test]
fn bessel_i0_values() {
    // Reference values of I0 (Abramowitz & Stegun table 9.8).
    assert_eq!(bessel_i0(0.0), 1.0);
    assert!((bessel_i0(1.0) - 1.266_065_877_752_008_4).abs() < 1e-15);
    assert!((bessel_i0(5.0) / 27.239_871_823_604_44 - 1.0).abs() < 1e-14);
}

#[test]
fn ramp_quadrature_matches_closed_form() {
    // ∫ w (b - w)/(b - a) sin(kw) dw via ∫ w sin = F1, ∫ w² sin = F2.
    let f1 = |k: f64, w: f64| (k * w).sin() / (k * k) - w * (k * w).cos() / k;
    let f2 = |k: f64, w: f64| {
        -w * w * (k * w).cos() / k
            + 2.0 * w * (k * w).sin() / (k * k)
            + 2.0 * (k * w).cos() / (k * k * k)
    };
    let (nodes, weights) = gauss_legendre(GL_ORDER);
    let weight_sum: f64 = weights.iter().sum();
    assert!((weight_sum - 2.0).abs() < 1e-14);
    for &(a, b) in &[(0.3, 0.6), (0.2, 2.9), (1.0, 1.05)] {
        for k in [1.0, 7.0, 30.0, 200.0] {
            let exact = (b * (f1(k, b) - f1(k, a)) - (f2(k, b) - f2(k, a))) / (b - a);
            let quad = ramp_integral(k, a, b, &nodes, &weights);
            assert!(
                (quad - exact).abs() < 1e-13,
                "k={k} a={a} b={b}: {quad} vs {exact}"
            );
        }
    }
}

#[test]
fn default_design_is_ideal_cutoff_at_band_centre() {
    // With D = D_w the ramp degenerates into a step at w_c = π (B + D_w/2):
    // before the DC correction, d_k = [sin(w_c k)/k² - w_c cos(w_c k)/k]/π · w_k.
    let f = filter(0.08);
    let n = 30.0;
    let wc = PI * (0.08 + 0.5 * f.window_transition());
    let alpha = f.kaiser_alpha();
    let mut raw: Vec<f64> = (1..=30)
        .map(|k| {
            let k = k as f64;
            let r = k / n;
            ((wc * k).sin() / (k * k) - wc * (wc * k).cos() / k) / PI
                * bessel_i0(alpha * (1.0 - r * r).sqrt())
                / bessel_i0(alpha)
        })
        .collect();
    let g = dc_gain(&raw);
    assert!((g - f.raw_dc_gain()).abs() < 1e-14);
    let sum_k2: f64 = (1..=30).map(|k| (k * k) as f64).sum();
    for (k, d) in raw.iter_mut().enumerate() {
        *d += (1.0 - g) * (k + 1) as f64 / (2.0 * sum_k2);
    }
    for (a, b) in raw.iter().zip(f.coefficients()) {
        assert!((a - b).abs() < 1e-15);
    }
}

#[test]
fn dc_normalisation_is_exact() {
    for b in [0.05, 0.08, 0.1] {
        let f = filter(b);
        assert!((dc_gain(f.coefficients()) - 1.0).abs() < 1e-14);
        let h = 1e-6;
        assert!((f.response(h) / h - 1.0).abs() < 1e-9);
        println!("B = {b}: raw Σ2k d_k = {:.6}", f.raw_dc_gain());
    }
}

/// Passband and stopband against the specification.
///
/// Window-design theory: a jump of height J in the target gives ripple of
/// about `delta J` on both sides; here J = w_c = π (B + D/2). The raw design
/// measures 1.1-1.3 delta w_c; the DC correction adds a reshaped ripple near
/// DC, measured at most 1.82 delta w_c (B = 0.05), 1.34 (B = 0.08), 0.97
/// (B = 0.1). The tolerances are 2 delta w_c in the passband and 1.5 delta
/// w_c in the stopband (measured 1.27, 1.12, 0.95), plus the relative
/// passband error |H - w| / w measured 4.6 %, 3.6 %, 1.5 %.
#[test]
fn frequency_response_meets_specification() {
    let delta = 0.01;
    for (b, rel_tol) in [(0.05, 0.05), (0.08, 0.04), (0.1, 0.02)] {
        let f = filter(b);
        let wc = PI * (b + 0.5 * f.transition());
        let (abs, rel) = passband_errors(&f);
        let stop = stopband_level(&f);
        println!(
            "B = {b}: D = {:.4}, passband max|H-w| = {abs:.3e} ({:.2} delta w_c, {:.2} % of π B), \
             max rel {:.2} %, stopband max|H| = {stop:.3e} ({:.2} delta w_c, {:.2} % of π B)",
            f.transition(),
            abs / (delta * wc),
            100.0 * abs / (PI * b),
            100.0 * rel,
            stop / (delta * wc),
            100.0 * stop / (PI * b),
        );
        assert!(abs <= 2.0 * delta * wc, "B = {b}: passband error {abs}");
        assert!(rel <= rel_tol, "B = {b}: relative passband error {rel}");
        assert!(stop <= 1.5 * delta * wc, "B = {b}: stopband level {stop}");
    }
    // The paper's B = 0.08: the brief's 2 delta π B stopband bound also holds.
    let f = filter(0.08);
    assert!(stopband_level(&f) < 2.0 * 0.01 * PI * 0.08);
}

#[test]
fn wider_transition_lowers_ripple() {
    // D = 2 D_w: the achieved ripple drops well below delta (measured about
    // 0.3 % of π B in the passband and stopband for B = 0.08).
    let dw = kaiser_transition(30, 0.01);
    let f = NerdFilter::design(&NerdDesign {
        transition: Some(2.0 * dw),
        ..NerdDesign::paper(0.08)
    })
    .unwrap();
    assert_eq!(f.transition(), 2.0 * dw);
    let (abs, _) = passband_errors(&f);
    let stop = stopband_level(&f);
    println!(
        "B = 0.08, D = {:.4}: passband {abs:.3e}, stopband {stop:.3e}",
        2.0 * dw
    );
    assert!(abs < 0.5 * 0.01 * PI * 0.08);
    assert!(stop < 0.5 * 0.01 * PI * 0.08);
}

/// 2 Hz at dt = 0.0045 s: w = 0.0565 rad/sample, well inside the passband
/// (B = 0.08: π B = 0.251 rad/sample, 8.9 Hz). A sinusoid is an
/// eigenfunction of the filter, so in the interior the error is exactly the
/// gain error H(w)/w - 1 (checked to 1e-9 relative); that gain error is the
/// design ripple: -1.9 % with the default (linear) DC normalisation, which
/// the test bounds by the passband specification |H - w| <= 2 delta w_c;
/// 0.09 % with the cubic normalisation, asserted below 2e-3.
#[test]
fn sinusoid_derivative_in_interior() {
    let omega = 2.0 * PI * 2.0;
    let w = omega * DT;
    let x: Vec<f64> = (0..400).map(|i| (omega * i as f64 * DT).sin()).collect();
    for mode in [DcNormalisation::Linear, DcNormalisation::Cubic] {
        let f = NerdFilter::design_with(&NerdDesign::paper(0.08), mode).unwrap();
        let y = f.derivative_interior(&x, DT).unwrap();
        assert_eq!(y.len(), 400 - 60);
        let gain = f.response(w) / w;
        let gain_err = gain - 1.0;
        let mut max_err: f64 = 0.0;
        for (m, v) in y.iter().enumerate() {
            let exact = omega * (omega * (m + 30) as f64 * DT).cos();
            max_err = max_err.max((v - exact).abs());
            // Time-domain result agrees with the frequency response.
            assert!((v - gain * exact).abs() < 1e-9 * omega);
        }
        println!(
            "{mode:?}: 2 Hz gain error H(w)/w - 1 = {gain_err:.3e}, max |error| / amplitude = {:.3e}",
            max_err / omega
        );
        assert!(max_err / omega <= gain_err.abs() * (1.0 + 1e-6) + 1e-12);
        let wc = PI * (0.08 + 0.5 * f.transition());
        assert!(gain_err.abs() * w <= 2.0 * 0.01 * wc);
        match mode {
            DcNormalisation::Cubic => assert!(gain_err.abs() < 2e-3, "{gain_err}"),
            _ => assert!(gain_err.abs() < 2.5e-2, "{gain_err}"),
        }
        // derivative() agrees with derivative_interior() away from the ends.
        let full = f.derivative(&x, DT).unwrap();
        for (m, v) in y.iter().enumerate() {
            assert!((full[m + 30] - v).abs() < 1e-12);
        }
    }
}

#[test]
fn normalisation_variants() {
    let design = NerdDesign::paper(0.08);
    let raw = NerdFilter::design_with(&design, DcNormalisation::Raw).unwrap();
    let lin = NerdFilter::design(&design).unwrap();
    let cub = NerdFilter::design_with(&design, DcNormalisation::Cubic).unwrap();
    assert_eq!(lin.normalisation(), DcNormalisation::Linear);
    assert!((dc_gain(raw.coefficients()) - raw.raw_dc_gain()).abs() < 1e-15);
    assert!(
        (raw.raw_dc_gain() - 1.0).abs() > 0.05,
        "raw gain {}",
        raw.raw_dc_gain()
    );
    assert!((dc_gain(cub.coefficients()) - 1.0).abs() < 1e-14);
    let cubic_moment: f64 = cub
        .coefficients()
        .iter()
        .enumerate()
        .map(|(k, d)| ((k + 1) as f64).powi(3) * d)
        .sum();
    assert!(cubic_moment.abs() < 1e-10, "{cubic_moment}");
    // Cubic data: exact in the interior with the cubic normalisation.
    let x: Vec<f64> = (0..101).map(|i| (i as f64 * DT - 0.2).powi(3)).collect();
    let y = cub.derivative_interior(&x, DT).unwrap();
    for (m, v) in y.iter().enumerate() {
        let t = (m + 30) as f64 * DT - 0.2;
        assert!((v - 3.0 * t * t).abs() < 1e-10);
    }
    // Both corrections change the response only a little (well within the
    // ripple) and the cubic one keeps the specification with the
    // tolerances measured for it (passband 1.93, stopband 1.49 delta w_c).
    let wc = PI * (0.08 + 0.5 * cub.transition());
    let (abs, rel) = passband_errors(&cub);
    let stop = stopband_level(&cub);
    println!(
        "Cubic, B = 0.08: passband {:.2} delta w_c, max rel {:.2} %, stopband {:.2} delta w_c",
        abs / (0.01 * wc),
        100.0 * rel,
        stop / (0.01 * wc)
    );
    assert!(abs <= 2.0 * 0.01 * wc && rel < 0.04 && stop <= 1.6 * 0.01 * wc);
    let e = NerdFilter::design_with(
        &NerdDesign {
            half_length: 1,
            ..design
        },
        DcNormalisation::Cubic,
    )
    .unwrap_err();
    assert!(matches!(
        e,
        NerdError::HalfLength {
            value: 1,
            min: 2,
            ..
        }
    ));
    assert!(e.to_string().contains("half_length"));
}

#[test]
fn linear_function_exact_everywhere() {
    let f = filter(0.08);
    for len in [1usize, 2, 3, 10, 31, 61, 101, 250] {
        let x: Vec<f64> = (0..len).map(|i| 3.0 - 1.7 * i as f64 * DT).collect();
        let y = f.derivative(&x, DT).unwrap();
        assert_eq!(y.len(), len);
        let expect = if len == 1 { 0.0 } else { -1.7 };
        for v in &y {
            assert!((v - expect).abs() < 1e-10, "len {len}: {v}");
        }
    }
    assert!(f.derivative(&[], DT).unwrap().is_empty());
}

#[test]
fn quadratic_exact_in_interior() {
    let f = filter(0.05);
    let x: Vec<f64> = (0..101)
        .map(|i| {
            let t = i as f64 * DT;
            0.5 + 2.0 * t - 7.0 * t * t
        })
        .collect();
    let y = f.derivative(&x, DT).unwrap();
    for (i, v) in y.iter().enumerate().take(101 - 30).skip(30) {
        let t = i as f64 * DT;
        assert!((v - (2.0 - 14.0 * t)).abs() < 1e-10, "sample {i}: {v}");
    }
    let yi = f.derivative_interior(&x, DT).unwrap();
    assert_eq!(yi.len(), 41);
    for (m, v) in yi.iter().enumerate() {
        assert!((v - y[m + 30]).abs() < 1e-12);
    }
    // The second derivative of a quadratic is exact where both passes have
    // full support.
    let z = f.second_derivative_interior(&x, DT);
    assert!(matches!(z, Err(NerdError::SignalTooShort { min: 121, .. })));
    let x2: Vec<f64> = (0..200).map(|i| (i as f64 * DT).powi(2)).collect();
    let z = f.second_derivative_interior(&x2, DT).unwrap();
    assert_eq!(z.len(), 80);
    assert!(z.iter().all(|v| (v - 2.0).abs() < 1e-8));
}

/// Second derivative of a 2 Hz sinusoid: in the interior (4N from the
/// ends) the error is exactly the squared gain error (H/w)² - 1.
#[test]
fn second_derivative_of_sinusoid_in_interior() {
    let omega = 2.0 * PI * 2.0;
    let w = omega * DT;
    let len = 400;
    let x: Vec<f64> = (0..len).map(|i| (omega * i as f64 * DT).sin()).collect();
    for (mode, tol) in [
        (DcNormalisation::Linear, 5e-2),
        (DcNormalisation::Cubic, 4e-3),
    ] {
        let f = NerdFilter::design_with(&NerdDesign::paper(0.08), mode).unwrap();
        let z = f.second_derivative(&x, DT).unwrap();
        let zi = f.second_derivative_interior(&x, DT).unwrap();
        assert_eq!(zi.len(), len - 120);
        let gain = (f.response(w) / w).powi(2);
        let gain_err = gain - 1.0;
        let mut max_err: f64 = 0.0;
        for (m, v) in zi.iter().enumerate() {
            let i = m + 60;
            let exact = -omega * omega * (omega * i as f64 * DT).sin();
            max_err = max_err.max((v - exact).abs());
            assert!((v - gain * exact).abs() < 1e-8 * omega * omega);
            assert!((z[i] - v).abs() < 1e-9);
        }
        let rel = max_err / (omega * omega);
        println!("{mode:?}: 2 Hz second derivative max rel error {rel:.3e}, (H/w)^2 - 1 = {gain_err:.3e}");
        assert!(rel <= gain_err.abs() * (1.0 + 1e-6) + 1e-12);
        assert!(rel < tol, "{mode:?}: {rel}");
    }
}

/// White noise of std sigma = 0.01 (1 % of the amplitude) on a 2 Hz
/// sinusoid. The noise part of the NERD output has standard deviation
/// `sqrt(2 Σ d_k²) sigma / dt` against `sigma / (sqrt 2 dt)` for central
/// differences: ratio 11.2 for B = 0.08, 18 for B = 0.05. The total error
/// also contains the filter's deterministic gain error at 2 Hz (1.9 % of
/// 4π rad/s with the linear normalisation), which at this noise level
/// is comparable with its noise part: the measured total-error ratio is
/// about 7 (linear), 11 (cubic) for B = 0.08.
#[test]
fn noise_rejection_against_central_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(1977);
    let omega = 2.0 * PI * 2.0;
    let sigma = 1e-2;
    let len = 20000;
    let clean: Vec<f64> = (0..len).map(|i| (omega * i as f64 * DT).sin()).collect();
    let exact: Vec<f64> = (0..len)
        .map(|i| omega * (omega * i as f64 * DT).cos())
        .collect();
    let noise: Vec<f64> = (0..len).map(|_| sigma * gaussian(&mut rng)).collect();
    let x: Vec<f64> = clean.iter().zip(&noise).map(|(c, e)| c + e).collect();
    let central = |v: &[f64]| -> Vec<f64> {
        let mut out = vec![0.0; v.len()];
        for i in 1..v.len() - 1 {
            out[i] = (v[i + 1] - v[i - 1]) / (2.0 * DT);
        }
        out
    };
    let interior = 31..len - 31;
    let cd = central(&x);
    let cd_noise = central(&noise);
    let cd_rms = rms(interior.clone().map(|i| cd[i] - exact[i]));
    let cd_noise_rms = rms(interior.clone().map(|i| cd_noise[i]));
    assert!((cd_noise_rms * (2.0f64).sqrt() * DT / sigma - 1.0).abs() < 0.05);
    for (b, mode, min_total_ratio) in [
        (0.08, DcNormalisation::Linear, 6.0),
        (0.08, DcNormalisation::Cubic, 9.5),
        (0.05, DcNormalisation::Linear, 4.0),
        (0.05, DcNormalisation::Cubic, 12.0),
    ] {
        let f = NerdFilter::design_with(&NerdDesign::paper(b), mode).unwrap();
        let y = f.derivative(&x, DT).unwrap();
        let y_noise = f.derivative(&noise, DT).unwrap();
        let nerd_rms = rms(interior.clone().map(|i| y[i] - exact[i]));
        let nerd_noise_rms = rms(interior.clone().map(|i| y_noise[i]));
        let theory = (0.5f64).sqrt() / f.noise_gain();
        let noise_ratio = cd_noise_rms / nerd_noise_rms;
        let ratio = cd_rms / nerd_rms;
        println!(
            "B = {b}, {mode:?}: error RMS central differences {cd_rms:.4} rad/s, NERD {nerd_rms:.4} \
             (ratio {ratio:.2}); noise-only ratio {noise_ratio:.2} (theory {theory:.2})"
        );
        assert!(
            (noise_ratio / theory - 1.0).abs() < 0.1,
            "B = {b}: noise ratio {noise_ratio}"
        );
        assert!(noise_ratio > 10.0);
        assert!(
            ratio > min_total_ratio,
            "B = {b}, {mode:?}: total ratio {ratio}"
        );
    }
}

#[test]
fn bad_designs_name_the_field() {
    let base = NerdDesign::paper(0.08);
    let err = |d: NerdDesign| NerdFilter::design(&d).unwrap_err();

    let e = err(NerdDesign {
        half_length: 0,
        ..base
    });
    assert!(matches!(e, NerdError::HalfLength { value: 0, .. }));
    assert!(e.to_string().contains("half_length"), "{e}");
    assert!(matches!(
        err(NerdDesign {
            half_length: MAX_HALF_LENGTH + 1,
            ..base
        }),
        NerdError::HalfLength { .. }
    ));

    for b in [0.0, -0.1, 1.0, 1.5, f64::NAN] {
        let e = err(NerdDesign {
            passband: b,
            ..base
        });
        assert!(matches!(e, NerdError::Passband { .. }), "{b}: {e:?}");
        assert!(e.to_string().contains("passband") && e.to_string().contains("(0, 1)"));
    }
    for d in [0.0, -0.01, 1.0, 2.0, f64::NAN, 1e-20] {
        let e = err(NerdDesign { ripple: d, ..base });
        assert!(matches!(e, NerdError::Ripple { .. }), "{d}: {e:?}");
        assert!(e.to_string().contains("ripple"), "{e}");
    }
    for t in [0.05, 0.93, f64::NAN, -1.0] {
        let e = err(NerdDesign {
            transition: Some(t),
            ..base
        });
        assert!(matches!(e, NerdError::Transition { .. }), "{t}: {e:?}");
        assert!(e.to_string().contains("transition"), "{e}");
    }
    let e = err(NerdDesign::paper(0.95));
    assert!(matches!(e, NerdError::PassbandTooWide { .. }));
    assert!(e.to_string().contains("passband"), "{e}");

    let f = filter(0.08);
    for dt in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = f.derivative(&[1.0, 2.0], dt).unwrap_err();
        assert!(matches!(e, NerdError::SamplingInterval { .. }));
        assert!(e.to_string().contains("dt"));
    }
    let e = f.derivative_interior(&[0.0; 60], DT).unwrap_err();
    assert_eq!(
        e,
        NerdError::SignalTooShort {
            len: 60,
            min: 61,
            what: "derivative_interior (2 * half_length + 1)"
        }
    );
    assert!(e.to_string().contains("61"));
}

#[test]
fn odd_extension_properties() {
    let x = [1.0, 4.0, 2.0, 5.0];
    // Inside.
    for (i, v) in x.iter().enumerate() {
        assert_eq!(odd_extension(&x, i as isize), *v);
    }
    // Reflection about x[0] and x[3].
    for k in 1..10isize {
        assert!((odd_extension(&x, -k) - (2.0 * x[0] - odd_extension(&x, k))).abs() < 1e-12);
        assert!((odd_extension(&x, 3 + k) - (2.0 * x[3] - odd_extension(&x, 3 - k))).abs() < 1e-12);
    }
}
