//! The structure-exploiting factorization (and the other two) against dense
//! algebra (nalgebra: LU for the solution, symmetric eigenvalues for the
//! inertia) on random matrices: symmetric indefinite ones for the dense
//! Bunch-Kaufman, and KKT matrices of colloc's stage structure (states and
//! controls per node, defects coupling a node to the next, path constraints
//! within a node, a control-rate coupling in the Hessian) in Ipopt's order
//! (all variables, then all constraints) for the block-tridiagonal LDLᵀ.

use colloc_kkt::blocktri::BlockTri;
use colloc_kkt::dense::BunchKaufman;
use colloc_kkt::mumps::{Mumps, Settings};
#[cfg(feature = "faer")]
use colloc_kkt::sparse_lblt::FaerLblt;
use colloc_kkt::stage::Stages;
use colloc_kkt::{Inertia, SymCoo};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn dense(a: &SymCoo) -> DMatrix<f64> {
    let mut d = DMatrix::zeros(a.n, a.n);
    for k in 0..a.nnz() {
        let (i, j, v) = (a.row[k], a.col[k], a.val[k]);
        d[(i, j)] += v;
        if i != j {
            d[(j, i)] += v;
        }
    }
    d
}

/// The eigenvalues' signs, none of them within 1e-9 of zero relative to
/// the largest (the test matrices are drawn to be safely nonsingular).
fn eigen_inertia(d: &DMatrix<f64>) -> Inertia {
    let ev = d.clone().symmetric_eigen().eigenvalues;
    let big = ev.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut r = Inertia::default();
    for &v in ev.iter() {
        assert!(
            v.abs() > 1e-9 * big,
            "a test matrix too close to singular: eigenvalue {v:e}"
        );
        r.add_pivot(v);
    }
    r
}

/// Relative difference from nalgebra's LU solution.
fn error_vs_lu(d: &DMatrix<f64>, b: &[f64], x: &[f64]) -> f64 {
    let xs = d
        .clone()
        .lu()
        .solve(&nalgebra::DVector::from_column_slice(b))
        .expect("nonsingular");
    let num = xs
        .iter()
        .zip(x)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    num / xs.amax()
}

/// A random stage-structured KKT matrix: `nodes` nodes of `ns` states and
/// `nu` controls, the first node's states fixed (left out, as Ipopt
/// removes fixed variables), defects x_{k+1} - x_k - h/2 (A_k x_k + B_k
/// u_k + A_{k+1} x_{k+1} + B_{k+1} u_{k+1}) and `np` path constraints per
/// node on its states and controls; Hessian: a random symmetric block per
/// node (indefinite), a positive diagonal (the barrier's Σ, with `delta` added),
/// control-rate couplings between nodes. Constraint diagonal -delta_c.
fn stage_kkt(
    rng: &mut ChaCha8Rng,
    nodes: usize,
    ns: usize,
    nu: usize,
    np: usize,
    delta_c: f64,
) -> SymCoo {
    let nz = ns + nu;
    // Variable index of (node, i), node 0's states fixed.
    let var = |k: usize, i: usize| -> Option<usize> {
        if k == 0 {
            (i >= ns).then(|| i - ns)
        } else {
            Some(nu + (k - 1) * nz + i)
        }
    };
    let nx = nu + (nodes - 1) * nz;
    let m = (nodes - 1) * ns + nodes * np;
    let mut a = SymCoo {
        n: nx + m,
        ..Default::default()
    };
    let push = |a: &mut SymCoo, i: usize, j: usize, v: f64| {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        a.row.push(i);
        a.col.push(j);
        a.val.push(v);
    };
    for k in 0..nodes {
        let idx: Vec<usize> = (0..nz).filter_map(|i| var(k, i)).collect();
        for (p, &i) in idx.iter().enumerate() {
            push(&mut a, i, i, rng.random_range(0.1..2.0));
            for &j in &idx[..p] {
                if rng.random_bool(0.3) {
                    push(&mut a, i, j, rng.random_range(-1.0..1.0));
                }
            }
        }
        if k + 1 < nodes {
            for c in 0..nu {
                push(
                    &mut a,
                    var(k + 1, ns + c).unwrap(),
                    var(k, ns + c).unwrap(),
                    -rng.random_range(0.1..1.0),
                );
            }
        }
    }
    let h = 0.05;
    let mut row = nx;
    for k in 0..nodes - 1 {
        for r in 0..ns {
            for (node, sign) in [(k, -1.0), (k + 1, 1.0)] {
                for i in 0..nz {
                    let Some(v) = var(node, i) else { continue };
                    let jac = if rng.random_bool(0.3) {
                        rng.random_range(-1.0..1.0)
                    } else {
                        0.0
                    };
                    let id = if i == r { sign } else { 0.0 };
                    let val = id - h / 2.0 * jac;
                    if val != 0.0 {
                        push(&mut a, row, v, val);
                    }
                }
            }
            push(&mut a, row, row, -delta_c);
            row += 1;
        }
    }
    for k in 0..nodes {
        for r in 0..np {
            // A path constraint on one control (its own: the CE velocity) and a few states.
            push(
                &mut a,
                row,
                var(k, ns + r % nu).unwrap(),
                rng.random_range(0.5..1.5),
            );
            for i in 0..ns {
                if let Some(v) = var(k, i) {
                    if rng.random_bool(0.3) {
                        push(&mut a, row, v, rng.random_range(-1.0..1.0));
                    }
                }
            }
            push(&mut a, row, row, -delta_c);
            row += 1;
        }
    }
    assert_eq!(row, nx + m);
    a
}

#[test]
fn dense_bunch_kaufman_matches_eigenvalues_and_lu() {
    let mut rng = ChaCha8Rng::seed_from_u64(28);
    let mut two_by_two = 0;
    for trial in 0..200 {
        let m = 1 + trial % 37;
        let mut d = DMatrix::<f64>::zeros(m, m);
        for j in 0..m {
            for i in j..m {
                // Every third matrix has a zero diagonal block (a KKT's),
                // which forces 2×2 pivots.
                let zero = trial % 3 == 0 && i == j && i >= m / 2;
                let v = if zero {
                    0.0
                } else {
                    rng.random_range(-1.0..1.0)
                };
                d[(i, j)] = v;
                d[(j, i)] = v;
            }
        }
        let ev = d.clone().symmetric_eigen().eigenvalues;
        if ev.iter().any(|v| v.abs() < 1e-6) {
            continue;
        }
        let mut bk = BunchKaufman::default();
        bk.factor_in_place(m, d.as_slice().to_vec());
        two_by_two += bk.two.iter().filter(|&&t| t).count();
        assert_eq!(bk.inertia(), eigen_inertia(&d), "trial {trial}, order {m}");
        let b: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut x = b.clone();
        bk.solve(&mut x, &mut vec![0.0; m]);
        let res = (&d * nalgebra::DVector::from_column_slice(&x)
            - nalgebra::DVector::from_column_slice(&b))
        .amax()
            / (d.amax() * m as f64 * x.iter().fold(0.0f64, |s, v| s.max(v.abs())) + 1.0);
        assert!(res < 1e-13, "trial {trial}: residual {res:e}");
        assert!(error_vs_lu(&d, &b, &x) < 1e-8, "trial {trial}");
    }
    assert!(
        two_by_two > 50,
        "only {two_by_two} 2×2 pivots: the test does not reach them"
    );
}

#[test]
fn block_tridiagonal_matches_dense_on_stage_structured_kkt() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for (trial, &(nodes, ns, nu, np, dc)) in [
        (6, 4, 2, 2, 0.0),
        (12, 6, 3, 3, 0.0),
        (9, 5, 4, 4, 1e-8),
        (20, 3, 1, 1, 0.0),
        (3, 8, 3, 0, 0.0),
    ]
    .iter()
    .enumerate()
    {
        let a = stage_kkt(&mut rng, nodes, ns, nu, np, dc);
        let d = dense(&a);
        let nx = a.primal_rows();
        let want = eigen_inertia(&d);
        let st = Stages::new(&a, nx, 0);
        assert!(
            st.blocks() >= nodes - 1,
            "trial {trial}: {} blocks for {nodes} nodes",
            st.blocks()
        );
        let bt = BlockTri::new(&a, st);
        let f = bt.factor(&a.val);
        assert_eq!(f.inertia(), want, "trial {trial}");
        let b = SymCoo::test_rhs(a.n, trial as u64);
        let mut x = b.clone();
        f.solve(&bt, &mut x);
        let res = a.residual(&x, &b);
        assert!(res < 1e-14, "trial {trial}: backward error {res:e}");
        assert!(error_vs_lu(&d, &b, &x) < 1e-8, "trial {trial}");
        // MUMPS on the same matrix agrees.
        let mut mu = Mumps::new(&a, Settings::default()).unwrap();
        assert_eq!(
            mu.factor(&a.val).unwrap(),
            want.neg,
            "trial {trial}: MUMPS, n {} want {want}",
            a.n
        );
        let mut y = b.clone();
        mu.solve(&mut y).unwrap();
        let res = a.residual(&y, &b);
        // Ipopt's pivot tolerance 1e-6 trades accuracy for sparsity (Ipopt
        // refines iteratively; this solve does not): 1.2e-11 on trial 1.
        assert!(res < 1e-10, "trial {trial}: MUMPS backward error {res:e}");
    }
}

#[test]
fn block_tridiagonal_sees_a_wrong_inertia() {
    // A negative curvature in the null space of J: one more negative
    // eigenvalue than constraints, which Ipopt would correct.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut a = stage_kkt(&mut rng, 8, 4, 2, 1, 0.0);
    let nx = a.primal_rows();
    let mut want = eigen_inertia(&dense(&a));
    let mut shift = 0.0;
    while want.neg == a.n - nx {
        shift += 1.0;
        for k in 0..a.nnz() {
            if a.row[k] == a.col[k] && a.row[k] < nx {
                a.val[k] -= 1.0;
            }
        }
        want = eigen_inertia(&dense(&a));
        assert!(shift < 10.0);
    }
    let bt = BlockTri::new(&a, Stages::new(&a, nx, 0));
    assert_eq!(bt.factor(&a.val).inertia(), want);
}

/// Built with `--features faer` only (the measurement's dependency).
#[cfg(feature = "faer")]
#[test]
fn faer_inertia_from_its_blocks_on_a_quasidefinite_kkt() {
    // With -1 on the constraints' diagonal every pivot order is stable
    // (quasidefinite), so faer's LBLᵀ works and its B gives the inertia.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut a = stage_kkt(&mut rng, 10, 4, 2, 2, 1.0);
    let nx = a.primal_rows();
    for k in 0..a.nnz() {
        if a.row[k] == a.col[k] && a.row[k] < nx {
            a.val[k] += 10.0;
        }
    }
    let want = eigen_inertia(&dense(&a));
    assert_eq!(
        want,
        Inertia {
            pos: nx,
            neg: a.n - nx,
            zero: 0
        }
    );
    let mut f = FaerLblt::new(&a).unwrap();
    let fac = f.factor(&a.val);
    assert_eq!(fac.inertia(&f), want);
    let b = SymCoo::test_rhs(a.n, 2);
    let mut x = b.clone();
    fac.solve(&f, &mut x);
    assert!(a.residual(&x, &b) < 1e-13);
}

#[test]
fn dump_format_round_trip() {
    let a = SymCoo::parse("3 4 2\n1 1 2.0\n3 1 -1.5\n1 3 0.5\n2 2 1e-3\n").unwrap();
    assert_eq!((a.n, a.nnz()), (3, 4));
    // Either triangle is read into the lower one.
    assert_eq!((a.row[2], a.col[2]), (2, 0));
    let d = dense(&a);
    assert_eq!(d[(0, 2)], -1.0);
    assert_eq!(a.primal_rows(), 1);
    assert!(SymCoo::parse("3 2 2\n1 1 2.0\n").is_err());
    assert!(SymCoo::parse("2 1 2\n3 1 2.0\n").is_err());
}
