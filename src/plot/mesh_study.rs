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

/// The figure from the study's table.
pub fn figure(t: &Table, title: &str) -> Result<Figure, PlotError> {
    let f = "mesh_study.csv";
    let c = |n: &str| t.column(n, f);
    let (scheme, nodes, h, err, change, iters, stage, cold, cold_stage, status) = (
        c("scheme")?,
        c("nodes")?,
        c("h_s")?,
        c("state_error")?,
        c("objective_change")?,
        c("iterations")?,
        c("start_stage_iterations")?,
        c("cold_iterations")?,
        c("cold_start_stage_iterations")?,
        c("status")?,
    );
    let mut schemes: Vec<String> = Vec::new();
    for r in &t.rows {
        if !schemes.contains(&r[scheme]) {
            schemes.push(r[scheme].clone());
        }
    }
    let series = |k: usize, pick: &Pick| -> Line {
        let mut pts: Vec<(f64, f64)> = t
            .rows
            .iter()
            .filter(|r| r[scheme] == schemes[k] && r[status] == "solved")
            .filter_map(pick)
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        Line {
            markers: true,
            ..Line::new(series_style(k), pts)
        }
    };
    let positive = |col: usize| {
        move |r: &Vec<String>| {
            let y = number(&r[col]);
            (y > 0.0).then(|| (1e3 * number(&r[h]), y))
        }
    };
    let mut a = Panel::new(
        format!("{} state error against the finest mesh", letter(0)),
        "node spacing h (ms)",
        "largest state error / range (-)",
    );
    a.x_scale = Scale::Log;
    a.y_scale = Scale::Log;
    a.lines = (0..schemes.len())
        .map(|k| series(k, &positive(err)))
        .collect();
    let slopes_a = slope_lines(&a.lines);
    a.lines.extend(slopes_a);
    let mut b = Panel::new(
        format!(
            "{} change of the objective from the coarser mesh",
            letter(1)
        ),
        "node spacing h (ms)",
        "|J(h) - J(coarser)| (-)",
    );
    b.x_scale = Scale::Log;
    b.y_scale = Scale::Log;
    b.lines = (0..schemes.len())
        .map(|k| series(k, &positive(change)))
        .collect();
    let slopes_b = slope_lines(&b.lines);
    b.lines.extend(slopes_b);
    let mut i = Panel::new(
        format!("{} iterations", letter(2)),
        "nodes",
        "Ipopt iterations (both stages)",
    );
    i.x_scale = Scale::Log;
    i.include_y = vec![0.0];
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
    let any_cold = t.rows.iter().any(|r| !r[cold].is_empty());
    for k in 0..schemes.len() {
        i.lines.push(series(k, &total(iters, stage)));
        if any_cold {
            let mut l = series(k, &total(cold, cold_stage));
            l.style.dash = Dash::Dashed;
            i.lines.push(l);
        }
    }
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
    Ok(Figure {
        title: format!("Mesh study: {title}"),
        legend,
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
