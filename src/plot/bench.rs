//! Figures of a `colloc bench` directory: convergence histories (objective,
//! primal and dual infeasibility against iteration and against seconds, one
//! line per run; `history.csv`) and mesh convergence (objective, force
//! distance to the finest Ipopt run and wall time against nodes, one line
//! per back-end and scheme; `bench.csv`).

use std::collections::HashMap;
use std::path::Path;

use super::draw::{letter, series_style, Figure, LegendEntry, Line, Panel, PlotError, Scale};

/// A CSV file as `colloc bench` writes it (no quoted fields).
#[derive(Debug, Clone)]
pub struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// Parses `text`; `name` names the file in errors.
    pub fn parse(text: &str, name: &str) -> Result<Table, PlotError> {
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let header: Vec<String> = lines
            .next()
            .ok_or_else(|| PlotError::Input(format!("{name}: empty")))?
            .split(',')
            .map(|s| s.trim().to_string())
            .collect();
        let mut rows = Vec::new();
        for (i, l) in lines.enumerate() {
            let row: Vec<String> = l.split(',').map(|s| s.trim().to_string()).collect();
            if row.len() != header.len() {
                return Err(PlotError::Input(format!(
                    "{name}: line {} has {} fields, the header {}",
                    i + 2,
                    row.len(),
                    header.len()
                )));
            }
            rows.push(row);
        }
        Ok(Table { header, rows })
    }

    pub fn read(path: &Path) -> Result<Table, PlotError> {
        // A regular file under the cap only (a FIFO would block the read).
        let text = crate::problem::read_text_limited(path, 256 << 20, "bench table")
            .map_err(|e| PlotError::Input(format!("{}: {e}", path.display())))?;
        Table::parse(&text, &path.display().to_string())
    }

    /// Index of a column; an error naming the file if it is missing.
    pub fn column(&self, name: &str, file: &str) -> Result<usize, PlotError> {
        self.header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| PlotError::Input(format!("{file}: no column `{name}`")))
    }
}

fn number(s: &str) -> f64 {
    s.parse::<f64>().unwrap_or(f64::NAN)
}

/// One run's history.
struct History {
    run: String,
    iter: Vec<f64>,
    time: Vec<f64>,
    objective: Vec<f64>,
    inf_pr: Vec<f64>,
    inf_du: Vec<f64>,
    cg: bool,
}

fn histories(t: &Table, file: &str) -> Result<Vec<History>, PlotError> {
    let c = |n: &str| t.column(n, file);
    let (run, solver, it, ts, obj, pr, du) = (
        c("run")?,
        c("solver")?,
        c("iter")?,
        c("time_s")?,
        c("objective")?,
        c("inf_pr")?,
        c("inf_du")?,
    );
    let mut out: Vec<History> = Vec::new();
    let mut index: HashMap<String, usize> = HashMap::new();
    for r in &t.rows {
        let k = *index.entry(r[run].clone()).or_insert_with(|| {
            out.push(History {
                run: r[run].clone(),
                iter: Vec::new(),
                time: Vec::new(),
                objective: Vec::new(),
                inf_pr: Vec::new(),
                inf_du: Vec::new(),
                cg: r[solver].parse() == Ok(crate::backend::BackendKind::Cg),
            });
            out.len() - 1
        });
        let h = &mut out[k];
        h.iter.push(number(&r[it]));
        h.time.push(number(&r[ts]));
        h.objective.push(number(&r[obj]));
        h.inf_pr.push(number(&r[pr]));
        h.inf_du.push(number(&r[du]));
    }
    Ok(out)
}

/// Log scale for an x axis whose runs end orders of magnitude apart.
fn spread_scale(ends: impl Iterator<Item = f64>) -> Scale {
    let ends: Vec<f64> = ends.filter(|v| v.is_finite() && *v > 0.0).collect();
    let lo = ends.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = ends.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if lo.is_finite() && hi / lo > 20.0 {
        Scale::Log
    } else {
        Scale::Linear
    }
}

/// The convergence figure: objective, primal infeasibility, dual
/// infeasibility (Ipopt) or projected gradient (cg), against iteration
/// and against seconds; None if no run has a history.
pub fn convergence(history: &Table, title: &str) -> Result<Option<Figure>, PlotError> {
    let runs = histories(history, "history.csv")?;
    if runs.is_empty() {
        return Ok(None);
    }
    let x_iter = spread_scale(runs.iter().map(|h| h.iter.last().copied().unwrap_or(0.0)));
    let x_time = spread_scale(runs.iter().map(|h| h.time.last().copied().unwrap_or(0.0)));
    let any_cg = runs.iter().any(|h| h.cg);
    let any_primal = runs.iter().any(|h| h.inf_pr.iter().any(|&v| v > 0.0));
    let dual = if any_cg {
        "dual infeasibility / projected gradient"
    } else {
        "dual infeasibility"
    };
    type Pick = fn(&History) -> &Vec<f64>;
    let mut quantities: Vec<(&str, Pick)> = vec![("objective", |h| &h.objective)];
    if any_primal {
        quantities.push(("primal infeasibility", |h| &h.inf_pr));
    }
    quantities.push((dual, |h| &h.inf_du));
    let mut panels = Vec::new();
    for (name, pick) in &quantities {
        for (against, xscale) in [("iteration", x_iter), ("time (s)", x_time)] {
            let x_label = if xscale == Scale::Log && against == "iteration" {
                "iteration (from 1)"
            } else {
                against
            };
            let mut p = Panel::new(
                format!(
                    "{} {name} against {}",
                    letter(panels.len()),
                    against.trim_end_matches(" (s)")
                ),
                x_label,
                &format!("{name} (-)"),
            );
            p.x_scale = xscale;
            p.y_scale = Scale::Log;
            for (k, h) in runs.iter().enumerate() {
                let xs = if against == "iteration" {
                    &h.iter
                } else {
                    &h.time
                };
                let points = xs
                    .iter()
                    .zip(pick(h))
                    .map(|(&x, &y)| (x, y))
                    .filter(|&(x, y)| y > 0.0 && (xscale == Scale::Linear || x > 0.0))
                    .collect();
                p.lines.push(Line::new(series_style(k), points));
            }
            panels.push(p);
        }
    }
    let legend = runs
        .iter()
        .enumerate()
        .map(|(k, h)| LegendEntry {
            label: h.run.clone(),
            style: series_style(k),
        })
        .collect();
    Ok(Some(Figure {
        title: format!("Convergence: {title}"),
        legend,
        panels,
        cols: 2,
        panel_size: (560, 360),
    }))
}

/// The rows of each back-end and scheme (`ipopt trapezoidal`, `static`),
/// in the file's order.
fn groups(bench: &Table, solver: usize, scheme: usize) -> Vec<(String, Vec<&Vec<String>>)> {
    let mut groups: Vec<(String, Vec<&Vec<String>>)> = Vec::new();
    for r in &bench.rows {
        let g = if r[scheme].is_empty() {
            r[solver].clone()
        } else {
            format!("{} {}", r[solver], r[scheme])
        };
        match groups.iter_mut().find(|(n, _)| *n == g) {
            Some((_, v)) => v.push(r),
            None => groups.push((g, vec![r])),
        }
    }
    groups
}

/// The mesh-convergence figure: objective, force distance and wall time
/// against nodes, one line per back-end and scheme.
pub fn mesh(bench: &Table, title: &str) -> Result<Figure, PlotError> {
    let f = "bench.csv";
    let c = |n: &str| bench.column(n, f);
    let (solver, scheme, nodes, obj, dist, wall) = (
        c("solver")?,
        c("scheme")?,
        c("nodes")?,
        c("objective")?,
        c("force_distance_N")?,
        c("wall_median_s")?,
    );
    let reference = bench.column("reference_run", f).ok().and_then(|k| {
        bench
            .rows
            .iter()
            .find_map(|r| (!r[k].is_empty()).then(|| r[k].clone()))
    });
    let groups = groups(bench, solver, scheme);
    let series = |col: usize| -> Vec<Line> {
        groups
            .iter()
            .enumerate()
            .map(|(k, (_, rows))| {
                let mut pts: Vec<(f64, f64)> = rows
                    .iter()
                    .map(|r| (number(&r[nodes]), number(&r[col])))
                    .filter(|(x, y)| x.is_finite() && y.is_finite())
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                Line {
                    markers: true,
                    ..Line::new(series_style(k), pts)
                }
            })
            .collect()
    };
    let mut a = Panel::new(
        format!("{} objective (1)", letter(0)),
        "nodes",
        "objective (-)",
    );
    a.lines = series(obj);
    let mut b = Panel::new(
        format!(
            "{} force distance to {}",
            letter(1),
            reference.as_deref().unwrap_or("the finest Ipopt run")
        ),
        "nodes",
        "RMS force difference (N)",
    );
    b.y_scale = Scale::Log;
    b.lines = series(dist);
    let mut w = Panel::new(format!("{} wall time", letter(2)), "nodes", "wall time (s)");
    w.y_scale = Scale::Log;
    w.lines = series(wall);
    let legend = groups
        .iter()
        .enumerate()
        .map(|(k, (g, _))| LegendEntry {
            label: g.clone(),
            style: series_style(k),
        })
        .collect();
    Ok(Figure {
        title: format!("Mesh convergence: {title}"),
        legend,
        panels: vec![a, b, w],
        cols: 3,
        panel_size: (450, 380),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_parse_and_reject_ragged_rows() {
        let t = Table::parse("a,b\n1,2\n3,4\n", "t.csv").unwrap();
        assert_eq!(t.rows.len(), 2);
        assert_eq!(t.column("b", "t.csv").unwrap(), 1);
        assert!(t.column("c", "t.csv").is_err());
        let e = Table::parse("a,b\n1\n", "t.csv").unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
    }

    #[test]
    fn log_x_only_for_runs_orders_of_magnitude_apart() {
        assert_eq!(spread_scale([70.0, 112.0].into_iter()), Scale::Linear);
        assert_eq!(spread_scale([70.0, 3000.0].into_iter()), Scale::Log);
    }
}
