//! Upper bounds `x <= u`: without finite bounds the result is bit for bit
//! the unbounded one; with binding bounds the optimum meets the KKT
//! conditions and agrees with an independent log-barrier solve; bounds that
//! leave no feasible point are reported infeasible; a zero bound removes
//! the variable.
#![allow(clippy::needless_range_loop)]

mod common;

use colloc_force_sharing::{Matrix, Status};
use common::{
    barrier_reference, kkt_residuals, max_rel_diff, random, realistic, solve, solver, Instance,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn infinite_bounds_change_nothing() {
    let mut rng = ChaCha8Rng::seed_from_u64(61);
    for case in 0..20 {
        let p = [3.0, 2.0, 5.0][case % 3];
        let inst = realistic(&mut rng);
        let sharing = solver(p, &inst.areas, true);
        let r = Matrix::from_columns(&inst.arms);
        let free = sharing.solve(&r, &inst.moments).unwrap();
        let upper = vec![f64::INFINITY; inst.areas.len()];
        let bounded = sharing.solve_bounded(&r, &inst.moments, &upper).unwrap();
        assert_eq!(free.status, Status::Solved);
        assert_eq!(bounded.x, free.x, "case {case}");
        assert_eq!(bounded.objective, free.objective);
        assert_eq!(bounded.iterations, free.iterations);
        assert_eq!(bounded.polished, free.polished);
    }
}

/// Bounds that cut the unbounded optimum: `u_i = max(1.01 g_i, 0.6 x*_i)`
/// (g the generating vector, so it stays strictly feasible) on every other
/// variable. KKT conditions and the barrier reference to 1e-8 (relative to
/// the largest entry). Returns (largest difference, bounds active, polished).
fn check_bounded<const M: usize>(
    instances: impl Fn(&mut ChaCha8Rng) -> Instance<M>,
    seed: u64,
    cases: usize,
) -> (f64, usize, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut worst, mut active, mut polished) = (0.0f64, 0, 0);
    for case in 0..cases {
        let p = [3.0, 2.0, 4.0][case % 3];
        let inst = instances(&mut rng);
        let sharing = solver(p, &inst.areas, true);
        let r = Matrix::from_columns(&inst.arms);
        let free = sharing.solve(&r, &inst.moments).unwrap();
        let upper: Vec<f64> = (0..inst.areas.len())
            .map(|i| {
                if (i + case) % 2 == 0 {
                    (1.01 * inst.generating[i]).max(0.6 * free.x[i])
                } else {
                    f64::INFINITY
                }
            })
            .collect();
        let sol = sharing.solve_bounded(&r, &inst.moments, &upper).unwrap();
        assert_eq!(sol.status, Status::Solved, "{M} rows, case {case}");
        assert!(sol.x.iter().zip(&upper).all(|(x, u)| *x >= 0.0 && x <= u));
        let big_m = inst.moments.iter().fold(0.0f64, |m, t| m.max(t.abs()));
        assert!(
            sol.equality_residual <= 1e-8 * big_m,
            "{M} rows, case {case}"
        );
        let (stat, sign) = kkt_residuals(&inst.arms, &inst.areas, p, &sol.x, Some(&upper));
        assert!(
            stat < 1e-8,
            "{M} rows, case {case}: stationarity {stat:.1e}"
        );
        assert!(
            sign < 1e-8,
            "{M} rows, case {case}: sign condition {sign:.1e}"
        );
        let reference =
            barrier_reference(&inst.arms, &inst.areas, p, &inst.generating, Some(&upper));
        let diff = max_rel_diff(&sol.x, &reference);
        assert!(
            diff < 1e-8,
            "{M} rows, case {case} (p = {p}): differ by {diff:.1e}"
        );
        let obj_ref = sharing.norm().value(&reference);
        assert!((sol.objective - obj_ref).abs() <= 1e-9 * obj_ref);
        assert!(sol.objective >= free.objective * (1.0 - 1e-12));
        worst = worst.max(diff);
        active += sol.x.iter().zip(&upper).filter(|(x, u)| **x == **u).count();
        polished += sol.polished as usize;
    }
    println!(
        "{M} rows, {cases} bounded cases: max difference vs barrier {worst:.1e}, \
         {active} bounds active, {polished} polished"
    );
    (worst, active, polished)
}

#[test]
fn binding_bounds_three_rows() {
    let (_, active, polished) = check_bounded(realistic, 62, 30);
    assert!(active >= 15, "only {active} bounds active");
    assert!(polished >= 27, "only {polished} of 30 polished");
}

#[test]
fn binding_bounds_five_rows() {
    let (_, active, polished) = check_bounded(|rng| random::<5>(rng, 14, 0.4), 63, 30);
    assert!(active >= 30, "only {active} bounds active");
    assert!(polished >= 27, "only {polished} of 30 polished");
}

/// `x_0 + x_1 = 10` with `x <= 3`: infeasible; with `x_1 <= 8` it is
/// feasible and the bound binds.
#[test]
fn bounds_can_make_a_problem_infeasible() {
    let sharing = solver(3.0, &[1.0, 1.0], true);
    let r = Matrix::from_rows(&[[1.0, 1.0]]);
    let sol = sharing.solve_bounded(&r, &[10.0], &[3.0, 3.0]).unwrap();
    assert_eq!(sol.status, Status::Infeasible);
    assert!(sol.iterations > 0 && sol.x.iter().all(|x| x.is_nan()));
    let sol = sharing.solve_bounded(&r, &[10.0], &[3.0, 8.0]).unwrap();
    assert_eq!(sol.status, Status::Solved);
    assert_eq!(sol.x[0], 3.0);
    assert!((sol.x[1] - 7.0).abs() < 1e-12, "{:?}", sol.x);
}

/// A zero bound removes the variable: the same optimum as with its column
/// set to zero.
#[test]
fn a_zero_bound_removes_the_variable() {
    let mut rng = ChaCha8Rng::seed_from_u64(64);
    let mut checked = 0;
    while checked < 10 {
        let inst = realistic(&mut rng);
        let k = rng.random_range(0..9);
        let mut arms = inst.arms.clone();
        arms[k] = [0.0; 3];
        let sharing = solver(3.0, &inst.areas, true);
        let without = solve(&sharing, &arms, inst.moments);
        if without.status != Status::Solved {
            continue; // the others cannot produce the moments
        }
        let mut upper = vec![f64::INFINITY; 9];
        upper[k] = 0.0;
        let r = Matrix::from_columns(&inst.arms);
        let sol = sharing.solve_bounded(&r, &inst.moments, &upper).unwrap();
        assert_eq!(sol.status, Status::Solved);
        assert_eq!(sol.x[k], 0.0);
        let diff = max_rel_diff(&sol.x, &without.x);
        assert!(diff < 1e-9, "muscle {k}: differ by {diff:.1e}");
        checked += 1;
    }
}
