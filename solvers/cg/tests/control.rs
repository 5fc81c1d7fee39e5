//! Stopping rules, statuses, the observer, errors and determinism.

mod common;

use colloc_cg::{
    minimize, minimize_with_observer, BoundStrategy, CgError, CgSolution, Problem, Progress,
    Settings, Status,
};
use common::*;
use std::time::Duration;

#[test]
fn the_observer_sees_every_iteration_and_can_stop_the_run() {
    let mut p = Rosenbrock::new(10);
    let x0 = p.start();
    let mut seen: Vec<Progress> = Vec::new();
    let r = minimize_with_observer(&mut p, &x0, &Settings::default(), &mut |q: &Progress| {
        seen.push(*q);
        q.iteration < 3
    })
    .unwrap();
    assert_eq!(r.status, Status::StoppedByObserver);
    assert_eq!(r.iterations, 3);
    assert_eq!(r.history, seen);
    assert_eq!(seen.len(), 4);
    assert_eq!(seen[0].iteration, 0);
    assert_eq!(seen[0].evaluations, 1);
    assert_eq!(seen[0].step, 0.0);
    assert_eq!(r.objective, seen[3].objective);
    assert_eq!(r.evaluations, seen[3].evaluations);
    assert_eq!(p.evals, r.evaluations);
}

/// The history is consistent: iterations numbered in order, the objective
/// strictly decreasing, evaluations adding up, time not going back.
#[test]
fn the_history_is_consistent() {
    let (mut q, _, _) = bound_quadratic(50, 1e3, 3);
    let r = minimize(&mut q, &[0.0; 50], &Settings::default()).unwrap();
    assert!(r.status.is_converged());
    let h = &r.history;
    assert_eq!(h.len(), r.iterations + 1);
    let mut total = 0;
    for (k, p) in h.iter().enumerate() {
        assert_eq!(p.iteration, k);
        total += p.line_search_evals;
        assert_eq!(p.evaluations, total);
        if k > 0 {
            assert!(p.objective < h[k - 1].objective);
            assert!(p.step > 0.0 && p.displacement > 0.0);
            assert!(p.seconds >= h[k - 1].seconds);
        }
    }
    assert_eq!(total, r.evaluations);
    assert!(r.seconds >= h.last().unwrap().seconds);
}

#[test]
fn the_iteration_limit_is_honoured() {
    let mut p = Rosenbrock::new(10);
    let x0 = p.start();
    let s = Settings::builder().max_iter(5).build().unwrap();
    let r = minimize(&mut p, &x0, &s).unwrap();
    assert_eq!(r.status, Status::IterationLimit);
    assert_eq!(r.iterations, 5);
    assert_eq!(r.history.len(), 6);

    let s = Settings::builder().max_iter(0).build().unwrap();
    let r = minimize(&mut p, &x0, &s).unwrap();
    assert_eq!(
        (r.status, r.iterations, r.evaluations),
        (Status::IterationLimit, 0, 1)
    );
    assert_eq!(r.x, x0);
}

/// A slow problem (5 ms per evaluation) that needs hundreds of iterations,
/// stopped after 0.1 s.
#[test]
fn the_time_limit_is_honoured() {
    struct Slow(Quadratic);
    impl Problem for Slow {
        fn dimension(&self) -> usize {
            self.0.dimension()
        }
        fn bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
            self.0.bounds(lo, hi)
        }
        fn cost_gradient(&mut self, x: &[f64], g: &mut [f64]) -> Option<f64> {
            std::thread::sleep(Duration::from_millis(5));
            self.0.cost_gradient(x, g)
        }
    }
    let (q, _, _) = bound_quadratic(50, 1e4, 7);
    let mut p = Slow(q);
    let s = Settings::builder().time_limit(0.1).build().unwrap();
    let r = minimize(&mut p, &[0.0; 50], &s).unwrap();
    assert_eq!(r.status, Status::TimeLimit);
    assert!(r.seconds >= 0.1, "stopped after {} s", r.seconds);
    // At most one evaluation (5 ms) late; generous for a loaded machine.
    assert!(r.seconds < 1.0, "stopped after {} s", r.seconds);
    assert!(r.iterations < 100);
    assert!(r.iterations > 0);

    let s = Settings::builder().time_limit(0.0).build().unwrap();
    let r = minimize(&mut p, &[0.0; 50], &s).unwrap();
    assert_eq!(
        (r.status, r.iterations, r.evaluations),
        (Status::TimeLimit, 0, 1)
    );
}

#[test]
fn the_objective_change_test_stops_a_stalled_run() {
    // Its optimum is about 88: a relative test can fire.
    let mut q = Tracking::new(200);
    let s = Settings::builder()
        .gradient_tol(0.0)
        .gradient_tol_rel(0.0)
        .objective_tol(1e-6)
        .objective_window(3)
        .max_iter(100_000)
        .build()
        .unwrap();
    let r = minimize(&mut q, &[0.5; 200], &s).unwrap();
    assert_eq!(r.status, Status::ConvergedObjective);
    let k = r.iterations;
    let (old, new) = (r.history[k - 3].objective, r.objective);
    assert!(old - new <= 1e-6 * old.abs().max(new.abs()));
    // ... and it had not fired one iteration earlier.
    let (old, new) = (r.history[k - 4].objective, r.history[k - 1].objective);
    assert!(old - new > 1e-6 * old.abs().max(new.abs()));
}

/// A gradient of the wrong sign: no step along "steepest descent" decreases
/// the cost.
#[test]
fn a_wrong_gradient_fails_the_line_search() {
    struct Wrong;
    impl Problem for Wrong {
        fn dimension(&self) -> usize {
            3
        }
        fn cost_gradient(&mut self, x: &[f64], g: &mut [f64]) -> Option<f64> {
            for (gi, xi) in g.iter_mut().zip(x) {
                *gi = -2.0 * xi;
            }
            Some(x.iter().map(|v| v * v).sum())
        }
    }
    let s = Settings::default();
    let r = minimize(&mut Wrong, &[1.0, -2.0, 0.5], &s).unwrap();
    assert_eq!(r.status, Status::LineSearchFailed);
    assert_eq!(r.iterations, 0);
    assert_eq!(r.evaluations, 1 + s.max_line_search_evals);
    assert_eq!(r.x, vec![1.0, -2.0, 0.5]);
}

#[test]
fn an_undefined_start_point_is_reported() {
    let mut p = Ball {
        c: vec![2.0, 0.0],
        radius: 1.0,
        evals: 0,
        undefined: 0,
    };
    let r = minimize(&mut p, &[1.0, 1.0], &Settings::default()).unwrap();
    assert_eq!(r.status, Status::EvaluationFailed);
    assert_eq!((r.iterations, r.evaluations), (0, 1));
    assert!(r.objective.is_nan());
    assert_eq!(r.x, vec![1.0, 1.0]);
}

/// A cost defined only at the start point: every trial point fails.
#[test]
fn a_cost_undefined_everywhere_else_is_reported() {
    struct Point;
    impl Problem for Point {
        fn dimension(&self) -> usize {
            2
        }
        fn cost_gradient(&mut self, x: &[f64], g: &mut [f64]) -> Option<f64> {
            (x == [0.5, 0.5]).then(|| {
                g.fill(1.0);
                1.0
            })
        }
    }
    let r = minimize(&mut Point, &[0.5, 0.5], &Settings::default()).unwrap();
    assert_eq!(r.status, Status::EvaluationFailed);
    assert_eq!(r.objective, 1.0);
    assert_eq!(r.x, vec![0.5, 0.5]);
}

#[test]
fn the_start_point_is_projected_onto_the_bounds() {
    struct Box2 {
        first: Option<Vec<f64>>,
    }
    impl Problem for Box2 {
        fn dimension(&self) -> usize {
            2
        }
        fn bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
            lo.copy_from_slice(&[0.0, f64::NEG_INFINITY]);
            hi.copy_from_slice(&[1.0, 2.0]);
        }
        fn cost_gradient(&mut self, x: &[f64], g: &mut [f64]) -> Option<f64> {
            self.first.get_or_insert_with(|| x.to_vec());
            g[0] = 2.0 * (x[0] + 1.0);
            g[1] = 2.0 * (x[1] - 3.0);
            Some((x[0] + 1.0).powi(2) + (x[1] - 3.0).powi(2))
        }
    }
    let mut p = Box2 { first: None };
    let r = minimize(&mut p, &[5.0, -7.0], &Settings::default()).unwrap();
    assert_eq!(p.first.unwrap(), vec![1.0, -7.0]);
    assert_eq!(r.status, Status::ConvergedGradient);
    assert_eq!(r.x, vec![0.0, 2.0]);
    assert_eq!(r.pg_norm, 0.0);
    assert_eq!(r.history.last().unwrap().active_bounds, 2);
}

#[test]
fn a_problem_without_variables_converges_at_once() {
    struct Empty;
    impl Problem for Empty {
        fn dimension(&self) -> usize {
            0
        }
        fn cost_gradient(&mut self, _: &[f64], _: &mut [f64]) -> Option<f64> {
            Some(4.0)
        }
    }
    let r = minimize(&mut Empty, &[], &Settings::default()).unwrap();
    assert_eq!(
        (r.status, r.iterations, r.objective),
        (Status::ConvergedGradient, 0, 4.0)
    );
}

#[test]
fn bad_input_is_an_error() {
    let mut p = Rosenbrock::new(2);
    let s = Settings::default();
    assert_eq!(
        minimize(&mut p, &[1.0], &s).unwrap_err(),
        CgError::DimensionMismatch {
            expected: 2,
            found: 1
        }
    );
    assert!(matches!(
        minimize(&mut p, &[1.0, f64::NAN], &s).unwrap_err(),
        CgError::NonFiniteStart { index: 1, .. }
    ));
    assert!(matches!(
        minimize(&mut p, &[1.0, f64::INFINITY], &s).unwrap_err(),
        CgError::NonFiniteStart { index: 1, .. }
    ));
    p.lo[1] = 2.0;
    p.hi[1] = 1.0;
    assert_eq!(
        minimize(&mut p, &[1.0, 1.0], &s).unwrap_err(),
        CgError::InvalidBounds {
            index: 1,
            lo: 2.0,
            hi: 1.0
        }
    );
    p.lo[1] = f64::NAN;
    assert!(matches!(
        minimize(&mut p, &[1.0, 1.0], &s).unwrap_err(),
        CgError::InvalidBounds { index: 1, .. }
    ));
    p.lo[1] = f64::INFINITY;
    p.hi[1] = f64::INFINITY;
    assert!(matches!(
        minimize(&mut p, &[1.0, 1.0], &s).unwrap_err(),
        CgError::InvalidBounds { index: 1, .. }
    ));
    assert_eq!(p.evals, 0);

    // Settings built by hand are checked too.
    let bad = Settings {
        sigma: 2.0,
        ..Settings::default()
    };
    let err = minimize(&mut Rosenbrock::new(2), &[0.0, 0.0], &bad).unwrap_err();
    assert!(matches!(&err, CgError::Settings(e) if e.name == "sigma"));
    assert!(err.to_string().contains("sigma"), "{err}");
}

#[test]
fn settings_out_of_range_are_refused() {
    let b = Settings::builder;
    let name = |r: Result<Settings, colloc_cg::SettingsError>| r.unwrap_err().name;
    assert_eq!(name(b().gradient_tol(-1.0).build()), "gradient_tol");
    assert_eq!(name(b().gradient_tol(f64::NAN).build()), "gradient_tol");
    assert_eq!(
        name(b().gradient_tol_rel(-1e-3).build()),
        "gradient_tol_rel"
    );
    assert_eq!(
        name(b().objective_tol(f64::INFINITY).build()),
        "objective_tol"
    );
    assert_eq!(name(b().objective_window(0).build()), "objective_window");
    assert_eq!(name(b().time_limit(-1.0).build()), "time_limit");
    assert_eq!(name(b().time_limit(f64::NAN).build()), "time_limit");
    assert_eq!(
        name(b().max_line_search_evals(0).build()),
        "max_line_search_evals"
    );
    assert_eq!(name(b().restart_every(0).build()), "restart_every");
    assert_eq!(name(b().sigma(1.0).build()), "sigma");
    assert_eq!(name(b().sigma(1e-5).build()), "sigma"); // below armijo
    assert_eq!(name(b().armijo(0.0).build()), "armijo");
    assert_eq!(name(b().initial_step(0.0).build()), "initial_step");
    assert_eq!(name(b().max_growth(1.0).build()), "max_growth");
    // In range: the builder keeps every value.
    let s = b()
        .max_iter(7)
        .gradient_tol(1e-3)
        .gradient_tol_rel(0.0)
        .objective_tol(0.0)
        .objective_window(2)
        .time_limit(f64::INFINITY)
        .max_line_search_evals(5)
        .restart_every(4)
        .sigma(0.3)
        .armijo(0.01)
        .initial_step(0.5)
        .max_growth(2.0)
        .bound_strategy(BoundStrategy::FirstBound)
        .build()
        .unwrap();
    let expected = Settings {
        max_iter: 7,
        gradient_tol: 1e-3,
        gradient_tol_rel: 0.0,
        objective_tol: 0.0,
        objective_window: 2,
        time_limit: f64::INFINITY,
        max_line_search_evals: 5,
        restart_every: Some(4),
        sigma: 0.3,
        armijo: 0.01,
        initial_step: 0.5,
        max_growth: 2.0,
        bound_strategy: BoundStrategy::FirstBound,
        restart_on_active_set: true,
    };
    assert_eq!(s, expected);
    assert_eq!(
        b().restart_every(4)
            .restart_every_dimension()
            .build()
            .unwrap()
            .restart_every,
        None
    );
    assert_eq!(b().build().unwrap(), Settings::default());
}

/// The bits of x, of the gradient, and of each iteration (iteration,
/// objective, projected gradient, step, evaluations).
type Fingerprint = (Vec<u64>, Vec<u64>, Vec<(usize, u64, u64, u64, usize)>);

/// A run's iterates, with the wall-clock seconds taken out.
fn fingerprint(r: &CgSolution) -> Fingerprint {
    let bits = |v: &[f64]| v.iter().map(|a| a.to_bits()).collect::<Vec<_>>();
    let h = r
        .history
        .iter()
        .map(|p| {
            (
                p.iteration,
                p.objective.to_bits(),
                p.pg_norm.to_bits(),
                p.step.to_bits(),
                p.evaluations,
            )
        })
        .collect();
    (bits(&r.x), bits(&r.gradient), h)
}

#[test]
fn two_runs_are_bit_identical() {
    for strategy in [BoundStrategy::ProjectedPath, BoundStrategy::FirstBound] {
        let s = Settings::builder()
            .bound_strategy(strategy)
            .build()
            .unwrap();
        let runs: Vec<CgSolution> = (0..2)
            .map(|_| {
                let (mut q, _, _) = bound_quadratic(50, 1e3, 11);
                minimize(&mut q, &[0.0; 50], &s).unwrap()
            })
            .collect();
        assert_eq!(fingerprint(&runs[0]), fingerprint(&runs[1]));
        assert_eq!(runs[0].status, runs[1].status);
        let runs: Vec<CgSolution> = (0..2)
            .map(|_| {
                let mut p = Rosenbrock::new(10);
                let x0 = p.start();
                minimize(&mut p, &x0, &s).unwrap()
            })
            .collect();
        assert_eq!(fingerprint(&runs[0]), fingerprint(&runs[1]));
    }
}

/// The quadratic, with the evaluations numbered in `undefined` returning
/// None.
struct Blackout {
    inner: Quadratic,
    undefined: std::ops::RangeInclusive<usize>,
    count: usize,
}

impl Problem for Blackout {
    fn dimension(&self) -> usize {
        self.inner.dimension()
    }
    fn cost_gradient(&mut self, x: &[f64], g: &mut [f64]) -> Option<f64> {
        self.count += 1;
        let f = self.inner.cost_gradient(x, g);
        if self.undefined.contains(&self.count) {
            None
        } else {
            f
        }
    }
}

/// A line search along a conjugate direction that fails is retried along
/// steepest descent; if that fails too, the run ends.
#[test]
fn a_failed_conjugate_line_search_is_retried_along_steepest_descent() {
    let s = Settings::builder()
        .max_line_search_evals(3)
        .max_iter(3)
        .build()
        .unwrap();
    let (q, _) = quadratic_50(1e2);
    let clean = minimize(
        &mut Blackout {
            inner: q,
            undefined: 0..=0, // evaluations are numbered from 1: none
            count: 0,
        },
        &[0.0; 50],
        &s,
    )
    .unwrap();
    assert_eq!(
        clean.history[2].restart, None,
        "iteration 2 is a conjugate step"
    );
    // Black out the whole line search of iteration 2.
    let e1 = clean.history[1].evaluations;
    let (q, _) = quadratic_50(1e2);
    let mut p = Blackout {
        inner: q,
        undefined: e1 + 1..=e1 + 3,
        count: 0,
    };
    let r = minimize(&mut p, &[0.0; 50], &s).unwrap();
    assert_eq!(r.status, Status::IterationLimit);
    assert_eq!(r.history[2].restart, Some(colloc_cg::Restart::LineSearch));
    assert!(r.history[2].line_search_evals > 3);
    assert!(r.history[2].objective < r.history[1].objective);
    // Black out the retry as well.
    let (q, _) = quadratic_50(1e2);
    let mut p = Blackout {
        inner: q,
        undefined: e1 + 1..=e1 + 6,
        count: 0,
    };
    let r = minimize(&mut p, &[0.0; 50], &s).unwrap();
    assert_eq!(r.status, Status::EvaluationFailed);
    assert_eq!((r.iterations, r.evaluations), (1, e1 + 6));
    assert_eq!(r.objective, clean.history[1].objective);
}
