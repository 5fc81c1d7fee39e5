//! The four-element muscle of Davy & Audu (1987), Fig. 2: a contractile
//! element (CE) in series with a series elastic element (SE), both in
//! parallel with a parallel elastic element (PE) and a damper (DE).
//!
//! Each function returns a quantity and its derivative(s) side by side, so
//! one formula serves the values, the hand-derived Jacobian and (through dual
//! numbers) the exact second derivatives.

use super::real::{c, smoothstep, softplus, Real};

/// Constants of one muscle (Table 1 of the paper, with the problem file's
/// names), already validated.
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleParams {
    pub name: String,
    /// b1: active-state rate of q(g), 1.
    pub active_state_rate: f64,
    /// b2: width of the length-tension curve.
    pub length_tension_width: f64,
    /// b4 = P: maximum isometric force at optimum length, N.
    pub max_isometric_force: f64,
    /// b5 = L_CE0: optimum contractile-element length, m.
    pub optimal_ce_length: f64,
    /// L_SR: SE rest (slack) length, m.
    pub tendon_slack_length: f64,
    /// L_SO - L_SR: SE stretch at which it carries P, m.
    pub tendon_stretch_at_max_force: f64,
    /// b9: excitation (calcium) rate, 1/s.
    pub excitation_rate: f64,
    /// b11: shortening constant, 1/s (per optimum CE length).
    pub shortening_rate: f64,
    /// b12: lengthening constant, 1/s.
    pub lengthening_rate: f64,
    /// b13: Hill's a/P0.
    pub hill_a: f64,
    /// Force ratio F_SE/F_I at which the yielding branch is singular (1.33).
    pub yield_ratio: f64,
    /// k5: PE scale, N.
    pub parallel_scale: f64,
    /// k6: PE exponent, 1/m.
    pub parallel_exponent: f64,
    /// L0: muscle rest length (PE slack), m.
    pub rest_length: f64,
    /// c: damper coefficient (DE and the dissipation term), N s/m.
    pub damping: f64,
    /// W_m = rho A_m L0: muscle mass for the heat rates, kg.
    pub mass: f64,
    /// f_A: activation heat rate, W/kg.
    pub activation_heat_rate: f64,
    /// f_m: maintenance heat rate, W/kg.
    pub maintenance_heat_rate: f64,
    /// Physiological cross-section area, m^2 (force sharing).
    pub cross_section_area: f64,
}

/// Widths of the documented smooth safeguards (the problem file's
/// `smoothing` section).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Smoothing {
    /// Softplus width of the SE slack region, in units of normalized SE stretch delta.
    pub tendon_slack: f64,
    /// Softplus width of the PE slack region, m.
    pub parallel_slack: f64,
    /// Half-width of the blend between shortening and yielding branches,
    /// in units of the force ratio F_SE/F_I.
    pub branch_blend: f64,
    /// Distance below the yield ratio at which the lengthening branch is
    /// continued by its C2 continuation (see [`ce_velocity`]).
    pub yield_margin: f64,
}

impl Default for Smoothing {
    fn default() -> Self {
        Smoothing {
            tendon_slack: 0.02,
            parallel_slack: 0.002,
            branch_blend: 0.05,
            yield_margin: 0.08,
        }
    }
}

/// e^1.53 - 1: the SE law's value at delta = 1, so b8 = P / (e^1.53 - 1).
pub const SE_EXP: f64 = 1.53;

impl MuscleParams {
    /// b8 = P / (e^1.53 - 1), N (Table 1).
    pub fn se_scale(&self) -> f64 {
        self.max_isometric_force / (SE_EXP.exp() - 1.0)
    }
}

/// Active state q(g) = 1 - 0.995 exp(-b1 g) (7)/(A15) and dq/dg.
#[inline]
pub fn active_state<T: Real>(m: &MuscleParams, calcium: T) -> (T, T) {
    let e = (calcium * (-m.active_state_rate)).exp() * 0.995;
    (c::<T>(1.0) - e, e * m.active_state_rate)
}

/// Length-tension k(eps) = exp(-(eps - 1)^2 / b2) (12)/(A16) and dk/deps.
#[inline]
pub fn length_tension<T: Real>(m: &MuscleParams, ce_length_norm: T) -> (T, T) {
    let d = ce_length_norm - 1.0;
    let k = (-(d * d) / m.length_tension_width).exp();
    (k, k * d * (-2.0 / m.length_tension_width))
}

/// Isometric force F_I = b4 q(g) k(eps) (11)/(A14), with dF_I/dg and dF_I/deps.
#[inline]
pub fn isometric_force<T: Real>(m: &MuscleParams, calcium: T, ce_length_norm: T) -> (T, T, T) {
    isometric_force_of(
        m,
        active_state(m, calcium),
        length_tension(m, ce_length_norm),
    )
}

/// F_I, dF_I/dg and dF_I/deps from (q, dq/dg) of [`active_state`] and
/// (k, dk/deps) of [`length_tension`] already at hand.
#[inline]
pub fn isometric_force_of<T: Real>(
    m: &MuscleParams,
    (q, dq): (T, T),
    (k, dk): (T, T),
) -> (T, T, T) {
    let p = m.max_isometric_force;
    (q * k * p, dq * k * p, q * dk * p)
}

/// SE force (13)-(14) as a function of the muscle-tendon length L and eps:
/// delta = (L - b5 eps - L_SR) / (L_SO - L_SR), F_SE = b8 (exp(1.53 delta+) - 1),
/// where delta+ = softplus(delta) is the smooth stand-in for max(delta, 0): the
/// SE carries no compression, and the kink at slack is rounded over a width
/// `smoothing.tendon_slack` of delta. Returns (F_SE, dF_SE/dL, dF_SE/deps).
#[inline]
pub fn tendon_force<T: Real>(
    m: &MuscleParams,
    s: &Smoothing,
    length: T,
    ce_length_norm: T,
) -> (T, T, T) {
    let range = m.tendon_stretch_at_max_force;
    let delta = (length - ce_length_norm * m.optimal_ce_length - m.tendon_slack_length) / range;
    let (dp, ddp) = softplus(delta, s.tendon_slack);
    // exp_m1 keeps F_SE accurate deep in the slack region, where it is tiny.
    let em1 = (dp * SE_EXP).exp_m1();
    let slope = (em1 + 1.0) * ddp * (m.se_scale() * SE_EXP / range); // dF/dL
    (em1 * m.se_scale(), slope, slope * (-m.optimal_ce_length))
}

/// PE force (17): k5 (exp(k6 (L - L0)+) - 1), with (L - L0)+ the softplus of
/// width `smoothing.parallel_slack`. Returns (F_PE, dF_PE/dL).
#[inline]
pub fn parallel_force<T: Real>(m: &MuscleParams, s: &Smoothing, length: T) -> (T, T) {
    let (sp, dsp) = softplus(length - m.rest_length, s.parallel_slack);
    let em1 = (sp * m.parallel_exponent).exp_m1();
    (
        em1 * m.parallel_scale,
        (em1 + 1.0) * dsp * (m.parallel_scale * m.parallel_exponent),
    )
}

/// Normalized CE velocity eps' as a function of rho = F_SE / F_I, the
/// force-velocity relation (10)/(A8), and d eps'/d rho.
///
/// - shortening (rho < 1): eps' = b11 (rho - 1) / (rho + b13) (Hill);
/// - yielding (rho > 1): eps' = b12 (rho - 1) / (Y - rho), Y = 1.33.
///
/// Safeguards (documented in problems/README.md): the yielding branch is
/// continued beyond rho_c = Y - margin by a C2 continuation that matches its
/// value, slope and curvature at rho_c and rises to the maximum lengthening
/// speed b11/b13 (increasing, bounded, no singularity); and the two branches, which
/// meet with equal slope at rho = 1 only, are blended by a quintic smoothstep
/// over [1 - w, 1 + w], so eps'(rho) has continuous second derivatives.
#[inline]
pub fn ce_velocity<T: Real>(m: &MuscleParams, s: &Smoothing, rho: T) -> (T, T) {
    let w = s.branch_blend;
    if rho.re() <= 1.0 - w {
        shortening_branch(m, rho)
    } else if rho.re() >= 1.0 + w {
        yielding_branch(m, s, rho)
    } else {
        let (fs, dfs) = shortening_branch(m, rho);
        let (fl, dfl) = yielding_branch(m, s, rho);
        let (b, db) = smoothstep(rho, 1.0 - w, 1.0 + w);
        let one = c::<T>(1.0);
        (
            fs * (one - b) + fl * b,
            dfs * (one - b) + dfl * b + db * (fl - fs),
        )
    }
}

/// The force-velocity relation the other way round, for the implicit CE
/// formulation: the force ratio rho = F_SE / F_I at which the CE moves at
/// eps' = v, and d rho / d v. The exact inverse of [`ce_velocity`]'s two
/// branches,
///
/// - shortening (v < 0): rho = (b11 + b13 v) / (b11 - v), 0 at v = -b11/b13;
/// - yielding (v > 0): rho = (b12 + Y v) / (b12 + v), rising to Y;
///
/// blended by a quintic smoothstep over |v| < w b11 / (1 + b13) (w =
/// `smoothing.branch_blend`, the same band of rho as in [`ce_velocity`]),
/// so rho(v) is C2. Defined for v > -b11/b13 (the transcription bounds v).
#[inline]
pub fn force_velocity_ratio<T: Real>(m: &MuscleParams, s: &Smoothing, v: T) -> (T, T) {
    let w = s.branch_blend * m.shortening_rate / (1.0 + m.hill_a);
    let short = |v: T| {
        let den = -v + m.shortening_rate;
        (
            (v * m.hill_a + m.shortening_rate) / den,
            (den * den).recip() * (m.shortening_rate * (1.0 + m.hill_a)),
        )
    };
    let long = |v: T| {
        let den = v + m.lengthening_rate;
        let y = m.yield_ratio;
        (
            (v * y + m.lengthening_rate) / den,
            (den * den).recip() * (m.lengthening_rate * (y - 1.0)),
        )
    };
    if v.re() <= -w {
        short(v)
    } else if v.re() >= w {
        long(v)
    } else {
        let (fs, dfs) = short(v);
        let (fl, dfl) = long(v);
        let (b, db) = smoothstep(v, -w, w);
        let one = c::<T>(1.0);
        (
            fs * (one - b) + fl * b,
            dfs * (one - b) + dfl * b + db * (fl - fs),
        )
    }
}

#[inline]
fn shortening_branch<T: Real>(m: &MuscleParams, rho: T) -> (T, T) {
    let den = rho + m.hill_a;
    let v = (rho - 1.0) / den * m.shortening_rate;
    let dv = (den * den).recip() * (m.shortening_rate * (1.0 + m.hill_a));
    (v, dv)
}

#[inline]
fn yielding_branch<T: Real>(m: &MuscleParams, s: &Smoothing, rho: T) -> (T, T) {
    let y = m.yield_ratio;
    let b12 = m.lengthening_rate;
    let rc = y - s.yield_margin;
    if rho.re() < rc {
        let den = -rho + y;
        (
            (rho - 1.0) / den * b12,
            (den * den).recip() * (b12 * (y - 1.0)),
        )
    } else {
        // C2 continuation at rc that saturates at the maximum lengthening
        // speed V = b11 / b13 (the shortening limit, mirrored):
        //   v = v0 + (V - v0) (1 - 1 / (1 + a x + b x^2)),  x = rho - rc,
        // with a, b chosen to match the branch's slope v1 and curvature v2.
        let d = y - rc;
        let v0 = b12 * (rc - 1.0) / d;
        let v1 = b12 * (y - 1.0) / (d * d);
        let v2 = 2.0 * b12 * (y - 1.0) / (d * d * d);
        let span = m.shortening_rate / m.hill_a - v0;
        let a = v1 / span;
        let b = 0.5 * v2 / span + a * a;
        let x = rho - rc;
        let den = x * (x * b + a) + 1.0;
        let v = (c::<T>(1.0) - den.recip()) * span + v0;
        let dv = (x * (2.0 * b) + a) / (den * den) * span;
        (v, dv)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn sample() -> MuscleParams {
        MuscleParams {
            name: "test".into(),
            active_state_rate: 9.6,
            length_tension_width: 0.11,
            max_isometric_force: 3800.0,
            optimal_ce_length: 0.1,
            tendon_slack_length: 0.16,
            tendon_stretch_at_max_force: 0.008,
            excitation_rate: 11.5,
            shortening_rate: 0.575,
            lengthening_rate: 0.33 * 0.575 / 1.25,
            hill_a: 0.25,
            yield_ratio: 1.33,
            parallel_scale: 5.85,
            parallel_exponent: 15.0,
            rest_length: 0.26,
            damping: 275.0,
            mass: 0.3,
            activation_heat_rate: 40.0,
            maintenance_heat_rate: 60.0,
            cross_section_area: 0.01,
        }
    }

    #[test]
    fn force_velocity_is_c2_and_has_no_singularity() {
        let m = sample();
        let s = Smoothing::default();
        let mut prev = f64::NEG_INFINITY;
        let h = 1e-6;
        for i in 0..4000 {
            let r = i as f64 * 1e-3; // 0 .. 4, well past the yield ratio
            let (v, dv) = ce_velocity(&m, &s, r);
            assert!(v.is_finite() && v > prev, "eps' must increase with rho");
            prev = v;
            let fd = (ce_velocity(&m, &s, r + h).0 - ce_velocity(&m, &s, r - h).0) / (2.0 * h);
            assert!((dv - fd).abs() < 1e-5 * (1.0 + dv.abs()), "slope at {r}");
        }
        // Second derivative continuous: no jump across the joins. Without the
        // blend the branches' curvatures differ at rho = 1 by `kink`; across
        // each join the second derivative changes by far less than that.
        let d2 = |r: f64| (ce_velocity(&m, &s, r + h).1 - ce_velocity(&m, &s, r - h).1) / (2.0 * h);
        let b13 = m.hill_a;
        let kink = 2.0 * m.shortening_rate / (1.0 + b13).powi(2)
            + 2.0 * m.lengthening_rate / 0.33f64.powi(2);
        for &join in &[
            1.0 - s.branch_blend,
            1.0 + s.branch_blend,
            1.33 - s.yield_margin,
        ] {
            let jump = (d2(join + 1e-6) - d2(join - 1e-6)).abs();
            assert!(
                jump < 1e-3 * kink.max(d2(join).abs()),
                "second derivative jumps by {jump} at {join} (kink {kink})"
            );
        }
        // Isometric at rho = 1, maximal shortening speed b11/b13 at rho = 0.
        assert!(ce_velocity(&m, &s, 1.0f64).0.abs() < 1e-12);
        assert!((ce_velocity(&m, &s, 0.0f64).0 + m.shortening_rate / m.hill_a).abs() < 1e-12);
    }

    #[test]
    fn force_velocity_ratio_inverts_ce_velocity_and_is_smooth() {
        let m = sample();
        let s = Smoothing::default();
        let wv = s.branch_blend * m.shortening_rate / (1.0 + m.hill_a);
        let vmax = m.shortening_rate / m.hill_a;
        let h = 1e-7;
        let mut prev = -1.0;
        for i in 1..2000 {
            let v = -vmax + i as f64 * (2.0 * vmax / 2000.0);
            let (rho, d) = force_velocity_ratio(&m, &s, v);
            assert!(rho > prev, "rho must increase with v");
            prev = rho;
            let fd = (force_velocity_ratio(&m, &s, v + h).0
                - force_velocity_ratio(&m, &s, v - h).0)
                / (2.0 * h);
            assert!((d - fd).abs() < 1e-5 * (1.0 + d.abs()), "slope at {v}");
            // Outside both blends and below the yield continuation, it is the
            // exact inverse of ce_velocity.
            if v.abs() > 1.5 * wv
                && rho < 1.33 - s.yield_margin
                && (rho - 1.0).abs() > s.branch_blend
            {
                let back = ce_velocity(&m, &s, rho).0;
                assert!(
                    (back - v).abs() < 1e-9 * (1.0 + v.abs()),
                    "v {v} -> rho {rho} -> {back}"
                );
            }
        }
        assert!(force_velocity_ratio(&m, &s, -vmax).0.abs() < 1e-12);
        assert!((force_velocity_ratio(&m, &s, 0.0f64).0 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn tendon_is_slack_when_short_and_carries_p_at_its_stretch() {
        let m = sample();
        let s = Smoothing::default();
        let l_at_p = m.optimal_ce_length + m.tendon_slack_length + m.tendon_stretch_at_max_force;
        let (f, _, _) = tendon_force(&m, &s, l_at_p, 1.0);
        assert!((f - m.max_isometric_force).abs() < 0.01 * m.max_isometric_force);
        let (f, _, _) = tendon_force(&m, &s, l_at_p - 0.05, 1.0);
        assert!(f.abs() < 1e-6);
    }
}
