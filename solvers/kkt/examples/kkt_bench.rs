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

/// The median (min, max) times of `reps` factorizations (`factor`) and
/// of as many solves of `b` with each (`solve`), the last factor (None if
/// `reps` is 0) and the last solution (`b` if none).
struct Timed<F> {
    fact: (f64, f64, f64),
    solve: (f64, f64, f64),
    last: Option<F>,
    x: Vec<f64>,
}

fn time_reps<S, F>(
    reps: usize,
    b: &[f64],
    s: &mut S,
    mut factor: impl FnMut(&mut S) -> F,
    mut solve: impl FnMut(&mut S, &F, &mut [f64]),
) -> Timed<F> {
    let (mut tf, mut ts) = (Vec::new(), Vec::new());
    let (mut last, mut x) = (None, b.to_vec());
    for _ in 0..reps {
        // One factor alive at a time, as each is timed.
        drop(last.take());
        let t = Instant::now();
        let fac = factor(s);
        tf.push(t.elapsed().as_secs_f64());
        x.copy_from_slice(b);
        let t = Instant::now();
        solve(s, &fac, &mut x);
        ts.push(t.elapsed().as_secs_f64());
        last = Some(fac);
    }
    Timed {
        fact: median(&mut tf),
        solve: median(&mut ts),
        last,
        x,
    }
}

/// The command line.
struct Args {
    file: String,
    reps: usize,
    block: usize,
    only: Option<String>,
    first: Option<String>,
}

fn parse_args() -> Args {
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
    Args {
        file,
        reps,
        block,
        only,
        first,
    }
}

fn read_matrix(file: &str) -> SymCoo {
    let text = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{file}: {e}"));
    SymCoo::parse(&text).unwrap_or_else(|e| panic!("{file}: {e}"))
}

/// MUMPS, analysed on `first`'s values if given (the same pattern).
fn bench_mumps(a: &SymCoo, b: &[f64], reps: usize, first: Option<&str>) -> Row {
    let analysed = match first {
        Some(f) => {
            let a0 = read_matrix(f);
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
    let r = time_reps(
        reps,
        b,
        &mut m,
        |m| m.factor(&a.val).expect("MUMPS factorization"),
        |m, _, x| m.solve(x).expect("MUMPS solve"),
    );
    let neg = r.last.unwrap_or(0);
    let (fe, fa) = m.flops();
    Row {
        name: "mumps",
        analysis,
        fact: r.fact,
        solve: r.solve,
        residual: a.residual(&r.x, b),
        // MUMPS reports the negative pivots only (and no zero ones: it
        // stops, or with ICNTL(24) 0 as here, takes tiny ones).
        inertia: Inertia {
            pos: a.n - neg,
            neg,
            zero: 0,
        },
        note: format!("{:.1} Mflop estimated, {:.1} actual", fe / 1e6, fa / 1e6),
    }
}

fn bench_faer(a: &SymCoo, b: &[f64], reps: usize) -> Row {
    let t = Instant::now();
    let mut f = FaerLblt::new(a).expect("faer");
    let analysis = t.elapsed().as_secs_f64();
    let r = time_reps(
        reps,
        b,
        &mut f,
        |f| f.factor(&a.val),
        |f, fac, x| fac.solve(f, x),
    );
    Row {
        name: "faer",
        analysis,
        fact: r.fact,
        solve: r.solve,
        residual: a.residual(&r.x, b),
        inertia: r.last.map_or_else(Inertia::default, |fac| fac.inertia(&f)),
        note: format!(
            "{} supernodes, {} factor entries",
            f.supernodes(),
            f.factor_entries()
        ),
    }
}

fn bench_blocktri(a: &SymCoo, b: &[f64], reps: usize, nx: usize, block: usize) -> Row {
    let t = Instant::now();
    let st = Stages::new(a, nx, block);
    let bw = st.bandwidth(a);
    let mut bt = BlockTri::new(a, st);
    let analysis = t.elapsed().as_secs_f64();
    let r = time_reps(
        reps,
        b,
        &mut bt,
        |bt| bt.factor(&a.val),
        |bt, fac, x| fac.solve(bt, x),
    );
    let (lb, li) = bt.largest();
    Row {
        name: "blocktri",
        analysis,
        fact: r.fact,
        solve: r.solve,
        residual: a.residual(&r.x, b),
        inertia: r.last.map_or_else(Inertia::default, |fac| fac.inertia()),
        note: format!(
            "{} blocks, largest {lb} rows, interface {li}, half bandwidth {bw}, {:.1} Mflop",
            bt.stages.blocks(),
            bt.flops() / 1e6
        ),
    }
}

fn main() {
    let args = parse_args();
    let file = &args.file;
    let a = read_matrix(file);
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
    let run = |name: &str| args.only.as_deref().is_none_or(|o| o == name);
    let mut rows = Vec::new();
    if run("mumps") {
        rows.push(bench_mumps(&a, &b, args.reps, args.first.as_deref()));
    }
    if run("faer") {
        rows.push(bench_faer(&a, &b, args.reps));
    }
    if run("blocktri") {
        rows.push(bench_blocktri(&a, &b, args.reps, nx, args.block));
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
