//! One panel: its axes (linear or logarithmic), grid, event markers and
//! lines.

use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::axes::{finite_range, padded, tick_label};
use super::lines::draw_data_line;
use super::{font, DrawingError, Panel, Scale, EVENT};
use super::{LABEL_SIZE, PANEL_TITLE_SIZE, TICK_SIZE};

pub(super) fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
) -> Result<(), DrawingError> {
    let xs = p
        .lines
        .iter()
        .flat_map(|l| l.points.iter().map(|q| q.0))
        .chain(p.events.iter().copied());
    let x = p
        .x_range
        .unwrap_or_else(|| padded(finite_range(xs, p.x_scale == Scale::Log), p.x_scale, 0.0));
    let ys = p
        .lines
        .iter()
        .flat_map(|l| l.points.iter().map(|q| q.1))
        .chain(p.include_y.iter().copied());
    let y = padded(
        finite_range(ys, p.y_scale == Scale::Log),
        p.y_scale,
        p.min_y_span,
    );
    let (xr, yr) = (x.0..x.1, y.0..y.1);
    match (p.x_scale, p.y_scale) {
        (Scale::Linear, Scale::Linear) => chart(area, p, xr, yr, x, y),
        (Scale::Linear, Scale::Log) => chart(area, p, xr, yr.log_scale(), x, y),
        (Scale::Log, Scale::Linear) => chart(area, p, xr.log_scale(), yr, x, y),
        (Scale::Log, Scale::Log) => chart(area, p, xr.log_scale(), yr.log_scale(), x, y),
    }
}

fn inside(v: f64, r: (f64, f64)) -> bool {
    v.is_finite() && v >= r.0 && v <= r.1
}

fn chart<DB, X, Y>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    xspec: X,
    yspec: Y,
    x: (f64, f64),
    y: (f64, f64),
) -> Result<(), DrawingError>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let e = DrawingError::of::<DB::ErrorType>;
    let mut c = ChartBuilder::on(area)
        .caption(p.title.clone(), font(PANEL_TITLE_SIZE))
        .margin_top(4)
        .margin_left(4)
        .margin_right(16)
        .margin_bottom(4)
        .x_label_area_size(46)
        .y_label_area_size(72)
        .build_cartesian_2d(xspec, yspec)
        .map_err(e)?;
    let (xs, ys) = (x.1 - x.0, y.1 - y.0);
    let (sx, sy) = (p.x_scale, p.y_scale);
    let fx = move |v: &f64| tick_label(*v, xs, sx);
    let fy = move |v: &f64| tick_label(*v, ys, sy);
    c.configure_mesh()
        .x_desc(p.x_label.clone())
        .y_desc(p.y_label.clone())
        .label_style(font(TICK_SIZE))
        .axis_desc_style(font(LABEL_SIZE))
        .x_labels(7)
        .y_labels(7)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(e)?;
    for &t in &p.events {
        if inside(t, x) {
            let pts = vec![(t, y.0), (t, y.1)];
            draw_data_line(&mut c, &pts, EVENT).map_err(e)?;
        }
    }
    for line in &p.lines {
        let pts: Vec<(f64, f64)> = line
            .points
            .iter()
            .copied()
            .filter(|&(a, b)| {
                a.is_finite()
                    && b.is_finite()
                    && (p.x_scale == Scale::Linear || a > 0.0)
                    && (p.y_scale == Scale::Linear || b > 0.0)
            })
            .collect();
        draw_data_line(&mut c, &pts, line.style).map_err(e)?;
        if line.markers {
            let dot = ShapeStyle::from(line.style.color).filled();
            c.draw_series(pts.iter().map(|&q| Circle::new(q, 4, dot)))
                .map_err(e)?;
        }
    }
    Ok(())
}
