//! `colloc bench PROBLEM [--repeats 5] [--scheme S] [--nodes N] [--solver ipopt|static]`
//! and `colloc bench PROBLEM --mesh 51,101,201`.
//!
//! Timing mode solves the problem `repeats` times (Ipopt with `print_level
//! 0`) and prints the median, min and max wall time of a whole run
//! (transcription set-up included), Ipopt's own solve time, its iterations,
//! the time in each of our evaluation callbacks and its share of Ipopt's solve
//! time (`solution.extra["ipopt"]["evaluation_time_s"]`,
//! `["evaluation_share"]`), the status, the machine and the build profile.
//! With `--solver static` it prints the median time per instant instead
//! (`solution.extra["static"]["time_per_instant_s"]`).
//!
//! Mesh mode solves once at each node count and prints the objective parts,
//! iterations, time and each muscle's peak force, with the differences
//! between consecutive meshes (mesh convergence).
//!
//! Exit codes: 0 all solves succeeded; 1 a solve ran and failed; 2 bad input.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use colloc_ipopt::OptionValue;

use crate::backend::collocation::IpoptReport;
use crate::backend::{BackendKind, Silent, Status};
use crate::problem::Problem;
use crate::run::{run, solution, RunSettings};
use crate::solution::{Objective, Solution};
use crate::transcription::Scheme;

/// Arguments of `colloc bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    pub problem: PathBuf,
    /// Number of solves to time.
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// Collocation scheme: trapezoidal, hermite-simpson (default: the file's).
    #[arg(long)]
    pub scheme: Option<String>,
    /// Number of grid nodes (default: the file's).
    #[arg(long, conflicts_with = "mesh")]
    pub nodes: Option<usize>,
    /// Mesh convergence: solve once at each of these node counts, e.g. 51,101,201.
    #[arg(long, value_delimiter = ',', num_args = 1..)]
    pub mesh: Option<Vec<usize>>,
    /// Back-end: ipopt or static (default: ipopt).
    #[arg(long)]
    pub solver: Option<String>,
}

/// Entry point of `colloc bench`.
pub fn main(args: &BenchArgs) -> ExitCode {
    match bench(args) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(msg) => {
            crate::errln!("error: {msg}");
            ExitCode::from(2)
        }
    }
}

/// Runs the benchmark; Ok(false) if a solve failed, Err for bad input.
fn bench(args: &BenchArgs) -> Result<bool, String> {
    let problem =
        Problem::load(&args.problem).map_err(|e| format!("{}: {e}", args.problem.display()))?;
    let mut settings = RunSettings::from_problem(&problem);
    settings.solver.backend = match args.solver.as_deref() {
        None => BackendKind::Ipopt,
        Some(s) => match s.parse::<BackendKind>() {
            Ok(k @ (BackendKind::Ipopt | BackendKind::Static)) => k,
            _ => {
                return Err(format!(
                    "--solver: cannot benchmark solver `{s}`; expected ipopt or static"
                ))
            }
        },
    };
    if let Some(s) = &args.scheme {
        settings.solver.collocation.scheme =
            s.parse::<Scheme>().map_err(|e| format!("--scheme: {e}"))?;
    }
    if let Some(n) = args.nodes {
        crate::problem::check_nodes(n).map_err(|e| format!("--nodes: {e}"))?;
        settings.grid = settings.grid.with_nodes(n);
    }
    if settings.backend() == BackendKind::Static
        && (args.mesh.is_some() || args.nodes.is_some() || args.scheme.is_some())
    {
        return Err("--mesh, --nodes and --scheme apply to the ipopt solver only (static works on the problem's grid)".into());
    }
    if args.repeats == 0 {
        return Err("--repeats: expected at least 1".into());
    }
    settings.set_ipopt("print_level", OptionValue::Int(0));
    print_machine();
    match &args.mesh {
        Some(mesh) => {
            if mesh.is_empty() {
                return Err("--mesh: expected node counts, e.g. 51,101,201".into());
            }
            for &n in mesh {
                crate::problem::check_nodes(n).map_err(|e| format!("--mesh: {e}"))?;
            }
            mesh_convergence(&problem, &settings, mesh)
        }
        None => timing(&problem, &settings, args.repeats),
    }
}

/// The machine and build profile.
fn print_machine() {
    let nproc = std::thread::available_parallelism()
        .map(|n| n.get().to_string())
        .unwrap_or_else(|_| "?".into());
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    let profile = if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    };
    crate::outln!("machine: nproc {nproc}, CPU {cpu}; build profile {profile}");
}

/// One solve, timed from outside (transcription set-up included).
fn solve(problem: &Problem, settings: &RunSettings) -> Result<(Solution, f64), String> {
    let started = Instant::now();
    let outcome = run(problem, settings, &mut Silent).map_err(|e| e.to_string())?;
    let wall = started.elapsed().as_secs_f64();
    Ok((solution(problem, &outcome), wall))
}

fn sorted(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(|a, b| a.total_cmp(b));
    v
}

/// Median of a non-empty list (mean of the middle two for an even length).
pub fn median(v: &[f64]) -> f64 {
    let s = sorted(v.to_vec());
    let n = s.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

fn min_max(v: &[f64]) -> (f64, f64) {
    (
        v.iter().cloned().fold(f64::INFINITY, f64::min),
        v.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    )
}

fn ms(s: f64) -> String {
    let m = 1e3 * s;
    if m < 10.0 {
        format!("{m:.3} ms")
    } else {
        format!("{m:.1} ms")
    }
}

const EVALUATIONS: [&str; 5] = [
    "objective",
    "gradient",
    "constraints",
    "jacobian",
    "hessian",
];

/// Timing mode.
fn timing(problem: &Problem, settings: &RunSettings, repeats: usize) -> Result<bool, String> {
    let what = if settings.backend() == BackendKind::Ipopt {
        format!(
            "ipopt, {}, {} nodes",
            settings.solver.collocation.scheme.name(),
            settings.grid.nodes
        )
    } else {
        format!("static, {} nodes", problem.grid.nodes)
    };
    crate::outln!("problem {} ({what}), {repeats} solves", problem.name);
    let mut walls = Vec::new();
    let mut sols = Vec::new();
    for r in 0..repeats {
        let (sol, wall) = solve(problem, settings)?;
        if sol.status != Status::Solved {
            crate::errln!(
                "solve {} of {repeats}: {}: {}",
                r + 1,
                sol.status.as_str(),
                sol.message
            );
        }
        walls.push(wall);
        sols.push(sol);
    }
    let (lo, hi) = min_max(&walls);
    crate::outln!(
        "wall time: median {}, min {}, max {}",
        ms(median(&walls)),
        ms(lo),
        ms(hi)
    );
    let mut statuses: Vec<String> = sols.iter().map(|s| s.status.as_str().to_string()).collect();
    statuses.dedup();
    let iterations: Vec<usize> = sols.iter().map(|s| s.iterations).collect();
    let mut distinct = iterations.clone();
    distinct.sort();
    distinct.dedup();
    let iters = if distinct.len() == 1 {
        distinct[0].to_string()
    } else {
        format!("{iterations:?} (differ between solves)")
    };
    if settings.backend() == BackendKind::Ipopt {
        let ip: Vec<&IpoptReport> = sols
            .iter()
            .map(|s| s.ipopt.as_ref().ok_or("an Ipopt solve without its report"))
            .collect::<Result<_, _>>()?;
        print_ipopt_timing(&sols, &ip, &iters, &statuses);
    } else {
        let stat = |s: &Solution, max: bool| {
            s.static_opt.as_ref().map_or(f64::NAN, |r| {
                if max {
                    r.time_per_instant_s.max
                } else {
                    r.time_per_instant_s.median
                }
            })
        };
        let per: Vec<f64> = sols.iter().map(|s| stat(s, false)).collect();
        let worst: Vec<f64> = sols.iter().map(|s| stat(s, true)).collect();
        crate::outln!(
            "time per instant: median {:.3} ms (median over solves of each solve's median), slowest instant {:.3} ms; {} instants; iterations {iters}; status {}",
            1e3 * median(&per),
            1e3 * min_max(&worst).1,
            sols[0].time.len(),
            statuses.join(", ")
        );
    }
    Ok(sols.iter().all(|s| s.status == Status::Solved))
}

/// Ipopt's solve time, the NLP's size and each evaluation's time and share.
fn print_ipopt_timing(sols: &[Solution], ip: &[&IpoptReport], iters: &str, statuses: &[String]) {
    let solve_t: Vec<f64> = sols.iter().map(|s| s.solve_time_s).collect();
    crate::outln!(
        "Ipopt solve time: median {}; iterations {iters}; status {} ({})",
        ms(median(&solve_t)),
        statuses.join(", "),
        ip[0].status
    );
    crate::outln!(
        "NLP: {} variables, {} constraints, {} Jacobian and {} Hessian nonzeros",
        ip[0].num_variables,
        ip[0].num_constraints,
        ip[0].jacobian_nonzeros,
        ip[0].hessian_nonzeros
    );
    crate::outln!("our evaluations (median over solves; share of Ipopt's solve time):");
    for kind in EVALUATIONS {
        let t: Vec<f64> = ip.iter().map(|v| v.evaluation_time_s.get(kind)).collect();
        let share: Vec<f64> = ip
            .iter()
            .zip(&solve_t)
            .map(|(v, s)| v.evaluation_time_s.get(kind) / s)
            .collect();
        let c = &ip[0].evaluation_calls;
        let calls = match kind {
            "objective" => c.objective,
            "gradient" => c.gradient,
            "constraints" => c.constraints,
            "jacobian" => c.jacobian,
            _ => c.hessian,
        };
        crate::outln!(
            "  {kind:<12} {:>10}  {:>5.1} %  ({calls} calls)",
            ms(median(&t)),
            100.0 * median(&share)
        );
    }
    let total: Vec<f64> = ip.iter().map(|v| v.evaluation_time_s.total).collect();
    let share: Vec<f64> = ip.iter().map(|v| v.evaluation_share).collect();
    crate::outln!(
        "  {:<12} {:>10}  {:>5.1} %  (the rest is Ipopt and MUMPS)",
        "total",
        ms(median(&total)),
        100.0 * median(&share)
    );
    let o = &sols[0].objective;
    let v = |x: Option<f64>| x.unwrap_or(f64::NAN);
    crate::outln!(
        "objective {:.9} (tracking {:.6}, terminal {:.6}, energy {:.6}, stimulation rate {:.6}); final inf_pr {:.2e}, inf_du {:.2e}, max defect {:.2e}",
        v(o.total),
        v(o.tracking),
        v(o.terminal),
        v(o.energy),
        v(o.stimulation_rate),
        ip[0].final_inf_pr,
        ip[0].final_inf_du,
        ip[0].max_defect
    );
}

/// Peak muscle force (F_SE + F_PE + F_DE) of each muscle over the nodes, N.
fn peak_forces(sol: &Solution) -> Vec<f64> {
    sol.muscles
        .values()
        .map(|m| m.force.iter().cloned().fold(f64::NAN, f64::max))
        .collect()
}

fn parts(o: &Objective) -> [f64; 5] {
    [
        o.total,
        o.tracking,
        o.terminal,
        o.energy,
        o.stimulation_rate,
    ]
    .map(|x| x.unwrap_or(f64::NAN))
}

/// Mesh mode.
fn mesh_convergence(
    problem: &Problem,
    settings: &RunSettings,
    mesh: &[usize],
) -> Result<bool, String> {
    crate::outln!(
        "problem {} (ipopt, {}), mesh convergence over {mesh:?} nodes",
        problem.name,
        settings.solver.collocation.scheme.name()
    );
    let muscles = problem.ocp.muscle_names();
    let mut rows: Vec<(usize, Solution, f64, Vec<f64>)> = Vec::new();
    let mut ok = true;
    for &n in mesh {
        let mut s = settings.clone();
        s.grid = s.grid.with_nodes(n);
        let (sol, wall) = solve(problem, &s)?;
        if sol.status != Status::Solved {
            crate::errln!("{n} nodes: {}: {}", sol.status.as_str(), sol.message);
            ok = false;
        }
        let peaks = peak_forces(&sol);
        rows.push((n, sol, wall, peaks));
    }
    print_mesh_table(&rows, &muscles);
    Ok(ok)
}

fn print_mesh_table(rows: &[(usize, Solution, f64, Vec<f64>)], muscles: &[String]) {
    let names = ["total", "tracking", "terminal", "energy", "stim_rate"];
    crate::outln!();
    crate::out!(
        "{:>6} {:>11} {:>6} {:>9}",
        "nodes",
        "status",
        "iters",
        "time"
    );
    for n in names {
        crate::out!(" {n:>12}");
    }
    crate::outln!();
    for (n, sol, wall, _) in rows.iter() {
        crate::out!(
            "{n:>6} {:>11} {:>6} {:>9}",
            sol.status.as_str(),
            sol.iterations,
            ms(*wall)
        );
        for v in parts(&sol.objective) {
            crate::out!(" {v:>12.6}");
        }
        crate::outln!();
    }
    crate::outln!();
    crate::out!("{:<20}", "peak force (N)");
    for (n, ..) in rows.iter() {
        crate::out!(" {:>10}", format!("{n} nodes"));
    }
    crate::outln!();
    for (k, name) in muscles.iter().enumerate() {
        crate::out!("{name:<20}");
        for (.., peaks) in rows.iter() {
            crate::out!(" {:>10.1}", peaks[k]);
        }
        crate::outln!();
    }
    if rows.len() > 1 {
        crate::outln!();
        crate::outln!("differences between consecutive meshes (finer minus coarser):");
        crate::out!("{:<12}", "meshes");
        for n in names {
            crate::out!(" {n:>12}");
        }
        crate::outln!(" {:>16}", "peak force, max");
        for w in rows.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            crate::out!("{:<12}", format!("{}->{}", a.0, b.0));
            for (x, y) in parts(&a.1.objective).iter().zip(parts(&b.1.objective)) {
                crate::out!(" {:>12.3e}", y - x);
            }
            let (mut worst, mut who) = (0.0f64, 0);
            for k in 0..muscles.len() {
                let d = (b.3[k] - a.3[k]).abs();
                if d > worst {
                    worst = d;
                    who = k;
                }
            }
            let rel = worst / b.3[who].abs().max(1.0);
            crate::outln!(
                " {:>9.1} N ({:.1} %, {})",
                worst,
                100.0 * rel,
                muscles.get(who).map(String::as_str).unwrap_or("-")
            );
        }
        for w in rows.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            let d: Vec<String> = muscles
                .iter()
                .enumerate()
                .map(|(k, m)| format!("{m} {:+.1}", b.3[k] - a.3[k]))
                .collect();
            crate::outln!("peak force change {}->{} (N): {}", a.0, b.0, d.join(", "));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::median;

    #[test]
    fn median_of_odd_and_even_lists() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&[]).is_nan());
    }
}
