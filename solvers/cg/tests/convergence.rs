//! Convergence on problems with known minimisers.

mod common;

use colloc_cg::{minimize, BoundStrategy, Restart, Settings, Status};
use common::*;

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

/// A strictly convex quadratic in n = 50 (condition number 100): with a
/// nearly exact line search, Fletcher-Reeves behaves as linear conjugate
/// gradients and reaches a 1e-8 relative gradient in about n iterations
/// (finite termination, loosely: measured 53), where steepest descent with
/// the same line search needs more than ten times as many.
#[test]
fn quadratic_converges_in_about_n_iterations() {
    let (mut q, x_star) = quadratic_50(1e2);
    let exact = Settings::builder()
        .sigma(1e-3)
        .gradient_tol(0.0)
        .gradient_tol_rel(1e-8)
        .objective_tol(0.0)
        .build()
        .unwrap();
    let r = minimize(&mut q, &[0.0; 50], &exact).unwrap();
    eprintln!(
        "quadratic n = 50: {} iterations, {} evaluations",
        r.iterations, r.evaluations
    );
    assert_eq!(r.status, Status::ConvergedGradient);
    assert!(r.iterations <= 60, "{} iterations", r.iterations);
    // |x - x*| <= |A^-1| |g| <= sqrt(50) ||g||_inf / lambda_min, lambda_min = 1.
    assert!(
        max_diff(&r.x, &x_star) <= 7.1 * r.pg_norm,
        "error {}",
        max_diff(&r.x, &x_star)
    );
    // phi' is linear on a quadratic: the secant or regula-falsi step is
    // exact, so a line search takes two or three evaluations.
    assert!(
        r.evaluations <= 3 * r.iterations + 1,
        "{} evaluations",
        r.evaluations
    );
    assert_eq!(q.evals, r.evaluations);

    let (mut q, _) = quadratic_50(1e2);
    let steepest = Settings {
        restart_every: Some(1),
        ..exact
    };
    let sd = minimize(&mut q, &[0.0; 50], &steepest).unwrap();
    eprintln!("steepest descent: {} iterations", sd.iterations);
    assert!(
        sd.iterations > 10 * r.iterations,
        "steepest descent took {}",
        sd.iterations
    );
    assert!(sd.history.iter().skip(1).all(|p| p.restarted()));
}

/// The same quadratic with the default settings.
#[test]
fn quadratic_converges_with_default_settings() {
    let (mut q, x_star) = quadratic_50(1e2);
    let r = minimize(&mut q, &[0.0; 50], &Settings::default()).unwrap();
    eprintln!(
        "quadratic, defaults: {} {} iterations, {} evaluations",
        r.status, r.iterations, r.evaluations
    );
    assert_eq!(r.status, Status::ConvergedGradient);
    // The default tolerance: max(1e-6, 1e-8 ||P g(x0)||_inf).
    assert!(r.pg_norm <= 1e-6f64.max(1e-8 * r.history[0].pg_norm));
    assert!(r.iterations <= 100, "{} iterations", r.iterations);
    assert!(max_diff(&r.x, &x_star) <= 7.1 * r.pg_norm);
}

/// Restarts every n iterations on an unconstrained quadratic: every restart
/// is at iteration 1 + 50 m, the first the initial one.
#[test]
fn restarts_every_n_iterations_by_default() {
    let (mut q, _) = quadratic_50(1e4);
    let s = Settings::builder()
        .sigma(1e-3)
        .max_iter(400)
        .build()
        .unwrap();
    let r = minimize(&mut q, &[0.0; 50], &s).unwrap();
    assert!(r.iterations > 150, "{} iterations", r.iterations);
    for p in &r.history[1..] {
        let expected = match p.iteration {
            1 => Some(Restart::Initial),
            k if (k - 1) % 50 == 0 => Some(Restart::Periodic),
            _ => None,
        };
        assert_eq!(p.restart, expected, "iteration {}", p.iteration);
    }
}

#[test]
fn restart_period_is_settable() {
    let (mut q, _) = quadratic_50(1e2);
    let s = Settings::builder()
        .restart_every(3)
        .max_iter(30)
        .build()
        .unwrap();
    let r = minimize(&mut q, &[0.0; 50], &s).unwrap();
    assert_eq!(r.iterations, 30);
    for p in &r.history[2..] {
        let periodic = (p.iteration - 1) % 3 == 0;
        assert_eq!(
            p.restart,
            periodic.then_some(Restart::Periodic),
            "iteration {}",
            p.iteration
        );
    }
}

#[test]
fn rosenbrock_2() {
    let mut p = Rosenbrock::new(2);
    let x0 = p.start();
    let r = minimize(&mut p, &x0, &Settings::default()).unwrap();
    eprintln!(
        "Rosenbrock n = 2: {} iterations, {} evaluations",
        r.iterations, r.evaluations
    );
    assert_eq!(r.status, Status::ConvergedGradient);
    assert!(max_diff(&r.x, &[1.0; 2]) < 1e-5, "x = {:?}", r.x);
    assert!(r.objective < 1e-10);
    assert!(r.iterations <= 120, "{} iterations", r.iterations);
}

#[test]
fn rosenbrock_extended_10() {
    let mut p = Rosenbrock::new(10);
    let x0 = p.start();
    let r = minimize(&mut p, &x0, &Settings::default()).unwrap();
    eprintln!(
        "extended Rosenbrock n = 10: {} iterations, {} evaluations",
        r.iterations, r.evaluations
    );
    assert_eq!(r.status, Status::ConvergedGradient);
    assert!(max_diff(&r.x, &[1.0; 10]) < 1e-5, "x = {:?}", r.x);
    assert!(r.iterations <= 70, "{} iterations", r.iterations);
}

/// With sigma close to 1 (loose line search), Fletcher-Reeves loses descent
/// now and then; each such direction is replaced by steepest descent and the
/// run still converges.
#[test]
fn lost_descent_restarts_and_still_converges() {
    let mut p = Rosenbrock::new(10);
    let x0 = p.start();
    let s = Settings::builder().sigma(0.9).build().unwrap();
    let r = minimize(&mut p, &x0, &s).unwrap();
    assert_eq!(r.status, Status::ConvergedGradient);
    let lost = r
        .history
        .iter()
        .filter(|p| p.restart == Some(Restart::NotDescent))
        .count();
    assert!(lost > 0);
    assert!(max_diff(&r.x, &[1.0; 10]) < 1e-5);
}

/// KKT at the result of the bound-constrained quadratic: projected gradient
/// ~0, every bound held exactly, the variables that end on a bound exactly
/// on it, with a gradient pointing out of the box, the free ones at the
/// known minimiser.
fn bound_quadratic_kkt(strategy: BoundStrategy) {
    let (mut q, x_star, side) = bound_quadratic(50, 1e2, 7);
    let (lo, hi) = (q.lo.clone(), q.hi.clone());
    let s = Settings::builder()
        .bound_strategy(strategy)
        .gradient_tol(1e-9)
        .gradient_tol_rel(0.0)
        .objective_tol(0.0)
        .build()
        .unwrap();
    // The start violates the two fixed variables' bounds: it is projected.
    let r = minimize(&mut q, &[0.0; 50], &s).unwrap();
    eprintln!(
        "bound quadratic, {strategy}: {} iterations, {} evaluations",
        r.iterations, r.evaluations
    );
    assert_eq!(r.status, Status::ConvergedGradient);
    let (residual, inside) = kkt(&r.x, &r.gradient, &lo, &hi);
    assert!(inside, "a bound is violated");
    assert!(residual <= 1e-9, "projected gradient {residual}");
    assert_eq!(residual, r.pg_norm);
    let at_bound = side.iter().filter(|s| **s != Side::Free).count();
    assert_eq!(r.history.last().unwrap().active_bounds, at_bound);
    for i in 0..50 {
        match side[i] {
            Side::Lower => {
                assert_eq!(r.x[i], lo[i], "variable {i}");
                assert!(r.gradient[i] > 0.0 || lo[i] == hi[i]);
            }
            Side::Upper => {
                assert_eq!(r.x[i], hi[i], "variable {i}");
                assert!(r.gradient[i] < 0.0);
            }
            Side::Free => {
                assert!(lo[i] < r.x[i] && r.x[i] < hi[i]);
                assert!((r.x[i] - x_star[i]).abs() < 1e-8, "variable {i}");
            }
        }
    }
    assert!(r
        .history
        .iter()
        .any(|p| p.restart == Some(Restart::ActiveSet)));
}

#[test]
fn bound_quadratic_kkt_projected_path() {
    bound_quadratic_kkt(BoundStrategy::ProjectedPath);
}

#[test]
fn bound_quadratic_kkt_first_bound() {
    bound_quadratic_kkt(BoundStrategy::FirstBound);
}

/// A control-like problem (200 controls in [0, 1], most of them on a bound
/// at the solution): KKT holds at the result, and every evaluated point lay
/// in the box.
#[test]
fn tracking_problem_kkt() {
    struct Checked(Tracking, bool);
    impl colloc_cg::Problem for Checked {
        fn dimension(&self) -> usize {
            self.0.dimension()
        }
        fn bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
            self.0.bounds(lo, hi)
        }
        fn cost_gradient(&mut self, x: &[f64], g: &mut [f64]) -> Option<f64> {
            self.1 &= x.iter().all(|v| (0.0..=1.0).contains(v));
            self.0.cost_gradient(x, g)
        }
    }
    let mut p = Checked(Tracking::new(200), true);
    // 1e-6: the objective (about 88) cannot resolve the decrease left
    // much below that.
    let s = Settings::builder()
        .gradient_tol(1e-6)
        .gradient_tol_rel(0.0)
        .objective_tol(0.0)
        .build()
        .unwrap();
    let r = minimize(&mut p, &[0.5; 200], &s).unwrap();
    eprintln!(
        "tracking n = 200: {} iterations, {} evaluations",
        r.iterations, r.evaluations
    );
    assert_eq!(r.status, Status::ConvergedGradient);
    assert!(p.1, "a point outside the box was evaluated");
    let (residual, inside) = kkt(&r.x, &r.gradient, &[0.0; 200], &[1.0; 200]);
    assert!(inside && residual <= 1e-6);
    let active = r.history.last().unwrap().active_bounds;
    assert!(active >= 100, "{active} bounds active");
}

/// A cost undefined outside the unit ball (None there), with its minimiser
/// near the surface: the first trial step leaves the ball, the line search
/// backs off, and the run converges to the minimiser.
#[test]
fn undefined_points_are_backed_off() {
    let mut p = Ball {
        c: vec![2.0, 1.0, 0.0, -1.0, 0.5],
        radius: 1.0,
        evals: 0,
        undefined: 0,
    };
    let x_star = p.minimiser();
    let r = minimize(&mut p, &[0.0; 5], &Settings::default()).unwrap();
    eprintln!(
        "ball: {} iterations, {} evaluations, {} undefined",
        r.iterations, r.evaluations, p.undefined
    );
    assert_eq!(r.status, Status::ConvergedGradient);
    assert!(p.undefined > 0, "the test should meet an undefined point");
    assert!(
        max_diff(&r.x, &x_star) < 1e-7,
        "error {}",
        max_diff(&r.x, &x_star)
    );
    assert_eq!(p.evals, r.evaluations);
}

/// A non-finite value or gradient counts as undefined.
#[test]
fn non_finite_values_are_treated_as_undefined() {
    struct NanOutside(Ball);
    impl colloc_cg::Problem for NanOutside {
        fn dimension(&self) -> usize {
            self.0.dimension()
        }
        fn cost_gradient(&mut self, x: &[f64], g: &mut [f64]) -> Option<f64> {
            match self.0.cost_gradient(x, g) {
                Some(f) => Some(f),
                None => {
                    g.fill(1.0);
                    g[0] = f64::NAN;
                    Some(0.0)
                }
            }
        }
    }
    let mut p = NanOutside(Ball {
        c: vec![2.0, 1.0, 0.0, -1.0, 0.5],
        radius: 1.0,
        evals: 0,
        undefined: 0,
    });
    let x_star = p.0.minimiser();
    let r = minimize(&mut p, &[0.0; 5], &Settings::default()).unwrap();
    assert_eq!(r.status, Status::ConvergedGradient);
    assert!(p.0.undefined > 0);
    assert!(max_diff(&r.x, &x_star) < 1e-7);
}

/// Without the restart on active-set changes the method still meets the
/// KKT conditions on the control-like problem, keeping its conjugate
/// directions (no active-set restart in the history).
#[test]
fn tracking_problem_kkt_without_active_set_restarts() {
    let mut p = Tracking::new(200);
    let s = Settings::builder()
        .gradient_tol(1e-6)
        .gradient_tol_rel(0.0)
        .objective_tol(0.0)
        .restart_on_active_set(false)
        .build()
        .unwrap();
    let r = minimize(&mut p, &[0.5; 200], &s).unwrap();
    eprintln!(
        "tracking n = 200, no active-set restarts: {} iterations, {} evaluations",
        r.iterations, r.evaluations
    );
    assert_eq!(r.status, Status::ConvergedGradient);
    let (residual, inside) = kkt(&r.x, &r.gradient, &[0.0; 200], &[1.0; 200]);
    assert!(inside && residual <= 1e-6);
    assert!(r
        .history
        .iter()
        .all(|p| p.restart != Some(Restart::ActiveSet)));
}
