//! The bench's flags turned into the runs: back-ends, schemes and node
//! counts (with each caller's default), the matrix of cases, and the run
//! settings every case starts from.

use colloc_ipopt::OptionValue;

use super::{BenchArgs, Case};
use crate::backend::BackendKind;
use crate::problem::Problem;
use crate::report::BenchError;
use crate::run::RunSettings;
use crate::solution::Solver;
use crate::transcription::Scheme;

/// Parses a comma list of back-ends.
pub(super) fn backends(names: &[String]) -> Result<Vec<BackendKind>, BenchError> {
    if names.is_empty() {
        return Ok(vec![BackendKind::Ipopt]);
    }
    let mut out = Vec::new();
    for n in names {
        let k = n
            .trim()
            .parse::<BackendKind>()
            .map_err(BenchError::Solvers)?;
        if !out.contains(&k) {
            out.push(k);
        }
    }
    Ok(out)
}

/// `--schemes`, or `default` if none is given, each once.
pub fn schemes(names: &[String], default: &[Scheme]) -> Result<Vec<Scheme>, BenchError> {
    if names.is_empty() {
        return Ok(default.to_vec());
    }
    let mut out = Vec::new();
    for n in names {
        let s = n.trim().parse::<Scheme>().map_err(BenchError::Schemes)?;
        if !out.contains(&s) {
            out.push(s);
        }
    }
    Ok(out)
}

/// `--nodes`, or `default` if none is given; each node count checked.
pub fn nodes(given: &[usize], default: &[usize]) -> Result<Vec<usize>, BenchError> {
    let nodes = if given.is_empty() {
        default.to_vec()
    } else {
        given.to_vec()
    };
    for &n in &nodes {
        crate::problem::check_nodes(n).map_err(BenchError::Nodes)?;
    }
    Ok(nodes)
}

/// The matrix: back-ends in the given order, schemes, nodes ascending.
pub fn cases(backends: &[BackendKind], schemes: &[Scheme], nodes: &[usize]) -> Vec<Case> {
    let mut nodes = nodes.to_vec();
    nodes.sort();
    nodes.dedup();
    let mut out = Vec::new();
    for &backend in backends {
        if backend == BackendKind::Ipopt {
            for &s in schemes {
                for &n in &nodes {
                    out.push(Case {
                        backend: Solver::Backend(backend),
                        scheme: Some(s),
                        nodes: n,
                    });
                }
            }
        } else {
            for &n in &nodes {
                out.push(Case {
                    backend: Solver::Backend(backend),
                    scheme: None,
                    nodes: n,
                });
            }
        }
    }
    out
}

/// `NAME=VALUE` as an Ipopt option (numbers as numbers).
fn ipopt_option(kv: &str) -> Result<(String, OptionValue), BenchError> {
    let Some((k, v)) = kv.split_once('=') else {
        return Err(BenchError::IpoptOption(kv.to_string()));
    };
    let value = match v.parse::<f64>() {
        Ok(n) => OptionValue::from_number(k, n),
        Err(_) => OptionValue::Str(v.to_string()),
    };
    Ok((k.to_string(), value))
}

/// The settings every run starts from: the file's, with the flags applied.
pub(crate) fn base_settings(
    problem: &Problem,
    args: &BenchArgs,
) -> Result<RunSettings, BenchError> {
    let mut settings = RunSettings::from_problem(problem);
    for kv in &args.ipopt {
        let (k, v) = ipopt_option(kv)?;
        settings.set_ipopt(&k, v);
    }
    settings.set_ipopt("print_level", OptionValue::Int(0));
    if let Some(t) = args.cg_time_limit {
        if !(t.is_finite() && t > 0.0) {
            return Err(BenchError::CgTimeLimit(t));
        }
        settings.solver.shooting.time_limit_s = t;
    }
    if let Some(n) = args.cg_max_iter {
        if n == 0 {
            return Err(BenchError::CgMaxIter);
        }
        settings.solver.shooting.max_iter = n;
    }
    settings
        .solver
        .shooting
        .validate()
        .map_err(BenchError::CgSettings)?;
    Ok(settings)
}

pub(super) fn settings_for(base: &RunSettings, case: &Case) -> RunSettings {
    let mut s = base.clone();
    if let Some(k) = case.backend.backend() {
        s.solver.backend = k;
    }
    if let Some(scheme) = case.scheme {
        s.solver.collocation.scheme = scheme;
    }
    s.grid = s.grid.with_nodes(case.nodes);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_matrix_runs_static_and_cg_once_per_node_count() {
        let c = cases(
            &[BackendKind::Ipopt, BackendKind::Static, BackendKind::Cg],
            &[Scheme::Trapezoidal, Scheme::HermiteSimpson],
            &[51, 26, 51],
        );
        let ids: Vec<String> = c.iter().map(Case::id).collect();
        assert_eq!(
            ids,
            [
                "ipopt-trapezoidal-26",
                "ipopt-trapezoidal-51",
                "ipopt-hermite-simpson-26",
                "ipopt-hermite-simpson-51",
                "static-26",
                "static-51",
                "cg-26",
                "cg-51"
            ]
        );
    }
}
