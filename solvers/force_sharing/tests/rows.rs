//! Problems with other than 3 rows (2 and 5): the optimum meets the KKT
//! conditions and agrees with an independent log-barrier solve; for p = 2
//! with every variable positive it is the closed form; layouts agree; a row
//! without entries and a zero right-hand side is dropped exactly.
#![allow(clippy::needless_range_loop)]

mod common;

use colloc_force_sharing::{Matrix, Status};
use common::{
    barrier_reference, gauss, kkt_residuals, max_rel_diff, moments_of, random, solve, solver,
    Instance,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Solves `cases` random `M`-row instances with `n` variables for p = 2, 3
/// and 4 and checks each against the barrier reference and the KKT
/// conditions (to 1e-8, relative to the largest entry); returns (largest force difference, number of zero variables).
fn check_against_barrier<const M: usize>(seed: u64, n: usize, cases: usize) -> (f64, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut worst = 0.0f64;
    let mut zeros = 0;
    let mut worst_kkt = 0.0f64;
    for case in 0..cases {
        let p = [3.0, 2.0, 4.0][case % 3];
        let inst: Instance<M> = random(&mut rng, n, 0.4);
        let sharing = solver(p, &inst.areas, true);
        let sol = solve(&sharing, &inst.arms, inst.moments);
        assert_eq!(sol.status, Status::Solved, "{M} rows, case {case}");
        assert!(sol.polished, "{M} rows, case {case}: polish rejected");
        let big_m = inst.moments.iter().fold(0.0f64, |m, t| m.max(t.abs()));
        assert!(
            sol.equality_residual <= 1e-10 * big_m,
            "{M} rows, case {case}: residual {}",
            sol.equality_residual
        );
        assert!(sol.x.iter().all(|&x| x >= 0.0));
        let (stat, sign) = kkt_residuals(&inst.arms, &inst.areas, p, &sol.x, None);
        worst_kkt = worst_kkt.max(stat).max(sign);
        assert!(
            stat < 1e-8,
            "{M} rows, case {case}: stationarity {stat:.1e}"
        );
        assert!(
            sign < 1e-8,
            "{M} rows, case {case}: sign condition {sign:.1e}"
        );
        let reference = barrier_reference(&inst.arms, &inst.areas, p, &inst.generating, None);
        let diff = max_rel_diff(&sol.x, &reference);
        assert!(
            diff < 1e-8,
            "{M} rows, case {case} (p = {p}): differ by {diff:.1e}"
        );
        let obj_ref = sharing.norm().value(&reference);
        assert!((sol.objective - obj_ref).abs() <= 1e-9 * obj_ref);
        assert!(sol.objective <= sharing.norm().value(&inst.generating));
        worst = worst.max(diff);
        zeros += sol.x.iter().filter(|&&x| x < 1e-6 * sol.objective).count();
    }
    println!("{M} rows, {n} variables, {cases} cases: max difference vs barrier {worst:.1e}, KKT {worst_kkt:.1e}, {zeros} zero variables");
    (worst, zeros)
}

#[test]
fn two_rows_match_the_barrier_reference() {
    let (_, zeros) = check_against_barrier::<2>(22, 6, 30);
    // The sign conditions are exercised: many variables are silent.
    assert!(zeros > 30, "only {zeros} zero variables");
}

#[test]
fn five_rows_match_the_barrier_reference() {
    let (_, zeros) = check_against_barrier::<5>(55, 14, 30);
    assert!(zeros > 30, "only {zeros} zero variables");
}

/// p = 2 with every variable positive: `x = a² ⊙ Rᵀ mu` with
/// `R diag(a²) Rᵀ mu = t`, for 2 and 5 rows.
fn closed_form<const M: usize>(seed: u64, n: usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for _ in 0..10 {
        // Positive coefficients, so that Rᵀ mu > 0 for mu > 0.
        let arms: Vec<[f64; M]> = (0..n)
            .map(|i| {
                std::array::from_fn(|j| {
                    if i % M == j || rng.random_bool(0.5) {
                        rng.random_range(0.01..0.06)
                    } else {
                        0.0
                    }
                })
            })
            .collect();
        let areas: Vec<f64> = (0..n).map(|_| rng.random_range(5e-4..6e-3)).collect();
        let mu: [f64; M] = std::array::from_fn(|_| rng.random_range(1e6..1e7));
        let expected: Vec<f64> = arms
            .iter()
            .zip(&areas)
            .map(|(r, a)| a * a * (0..M).map(|j| r[j] * mu[j]).sum::<f64>())
            .collect();
        let t = moments_of(&arms, &expected);
        let mut nm = [[0.0; M]; M];
        for (r, a) in arms.iter().zip(&areas) {
            for j in 0..M {
                for k in 0..M {
                    nm[j][k] += r[j] * a * a * r[k];
                }
            }
        }
        let mu2 = gauss(nm, t).unwrap();
        for j in 0..M {
            assert!((mu2[j] / mu[j] - 1.0).abs() < 1e-10);
        }
        let sol = solve(&solver(2.0, &areas, true), &arms, t);
        assert_eq!(sol.status, Status::Solved);
        let diff = max_rel_diff(&sol.x, &expected);
        assert!(
            diff < 1e-10,
            "{M} rows, p = 2 closed form: differ by {diff:.1e}"
        );
    }
}

#[test]
fn p2_matches_closed_form_for_two_and_five_rows() {
    closed_form::<2>(12, 5);
    closed_form::<5>(15, 12);
}

/// The same problem given row-major and column-major gives the same bits.
#[test]
fn layouts_agree() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let inst: Instance<5> = random(&mut rng, 12, 0.3);
    let n = inst.areas.len();
    let row_major: Vec<f64> = (0..5)
        .flat_map(|j| inst.arms.iter().map(move |c| c[j]))
        .collect();
    let sharing = solver(3.0, &inst.areas, true);
    let a = solve(&sharing, &inst.arms, inst.moments);
    let r = Matrix::row_major(5, n, &row_major).unwrap();
    let b = sharing.solve(&r, &inst.moments).unwrap();
    assert_eq!(a.status, Status::Solved);
    assert_eq!(a.x, b.x);
    assert_eq!(a.objective, b.objective);
    assert_eq!(a.iterations, b.iterations);
}

/// A row with no entries and `t_j = 0` (or rounding noise) is dropped: the
/// 5-row problem solves exactly as the 4-row one without it. With `t_j`
/// clearly nonzero it is infeasible without calling Clarabel.
#[test]
fn an_empty_row_is_dropped_exactly() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let inst: Instance<4> = random(&mut rng, 10, 0.3);
    let sharing = solver(3.0, &inst.areas, true);
    let four = solve(&sharing, &inst.arms, inst.moments);
    assert_eq!(four.status, Status::Solved);
    let five_arms: Vec<[f64; 5]> = inst
        .arms
        .iter()
        .map(|c| [c[0], c[1], 0.0, c[2], c[3]])
        .collect();
    let t = inst.moments;
    for tiny in [0.0, 1e-12, -1e-10] {
        let five = solve(&sharing, &five_arms, [t[0], t[1], tiny, t[2], t[3]]);
        assert_eq!(five.status, Status::Solved);
        assert_eq!(five.x, four.x, "t_2 = {tiny}");
        assert_eq!(five.iterations, four.iterations);
        assert_eq!(five.polished, four.polished);
    }
    let five = solve(&sharing, &five_arms, [t[0], t[1], 1e-3, t[2], t[3]]);
    assert_eq!(five.status, Status::Infeasible);
    assert_eq!(five.iterations, 0);
}
