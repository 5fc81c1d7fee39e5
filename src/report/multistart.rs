//! `colloc bench PROBLEM --multistart K [--seed S] [--schemes ...]
//! [--nodes ...]`: local optima made visible. For each scheme and mesh,
//! the collocation back-end is solved from K starts: start 0 is the
//! scheme's default (cold) start, starts 1 to K-1 are perturbed: the
//! measured kinematics with every muscle's stimulation and calcium at its
//! own level, drawn uniformly from [0, 0.3] by a generator seeded with S
//! (default 1) and the start's number, so the same command gives the same
//! starts. The solved runs' objectives are grouped into distinct optima
//! (two objectives within 1e-5, relative, are one optimum), each reported
//! with its objective, how often it was found and by which starts.
//!
//! Writes to DIR (default colloc-out/<problem>-multistart) `multistart.csv`
//! (one row per start) and `multistart.md` (the optima). Exit codes: 0 at
//! least one start solved every case; 1 a case had no solved start; 2 bad
//! input.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use crate::backend::{BackendKind, Silent, Status, WarmStart};
use crate::ocp::{Ocp, Trajectory};
use crate::problem::Problem;
use crate::report::bench::{self, BenchArgs};
use crate::report::BenchError;
use crate::run::{run, RunSettings};
use crate::transcription::Scheme;

/// Two objectives within this relative difference are one optimum.
pub const SAME_OPTIMUM: f64 = 1e-5;

/// The highest stimulation (and calcium) level of a perturbed start.
pub const MAX_LEVEL: f64 = 0.3;

/// SplitMix64: a small, seeded, portable generator (the starts must not
/// change with a dependency's version).
#[derive(Debug, Clone)]
pub struct SplitMix(u64);

impl SplitMix {
    pub fn new(seed: u64, stream: u64) -> Self {
        SplitMix(seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15))
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Start `k` (at least 1) of a multistart on `nodes` nodes: the reference's
/// kinematics, each muscle's stimulation and calcium at a level drawn from
/// [0, MAX_LEVEL] (clamped into the bounds); the CE lengths left to the
/// NLP's own start (NaN).
pub fn perturbed_start(ocp: &Ocp, nodes: usize, seed: u64, k: u64) -> WarmStart {
    let l = ocp.model.layout();
    let mut rng = SplitMix::new(seed, k);
    let levels: Vec<f64> = (0..l.muscles).map(|_| MAX_LEVEL * rng.uniform()).collect();
    let time: Vec<f64> = (0..nodes)
        .map(|i| ocp.t0 + (ocp.tf - ocp.t0) * i as f64 / (nodes - 1) as f64)
        .collect();
    let b = ocp.bounds;
    let mut states = Vec::with_capacity(nodes);
    let mut controls = Vec::with_capacity(nodes);
    for &t in &time {
        let mut x = vec![f64::NAN; l.num_states()];
        ocp.reference.state_at(t, &mut x);
        for (m, &g) in levels.iter().enumerate() {
            x[l.calcium(m)] = g.clamp(b.calcium[0], b.calcium[1]);
            x[l.ce_length(m)] = f64::NAN;
        }
        states.push(x);
        controls.push(
            levels
                .iter()
                .map(|s| s.clamp(b.stimulation[0], b.stimulation[1]))
                .collect(),
        );
    }
    WarmStart {
        trajectory: Trajectory {
            time,
            states,
            controls,
        },
        ce_velocity: None,
        point: None,
    }
}

/// One start's result.
#[derive(Debug, Clone)]
pub struct StartResult {
    pub scheme: Scheme,
    pub nodes: usize,
    pub start: usize,
    pub status: Status,
    pub iterations: usize,
    pub wall_s: f64,
    pub objective: Option<f64>,
}

/// One distinct optimum: its (lowest) objective and the starts that found it.
#[derive(Debug, Clone, PartialEq)]
pub struct Optimum {
    pub objective: f64,
    pub starts: Vec<usize>,
}

/// The distinct optima of `(start, objective)` pairs, lowest first.
pub fn optima(found: &[(usize, f64)]) -> Vec<Optimum> {
    let mut v: Vec<(usize, f64)> = found
        .iter()
        .copied()
        .filter(|(_, j)| j.is_finite())
        .collect();
    v.sort_by(|a, b| a.1.total_cmp(&b.1));
    let mut out: Vec<Optimum> = Vec::new();
    for (k, j) in v {
        match out.last_mut() {
            Some(o) if (j - o.objective).abs() <= SAME_OPTIMUM * o.objective.abs().max(j.abs()) => {
                o.starts.push(k)
            }
            _ => out.push(Optimum {
                objective: j,
                starts: vec![k],
            }),
        }
    }
    for o in &mut out {
        o.starts.sort();
    }
    out
}

/// The multistart's arguments, checked.
struct Plan {
    seed: u64,
    schemes: Vec<Scheme>,
    nodes: Vec<usize>,
    out: PathBuf,
    base: RunSettings,
}

/// Checks the flags in the order the messages have always come in.
fn plan(args: &BenchArgs, problem: &Problem, k: usize) -> Result<Plan, BenchError> {
    if !(2..=1000).contains(&k) {
        return Err(BenchError::Starts(k));
    }
    if let Some(bad) = args
        .solvers
        .iter()
        .find(|s| s.trim().parse::<BackendKind>() != Ok(BackendKind::Ipopt))
    {
        return Err(BenchError::MultistartSolvers(bad.clone()));
    }
    let seed = args.seed.unwrap_or(1);
    let schemes = bench::schemes(&args.schemes, &[problem.solver.collocation.scheme])?;
    let mut nodes = bench::nodes(&args.nodes, &[problem.grid.nodes])?;
    nodes.sort();
    nodes.dedup();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| crate::output::default_out(&args.problem, "multistart"));
    crate::output::check_output_dir(&out, &FILES, &[args.problem.as_path()])?;
    let base = bench::base_settings(problem, args)?;
    Ok(Plan {
        seed,
        schemes,
        nodes,
        out,
        base,
    })
}

/// The files a multistart writes.
const FILES: [&str; 2] = ["multistart.csv", "multistart.md"];

/// Entry point: Ok(false) if a case had no solved start, Err for bad input.
pub fn study(args: &BenchArgs, problem: &Problem, k: usize) -> Result<bool, BenchError> {
    let plan = plan(args, problem, k)?;
    let (seed, schemes, nodes) = (plan.seed, &plan.schemes, &plan.nodes);
    crate::outln!("machine: {}", bench::machine());
    crate::outln!(
        "problem {}: {k} starts per case (start 0 the default, 1 to {} perturbed, seed {seed})",
        problem.name,
        k - 1
    );
    let mut results = Vec::new();
    for &scheme in schemes {
        for &n in nodes {
            for start in 0..k {
                let r = solve_start(problem, &plan.base, scheme, n, start, seed)?;
                crate::outln!(
                    "{} {n} nodes, start {start}: {} after {} iterations, objective {}",
                    scheme.name(),
                    r.status.as_str(),
                    r.iterations,
                    r.objective
                        .map(|j| format!("{j:.6}"))
                        .unwrap_or_else(|| "n/a".into())
                );
                results.push(r);
            }
        }
    }
    let md = markdown(&results, problem, schemes, nodes, k, seed);
    crate::outln!("\n{md}");
    let out = &plan.out;
    std::fs::create_dir_all(out).map_err(BenchError::write(out))?;
    for (name, text) in [
        ("multistart.csv", csv(&results, &problem.name, seed)),
        ("multistart.md", md),
    ] {
        let p = out.join(name);
        crate::output::write_file_atomically(&p, text.as_bytes()).map_err(BenchError::write(&p))?;
    }
    crate::outln!(
        "wrote multistart.csv and multistart.md to {}",
        out.display()
    );
    Ok(schemes.iter().all(|&s| {
        nodes.iter().all(|&n| {
            results
                .iter()
                .any(|r| r.scheme == s && r.nodes == n && r.status == Status::Solved)
        })
    }))
}

/// Solves one start: start 0 from the scheme's default start, the others
/// from their perturbed starts.
fn solve_start(
    problem: &Problem,
    base: &RunSettings,
    scheme: Scheme,
    n: usize,
    start: usize,
    seed: u64,
) -> Result<StartResult, BenchError> {
    let mut s = base.clone();
    s.solver.backend = BackendKind::Ipopt;
    s.solver.collocation.scheme = scheme;
    s.grid = s.grid.with_nodes(n);
    if start > 0 {
        s.warm_start = Some(perturbed_start(&problem.ocp, n, seed, start as u64));
    }
    let started = Instant::now();
    let o = run(problem, &s, &mut Silent).map_err(|source| BenchError::Run {
        run: format!("{} {n} nodes, start {start}", scheme.name()),
        source,
    })?;
    Ok(StartResult {
        scheme,
        nodes: n,
        start,
        status: o.status,
        iterations: o.iterations,
        wall_s: started.elapsed().as_secs_f64(),
        objective: o.objective.as_ref().map(|p| p.total),
    })
}

fn markdown(
    results: &[StartResult],
    problem: &Problem,
    schemes: &[Scheme],
    nodes: &[usize],
    k: usize,
    seed: u64,
) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| scheme | nodes | optimum | objective | found by | starts | iterations (median) |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---|---:|");
    for &scheme in schemes {
        for &n in nodes {
            let rs: Vec<&StartResult> = results
                .iter()
                .filter(|r| r.scheme == scheme && r.nodes == n)
                .collect();
            let solved: Vec<(usize, f64)> = rs
                .iter()
                .filter(|r| r.status == Status::Solved)
                .filter_map(|r| r.objective.map(|j| (r.start, j)))
                .collect();
            for (i, o) in optima(&solved).iter().enumerate() {
                let its: Vec<f64> = rs
                    .iter()
                    .filter(|r| o.starts.contains(&r.start))
                    .map(|r| r.iterations as f64)
                    .collect();
                let _ = writeln!(
                    s,
                    "| {} | {n} | {} | {:.6} | {} of {k} | {} | {} |",
                    scheme.name(),
                    i + 1,
                    o.objective,
                    o.starts.len(),
                    o.starts
                        .iter()
                        .map(|x| x.to_string())
                        .collect::<Vec<_>>()
                        .join(", "),
                    bench::median(&its)
                );
            }
            let failed: Vec<String> = rs
                .iter()
                .filter(|r| r.status != Status::Solved)
                .map(|r| r.start.to_string())
                .collect();
            if !failed.is_empty() {
                let _ = writeln!(
                    s,
                    "| {} | {n} | not solved | n/a | {} of {k} | {} | n/a |",
                    scheme.name(),
                    failed.len(),
                    failed.join(", ")
                );
            }
        }
    }
    let _ = writeln!(
        s,
        "\nProblem {}; machine: {}. Start 0: the default cold start; starts 1 to {}: the measured kinematics with each muscle's stimulation and calcium at a level drawn from [0, {MAX_LEVEL}] (seed {seed}; the same seed gives the same starts). Objectives within {SAME_OPTIMUM:e} (relative) are one optimum.",
        problem.name,
        bench::machine(),
        k - 1
    );
    s
}

fn csv(results: &[StartResult], problem: &str, seed: u64) -> String {
    let mut s =
        String::from("problem,scheme,nodes,start,seed,status,iterations,wall_s,objective\n");
    for r in results {
        let _ = writeln!(
            s,
            "{},{},{},{},{seed},{},{},{},{}",
            problem.replace([',', '\n', '\r'], ";"),
            r.scheme.name(),
            r.nodes,
            r.start,
            r.status.as_str(),
            r.iterations,
            r.wall_s,
            r.objective.map(|j| j.to_string()).unwrap_or_default()
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_generator_is_seeded_and_uniform() {
        let a: Vec<f64> = {
            let mut r = SplitMix::new(7, 3);
            (0..1000).map(|_| r.uniform()).collect()
        };
        let mut r = SplitMix::new(7, 3);
        assert!(a.iter().all(|&x| x == r.uniform()));
        assert!(a.iter().all(|&x| (0.0..1.0).contains(&x)));
        let mean = a.iter().sum::<f64>() / a.len() as f64;
        assert!((mean - 0.5).abs() < 0.05, "{mean}");
        let mut other = SplitMix::new(7, 4);
        assert_ne!(a[0], other.uniform());
    }

    #[test]
    fn optima_group_objectives_within_the_tolerance() {
        let o = optima(&[(0, 9.5), (1, 7.5), (2, 9.500001), (3, f64::NAN), (4, 7.5)]);
        assert_eq!(
            o,
            [
                Optimum {
                    objective: 7.5,
                    starts: vec![1, 4]
                },
                Optimum {
                    objective: 9.5,
                    starts: vec![0, 2]
                }
            ]
        );
    }
}
