//! The solver's optimum on force-sharing instances (3 rows, 9 variables:
//! hip, knee and ankle moments shared among 9 muscles): KKT conditions,
//! agreement with an independent log-barrier solve, a closed form, and
//! infeasibility, bad input, zero data and unit independence.
#![allow(clippy::needless_range_loop)]

mod common;

use colloc_force_sharing::{Error, Matrix, Settings, Solver, Status, WeightedPNorm};
use common::{
    barrier_reference, gauss, kkt_residuals, max_rel_diff, moments_of, realistic, solve, solver,
    Instance,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// (a) Random realistic instances: KKT conditions at the Clarabel optimum
/// and agreement with the independent log-barrier solve to 1e-6 (forces,
/// relative to the largest force) for p = 3 (the paper's), 2 and 4.
#[test]
fn optimum_satisfies_kkt_and_matches_log_barrier() {
    let mut rng = ChaCha8Rng::seed_from_u64(1987);
    let mut worst = (0.0f64, f64::NEG_INFINITY, 0.0f64, 0.0f64);
    let mut inactive_count = 0;
    let (mut worst_raw, mut worst_raw_obj) = (0.0f64, 0.0f64);
    for case in 0..60 {
        let p = [3.0, 2.0, 4.0][case % 3];
        let inst = realistic(&mut rng);
        let sharing = solver(p, &inst.areas, true);
        let sol = solve(&sharing, &inst.arms, inst.moments);
        assert_eq!(sol.status, Status::Solved, "case {case}");
        assert!(sol.polished, "case {case}: polish rejected");
        let raw = solve(&solver(p, &inst.areas, false), &inst.arms, inst.moments);
        assert!(!raw.polished);
        let m = inst.moments.iter().fold(0.0f64, |m, t| m.max(t.abs()));
        assert!(
            sol.equality_residual <= 1e-8 * m,
            "case {case}: {}",
            sol.equality_residual
        );
        let (stat, inactive) = kkt_residuals(&inst.arms, &inst.areas, p, &sol.x, None);
        assert!(stat < 1e-6, "case {case}: stationarity residual {stat}");
        assert!(
            inactive < 1e-6,
            "case {case}: inactive muscle with Σ r mu = {inactive}"
        );
        inactive_count += sol.x.iter().filter(|&&f| f < 1e-6 * sol.objective).count();

        let reference = barrier_reference(&inst.arms, &inst.areas, p, &inst.generating, None);
        let diff = max_rel_diff(&sol.x, &reference);
        assert!(
            diff < 1e-6,
            "case {case} (p = {p}): forces differ by {diff}"
        );
        let raw_diff = max_rel_diff(&raw.x, &reference);
        assert!(
            raw_diff < 1e-4,
            "case {case} (p = {p}): Clarabel forces differ by {raw_diff}"
        );
        worst_raw = worst_raw.max(raw_diff);
        worst_raw_obj =
            worst_raw_obj.max((raw.objective / sharing.norm().value(&reference) - 1.0).abs());
        let obj_ref = sharing.norm().value(&reference);
        let obj_diff = (sol.objective - obj_ref).abs() / obj_ref;
        assert!(
            obj_diff < 1e-8,
            "case {case}: objective differs by {obj_diff}"
        );
        // Never worse than the force vector that generated the moments.
        assert!(sol.objective <= sharing.norm().value(&inst.generating));
        worst = (
            worst.0.max(stat),
            worst.1.max(inactive),
            worst.2.max(diff),
            worst.3.max(obj_diff),
        );
    }
    println!(
        "60 instances: max stationarity residual {:.1e}, max inactive Σ r mu {:.1e}, \
         max force difference vs log barrier {:.1e}, max objective difference {:.1e}; \
         {inactive_count} inactive muscles in all; unpolished Clarabel: max force difference \
         {worst_raw:.1e}, objective {worst_raw_obj:.1e}",
        worst.0, worst.1, worst.2, worst.3
    );
    // Antagonists crossing one joint are never co-activated: the active
    // sets are genuinely non-trivial.
    assert!(inactive_count > 60);
}

/// Robustness over exponents: 480 realistic instances with p from 1.2 to
/// 8, against the log-barrier reference. The objective (well conditioned)
/// must agree to 1e-9 for every p. The forces are ill-conditioned for large
/// p: the cost of a muscle with a small force grows like `f^p`, so its force
/// barely changes the objective (for p = 8 two solutions whose objectives
/// agree to 1e-11 were seen to differ by 2e-3 of the largest force), and no
/// double-precision method pins them down; the forces must agree to 1e-6
/// (relative to the largest) for p <= 4, and are only reported for p > 4.
#[test]
fn robust_over_exponents() {
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let exponents = [1.2, 1.5, 2.5, 3.0, 4.0, 5.0, 8.0];
    let per = 70;
    let mut polished = [0usize; 7];
    let mut worst = [0.0f64; 7];
    let mut worst_obj = [0.0f64; 7];
    let mut iters = [0u32; 7];
    for case in 0..per * exponents.len() {
        let k = case % exponents.len();
        let p = exponents[k];
        let inst = realistic(&mut rng);
        let sharing = solver(p, &inst.areas, true);
        let sol = solve(&sharing, &inst.arms, inst.moments);
        assert_eq!(sol.status, Status::Solved, "case {case}, p = {p}");
        let big_m = inst.moments.iter().fold(0.0f64, |m, t| m.max(t.abs()));
        assert!(
            sol.equality_residual <= 1e-8 * big_m,
            "case {case}, p = {p}"
        );
        let reference = barrier_reference(&inst.arms, &inst.areas, p, &inst.generating, None);
        let diff = max_rel_diff(&sol.x, &reference);
        let obj_ref = sharing.norm().value(&reference);
        let obj_diff = (sol.objective - obj_ref).abs() / obj_ref;
        assert!(
            obj_diff < 1e-9,
            "case {case}, p = {p}: objective differs by {obj_diff}"
        );
        if p <= 4.0 {
            assert!(diff < 1e-6, "case {case}, p = {p}: forces differ by {diff}");
        }
        polished[k] += sol.polished as usize;
        worst[k] = worst[k].max(diff);
        worst_obj[k] = worst_obj[k].max(obj_diff);
        iters[k] = iters[k].max(sol.iterations);
    }
    for k in 0..exponents.len() {
        println!(
            "p = {}: polished {}/{per}, max force difference vs log barrier {:.1e}, \
             objective {:.1e}, max Clarabel iterations {}",
            exponents[k], polished[k], worst[k], worst_obj[k], iters[k]
        );
    }
}

/// (b) p = 2 with every force positive: `f = A² ⊙ Rᵀ mu` with
/// `R diag(A²) Rᵀ mu = T`.
#[test]
fn p2_matches_closed_form() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for _ in 0..10 {
        // All moment arms positive, with some muscles crossing one joint.
        let arms: Vec<[f64; 3]> = (0..9)
            .map(|i| {
                let mut row = [0.0; 3];
                for (j, v) in row.iter_mut().enumerate() {
                    if i % 3 == j || i >= 5 {
                        *v = rng.random_range(0.01..0.06);
                    }
                }
                row
            })
            .collect();
        let areas: Vec<f64> = (0..9).map(|_| rng.random_range(5e-4..6e-3)).collect();
        let mu: [f64; 3] = std::array::from_fn(|_| rng.random_range(1e6..1e7));
        let expected: Vec<f64> = arms
            .iter()
            .zip(&areas)
            .map(|(r, a)| a * a * (0..3).map(|j| r[j] * mu[j]).sum::<f64>())
            .collect();
        assert!(expected.iter().all(|&f| f > 0.0));
        let moments = moments_of(&arms, &expected);
        // Check the closed form itself: recover mu from R diag(A²) Rᵀ mu = T.
        let mut nm = [[0.0; 3]; 3];
        for (r, a) in arms.iter().zip(&areas) {
            for j in 0..3 {
                for k in 0..3 {
                    nm[j][k] += r[j] * a * a * r[k];
                }
            }
        }
        let mu2 = gauss(nm, moments).unwrap();
        for j in 0..3 {
            assert!((mu2[j] / mu[j] - 1.0).abs() < 1e-10);
        }
        let sol = solve(&solver(2.0, &areas, true), &arms, moments);
        assert_eq!(sol.status, Status::Solved);
        let diff = max_rel_diff(&sol.x, &expected);
        assert!(diff < 1e-7, "p = 2 closed form: forces differ by {diff}");
    }
}

/// (c) Moments that no muscle can produce.
#[test]
fn infeasible_instances_are_reported() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let inst = realistic(&mut rng);
    // Dorsiflexion moment without the tibialis anterior (muscle 7).
    let mut arms = inst.arms.clone();
    arms[6] = [0.0, 0.0, 0.0];
    let sharing = solver(3.0, &inst.areas, true);
    let sol = solve(&sharing, &arms, [5.0, -10.0, 8.0]);
    assert_eq!(sol.status, Status::Infeasible);
    assert!(sol.iterations > 0);
    assert!(sol.x.iter().all(|f| f.is_nan()) && sol.objective.is_nan());
    // Hip flexion moment with only extensors crossing the hip.
    let mut arms = inst.arms.clone();
    arms[0][0] = 0.0;
    arms[2][0] = 0.0;
    let sol = solve(&sharing, &arms, [12.0, 0.0, 0.0]);
    assert_eq!(sol.status, Status::Infeasible);

    // A joint no muscle crosses: moment nonzero is infeasible (no solve) ...
    let mut arms = inst.arms.clone();
    for row in arms.iter_mut() {
        row[2] = 0.0;
    }
    let sol = solve(&sharing, &arms, [inst.moments[0], inst.moments[1], 3.0]);
    assert_eq!(sol.status, Status::Infeasible);
    assert_eq!(sol.iterations, 0);
    // ... zero or tiny is dropped and solved.
    for tiny in [0.0, 1e-12, -3e-10] {
        let t = [inst.moments[0], inst.moments[1], tiny];
        let sol = solve(&sharing, &arms, t);
        assert_eq!(sol.status, Status::Solved, "ankle moment {tiny}");
        assert!(sol.equality_residual < 1e-8);
        assert!(sol.x[6] < 1e-9 && sol.x[7] < 1e-9);
    }
}

/// (d) Bad input names the field. (A norm with a bad exponent or weight
/// cannot be built at all: its fields are private and `new` checks them.)
#[test]
fn bad_input_names_the_field() {
    let arms = [[0.03, 0.0, 0.0]; 2];
    for p in [1.0, 0.5, -2.0, f64::NAN, f64::INFINITY] {
        let e = WeightedPNorm::new(p, vec![1.0, 1.0]).unwrap_err();
        assert!(matches!(e, Error::Exponent { .. }));
        assert!(
            e.to_string().contains("exponent") && e.to_string().contains("> 1"),
            "{e}"
        );
    }
    for a in [0.0, -1.0, f64::NAN] {
        let e = WeightedPNorm::new(3.0, vec![1.0, a]).unwrap_err();
        assert!(matches!(e, Error::Weight { index: 1, .. }), "{e:?}");
        assert!(e.to_string().contains("weights[1]"), "{e}");
    }
    let e = WeightedPNorm::new(3.0, vec![]).unwrap_err();
    assert_eq!(e, Error::NoVariables);
    assert!(e.to_string().contains("weights"));

    let sharing = solver(3.0, &[1.0, 1.0, 1.0], true);
    let e = sharing
        .solve(&Matrix::from_columns(&arms), &[1.0, 0.0, 0.0])
        .unwrap_err();
    assert_eq!(
        e,
        Error::Columns {
            columns: 2,
            weights: 3
        }
    );
    assert!(e.to_string().contains("R has 2 columns") && e.to_string().contains("3 weights"));
    let bad_arms = [[0.03, 0.0, 0.0], [0.02, f64::NAN, 0.0], [0.0, 0.0, 0.01]];
    let e = sharing
        .solve(&Matrix::from_columns(&bad_arms), &[1.0, 0.0, 0.0])
        .unwrap_err();
    assert!(matches!(e, Error::Entry { row: 1, col: 1, .. }));
    assert!(e.to_string().contains("R[1][1]"));
    // The same entry in a row-major matrix (R[1][2] there).
    let rows = [[0.03, 0.02, 0.0], [0.0, 0.0, f64::NAN], [0.0, 0.0, 0.01]];
    let e = sharing
        .solve(&Matrix::from_rows(&rows), &[1.0, 0.0, 0.0])
        .unwrap_err();
    assert!(matches!(e, Error::Entry { row: 1, col: 2, .. }), "{e:?}");
    let good_arms = [[0.03, 0.0, 0.0], [0.02, 0.01, 0.0], [0.0, 0.0, 0.01]];
    let good = Matrix::from_columns(&good_arms);
    let e = sharing
        .solve(&good, &[1.0, f64::INFINITY, 0.0])
        .unwrap_err();
    assert!(matches!(e, Error::Rhs { row: 1, .. }));
    assert!(e.to_string().contains("t[1]"));
    let e = sharing.solve(&good, &[1.0, 0.0]).unwrap_err();
    assert_eq!(e, Error::Rows { rows: 3, rhs: 2 });
    assert!(e.to_string().contains("t has 2 entries"));
    let e = Matrix::row_major(3, 3, &[0.0; 8]).unwrap_err();
    assert_eq!(
        e,
        Error::DataLength {
            rows: 3,
            cols: 3,
            len: 8
        }
    );
    for (upper, index) in [(vec![1.0, -1.0, 1.0], 1), (vec![f64::NAN, 1.0, 1.0], 0)] {
        let e = sharing
            .solve_bounded(&good, &[1.0, 0.0, 0.0], &upper)
            .unwrap_err();
        assert!(
            matches!(e, Error::Upper { index: i, .. } if i == index),
            "{e:?}"
        );
        assert!(e.to_string().contains(&format!("upper[{index}]")), "{e}");
    }
    let e = sharing
        .solve_bounded(&good, &[1.0, 0.0, 0.0], &[1.0; 2])
        .unwrap_err();
    assert_eq!(
        e,
        Error::UpperLength {
            upper: 2,
            weights: 3
        }
    );
}

/// Settings out of range are refused by `Solver::new`, naming the field.
#[test]
fn bad_settings_name_the_field() {
    let norm = WeightedPNorm::new(3.0, vec![1.0]).unwrap();
    assert!(Solver::new(norm.clone(), Settings::default()).is_ok());
    type Spoil = fn(&mut Settings);
    let cases: [(Spoil, &str); 6] = [
        (|s| s.tol_gap = 0.0, "settings.tol_gap"),
        (|s| s.tol_feas = f64::NAN, "settings.tol_feas"),
        (|s| s.zero_entry = 1.0, "settings.zero_entry"),
        (|s| s.zero_rhs = -1e-9, "settings.zero_rhs"),
        (|s| s.max_iter = 0, "settings.max_iter"),
        (
            |s| s.polish.accept = f64::INFINITY,
            "settings.polish.accept",
        ),
    ];
    for (spoil, name) in cases {
        let mut settings = Settings::default();
        spoil(&mut settings);
        let e = Solver::new(norm.clone(), settings).unwrap_err();
        assert!(matches!(e, Error::Setting { .. }), "{e:?}");
        assert!(e.to_string().contains(name), "{e}");
    }
}

#[test]
fn zero_moments_give_zero_forces() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let inst = realistic(&mut rng);
    let sol = solve(&solver(3.0, &inst.areas, true), &inst.arms, [0.0; 3]);
    assert_eq!(sol.status, Status::Solved);
    assert!(sol.x.iter().all(|&f| f == 0.0));
    assert_eq!(
        (sol.objective, sol.equality_residual, sol.iterations),
        (0.0, 0.0, 0)
    );
}

/// The internal scaling makes the result independent of units: scaling the
/// moments scales the forces, scaling the areas scales only the objective,
/// and moment arms in cm instead of m scale the forces by 1/100.
#[test]
fn results_are_unit_independent() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let inst = realistic(&mut rng);
    let base = solver(3.0, &inst.areas, true);
    let sol = solve(&base, &inst.arms, inst.moments);
    let t1000 = inst.moments.map(|t| t * 1e3);
    let big = solve(&base, &inst.arms, t1000);
    let scaled: Vec<f64> = big.x.iter().map(|f| f / 1e3).collect();
    assert!(max_rel_diff(&scaled, &sol.x) < 1e-7);
    let areas_cm2: Vec<f64> = inst.areas.iter().map(|a| a * 1e4).collect();
    let cm2 = solver(3.0, &areas_cm2, true);
    let sol_cm2 = solve(&cm2, &inst.arms, inst.moments);
    assert!(max_rel_diff(&sol_cm2.x, &sol.x) < 1e-7);
    assert!((sol_cm2.objective * 1e4 / sol.objective - 1.0).abs() < 1e-8);
    let arms_cm: Vec<[f64; 3]> = inst.arms.iter().map(|r| r.map(|v| v * 100.0)).collect();
    let sol_cm = solve(&base, &arms_cm, inst.moments);
    let rescaled: Vec<f64> = sol_cm.x.iter().map(|f| f * 100.0).collect();
    assert!(max_rel_diff(&rescaled, &sol.x) < 1e-7);
}

/// (e) A swing's worth of realistic instants (101, the paper's grid): each
/// solves, to primal and dual residuals near Clarabel's tolerance, in a
/// bounded number of interior-point iterations (13-22 seen). The time per
/// instant is measured by the `static_opt` benchmark (`cargo bench --bench
/// static_opt`), not here.
#[test]
fn a_swing_of_realistic_instants_each_solves_to_a_tight_residual() {
    let mut rng = ChaCha8Rng::seed_from_u64(101);
    let instants: Vec<Instance<3>> = (0..101).map(|_| realistic(&mut rng)).collect();
    let sharing = solver(3.0, &instants[0].areas, true);
    for (k, inst) in instants.iter().enumerate() {
        let sol = solve(&sharing, &inst.arms, inst.moments);
        assert_eq!(sol.status, Status::Solved, "instant {k}");
        let residual = sol.primal_residual.max(sol.dual_residual);
        assert!(residual < 1e-8, "instant {k}: residual {residual:e}");
        assert!(
            sol.iterations <= 40,
            "instant {k}: {} iterations",
            sol.iterations
        );
    }
}
