//! NERD (Nearly Equal Ripple Derivative) low-pass differentiating FIR filter
//! after Kaiser & Reed (1977), as used by Davy & Audu (1987) to differentiate
//! measured joint angles twice before inverse dynamics (docs/model.md section 7).
//!
//! # Filter
//!
//! The filter is antisymmetric with half-length `N`:
//!
//! ```text
//! y'(n) = (1/dt) Σ_{k=1..N} d_k [x(n+k) - x(n-k)],     H(w) = 2 Σ_{k=1..N} d_k sin(k w)
//! ```
//!
//! where `w` is the frequency in radians per sample (`w = 2 π f dt`, Nyquist at
//! `w = π`) and `H(w)` is the response per unit `dt`: an ideal differentiator has
//! `H(w) = w`.
//!
//! # Design
//!
//! Design parameters ([`NerdDesign`]): half-length `N`, passband edge `B` and
//! transition width `D`, both as fractions of Nyquist, and ripple `delta`.
//! The specification is: `H(w) ≈ w` for `w <= π B` (the passband), `H(w) ≈ 0`
//! for `w >= π (B + D)` (the stopband), with errors of order `delta`.
//!
//! * **Transition width.** Kaiser's relation between length, transition width
//!   and ripple, `N = ceil(K / (2 D) + 0.75)` with `K = 0.13927 (L - 7.95)` for
//!   `L = -20 log10(delta) > 21` (else `K = 1.8445`), is inverted to
//!   `D_w = K / (2 (N - 0.75))` ([`kaiser_transition`]). For `N = 30`,
//!   `delta = 0.01` this is `D_w ≈ 0.0763`. `D_w` is the width over which the
//!   Kaiser window smears a step of the target response; it is the default and
//!   also the smallest transition this `N` and `delta` can achieve. A wider
//!   transition may be requested with [`NerdDesign::transition`].
//! * **Target response** `w T(w)` with `T = 1` in `[0, w_a]`, a **linear** fall
//!   from 1 to 0 across `[w_a, w_b]`, and `T = 0` beyond, where
//!   `w_a = π (B + D_w/2)` and `w_b = π (B + D - D_w/2)`. The window widens each
//!   corner of the target by `± π D_w / 2`, so the *achieved* transition is
//!   `[π B, π (B + D)]` as specified. With the default `D = D_w` the ramp
//!   degenerates into an ideal cutoff at the band centre `w_c = π (B + D_w/2)`,
//!   which is Kaiser's classical window design; the ideal-cutoff coefficients are
//!   then `d_k = [sin(w_c k)/k² - w_c cos(w_c k)/k] / π`.
//!
//!   *Why not a ramp across the whole `[π B, π (B + D)]`?* Measured for `N = 30`,
//!   `B = 0.08`, `delta = 0.01`: windowing such a target (which already spans the
//!   full transition band) widens it again, giving a 12 % gain error at the
//!   passband edge and a stopband level of 16 % of `π B` at `π (B + D)`; the
//!   design here gives about 2 % and 1.7 % respectively (see the tests).
//!   A linear ramp (rather than a raised cosine) was chosen because, for
//!   moderately widened transitions (`D` up to about `2 D_w`), it gave the lower
//!   passband and stopband error of the two in the same measurement.
//! * **Coefficients** `d_k = (1/π) ∫_0^π w T(w) sin(k w) dw`: the flat part in
//!   closed form (`∫ w sin(kw) dw = sin(kw)/k² - w cos(kw)/k`), the ramp by
//!   composite 16-point Gauss–Legendre quadrature with at most 2 rad of phase
//!   `k w` per panel (accurate to rounding, with no cancellation for narrow
//!   ramps).
//! * **Kaiser window** `w_k = I0(α sqrt(1 - (k/N)²)) / I0(α)`, with
//!   `α = 0.1102 (L - 8.7)` for `L > 50`, `0.5842 (L - 21)^0.4 + 0.07886 (L - 21)`
//!   for `21 < L <= 50`, else 0 ([`kaiser_alpha`]).
//! * **DC normalisation** ([`DcNormalisation`]). An antisymmetric filter
//!   differentiates linear data exactly iff `Σ 2 k d_k = 1` (its slope
//!   `H'(0)`). The windowed design does not satisfy this: the passband ripple of
//!   amplitude about `delta w_c` has a period of about `2π / N`, so its slope at
//!   DC is of order `delta w_c N` (for `N = 30`, `delta = 0.01` the raw
//!   `Σ 2 k d_k` is 1.090 for `B = 0.08` and 0.904 for `B = 0.05`, see
//!   [`NerdFilter::raw_dc_gain`]). [`NerdFilter::design`] therefore corrects the
//!   coefficients by the smallest change that makes `Σ 2 k d_k = 1` exactly
//!   ([`DcNormalisation::Linear`]): `Δd_k = c k / (2 Σ k²)`, `c = 1 - Σ 2 k d_k`,
//!   which by Parseval is also the change of least `∫_0^π ΔH(w)² dw`.
//!   Simply rescaling all `d_k` by `1/Σ 2 k d_k` would also fix the slope, but it
//!   multiplies the whole passband by up to 10 % (measured: 8.9 % gain error at
//!   the passband edge for `B = 0.08`, 11 % for `B = 0.05`), whereas the
//!   minimum-norm correction only reshapes the ripple near DC
//!   (2.0 % resp. 3.2 % of `π B`, worst case over the passband).
//!
//!   The remaining ripple is nearly equal in *absolute* terms (about
//!   `delta w_c`), so at low frequencies the *relative* gain error is larger
//!   than `delta`: with `N = 30`, `B = 0.08`, `delta = 0.01` a 2 Hz sinusoid
//!   sampled at 4.5 ms is differentiated with a gain error of -1.9 %.
//!   [`DcNormalisation::Cubic`] (via [`NerdFilter::design_with`]) adds the
//!   condition `Σ k³ d_k = 0`, which makes the filter exact for cubic
//!   polynomials (error `O(w⁵)` at DC), again with the least-norm change: the
//!   2 Hz gain error drops to 0.09 % and the worst relative passband error is
//!   unchanged (3.6 %), at the cost of a higher stopband level (1.5 instead of
//!   1.1 `delta w_c`). [`DcNormalisation::Raw`] keeps the windowed coefficients.
//!
//! # End handling
//!
//! [`NerdFilter::derivative`] returns one value per input sample. Outside the
//! data the signal is continued by **odd (point-symmetric) reflection about each
//! end sample**, `x(-k) = 2 x(0) - x(k)` and `x(L-1+k) = 2 x(L-1) - x(L-1-k)`,
//! repeated as often as needed (which amounts to a periodic continuation plus
//! the linear trend `2 (x(L-1) - x(0))` per period `2 (L-1)`, so any length
//! works). This continuation is exact for linear data, so linear trends are
//! differentiated exactly everywhere, but near the ends (within `N` samples)
//! curvature is not: a quadratic is differentiated exactly only in the interior.
//! [`NerdFilter::derivative_interior`] returns only the `L - 2N` samples with
//! full support, for callers that pad their data themselves.

use std::f64::consts::PI;

use thiserror::Error;

mod kaiser;

pub use kaiser::{attenuation_db, kaiser_alpha, kaiser_transition};
use kaiser::{bessel_i0, flat_integral, gauss_legendre, ramp_integral, GL_ORDER};

/// Largest accepted half-length (gait data need `N` of a few tens).
pub const MAX_HALF_LENGTH: usize = 1024;

/// Smallest accepted ripple: a double-precision FIR cannot do better.
pub const MIN_RIPPLE: f64 = 1e-15;

/// Relative slack when comparing a requested transition with Kaiser's minimum.
const TRANSITION_SLACK: f64 = 1e-9;

/// Errors from designing or applying a NERD filter.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum NerdError {
    /// `half_length` outside `min..=MAX_HALF_LENGTH` (`min` is 1, or 2 with
    /// [`DcNormalisation::Cubic`]).
    #[error("half_length must be in {min}..={max} samples, got {value}")]
    HalfLength {
        /// The value given.
        value: usize,
        /// The smallest accepted value.
        min: usize,
        /// The largest accepted value.
        max: usize,
    },
    /// `passband` not in the open interval (0, 1).
    #[error("passband must be a fraction of Nyquist in (0, 1), got {value}")]
    Passband {
        /// The value given.
        value: f64,
    },
    /// `ripple` not in `[MIN_RIPPLE, 1)`.
    #[error("ripple must be in [{min:e}, 1), got {value}")]
    Ripple {
        /// The value given.
        value: f64,
        /// The smallest accepted value.
        min: f64,
    },
    /// An explicit `transition` outside the achievable range.
    #[error(
        "transition must be a fraction of Nyquist in [{min}, {max}] (at least Kaiser's width \
         for this half_length and ripple, at most 1 - passband), got {value}"
    )]
    Transition {
        /// The value given.
        value: f64,
        /// Kaiser's width `D_w` for the given half-length and ripple.
        min: f64,
        /// `1 - passband`.
        max: f64,
    },
    /// `passband + transition` beyond Nyquist with the default (Kaiser) transition.
    #[error(
        "passband must be at most 1 - transition = {max} (Kaiser transition {transition} for \
         this half_length and ripple), got {value}"
    )]
    PassbandTooWide {
        /// The passband given.
        value: f64,
        /// The transition width in use.
        transition: f64,
        /// The largest passband compatible with it.
        max: f64,
    },
    /// Sampling interval not finite and positive.
    #[error("dt must be a finite sampling interval > 0 s, got {value}")]
    SamplingInterval {
        /// The value given.
        value: f64,
    },
    /// Too few samples for an interior-only derivative.
    #[error("x has {len} samples, but {what} needs at least {min}")]
    SignalTooShort {
        /// Number of samples given.
        len: usize,
        /// Minimum number of samples.
        min: usize,
        /// Which operation (and why that minimum).
        what: &'static str,
    },
}

/// Design parameters of a NERD filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NerdDesign {
    /// Half-length `N` (number of coefficients `d_1..d_N`); the paper uses 30.
    pub half_length: usize,
    /// Passband edge `B` as a fraction of Nyquist, in (0, 1); the paper uses
    /// 0.08 (also 0.05 and 0.1). At sampling interval `dt` the passband ends at
    /// `B / (2 dt)` Hz.
    pub passband: f64,
    /// Ripple `delta`, in `[1e-15, 1)`; the paper uses 0.01. It sets the Kaiser
    /// window's `α` and, with `half_length`, the default transition width.
    pub ripple: f64,
    /// Transition width `D` (fraction of Nyquist) from the passband edge to the
    /// stopband edge. `None` uses Kaiser's relation `D = K / (2 (N - 0.75))`
    /// (the narrowest achievable); an explicit value must be at least that and
    /// at most `1 - passband`.
    pub transition: Option<f64>,
}

impl NerdDesign {
    /// The paper's design (`N = 30`, `delta = 0.01`, Kaiser transition) with the
    /// given passband edge (0.05, 0.08 or 0.1 in the paper).
    pub fn paper(passband: f64) -> Self {
        Self {
            half_length: 30,
            passband,
            ripple: 0.01,
            transition: None,
        }
    }

    /// Checks the parameters and returns the transition width to use.
    pub fn validate(&self) -> Result<f64, NerdError> {
        let n = self.half_length;
        if n == 0 || n > MAX_HALF_LENGTH {
            return Err(NerdError::HalfLength {
                value: n,
                min: 1,
                max: MAX_HALF_LENGTH,
            });
        }
        let b = self.passband;
        if !(b > 0.0 && b < 1.0) {
            return Err(NerdError::Passband { value: b });
        }
        let delta = self.ripple;
        if !(MIN_RIPPLE..1.0).contains(&delta) {
            return Err(NerdError::Ripple {
                value: delta,
                min: MIN_RIPPLE,
            });
        }
        let d_min = kaiser_transition(n, delta);
        match self.transition {
            None => {
                if b + d_min > 1.0 {
                    return Err(NerdError::PassbandTooWide {
                        value: b,
                        transition: d_min,
                        max: 1.0 - d_min,
                    });
                }
                Ok(d_min)
            }
            Some(d) => {
                let max = 1.0 - b;
                if !(d >= d_min * (1.0 - TRANSITION_SLACK) && d <= max) {
                    return Err(NerdError::Transition {
                        value: d,
                        min: d_min,
                        max,
                    });
                }
                Ok(d.max(d_min))
            }
        }
    }
}

impl Default for NerdDesign {
    /// The paper's main design: `N = 30`, `B = 0.08`, `delta = 0.01`.
    fn default() -> Self {
        Self::paper(0.08)
    }
}

/// How the windowed coefficients are corrected at DC (see the module
/// documentation). Every correction is the least-norm change of the
/// coefficients (equivalently, by Parseval, of least `∫_0^π ΔH(w)² dw`) that
/// meets its conditions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DcNormalisation {
    /// The Kaiser-windowed coefficients as designed (`Σ 2 k d_k ≠ 1` in general).
    Raw,
    /// `Σ 2 k d_k = 1`: unit derivative gain at DC, exact for linear (and, in the
    /// interior, quadratic) data. The default.
    #[default]
    Linear,
    /// `Σ 2 k d_k = 1` and `Σ k³ d_k = 0`: exact for cubic polynomials in the
    /// interior. Needs `half_length >= 2`.
    Cubic,
}

impl DcNormalisation {
    /// The name used in problem files and `solution.json` (`raw`, `linear`, `cubic`).
    pub fn name(&self) -> &'static str {
        match self {
            DcNormalisation::Raw => "raw",
            DcNormalisation::Linear => "linear",
            DcNormalisation::Cubic => "cubic",
        }
    }
}

/// A designed NERD differentiating filter.
#[derive(Debug, Clone, PartialEq)]
pub struct NerdFilter {
    design: NerdDesign,
    transition: f64,
    window_transition: f64,
    alpha: f64,
    normalisation: DcNormalisation,
    raw_dc_gain: f64,
    coefficients: Vec<f64>,
}

impl NerdFilter {
    /// Designs the filter with the default [`DcNormalisation::Linear`]
    /// (`Σ 2 k d_k = 1`); see the module documentation for the method.
    pub fn design(design: &NerdDesign) -> Result<Self, NerdError> {
        Self::design_with(design, DcNormalisation::default())
    }

    /// Designs the filter with the given DC normalisation.
    pub fn design_with(
        design: &NerdDesign,
        normalisation: DcNormalisation,
    ) -> Result<Self, NerdError> {
        let n = design.half_length;
        if normalisation == DcNormalisation::Cubic && n == 1 {
            return Err(NerdError::HalfLength {
                value: n,
                min: 2,
                max: MAX_HALF_LENGTH,
            });
        }
        let transition = design.validate()?;
        let window_transition = kaiser_transition(n, design.ripple);
        let alpha = kaiser_alpha(design.ripple);

        // Target: flat to w_a, linear ramp to w_b, zero beyond.
        let w_a = PI * (design.passband + 0.5 * window_transition);
        let w_b = (PI * (design.passband + transition - 0.5 * window_transition)).max(w_a);
        let (nodes, weights) = gauss_legendre(GL_ORDER);

        let i0_alpha = bessel_i0(alpha);
        let nf = n as f64;
        let mut coefficients: Vec<f64> = (1..=n)
            .map(|k| {
                let kf = k as f64;
                let ideal =
                    (flat_integral(kf, w_a) + ramp_integral(kf, w_a, w_b, &nodes, &weights)) / PI;
                let r = kf / nf;
                let window = bessel_i0(alpha * (1.0 - r * r).max(0.0).sqrt()) / i0_alpha;
                ideal * window
            })
            .collect();

        let raw_dc_gain = dc_gain(&coefficients);
        normalise(&mut coefficients, normalisation);

        Ok(Self {
            design: *design,
            transition,
            window_transition,
            alpha,
            normalisation,
            raw_dc_gain,
            coefficients,
        })
    }

    /// The design parameters this filter was built from.
    pub fn parameters(&self) -> &NerdDesign {
        &self.design
    }

    /// The DC normalisation applied.
    pub fn normalisation(&self) -> DcNormalisation {
        self.normalisation
    }

    /// Coefficients `d_1..d_N` (index 0 holds `d_1`), after DC normalisation.
    pub fn coefficients(&self) -> &[f64] {
        &self.coefficients
    }

    /// Half-length `N`.
    pub fn half_length(&self) -> usize {
        self.coefficients.len()
    }

    /// Passband edge `B` (fraction of Nyquist).
    pub fn passband(&self) -> f64 {
        self.design.passband
    }

    /// Transition width `D` in use (fraction of Nyquist): stopband from `B + D`.
    pub fn transition(&self) -> f64 {
        self.transition
    }

    /// Kaiser's transition width `D_w` for this half-length and ripple.
    pub fn window_transition(&self) -> f64 {
        self.window_transition
    }

    /// Kaiser window parameter `α`.
    pub fn kaiser_alpha(&self) -> f64 {
        self.alpha
    }

    /// `Σ 2 k d_k` of the windowed coefficients before DC normalisation (after
    /// [`DcNormalisation::Linear`] or [`DcNormalisation::Cubic`] it is 1 up to
    /// rounding).
    pub fn raw_dc_gain(&self) -> f64 {
        self.raw_dc_gain
    }

    /// Passband edge in Hz at sampling interval `dt` (s): `B / (2 dt)`.
    pub fn passband_hz(&self, dt: f64) -> f64 {
        self.design.passband / (2.0 * dt)
    }

    /// Stopband edge in Hz at sampling interval `dt` (s): `(B + D) / (2 dt)`.
    pub fn stopband_hz(&self, dt: f64) -> f64 {
        (self.design.passband + self.transition) / (2.0 * dt)
    }

    /// Frequency response per unit `dt`, `H(w) = 2 Σ d_k sin(k w)`, at `w` in
    /// radians per sample (an ideal differentiator gives `w`).
    pub fn response(&self, w: f64) -> f64 {
        2.0 * self
            .coefficients
            .iter()
            .enumerate()
            .map(|(k, d)| d * ((k + 1) as f64 * w).sin())
            .sum::<f64>()
    }

    /// White-noise gain `sqrt(2 Σ d_k²)`: the derivative of white noise of
    /// standard deviation `σ` has standard deviation `σ sqrt(2 Σ d_k²) / dt`
    /// (central differences: `σ / (sqrt(2) dt)`).
    pub fn noise_gain(&self) -> f64 {
        (2.0 * self.coefficients.iter().map(|d| d * d).sum::<f64>()).sqrt()
    }

    /// Derivative of the samples `x` taken every `dt` seconds, one value per
    /// sample, with odd reflection about each end sample (see the module
    /// documentation: exact for linear data everywhere). An empty `x` gives an
    /// empty result; a single sample gives 0.
    pub fn derivative(&self, x: &[f64], dt: f64) -> Result<Vec<f64>, NerdError> {
        let inv_dt = inverse_dt(dt)?;
        let n = self.half_length();
        let len = x.len();
        if len == 0 {
            return Ok(Vec::new());
        }
        let mut padded = Vec::with_capacity(len + 2 * n);
        padded.extend((0..len + 2 * n).map(|j| odd_extension(x, j as isize - n as isize)));
        let mut out = vec![0.0; len];
        self.apply(&padded, inv_dt, &mut out);
        Ok(out)
    }

    /// Derivative at the `x.len() - 2N` samples with full filter support, i.e.
    /// output `m` is the derivative at sample `m + N`. Needs at least `2N + 1`
    /// samples.
    pub fn derivative_interior(&self, x: &[f64], dt: f64) -> Result<Vec<f64>, NerdError> {
        let inv_dt = inverse_dt(dt)?;
        let n = self.half_length();
        let min = 2 * n + 1;
        if x.len() < min {
            return Err(NerdError::SignalTooShort {
                len: x.len(),
                min,
                what: "derivative_interior (2 * half_length + 1)",
            });
        }
        let mut out = vec![0.0; x.len() - 2 * n];
        self.apply(x, inv_dt, &mut out);
        Ok(out)
    }

    /// Second derivative: [`derivative`](Self::derivative) applied twice (odd
    /// reflection at each pass; samples within `2N` of an end are affected by
    /// the end handling).
    pub fn second_derivative(&self, x: &[f64], dt: f64) -> Result<Vec<f64>, NerdError> {
        let first = self.derivative(x, dt)?;
        self.derivative(&first, dt)
    }

    /// Second derivative at the `x.len() - 4N` samples with full support
    /// ([`derivative_interior`](Self::derivative_interior) applied twice):
    /// output `m` belongs to sample `m + 2N`. Needs at least `4N + 1` samples.
    pub fn second_derivative_interior(&self, x: &[f64], dt: f64) -> Result<Vec<f64>, NerdError> {
        let n = self.half_length();
        let min = 4 * n + 1;
        if x.len() < min {
            inverse_dt(dt)?;
            return Err(NerdError::SignalTooShort {
                len: x.len(),
                min,
                what: "second_derivative_interior (4 * half_length + 1)",
            });
        }
        let first = self.derivative_interior(x, dt)?;
        self.derivative_interior(&first, dt)
    }

    /// Convolution core: `out[m] = inv_dt Σ d_k (x[m+N+k] - x[m+N-k])`, with
    /// `x.len() == out.len() + 2N`.
    fn apply(&self, x: &[f64], inv_dt: f64, out: &mut [f64]) {
        let n = self.half_length();
        debug_assert_eq!(x.len(), out.len() + 2 * n);
        for (m, y) in out.iter_mut().enumerate() {
            let centre = m + n;
            let ahead = &x[centre + 1..=centre + n];
            let behind = &x[centre - n..centre];
            let mut acc = 0.0;
            // d_k pairs x[centre + k] with x[centre - k] = behind[n - k].
            for ((d, a), b) in self.coefficients.iter().zip(ahead).zip(behind.iter().rev()) {
                acc += d * (a - b);
            }
            *y = acc * inv_dt;
        }
    }
}

/// Least-norm correction of `d` (in place) to the conditions of `mode`.
///
/// The conditions are written with `u_k = k/N` (for conditioning):
/// `Σ u_k d_k = 1/(2N)` (unit DC slope) and, for `Cubic`, `Σ u_k³ d_k = 0`. The
/// least-norm change is `Δd = Σ_j λ_j c_j` over the condition vectors `c_j`, with
/// the Gram system `G λ = residual`.
fn normalise(d: &mut [f64], mode: DcNormalisation) {
    let n = d.len() as f64;
    let u = |k: usize| (k + 1) as f64 / n;
    match mode {
        DcNormalisation::Raw => {}
        DcNormalisation::Linear => {
            let (mut g, mut r) = (0.0, 1.0 / (2.0 * n));
            for (k, dk) in d.iter().enumerate() {
                g += u(k) * u(k);
                r -= u(k) * dk;
            }
            let lambda = r / g;
            for (k, dk) in d.iter_mut().enumerate() {
                *dk += lambda * u(k);
            }
        }
        DcNormalisation::Cubic => {
            let (mut g11, mut g12, mut g22) = (0.0, 0.0, 0.0);
            let (mut r1, mut r2) = (1.0 / (2.0 * n), 0.0);
            for (k, dk) in d.iter().enumerate() {
                let (a, b) = (u(k), u(k).powi(3));
                g11 += a * a;
                g12 += a * b;
                g22 += b * b;
                r1 -= a * dk;
                r2 -= b * dk;
            }
            // G is positive definite for N >= 2 (u and u³ independent); its
            // determinant ratio tends to 4/25 of g11 g22, so no cancellation.
            let det = g11 * g22 - g12 * g12;
            let l1 = (r1 * g22 - g12 * r2) / det;
            let l2 = (g11 * r2 - g12 * r1) / det;
            for (k, dk) in d.iter_mut().enumerate() {
                *dk += l1 * u(k) + l2 * u(k).powi(3);
            }
        }
    }
}

/// `Σ 2 k d_k`, the slope `H'(0)`.
fn dc_gain(coefficients: &[f64]) -> f64 {
    coefficients
        .iter()
        .enumerate()
        .map(|(k, d)| 2.0 * (k + 1) as f64 * d)
        .sum()
}

fn inverse_dt(dt: f64) -> Result<f64, NerdError> {
    if dt.is_finite() && dt > 0.0 {
        Ok(1.0 / dt)
    } else {
        Err(NerdError::SamplingInterval { value: dt })
    }
}

/// Value at (possibly out-of-range) index `i` of the odd-reflected
/// continuation of `x` (non-empty): reflection about `x[0]` and `x[L-1]`, i.e.
/// period `2 (L-1)` plus a trend of `2 (x[L-1] - x[0])` per period.
fn odd_extension(x: &[f64], i: isize) -> f64 {
    let last = x.len() - 1;
    if last == 0 {
        return x[0];
    }
    let p = last as isize;
    let period = 2 * p;
    let q = i.div_euclid(period);
    let r = i.rem_euclid(period);
    let base = if r <= p {
        x[r as usize]
    } else {
        2.0 * x[last] - x[(period - r) as usize]
    };
    base + q as f64 * 2.0 * (x[last] - x[0])
}

#[cfg(test)]
mod tests;
