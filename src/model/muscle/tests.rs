//! The force-velocity relation and its inverse (smoothness at every join,
//! monotonicity, derivatives against finite differences and dual numbers,
//! the NLP bounds) and the tendon, on sample muscles.

use super::*;
use num_dual::Dual64;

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
    let kink =
        2.0 * m.shortening_rate / (1.0 + b13).powi(2) + 2.0 * m.lengthening_rate / 0.33f64.powi(2);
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
        let fd = (force_velocity_ratio(&m, &s, v + h).0 - force_velocity_ratio(&m, &s, v - h).0)
            / (2.0 * h);
        assert!((d - fd).abs() < 1e-5 * (1.0 + d.abs()), "slope at {v}");
        // Outside both blends and below the yield continuation, it is the
        // exact inverse of ce_velocity.
        if v.abs() > 1.5 * wv && rho < 1.33 - s.yield_margin && (rho - 1.0).abs() > s.branch_blend {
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

/// The sample muscle and variants across the range the problem file
/// allows: narrow and wide blends, small and large yield margins,
/// lengthening constants off the shipped b12 = (Y - 1) b11 / (1 + b13),
/// other Hill constants.
fn variants() -> Vec<(MuscleParams, Smoothing)> {
    let m = sample();
    let s = Smoothing::default();
    let with = |f: &dyn Fn(&mut MuscleParams, &mut Smoothing)| {
        let (mut m, mut s) = (m.clone(), s);
        f(&mut m, &mut s);
        (m, s)
    };
    vec![
        (m.clone(), s),
        with(&|_, s| s.branch_blend = 0.01),
        with(&|_, s| s.branch_blend = 0.24),
        with(&|_, s| s.yield_margin = 0.04),
        with(&|_, s| s.yield_margin = 0.2),
        with(&|m, _| m.lengthening_rate *= 0.5),
        with(&|m, _| m.lengthening_rate *= 2.0),
        with(&|m, _| {
            m.hill_a = 0.1;
            m.lengthening_rate = 0.33 * m.shortening_rate / 1.1;
        }),
        with(&|m, _| {
            m.hill_a = 0.5;
            m.shortening_rate = 2.0;
            m.lengthening_rate = 0.33 * 2.0 / 1.5;
        }),
        // A blend reaching past v_c (w_v = 0.046 > v_c = 0.039, with
        // b12 > w_v and rho_c > 1 + w still): the blend then takes in
        // the continuation.
        with(&|m, s| {
            s.branch_blend = 0.1;
            s.yield_margin = 0.2;
            m.lengthening_rate = 0.06;
        }),
    ]
}

/// CE velocities across the whole admissible range [-b11/b13, V): a
/// uniform grid, a dense one through the blend, points on either side
/// of every join, and points approaching the pole at V.
fn velocities(m: &MuscleParams, s: &Smoothing) -> Vec<f64> {
    let fv = ForceVelocity::new(m, s);
    let (wv, vmax) = (fv.wv(), max_lengthening_speed(m));
    let mut v: Vec<f64> = (0..=4000)
        .map(|i| -vmax + 2.0 * vmax * i as f64 / 4000.0)
        .filter(|v| *v < vmax)
        .collect();
    v.extend((0..=400).map(|i| -1.2 * wv + 2.4 * wv * i as f64 / 400.0));
    for join in [-wv, wv, fv.vc(), 0.0] {
        for d in [1e-12, 1e-9, 1e-6, 1e-3] {
            v.extend([join - d, join + d]);
        }
    }
    v.extend((1..=14).map(|k| vmax * (1.0 - 10f64.powi(-k))));
    v
}

/// Force ratios from 0 to 1e6: logarithmic, dense near isometric, and
/// on either side of the blend's ends and of rho_c.
fn ratios(m: &MuscleParams, s: &Smoothing) -> Vec<f64> {
    let mut r: Vec<f64> = vec![0.0];
    r.extend((0..=1800).map(|i| 10f64.powf(-12.0 + 18.0 * i as f64 / 1800.0)));
    r.extend((0..=2000).map(|i| 0.8 + 0.8 * i as f64 / 2000.0));
    for e in joins_in_rho(m, s).into_iter().chain([1.0]) {
        for d in [1e-12, 1e-9, 1e-6, 1e-3] {
            r.extend([e - d, e + d]);
        }
    }
    r
}

/// The force ratios at the joins: rho(-w_v), rho(w_v), rho_c.
fn joins_in_rho(m: &MuscleParams, s: &Smoothing) -> [f64; 3] {
    let fv = ForceVelocity::new(m, s);
    [fv.short(-fv.wv()).0, fv.long(fv.wv()).0, fv.rc]
}

/// d2 rho / d v2, exactly, from a dual number.
fn d2_ratio(m: &MuscleParams, s: &Smoothing, v: f64) -> f64 {
    force_velocity_ratio(m, s, Dual64::new(v, 1.0)).1.eps
}

#[test]
fn relation_is_strictly_increasing_and_maps_the_range_onto_the_half_line() {
    for (m, s) in variants() {
        let vmax = max_lengthening_speed(&m);
        let mut v = velocities(&m, &s);
        v.sort_by(f64::total_cmp);
        v.dedup();
        let mut prev = (f64::NEG_INFINITY, -1.0);
        for &v in &v {
            let (rho, d) = force_velocity_ratio(&m, &s, v);
            assert!(rho.is_finite() && d > 0.0, "{v}: rho {rho}, slope {d}");
            assert!(
                rho > prev.1 || v - prev.0 < 1e-11,
                "rho must increase: rho({}) = {}, rho({v}) = {rho}",
                prev.0,
                prev.1
            );
            prev = (v, rho);
        }
        let (r0, _) = force_velocity_ratio(&m, &s, -vmax);
        assert!(r0.abs() < 1e-15, "rho(-b11/b13) = {r0}");
        assert!((force_velocity_ratio(&m, &s, 0.0f64).0 - 1.0).abs() < 1e-15);
        assert!(force_velocity_ratio(&m, &s, vmax * (1.0 - 1e-12)).0 > 1e9);
        assert_eq!(force_velocity_ratio(&m, &s, vmax).0, f64::INFINITY);
        // Above rho_c it keeps rising: no saturation at Y any more.
        assert!(force_velocity_ratio(&m, &s, 0.9 * vmax).0 > m.yield_ratio);
    }
}

#[test]
fn relation_derivatives_match_finite_differences() {
    for (m, s) in variants() {
        let vmax = max_lengthening_speed(&m);
        let fv = ForceVelocity::new(&m, &s);
        let joins = [-fv.wv(), fv.wv(), fv.vc()];
        let mut checked = 0;
        for &v in &velocities(&m, &s) {
            // Central differences that stay on one side of every join
            // and away from the pole, with the steps as represented.
            let h = 1e-6 * (vmax - v).min(1.0);
            if joins.iter().any(|j| (v - j).abs() < 2.0 * h) || h < 1e-12 * v.abs().max(1.0) {
                continue;
            }
            let (vp, vm) = (v + h, v - h);
            let (rho, d) = force_velocity_ratio(&m, &s, v);
            let fd = (force_velocity_ratio(&m, &s, vp).0 - force_velocity_ratio(&m, &s, vm).0)
                / (vp - vm);
            assert!(
                (d - fd).abs() < 1e-6 * d.abs().max(1.0),
                "rho' at {v}: {d} vs {fd}"
            );
            let d2 = d2_ratio(&m, &s, v);
            let fd2 = (force_velocity_ratio(&m, &s, vp).1 - force_velocity_ratio(&m, &s, vm).1)
                / (vp - vm);
            let scale = d2.abs().max(d.abs() / (vmax - v).min(1.0)).max(1.0);
            assert!(
                (d2 - fd2).abs() < 1e-5 * scale,
                "rho'' at {v}: {d2} vs {fd2}"
            );
            // The dual number's value and first derivative are the f64 ones.
            let dual = force_velocity_ratio(&m, &s, Dual64::new(v, 1.0));
            assert!((dual.0.re - rho).abs() <= 1e-15 * rho.abs().max(1.0));
            // (to rounding, which grows like 1 / (V - v) near the pole)
            let tol = 1e-13 * (v.abs() / (vmax - v)).max(1.0);
            assert!(
                (dual.0.eps - d).abs() <= tol * d,
                "{v}: {} vs {d}",
                dual.0.eps
            );
            checked += 1;
        }
        assert!(checked > 4000, "{checked} points checked");
    }
}

#[test]
fn relation_is_c2_at_every_join() {
    for (m, s) in variants() {
        let fv = ForceVelocity::new(&m, &s);
        // Without the blend the second derivative would jump at v = 0 by
        // the branches' difference in curvature; at each join it changes
        // by far less than that.
        let kink = (fv.short(0.0f64).1 * 2.0 / fv.b11 + fv.yielding(0.0f64).1 * 2.0 / fv.b12).abs();
        for join in [-fv.wv(), fv.wv(), fv.vc()] {
            let e = 1e-10 * join.abs();
            let (l, r) = (join - e, join + e);
            let (rl, dl) = force_velocity_ratio(&m, &s, l);
            let (rr, dr) = force_velocity_ratio(&m, &s, r);
            let (d2l, d2r) = (d2_ratio(&m, &s, l), d2_ratio(&m, &s, r));
            // Over the distance r - l, value and slope change by no more
            // than their (continuous) derivatives allow.
            let dist = r - l;
            assert!(
                (rr - rl).abs() <= 1.01 * dist * dl.max(dr) + 1e-15 * rl.abs(),
                "value jumps at {join}: {rl} vs {rr}"
            );
            assert!(
                (dr - dl).abs() <= 1.01 * dist * d2l.abs().max(d2r.abs()) + 1e-14 * dl,
                "slope jumps at {join}: {dl} vs {dr}"
            );
            assert!(
                (d2r - d2l).abs() < 1e-6 * kink.max(d2l.abs()),
                "second derivative jumps at {join}: {d2l} vs {d2r} (kink {kink})"
            );
        }
    }
}

#[test]
fn ce_velocity_inverts_the_relation_everywhere() {
    for (m, s) in variants() {
        let mut worst_v: f64 = 0.0;
        for &v in &velocities(&m, &s) {
            let rho = force_velocity_ratio(&m, &s, v).0;
            let back = ce_velocity(&m, &s, rho).0;
            worst_v = worst_v.max((back - v).abs());
            assert!((back - v).abs() < 1e-12, "v {v} -> rho {rho} -> v {back}");
        }
        let mut worst_r: f64 = 0.0;
        for &rho in &ratios(&m, &s) {
            let (v, dv) = ce_velocity(&m, &s, rho);
            let (back, drho) = force_velocity_ratio(&m, &s, v);
            // rho(v) is only as accurate as v is: v's rounding times the
            // slope, which grows like rho^2 near the pole.
            let cond = rho + v.abs() * drho;
            worst_r = worst_r.max((back - rho).abs() / cond);
            assert!(
                (back - rho).abs() <= 4.0 * f64::EPSILON * cond,
                "rho {rho} -> v {v} -> rho {back}"
            );
            // The slopes are reciprocal (rho'(v) is as sensitive to v's
            // rounding as rho is).
            let tol = 1e-13 + 8.0 * f64::EPSILON * v.abs() * drho / rho.max(1.0);
            assert!(
                (dv * drho - 1.0).abs() < tol,
                "slopes at rho {rho}: {dv} {drho}"
            );
        }
        println!(
            "worst |v(rho(v)) - v| {worst_v:.1e}, |rho(v(rho)) - rho| / (rho + |v| rho') {worst_r:.1e}"
        );
        let vmax = max_lengthening_speed(&m);
        assert!(ce_velocity(&m, &s, 1.0f64).0.abs() < 1e-16);
        assert!((ce_velocity(&m, &s, 0.0f64).0 + vmax).abs() < 1e-15);
        assert_eq!(ce_velocity(&m, &s, f64::INFINITY), (vmax, 0.0));
        let big = ce_velocity(&m, &s, 1e300f64);
        assert!(big.0 <= vmax && big.0 > vmax * (1.0 - 1e-12) && big.1 >= 0.0);
        assert!(ce_velocity(&m, &s, f64::NAN).0.is_nan());
    }
}

#[test]
fn ce_velocity_derivatives_are_exact() {
    for (m, s) in variants() {
        let mut prev = f64::NEG_INFINITY;
        let mut rs = ratios(&m, &s);
        rs.sort_by(f64::total_cmp);
        rs.dedup();
        let joins = joins_in_rho(&m, &s);
        let mut worst: f64 = 0.0;
        for &rho in &rs {
            let (v, dv) = ce_velocity(&m, &s, rho);
            assert!(v > prev, "eps' must increase with rho at {rho}");
            prev = v;
            let h = 1e-6 * rho.max(1e-3);
            if joins.iter().any(|j| (rho - j).abs() < 2.0 * h) {
                continue;
            }
            let fd = (ce_velocity(&m, &s, rho + h).0 - ce_velocity(&m, &s, rho - h).0) / (2.0 * h);
            assert!(
                (dv - fd).abs() < 1e-6 * dv.max(1e-3 / rho.max(1.0)),
                "slope at {rho}: {dv} vs {fd}"
            );
            // Dual numbers: the value's derivative is the slope, the
            // slope's derivative the second derivative, -rho''/rho'^3.
            let (dvd, dsd) = ce_velocity(&m, &s, Dual64::new(rho, 1.0));
            assert!((dvd.re - v).abs() <= 1e-15 * v.abs().max(1.0));
            worst = worst.max((dvd.eps - dv).abs() / dv);
            assert!(
                (dvd.eps - dv).abs() <= 1e-12 * dv,
                "{rho}: {} vs {dv}",
                dvd.eps
            );
            let (_, r1) = force_velocity_ratio(&m, &s, v);
            let exact = -d2_ratio(&m, &s, v) / (r1 * r1 * r1);
            assert!(
                (dsd.eps - exact).abs() <= 1e-9 * exact.abs().max(dv),
                "{rho}: {} vs {exact}",
                dsd.eps
            );
            let fd2 = (ce_velocity(&m, &s, rho + h).1 - ce_velocity(&m, &s, rho - h).1) / (2.0 * h);
            assert!(
                (dsd.eps - fd2).abs() < 1e-5 * dsd.eps.abs().max(dv / rho.max(1e-3)),
                "second derivative at {rho}: {} vs {fd2}",
                dsd.eps
            );
        }
        println!("dual slope vs f64 slope: worst relative difference {worst:.1e}");
    }
}

#[test]
fn ce_velocity_is_c2_at_every_join() {
    for (m, s) in variants() {
        for join in joins_in_rho(&m, &s) {
            let e = 1e-10 * join;
            let (l, r) = (join - e, join + e);
            let (vl, dl) = ce_velocity(&m, &s, l);
            let (vr, dr) = ce_velocity(&m, &s, r);
            let d2l = ce_velocity(&m, &s, Dual64::new(l, 1.0)).1.eps;
            let d2r = ce_velocity(&m, &s, Dual64::new(r, 1.0)).1.eps;
            let dist = r - l;
            assert!((vr - vl).abs() <= 1.01 * dist * dl.max(dr) + 1e-15);
            assert!((dr - dl).abs() <= 1.01 * dist * d2l.abs().max(d2r.abs()) + 1e-14 * dl);
            assert!(
                (d2r - d2l).abs() < 1e-6 * d2l.abs().max(dl),
                "second derivative jumps at rho {join}: {d2l} vs {d2r}"
            );
        }
    }
}

#[test]
fn nlp_bounds_are_the_relation_s_range_inside_the_pole() {
    for (m, s) in variants() {
        let vmax = max_lengthening_speed(&m);
        let (lo, hi) = ce_velocity_bounds(&m);
        assert_eq!(lo, -vmax);
        assert!(force_velocity_ratio(&m, &s, lo).0.abs() < 1e-15);
        // Far more than Ipopt's bound relaxation (1e-8 of the bound)
        // inside the pole, where rho is large but finite.
        assert!(vmax - hi > 1e-7 * vmax, "{} below the pole", vmax - hi);
        let r = force_velocity_ratio(&m, &s, hi).0;
        assert!(r > 5e3 && r < 1e7, "rho at the bound {r}");
        assert!((ce_velocity(&m, &s, r).0 - hi).abs() < 1e-12);
    }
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
