//! Times MUMPS (as Ipopt 3.11 calls it), faer's sparse LBLᵀ and the
//! block-tridiagonal LDLᵀ of the stage ordering on one KKT matrix dumped by
//! `tools/kkt/mumps_shim.c`:
//!
//!     cargo run --release -p colloc-kkt --example kkt_bench -- kkt_14.txt --reps 21
//!
//! For each: the analysis time, the median (min, max) over the repetitions
//! of the numerical factorization and of one solve, the backward error
//! ‖b - Ax‖∞ / (‖A‖∞‖x‖∞ + ‖b‖∞) of a fixed pseudo-random right-hand side
//! (no iterative refinement), and the inertia (positive, negative, zero)
//! against Ipopt's expected (primal rows, constraint rows, 0).
//! `--solver mumps|faer|blocktri` runs one only (for callgrind),
//! `--block B` sets the least rows per block. `--analyse FIRST` runs
//! MUMPS's analysis on FIRST's values (the same pattern), as Ipopt does:
//! it analyses once, on its first matrix (factorization 0), and the
//! permuting scaling (ICNTL(6) 7) and so the ordering depend on the values.

use colloc_kkt::blocktri::BlockTri;
use colloc_kkt::mumps::{Mumps, Settings};
use colloc_kkt::sparse_lblt::FaerLblt;
use colloc_kkt::stage::Stages;
use colloc_kkt::{Inertia, SymCoo};
use std::time::Instant;

fn median(v: &mut [f64]) -> (f64, f64, f64) {
    v.sort_by(|a, b| a.total_cmp(b));
    (v[v.len() / 2], v[0], v[v.len() - 1])
}

fn ms(t: (f64, f64, f64)) -> String {
    format!("{:.2} ({:.2}, {:.2})", 1e3 * t.0, 1e3 * t.1, 1e3 * t.2)
}

struct Row {
    name: &'static str,
    analysis: f64,
    fact: (f64, f64, f64),
    solve: (f64, f64, f64),
    residual: f64,
    inertia: Inertia,
    note: String,
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut file = None;
    let (mut reps, mut block, mut only, mut first) =
        (21usize, 0usize, None::<String>, None::<String>);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--reps" => reps = it.next().and_then(|v| v.parse().ok()).expect("--reps N"),
            "--block" => block = it.next().and_then(|v| v.parse().ok()).expect("--block B"),
            "--solver" => only = it.next().cloned(),
            "--analyse" => first = it.next().cloned(),
            _ => file = Some(a.clone()),
        }
    }
    let file =
        file.expect("usage: kkt_bench FILE [--reps N] [--block B] [--solver mumps|faer|blocktri]");
    let text = std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{file}: {e}"));
    let a = SymCoo::parse(&text).unwrap_or_else(|e| panic!("{file}: {e}"));
    let nx = a.primal_rows();
    let want = Inertia {
        pos: nx,
        neg: a.n - nx,
        zero: 0,
    };
    let b = SymCoo::test_rhs(a.n, 1);
    println!(
        "{file}: n {} nnz {} primal {} constraints {}, expected inertia {want}",
        a.n,
        a.nnz(),
        nx,
        a.n - nx
    );
    let run = |name: &str| only.as_deref().is_none_or(|o| o == name);
    let mut rows = Vec::new();

    if run("mumps") {
        let analysed = match &first {
            Some(f) => {
                let t = std::fs::read_to_string(f).unwrap_or_else(|e| panic!("{f}: {e}"));
                let a0 = SymCoo::parse(&t).unwrap_or_else(|e| panic!("{f}: {e}"));
                assert!(
                    a0.n == a.n && a0.row == a.row && a0.col == a.col,
                    "{f}: another pattern"
                );
                a0
            }
            None => a.clone(),
        };
        let t = Instant::now();
        let mut m = Mumps::new(&analysed, Settings::default()).expect("MUMPS");
        let analysis = t.elapsed().as_secs_f64();
        let (mut tf, mut ts) = (Vec::new(), Vec::new());
        let (mut neg, mut x) = (0, b.clone());
        for _ in 0..reps {
            let t = Instant::now();
            neg = m.factor(&a.val).expect("MUMPS factorization");
            tf.push(t.elapsed().as_secs_f64());
            x.copy_from_slice(&b);
            let t = Instant::now();
            m.solve(&mut x).expect("MUMPS solve");
            ts.push(t.elapsed().as_secs_f64());
        }
        let (fe, fa) = m.flops();
        rows.push(Row {
            name: "mumps",
            analysis,
            fact: median(&mut tf),
            solve: median(&mut ts),
            residual: a.residual(&x, &b),
            // MUMPS reports the negative pivots only (and no zero ones: it
            // stops, or with ICNTL(24) 0 as here, takes tiny ones).
            inertia: Inertia {
                pos: a.n - neg,
                neg,
                zero: 0,
            },
            note: format!("{:.1} Mflop estimated, {:.1} actual", fe / 1e6, fa / 1e6),
        });
    }
    if run("faer") {
        let t = Instant::now();
        let mut f = FaerLblt::new(&a).expect("faer");
        let analysis = t.elapsed().as_secs_f64();
        let (mut tf, mut ts) = (Vec::new(), Vec::new());
        let mut x = b.clone();
        let mut inertia = Inertia::default();
        for _ in 0..reps {
            let t = Instant::now();
            let fac = f.factor(&a.val);
            tf.push(t.elapsed().as_secs_f64());
            inertia = fac.inertia(&f);
            x.copy_from_slice(&b);
            let t = Instant::now();
            fac.solve(&f, &mut x);
            ts.push(t.elapsed().as_secs_f64());
        }
        rows.push(Row {
            name: "faer",
            analysis,
            fact: median(&mut tf),
            solve: median(&mut ts),
            residual: a.residual(&x, &b),
            inertia,
            note: format!(
                "{} supernodes, {} factor entries",
                f.supernodes(),
                f.factor_entries()
            ),
        });
    }
    if run("blocktri") {
        let t = Instant::now();
        let st = Stages::new(&a, nx, block);
        let bw = st.bandwidth(&a);
        let bt = BlockTri::new(&a, st);
        let analysis = t.elapsed().as_secs_f64();
        let (mut tf, mut ts) = (Vec::new(), Vec::new());
        let mut x = b.clone();
        let mut inertia = Inertia::default();
        for _ in 0..reps {
            let t = Instant::now();
            let fac = bt.factor(&a.val);
            tf.push(t.elapsed().as_secs_f64());
            inertia = fac.inertia();
            x.copy_from_slice(&b);
            let t = Instant::now();
            fac.solve(&bt, &mut x);
            ts.push(t.elapsed().as_secs_f64());
        }
        let (lb, li) = bt.largest();
        rows.push(Row {
            name: "blocktri",
            analysis,
            fact: median(&mut tf),
            solve: median(&mut ts),
            residual: a.residual(&x, &b),
            inertia,
            note: format!(
                "{} blocks, largest {lb} rows, interface {li}, half bandwidth {bw}, {:.1} Mflop",
                bt.stages.blocks(),
                bt.flops() / 1e6
            ),
        });
    }
    for r in rows {
        println!(
            "{:9} analysis {:.1} ms | factor {} ms | solve {} ms | residual {:.1e} | inertia {} {} | {}",
            r.name,
            1e3 * r.analysis,
            ms(r.fact),
            ms(r.solve),
            r.residual,
            r.inertia,
            if r.inertia == want { "= expected" } else { "≠ expected" },
            r.note
        );
    }
}
