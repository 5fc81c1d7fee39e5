//! A sweep's figures: for each swept parameter, the objective (1) and its
//! parts against it, and each finding of the paper (holds: 1, not: 0)
//! against it; one line per combination of the other parameters.

use std::path::{Path, PathBuf};

use serde_json::Value;

use super::table::{plain, Row, SweepTable, PARTS};
use crate::plot::draw::{
    letter, render, series_style, Figure, LegendEntry, Line, Panel, PlotError,
};

/// Writes `objective-<parameter>` and `findings-<parameter>` (SVG and PNG)
/// into `dir`; returns the files.
pub fn write(table: &SweepTable, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let mut files = Vec::new();
    for p in 0..table.parameters.len() {
        let slug = slug(&table.parameters[p]);
        let axis = Axis::of(table, p);
        files.extend(render(
            &objective(table, p, &axis),
            dir,
            &format!("objective-{slug}"),
        )?);
        if let Some(f) = findings(table, p, &axis) {
            files.extend(render(&f, dir, &format!("findings-{slug}"))?);
        }
    }
    Ok(files)
}

/// A file-name form of a JSON path: `joints[1].damping` -> `joints_1_damping`.
pub fn slug(path: &str) -> String {
    let s: String = path
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    s.split('_')
        .filter(|w| !w.is_empty())
        .collect::<Vec<_>>()
        .join("_")
}

/// The x axis of one parameter: its values if they are all numbers, else
/// their positions (the label lists them).
struct Axis {
    label: String,
    x: Vec<f64>,
}

impl Axis {
    fn of(t: &SweepTable, p: usize) -> Axis {
        let numeric = t.rows.iter().all(|r| r.values[p].is_number());
        if numeric {
            return Axis {
                label: t.labels[p].clone(),
                x: t.rows
                    .iter()
                    .map(|r| r.values[p].as_f64().unwrap_or(f64::NAN))
                    .collect(),
            };
        }
        let mut seen: Vec<&Value> = Vec::new();
        let mut index: std::collections::HashMap<String, usize> = Default::default();
        let x = t
            .rows
            .iter()
            .map(|r| {
                let v = &r.values[p];
                *index.entry(v.to_string()).or_insert_with(|| {
                    seen.push(v);
                    seen.len() - 1
                }) as f64
            })
            .collect();
        let mut names: Vec<String> = seen
            .iter()
            .take(MAX_LEGEND)
            .enumerate()
            .map(|(i, v)| format!("{i}: {}", plain(v)))
            .collect();
        if seen.len() > MAX_LEGEND {
            names.push(format!("... {} values in all", seen.len()));
        }
        Axis {
            label: format!("{} ({})", t.labels[p], names.join(", ")),
            x,
        }
    }
}

/// The rows grouped by the values of every parameter but `p`, each group's
/// rows in the order of `p`'s value; with the group's legend label.
fn groups<'a>(t: &'a SweepTable, p: usize, axis: &Axis) -> Vec<(String, Vec<(f64, &'a Row)>)> {
    // By label in a map: a linear search made 100 000 rows in thousands of
    // groups quadratic.
    let mut out: indexmap::IndexMap<String, Vec<(f64, &Row)>> = indexmap::IndexMap::new();
    for (i, r) in t.rows.iter().enumerate() {
        let label = t
            .parameters
            .iter()
            .zip(&r.values)
            .enumerate()
            .filter(|(q, _)| *q != p)
            .map(|(_, (name, v))| format!("{name}={}", plain(v)))
            .collect::<Vec<_>>()
            .join(", ");
        out.entry(label).or_default().push((axis.x[i], r));
    }
    let mut out: Vec<(String, Vec<(f64, &Row)>)> = out.into_iter().collect();
    for (_, v) in &mut out {
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    out
}

/// At most this many legend entries (beyond, a legend is unreadable and
/// its drawing alone took seconds).
const MAX_LEGEND: usize = 12;

fn legend(groups: &[(String, Vec<(f64, &Row)>)]) -> Vec<LegendEntry> {
    if groups.len() < 2 {
        return Vec::new();
    }
    groups
        .iter()
        .take(MAX_LEGEND)
        .enumerate()
        .map(|(k, (label, _))| LegendEntry {
            label: label.clone(),
            style: series_style(k),
        })
        .collect()
}

fn objective(t: &SweepTable, p: usize, axis: &Axis) -> Figure {
    let g = groups(t, p, axis);
    let panels = PARTS
        .iter()
        .enumerate()
        .map(|(i, part)| {
            let (key, name) = (part.key, part.name);
            let mut panel = Panel::new(format!("{} {name}", letter(i)), &axis.label, "(-)");
            panel.include_y = vec![0.0];
            panel.min_y_span = 1e-6;
            for (k, (_, rows)) in g.iter().enumerate() {
                let pts = rows
                    .iter()
                    .filter(|(_, r)| r.status.solved())
                    .filter_map(|(x, r)| r.objective.get(key).copied().flatten().map(|y| (*x, y)))
                    .collect();
                panel.lines.push(Line {
                    markers: true,
                    ..Line::new(series_style(k), pts)
                });
            }
            panel
        })
        .collect();
    Figure {
        title: format!(
            "Objective (1) and its parts against {} (solved runs)",
            t.labels[p]
        ),
        legend: legend(&g),
        panels,
        cols: 3,
        panel_size: (460, 320),
    }
}

fn findings(t: &SweepTable, p: usize, axis: &Axis) -> Option<Figure> {
    let claims = t.claims();
    if claims.is_empty() {
        return None;
    }
    let g = groups(t, p, axis);
    let mut panels = Vec::new();
    let mut holding = Panel::new(
        format!("{} findings holding", letter(0)),
        &axis.label,
        "count",
    );
    holding.include_y = vec![0.0, claims.len() as f64];
    for (k, (_, rows)) in g.iter().enumerate() {
        let pts = rows
            .iter()
            .filter(|(_, r)| r.status.solved())
            .filter_map(|(x, r)| r.claims_holding.map(|h| (*x, h as f64)))
            .collect();
        holding.lines.push(Line {
            markers: true,
            ..Line::new(series_style(k), pts)
        });
    }
    panels.push(holding);
    for c in &claims {
        let mut panel = Panel::new(
            format!("{} {}", letter(panels.len()), wrap(c, 40)),
            &axis.label,
            "holds (1) / not (0)",
        );
        panel.include_y = vec![-0.1, 1.1];
        for (k, (_, rows)) in g.iter().enumerate() {
            let pts = rows
                .iter()
                .filter(|(_, r)| r.status.solved())
                .filter_map(|(x, r)| {
                    r.findings
                        .get(c)
                        .and_then(|f| f.holds)
                        .map(|h| (*x, if h { 1.0 } else { 0.0 }))
                })
                .collect();
            panel.lines.push(Line {
                markers: true,
                ..Line::new(series_style(k), pts)
            });
        }
        panels.push(panel);
    }
    Some(Figure {
        title: format!("The paper's findings against {} (solved runs)", t.labels[p]),
        legend: legend(&g),
        panels,
        cols: 4,
        panel_size: (420, 240),
    })
}

/// Shortens a long claim for a panel title.
fn wrap(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        return s.to_string();
    }
    let cut: String = s.chars().take(n - 1).collect();
    format!("{}…", cut.trim_end())
}
