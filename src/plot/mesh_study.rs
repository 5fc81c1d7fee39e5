//! The figure of a mesh study (`colloc bench --study mesh`, its
//! `mesh_study.csv`): (a) the state error against the finest mesh and
//! (b) the change of the objective from the next coarser mesh, both against
//! the node spacing on log-log axes with lines of slope 2 and 4 (the orders
//! of trapezoidal and Hermite-Simpson collocation), one line per scheme;
//! (c) the iterations against the nodes, warm-started from the coarser
//! mesh (solid) and cold (dashed, when the study ran them).

use super::bench::Table;
use super::draw::{
    letter, series_style, Dash, Figure, LegendEntry, Line, LineStyle, Panel, PlotError, Scale,
};
use crate::backend::Status;
use plotters::style::RGBColor;
use std::path::{Path, PathBuf};

fn number(s: &str) -> f64 {
    s.parse::<f64>().unwrap_or(f64::NAN)
}

const SLOPES: [(f64, Dash); 2] = [(2.0, Dash::Dashed), (4.0, Dash::Dotted)];

fn slope_style(dash: Dash) -> LineStyle {
    LineStyle {
        color: RGBColor(90, 90, 90),
        dash,
        width: 1,
    }
}

/// Lines of slope 2 and 4 through the data's largest value at its largest
/// spacing, over the data's spacings.
fn slope_lines(lines: &[Line]) -> Vec<Line> {
    let pts: Vec<(f64, f64)> = lines
        .iter()
        .flat_map(|l| l.points.iter().copied())
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .collect();
    let (Some(hmax), Some(hmin)) = (
        pts.iter().map(|p| p.0).reduce(f64::max),
        pts.iter().map(|p| p.0).reduce(f64::min),
    ) else {
        return Vec::new();
    };
    if hmax <= hmin {
        return Vec::new();
    }
    let y0 = pts
        .iter()
        .filter(|p| p.0 == hmax)
        .map(|p| p.1)
        .fold(f64::NEG_INFINITY, f64::max);
    SLOPES
        .iter()
        .map(|&(p, dash)| {
            let n = 12;
            let points = (0..=n)
                .map(|i| {
                    let h = hmax * (hmin / hmax).powf(i as f64 / n as f64);
                    (h, y0 * (h / hmax).powf(p))
                })
                .collect();
            Line::new(slope_style(dash), points)
        })
        .collect()
}

/// A row's point of a series (x, y), if it has one.
type Pick<'a> = dyn Fn(&Vec<String>) -> Option<(f64, f64)> + 'a;

/// The columns of mesh_study.csv the figure reads.
struct Columns {
    scheme: usize,
    nodes: usize,
    h: usize,
    state_error: usize,
    objective_change: usize,
    iterations: usize,
    stage: usize,
    cold: usize,
    cold_stage: usize,
    status: usize,
}

impl Columns {
    /// Each column's index; an error naming the first one missing.
    fn of(t: &Table) -> Result<Columns, PlotError> {
        let c = |n: &str| t.column(n, "mesh_study.csv");
        Ok(Columns {
            scheme: c("scheme")?,
            nodes: c("nodes")?,
            h: c("h_s")?,
            state_error: c("state_error")?,
            objective_change: c("objective_change")?,
            iterations: c("iterations")?,
            stage: c("start_stage_iterations")?,
            cold: c("cold_iterations")?,
            cold_stage: c("cold_start_stage_iterations")?,
            status: c("status")?,
        })
    }
}

/// The study's table with its columns and schemes (in the file's order).
struct Study<'a> {
    t: &'a Table,
    c: Columns,
    schemes: Vec<String>,
}

impl Study<'_> {
    /// Scheme `k`'s solved meshes as a line with markers, sorted by x.
    fn series(&self, k: usize, pick: &Pick) -> Line {
        let (scheme, status) = (self.c.scheme, self.c.status);
        let mut pts: Vec<(f64, f64)> = self
            .t
            .rows
            .iter()
            .filter(|r| r[scheme] == self.schemes[k] && r[status].parse() == Ok(Status::Solved))
            .filter_map(pick)
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        Line {
            markers: true,
            ..Line::new(series_style(k), pts)
        }
    }

    /// A log-log panel of column `col` (its positive values) against the
    /// node spacing, one line per scheme, with the lines of slope 2 and 4.
    fn against_spacing(&self, title: String, y_label: &str, col: usize) -> Panel {
        let h = self.c.h;
        let positive = move |r: &Vec<String>| {
            let y = number(&r[col]);
            (y > 0.0).then(|| (1e3 * number(&r[h]), y))
        };
        let mut p = Panel::new(title, "node spacing h (ms)", y_label);
        p.x_scale = Scale::Log;
        p.y_scale = Scale::Log;
        p.lines = (0..self.schemes.len())
            .map(|k| self.series(k, &positive))
            .collect();
        let slopes = slope_lines(&p.lines);
        p.lines.extend(slopes);
        p
    }

    /// (c): both stages' iterations against the nodes, warm (solid) and
    /// cold (dashed, when the study ran them).
    fn iterations(&self, any_cold: bool) -> Panel {
        let mut i = Panel::new(
            format!("{} iterations", letter(2)),
            "nodes",
            "Ipopt iterations (both stages)",
        );
        i.x_scale = Scale::Log;
        i.include_y = vec![0.0];
        let nodes = self.c.nodes;
        let total = |it: usize, st: usize| {
            move |r: &Vec<String>| {
                let n = number(&r[it]);
                let s = if r[st].is_empty() {
                    0.0
                } else {
                    number(&r[st])
                };
                (!r[it].is_empty()).then(|| (number(&r[nodes]), n + s))
            }
        };
        for k in 0..self.schemes.len() {
            i.lines
                .push(self.series(k, &total(self.c.iterations, self.c.stage)));
            if any_cold {
                let mut l = self.series(k, &total(self.c.cold, self.c.cold_stage));
                l.style.dash = Dash::Dashed;
                i.lines.push(l);
            }
        }
        i
    }
}

/// One entry per scheme (and per scheme's cold solves), then the slopes.
fn legend(schemes: &[String], any_cold: bool) -> Vec<LegendEntry> {
    let mut legend: Vec<LegendEntry> = schemes
        .iter()
        .enumerate()
        .map(|(k, s)| LegendEntry {
            label: if any_cold {
                format!("{s} (warm from the coarser mesh)")
            } else {
                s.clone()
            },
            style: series_style(k),
        })
        .collect();
    if any_cold {
        for (k, s) in schemes.iter().enumerate() {
            let mut style = series_style(k);
            style.dash = Dash::Dashed;
            legend.push(LegendEntry {
                label: format!("{s} (cold)"),
                style,
            });
        }
    }
    for (p, dash) in SLOPES {
        legend.push(LegendEntry {
            label: format!("slope {p}"),
            style: slope_style(dash),
        });
    }
    legend
}

/// The figure from the study's table.
pub fn figure(t: &Table, title: &str) -> Result<Figure, PlotError> {
    let c = Columns::of(t)?;
    let mut schemes: Vec<String> = Vec::new();
    for r in &t.rows {
        if !schemes.contains(&r[c.scheme]) {
            schemes.push(r[c.scheme].clone());
        }
    }
    let any_cold = t.rows.iter().any(|r| !r[c.cold].is_empty());
    let (err, change) = (c.state_error, c.objective_change);
    let study = Study { t, c, schemes };
    let a = study.against_spacing(
        format!("{} state error against the finest mesh", letter(0)),
        "largest state error / range (-)",
        err,
    );
    let b = study.against_spacing(
        format!(
            "{} change of the objective from the coarser mesh",
            letter(1)
        ),
        "|J(h) - J(coarser)| (-)",
        change,
    );
    let i = study.iterations(any_cold);
    Ok(Figure {
        title: format!("Mesh study: {title}"),
        legend: legend(&study.schemes, any_cold),
        panels: vec![a, b, i],
        cols: 3,
        panel_size: (470, 400),
    })
}

/// The figure of a mesh-study directory (`colloc bench --study mesh`
/// hands this to the study, which writes `mesh_study.csv` first):
/// `mesh_study.svg` and `.png` beside the CSV, titled with its problem.
pub fn render_dir(dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let t = Table::read(&dir.join("mesh_study.csv"))?;
    let title = t
        .column("problem", "mesh_study.csv")
        .ok()
        .and_then(|k| t.rows.first().map(|r| r[k].clone()))
        .unwrap_or_default();
    super::render(&figure(&t, &title)?, dir, "mesh_study")
}
