//! The dual's value against its definition (a direct maximisation), and its
//! gradient and Hessian against central finite differences of its value and
//! gradient, with and without upper bounds.

use super::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn problem(rng: &mut ChaCha8Rng, k: usize, n: usize, bounded: bool) -> Scaled {
    Scaled {
        kept: (0..k).collect(),
        columns: (0..k * n).map(|_| rng.random_range(-1.0..1.0)).collect(),
        rhs: (0..k).map(|_| rng.random_range(-1.0..1.0)).collect(),
        weight_scale: 2.0,
        x_scale: 1.0,
        upper: bounded.then(|| {
            (0..n)
                .map(|i| if i % 2 == 0 { 0.3 } else { f64::INFINITY })
                .collect()
        }),
    }
}

fn at(sp: &SmoothProblem, mu: &[f64]) -> DualPoint {
    let mut point = DualPoint::new(mu.len());
    point.mu.copy_from_slice(mu);
    sp.dual(&mut point);
    point
}

/// Distance of `c_i` from the kinks of `x_i(c)` (0, and the bound).
fn kink_distance(sp: &SmoothProblem, mu: &[f64]) -> f64 {
    (0..sp.weights.len())
        .map(|i| {
            let c = sp.column_dot(i, mu);
            let p = sp.exponent;
            let to_bound = sp.scaled.upper.as_ref().map_or(f64::INFINITY, |u| {
                // c at which x_i(c) reaches u_i.
                let c_u = p * u[i].powf(p - 1.0) / sp.weights[i].powf(p);
                (c - c_u).abs() / c_u.max(1.0)
            });
            c.abs().min(to_bound)
        })
        .fold(f64::INFINITY, f64::min)
}

/// `max_{0 <= x <= u} (c x - (x/a)^p)` by ternary search (the function is
/// concave), independent of the closed form.
fn conjugate(c: f64, a: f64, p: f64, u: f64) -> f64 {
    let g = |x: f64| c * x - (x / a).powf(p);
    let (mut lo, mut hi) = (0.0, u.min(1e3));
    for _ in 0..200 {
        let (m1, m2) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
        if g(m1) < g(m2) {
            lo = m1;
        } else {
            hi = m2;
        }
    }
    g(0.5 * (lo + hi))
        .max(g(0.0))
        .max(if u.is_finite() { g(u) } else { 0.0 })
}

#[test]
fn dual_value_matches_its_definition() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    for case in 0..100 {
        let (k, n, p) = (1 + case % 4, 8, [1.5, 2.0, 3.0, 4.5][case % 4]);
        let sc = problem(&mut rng, k, n, case % 2 == 1);
        let weights: Vec<f64> = (0..n).map(|_| rng.random_range(0.5..2.0)).collect();
        let sp = SmoothProblem::new(&sc, &weights, p);
        let mu: Vec<f64> = (0..k).map(|_| rng.random_range(-2.0..2.0)).collect();
        let mut expected = -(0..k).map(|j| mu[j] * sc.rhs[j]).sum::<f64>();
        for i in 0..n {
            let u = sc.upper.as_ref().map_or(f64::INFINITY, |u| u[i]);
            expected += conjugate(sp.column_dot(i, &mu), sp.weights[i], p, u);
        }
        let psi = at(&sp, &mu).psi;
        assert!(
            (psi - expected).abs() < 1e-9 * (1.0 + expected.abs()),
            "case {case}: ψ {psi} vs definition {expected}"
        );
    }
}

#[test]
fn dual_derivatives_match_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut checked = [0usize; 2];
    let mut clamped_seen = 0;
    for case in 0..200 {
        let k = 1 + case % 4;
        let n = 6 + case % 5;
        let bounded = case % 2 == 1;
        let p = [1.5, 2.0, 3.0, 4.5][case % 4];
        let sc = problem(&mut rng, k, n, bounded);
        let weights: Vec<f64> = (0..n).map(|_| rng.random_range(0.5..2.0)).collect();
        let sp = SmoothProblem::new(&sc, &weights, p);
        let mu: Vec<f64> = (0..k).map(|_| rng.random_range(-2.0..2.0)).collect();
        let h = 1e-6;
        if kink_distance(&sp, &mu) < 1e-3 {
            continue; // a finite difference across a kink proves nothing
        }
        let base = at(&sp, &mu);
        clamped_seen += (0..n)
            .filter(|&i| sp.variable(i, sp.column_dot(i, &mu)).1)
            .count();
        for j in 0..k {
            let mut plus = mu.clone();
            let mut minus = mu.clone();
            plus[j] += h;
            minus[j] -= h;
            let (fp, fm) = (at(&sp, &plus), at(&sp, &minus));
            let scale = 1.0 + base.grad[j].abs();
            let fd = (fp.psi - fm.psi) / (2.0 * h);
            assert!(
                (fd - base.grad[j]).abs() < 1e-6 * scale,
                "case {case}: dψ/dmu_{j} {} vs finite difference {fd}",
                base.grad[j]
            );
            for l in 0..k {
                let fd = (fp.grad[l] - fm.grad[l]) / (2.0 * h);
                let exact = base.hess[l * k + j];
                assert!(
                    (fd - exact).abs() < 1e-5 * (1.0 + exact.abs()),
                    "case {case}: d²ψ/dmu_{l}dmu_{j} {exact} vs finite difference {fd}"
                );
            }
        }
        checked[bounded as usize] += 1;
    }
    assert!(checked[0] > 50 && checked[1] > 50, "checked {checked:?}");
    assert!(
        clamped_seen > 50,
        "only {clamped_seen} variables on their bound"
    );
}
