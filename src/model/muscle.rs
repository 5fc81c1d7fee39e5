//! The four-element muscle of Davy & Audu (1987), Fig. 2: a contractile
//! element (CE) in series with a series elastic element (SE), both in
//! parallel with a parallel elastic element (PE) and a damper (DE).
//!
//! Each function returns a quantity and its derivative(s) side by side, so
//! one formula serves the values, the hand-derived Jacobian and (through dual
//! numbers) the exact second derivatives.

use super::real::{c, softplus, Real};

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
    /// Half-width w of the blend between the shortening and yielding
    /// branches, in units of the force ratio F_SE/F_I: the branches are
    /// blended over |eps'| < w b11 / (1 + b13), which the isometric slope
    /// maps to rho in about [1 - w, 1 + w] (see [`force_velocity_ratio`]).
    pub branch_blend: f64,
    /// Distance below the yield ratio Y at which the yielding branch is
    /// continued by its C2 continuation to the maximum lengthening speed
    /// (see [`force_velocity_ratio`]).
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

/// Relative distance below the pole V at which [`ce_velocity_bounds`] puts
/// the implicit NLP's upper bound on the CE velocity: a hundred times
/// Ipopt's default bound relaxation (1e-8), so that no iterate reaches the
/// pole, and close enough to admit force ratios of about 1e5 on the shipped
/// muscles (rho grows like 1 / (V - v)).
pub const POLE_GAP: f64 = 1e-6;

/// The maximum lengthening speed V = b11/b13 (normalized, 1/s) of the
/// force-velocity relation: rho(v) tends to infinity as v tends to V. It is
/// the maximum shortening speed b11/b13 mirrored, the speed at which the
/// former explicit continuation saturated.
#[inline]
pub fn max_lengthening_speed(m: &MuscleParams) -> f64 {
    m.shortening_rate / m.hill_a
}

/// Bounds on the CE velocity eps' for the implicit NLP, the relation's
/// admissible range: from the fastest shortening -b11/b13 (rho = 0) to
/// V (1 - [`POLE_GAP`]), strictly below the pole at V = b11/b13.
pub fn ce_velocity_bounds(m: &MuscleParams) -> (f64, f64) {
    let vmax = max_lengthening_speed(m);
    (-vmax, vmax * (1.0 - POLE_GAP))
}

/// The force-velocity relation (10)/(A8), the one definition both CE
/// formulations use: the force ratio rho = F_SE / F_I at which the CE moves
/// at the normalized velocity eps' = v, and d rho / d v. [`ce_velocity`] is
/// its exact inverse.
///
/// - shortening (v < 0, Hill): rho = (b11 + b13 v) / (b11 - v), 0 at the
///   fastest shortening v = -b11/b13;
/// - yielding (0 < v <= v_c): rho = (b12 + Y v) / (b12 + v), the paper's
///   lengthening branch (which alone would only approach Y = 1.33 as
///   v -> infinity), up to v_c = b12 (rho_c - 1) / (Y - rho_c), where it
///   reaches rho_c = Y - `smoothing.yield_margin`;
/// - continuation (v_c < v < V, V = b11/b13 the maximum lengthening speed):
///   rho = rho_c + x, x >= 0 the root of g(x) = (V - v_c) / (V - v) with
///   g(x) = 1 + a x (1 + 2 gamma x) / (1 + gamma x). With
///   a = v1 / (V - v_c) and gamma = a + 1 / (Y - rho_c), v1 the yielding
///   branch's d eps'/d rho at rho_c, rho has continuous first and second
///   derivatives at v_c; g's slope rises from a to 2a, so rho rises without
///   bound as v -> V, like (V - v_c) / (2 a (V - v)).
///
/// The shortening and yielding branches meet at v = 0 (rho = 1) with equal
/// slope (when b12 = (Y - 1) b11 / (1 + b13), as in the shipped files) but
/// different curvature, and are blended by the quintic smoothstep
/// S(u) = 6u^5 - 15u^4 + 10u^3 over |v| < w_v = w b11 / (1 + b13),
/// w = `smoothing.branch_blend` (the band the isometric slope maps to rho in
/// about [1 - w, 1 + w]). So rho(v) is C2 and strictly increasing and maps
/// [-b11/b13, V) onto [0, infinity). Below -b11/b13 the Hill branch goes on
/// (rho < 0); at and above V there is no finite rho, and the result is
/// +infinity. (Requires b12 > w_v, so that the yielding branch's pole at
/// v = -b12 is outside the blend, and v_c < V.)
#[inline]
pub fn force_velocity_ratio<T: Real>(m: &MuscleParams, s: &Smoothing, v: T) -> (T, T) {
    ForceVelocity::new(m, s).ratio(v)
}

/// Normalized CE velocity eps' as a function of rho = F_SE / F_I, and
/// d eps' / d rho: the exact inverse of [`force_velocity_ratio`], for the
/// explicit CE formulation eps' = v(F_SE / F_I).
///
/// On the three branches the inverse has a closed form, evaluated in `T`:
///
/// - rho <= rho(-w_v): Hill, eps' = b11 (rho - 1) / (rho + b13), -b11/b13 at
///   rho = 0;
/// - rho(w_v) <= rho <= rho_c: yielding, eps' = b12 (rho - 1) / (Y - rho);
/// - rho > rho_c: eps' = V - (V - v_c) / g(rho - rho_c), rising to V.
///
/// Inside the blend (rho(-w_v) < rho < rho(w_v)), which has none, a
/// bracketed Newton iteration on rho(v) = rho in f64, started from the
/// smoothstep blend of the two branches' inverses, gives v0 (three
/// evaluations of rho(v) on the shipped muscles), and one more Newton step
/// taken in `T`, v = v0 + (rho - rho(v0)) / rho'(v0), with d eps'/d rho =
/// 1 / rho'(v) evaluated in `T`, makes the value exact to rounding and gives
/// dual numbers the exact derivative and second derivative
/// (-rho'' / rho'^3). Defined for rho > -b13 (F_SE, F_I >= 0 keep
/// rho >= 0); rho = +infinity gives V.
#[inline]
pub fn ce_velocity<T: Real>(m: &MuscleParams, s: &Smoothing, rho: T) -> (T, T) {
    let fv = ForceVelocity::new(m, s);
    let r = rho.re();
    // Which piece, by cross-multiplied comparisons (no divisions).
    let (opb, wb) = (1.0 + fv.b13, fv.w * fv.b11);
    if r.is_nan() || r * (opb + fv.w) <= opb - fv.b13 * fv.w {
        // r <= rho(-w_v) = (1 + b13 - b13 w) / (1 + b13 + w), or NaN.
        return fv.short_inverse(rho);
    }
    let above_blend = if fv.blend_ends_before_vc() {
        // r >= rho(w_v), rho(w_v) on the yielding branch.
        r * (fv.b12 * opb + wb) >= fv.b12 * opb + fv.y * wb
    } else {
        r >= fv.long(fv.wv()).0
    };
    if above_blend {
        return if r <= fv.rc {
            fv.yielding_inverse(rho)
        } else {
            fv.continuation().velocity(rho)
        };
    }
    let (v0, r0, d0) = fv.solve_blend(r);
    let v = (rho - r0) * d0.recip() + v0;
    let (_, d) = fv.ratio(v);
    (v, d.recip())
}

/// Newton iterations of [`ce_velocity`] in the blend at most (each step
/// either Newton's or, if that leaves the bracket, a bisection).
const MAX_NEWTON: usize = 60;
/// Newton stops when its next step is below this fraction of w_v (about 1e-15
/// in eps' on the shipped muscles, some ten times rounding): v0 is then
/// converged, the step taken in `T` corrects the value by rounding only, and
/// the dual part of the value, d rho / rho'(v0), is the derivative at the
/// returned point to about 1e-14.
const NEWTON_TOL: f64 = 1e-13;

/// The force-velocity relation's constants for one muscle (no divisions:
/// each piece computes what it needs).
#[derive(Debug, Clone, Copy)]
struct ForceVelocity {
    b11: f64,
    b12: f64,
    b13: f64,
    y: f64,
    /// `smoothing.branch_blend`.
    w: f64,
    /// rho_c = Y - yield margin, where the continuation starts.
    rc: f64,
}

/// Constants of the continuation beyond (v_c, rho_c).
#[derive(Debug, Clone, Copy)]
struct Continuation {
    rc: f64,
    vc: f64,
    /// The maximum lengthening speed V.
    vmax: f64,
    /// V - v_c.
    span: f64,
    a: f64,
    gamma: f64,
}

/// Quintic smoothstep S(u) and dS/du on [0, 1].
#[inline]
fn quintic<T: Real>(u: T) -> (T, T) {
    let u2 = u * u;
    let um = -u + 1.0;
    (u2 * u * (u * (u * 6.0 - 15.0) + 10.0), u2 * um * um * 30.0)
}

impl ForceVelocity {
    #[inline]
    fn new(m: &MuscleParams, s: &Smoothing) -> Self {
        ForceVelocity {
            b11: m.shortening_rate,
            b12: m.lengthening_rate,
            b13: m.hill_a,
            y: m.yield_ratio,
            w: s.branch_blend,
            rc: m.yield_ratio - s.yield_margin,
        }
    }

    /// Half-width w_v of the blend, in eps'.
    #[inline]
    fn wv(&self) -> f64 {
        self.w * self.b11 / (1.0 + self.b13)
    }

    /// v_c, the yielding branch's velocity at rho_c.
    #[cfg(test)]
    fn vc(&self) -> f64 {
        self.b12 * (self.rc - 1.0) / (self.y - self.rc)
    }

    /// Whether w_v <= v_c, so that the blend involves the yielding branch
    /// only (on all shipped muscles).
    #[inline]
    fn blend_ends_before_vc(&self) -> bool {
        self.w * self.b11 * (self.y - self.rc) <= self.b12 * (self.rc - 1.0) * (1.0 + self.b13)
    }

    /// Hill's shortening branch rho(v) and its slope.
    #[inline]
    fn short<T: Real>(&self, v: T) -> (T, T) {
        let inv = (-v + self.b11).recip();
        (
            (v * self.b13 + self.b11) * inv,
            inv * inv * (self.b11 * (1.0 + self.b13)),
        )
    }

    /// Its inverse eps'(rho) and slope.
    #[inline]
    fn short_inverse<T: Real>(&self, rho: T) -> (T, T) {
        let inv = (rho + self.b13).recip();
        (
            (rho - 1.0) * inv * self.b11,
            inv * inv * (self.b11 * (1.0 + self.b13)),
        )
    }

    /// The paper's yielding branch rho(v) and its slope.
    #[inline]
    fn yielding<T: Real>(&self, v: T) -> (T, T) {
        let inv = (v + self.b12).recip();
        (
            (v * self.y + self.b12) * inv,
            inv * inv * (self.b12 * (self.y - 1.0)),
        )
    }

    /// Its inverse eps'(rho) and slope.
    #[inline]
    fn yielding_inverse<T: Real>(&self, rho: T) -> (T, T) {
        let inv = (-rho + self.y).recip();
        (
            (rho - 1.0) * inv * self.b12,
            inv * inv * (self.b12 * (self.y - 1.0)),
        )
    }

    /// The lengthening side: yielding up to v_c, continued beyond.
    #[inline]
    fn long<T: Real>(&self, v: T) -> (T, T) {
        // v <= v_c, cross-multiplied.
        if v.re() * (self.y - self.rc) <= self.b12 * (self.rc - 1.0) {
            self.yielding(v)
        } else {
            self.continuation().ratio(v)
        }
    }

    /// rho(v) and d rho / d v (see [`force_velocity_ratio`]).
    #[inline]
    fn ratio<T: Real>(&self, v: T) -> (T, T) {
        // |v| against w_v = w b11 / (1 + b13), cross-multiplied.
        let (vo, wb) = (v.re() * (1.0 + self.b13), self.w * self.b11);
        if vo <= -wb {
            self.short(v)
        } else if vo >= wb {
            self.long(v)
        } else {
            self.blend(v)
        }
    }

    /// rho(v) inside the blend, |v| < w_v: (1 - S) rho_short + S rho_long
    /// with u = (v + w_v) / (2 w_v), and its slope. One division when the
    /// blend ends before v_c: 1 / (b11 - v), 1 / (b12 + v) and 1 / (2 w_v)
    /// from their product.
    #[inline]
    fn blend<T: Real>(&self, v: T) -> (T, T) {
        let opb = 1.0 + self.b13;
        let two_wb = 2.0 * self.w * self.b11; // 2 w_v (1 + b13)
        let ds = -v + self.b11;
        let dl = v + self.b12;
        let inv = (ds * dl * two_wb).recip();
        let is = dl * inv * two_wb; // 1 / (b11 - v)
        let (fs, dfs) = ((v * self.b13 + self.b11) * is, is * is * (self.b11 * opb));
        let (fl, dfl) = if self.blend_ends_before_vc() {
            let il = ds * inv * two_wb; // 1 / (b12 + v)
            (
                (v * self.y + self.b12) * il,
                il * il * (self.b12 * (self.y - 1.0)),
            )
        } else {
            self.long(v)
        };
        let i2w = ds * dl * inv * opb; // 1 / (2 w_v)
        let u = (v * opb + self.w * self.b11) * (ds * dl * inv); // (v + w_v) / (2 w_v)
        let (b, db) = quintic(u);
        let diff = fl - fs;
        (fs + diff * b, dfs + (dfl - dfs) * b + db * i2w * diff)
    }

    /// The CE velocity v0 in the blend at which rho(v0) = r (rho(-w_v) < r <
    /// rho(w_v)), with rho(v0) and rho'(v0), by Newton's method kept inside
    /// the shrinking bracket [lo, hi].
    fn solve_blend(&self, r: f64) -> (f64, f64, f64) {
        let wv = self.wv();
        let (mut lo, mut hi) = (-wv, wv);
        // Start: the two branches' inverses, blended by the smoothstep at
        // the isometric-slope estimate u = ((r - 1) b11 + w b11) / (2 w b11)
        // of (v + w_v) / (2 w_v).
        let mut v = if r < self.rc {
            let (a, b) = (r + self.b13, -r + self.y);
            let wb2 = 2.0 * self.w * self.b11;
            let inv = (a * b * wb2).recip();
            let vs = (r - 1.0) * self.b11 * b * wb2 * inv;
            let vl = (r - 1.0) * self.b12 * a * wb2 * inv;
            let u = ((r - 1.0) * self.b11 + 0.5 * wb2) * a * b * inv;
            let (s, _) = quintic(u.clamp(0.0, 1.0));
            vs + (vl - vs) * s
        } else {
            0.0
        };
        if !(v > lo && v < hi) {
            v = 0.5 * (lo + hi);
        }
        for _ in 0..MAX_NEWTON {
            let (rv, dv) = self.blend(v);
            let f = rv - r;
            let step = f / dv;
            if step.is_nan() || step.abs() <= NEWTON_TOL * wv || hi - lo <= NEWTON_TOL * wv {
                return (v, rv, dv);
            }
            if f > 0.0 {
                hi = v;
            } else {
                lo = v;
            }
            let next = v - step;
            v = if next > lo && next < hi {
                next
            } else {
                0.5 * (lo + hi)
            };
        }
        let (rv, dv) = self.blend(v);
        (v, rv, dv)
    }

    /// The continuation's constants. With d = Y - rho_c, the yielding
    /// branch's inverse eps'(rho) has at rho_c the value
    /// v_c = b12 (rho_c - 1) / d, the slope v1 = b12 (Y - 1) / d^2 and the
    /// curvature v2 = 2 v1 / d; eps' = V - (V - v_c) / g(x) matches them
    /// when g(0) = 1, g'(0) = a = v1 / (V - v_c) and g''(0) = 2 b with
    /// b = v2 / (2 (V - v_c)) + a^2 = a (1/d + a), that is
    /// gamma = b / a = a + 1/d.
    #[inline]
    fn continuation(&self) -> Continuation {
        let id = (self.y - self.rc).recip();
        let vc = self.b12 * (self.rc - 1.0) * id;
        let vmax = self.b11 / self.b13;
        let span = vmax - vc;
        let a = self.b12 * (self.y - 1.0) * id * id / span;
        Continuation {
            rc: self.rc,
            vc,
            vmax,
            span,
            a,
            gamma: a + id,
        }
    }
}

impl Continuation {
    /// eps'(rho) = V - (V - v_c) / g(rho - rho_c) and its slope, rho > rho_c.
    /// With D = 1 + gamma x and N = D + a x (1 + 2 gamma x), g = N / D and
    /// d eps'/d rho = (V - v_c) a (2 D^2 - 1) / N^2: one division.
    #[inline]
    fn velocity<T: Real>(&self, rho: T) -> (T, T) {
        let x = rho - self.rc;
        if x.re() > 1e150 {
            // V to rounding, slope below 1e-150 (and N^2 would overflow).
            return (c(self.vmax), c(0.0));
        }
        let d = x * self.gamma + 1.0;
        let n = d + x * (x * (2.0 * self.gamma) + 1.0) * self.a;
        let ni = n.recip();
        let q = d * ni; // 1 / g
        (
            -q * self.span + self.vmax,
            (q * q * 2.0 - ni * ni) * (self.span * self.a),
        )
    }

    /// The inverse rho(v) of [`Continuation::velocity`] and its slope,
    /// v_c <= v: with s = g - 1 = (v - v_c) / (V - v), y = gamma x and
    /// kappa = a / gamma, g(x) = 1 + s is the quadratic
    /// 2 kappa y^2 + (kappa - s) y - s = 0; d rho / d v = (dg / dv) / g'(x),
    /// dg / dv = (V - v_c) / (V - v)^2, g'(x) = a (2 - 1 / (1 + y)^2).
    #[inline]
    fn ratio<T: Real>(&self, v: T) -> (T, T) {
        if v.re() >= self.vmax {
            return (c(f64::INFINITY), c(f64::INFINITY));
        }
        let gi = (-v + self.vmax).recip();
        let s = (v - self.vc) * gi;
        let k = self.a / self.gamma;
        let disc = (s * (s + 6.0 * k) + k * k).sqrt();
        // The positive root, without cancellation on either side of s = kappa.
        let y = if s.re() >= k {
            (s - k + disc) * (0.25 / k)
        } else {
            s * 2.0 / (-s + k + disc)
        };
        let y1 = y + 1.0;
        let y12 = y1 * y1;
        (
            y * self.gamma.recip() + self.rc,
            gi * gi * y12 * self.span / ((y12 * 2.0 - 1.0) * self.a),
        )
    }
}

#[cfg(test)]
mod tests;
