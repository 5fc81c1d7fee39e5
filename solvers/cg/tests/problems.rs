//! The test problems' hand-written gradients against central differences.

mod common;

use common::*;

fn random_point(n: usize, a: f64, b: f64, seed: u64) -> Vec<f64> {
    let mut rng = Rng::new(seed);
    (0..n).map(|_| rng.range(a, b)).collect()
}

#[test]
fn quadratic_gradients_match_finite_differences() {
    let (mut q, _) = quadratic_50(1e2);
    assert!(gradient_error(&mut q, &random_point(50, -2.0, 2.0, 1)) < 1e-7);
    let (mut q, _, _) = bound_quadratic(50, 1e2, 7);
    assert!(gradient_error(&mut q, &random_point(50, -1.0, 1.0, 2)) < 1e-7);
}

#[test]
fn rosenbrock_gradient_matches_finite_differences() {
    let mut p = Rosenbrock::new(10);
    assert!(gradient_error(&mut p, &random_point(10, -1.5, 1.5, 3)) < 1e-7);
}

#[test]
fn ball_gradient_matches_finite_differences() {
    let mut p = Ball {
        c: vec![2.0, 1.0, 0.0, -1.0, 0.5],
        radius: 1.0,
        evals: 0,
        undefined: 0,
    };
    assert!(gradient_error(&mut p, &random_point(5, -0.4, 0.4, 4)) < 1e-7);
}

#[test]
fn tracking_gradient_matches_finite_differences() {
    let mut p = Tracking::new(60);
    assert!(gradient_error(&mut p, &random_point(60, 0.0, 1.0, 5)) < 1e-7);
}

#[test]
fn the_gradient_check_catches_a_wrong_gradient() {
    /// Rosenbrock with one gradient component off by 1 %.
    struct Off(Rosenbrock);
    impl colloc_cg::Problem for Off {
        fn dimension(&self) -> usize {
            self.0.n
        }
        fn cost_gradient(&mut self, x: &[f64], g: &mut [f64]) -> Option<f64> {
            let f = self.0.cost_gradient(x, g);
            g[3] *= 1.01;
            f
        }
    }
    let mut p = Off(Rosenbrock::new(10));
    assert!(gradient_error(&mut p, &random_point(10, -1.5, 1.5, 3)) > 1e-4);
}
