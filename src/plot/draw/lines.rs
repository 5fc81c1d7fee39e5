//! Polylines in a line style: solid, or dashed and dotted with the
//! pattern laid out in pixels (even whatever the axes' scales).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Dash, LineStyle};

/// A line in pixel coordinates of `area`, in the style's pattern.
pub(super) fn draw_pixel_line<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    points: &[(i32, i32)],
    style: LineStyle,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let shape = ShapeStyle::from(style.color).stroke_width(style.width);
    match style.dash {
        Dash::Solid => area.draw(&PathElement::new(points.to_vec(), shape)),
        Dash::Dashed | Dash::Dotted => {
            let (on, off) = dash_pattern(style.dash);
            for seg in dashes(points, on, off) {
                area.draw(&PathElement::new(seg, shape))?;
            }
            Ok(())
        }
    }
}

fn dash_pattern(dash: Dash) -> (f64, f64) {
    match dash {
        Dash::Dashed => (9.0, 6.0),
        _ => (2.5, 4.0),
    }
}

/// Splits a pixel polyline into dash segments (`on` pixels drawn, `off` skipped).
fn dashes(points: &[(i32, i32)], on: f64, off: f64) -> Vec<Vec<(i32, i32)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let mut drawing = true;
    let mut left = on;
    for w in points.windows(2) {
        let (mut x0, mut y0) = (w[0].0 as f64, w[0].1 as f64);
        let (x1, y1) = (w[1].0 as f64, w[1].1 as f64);
        let mut len = ((x1 - x0).powi(2) + (y1 - y0).powi(2)).sqrt();
        if drawing && cur.is_empty() {
            cur.push((x0, y0));
        }
        while len > left {
            let t = left / len;
            let (xm, ym) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
            if drawing {
                cur.push((xm, ym));
                out.push(cur.drain(..).map(|(x, y)| (x as i32, y as i32)).collect());
            } else {
                cur.push((xm, ym));
            }
            drawing = !drawing;
            len -= left;
            left = if drawing { on } else { off };
            (x0, y0) = (xm, ym);
        }
        left -= len;
        if drawing {
            cur.push((x1, y1));
        } else {
            cur.clear();
        }
    }
    if drawing && cur.len() > 1 {
        out.push(cur.into_iter().map(|(x, y)| (x as i32, y as i32)).collect());
    }
    out
}

/// A polyline in data coordinates, clipped to the plot area, in its pattern.
pub(super) fn draw_data_line<DB, X, Y>(
    c: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    pts: &[(f64, f64)],
    style: LineStyle,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    if pts.len() < 2 {
        if let Some(&q) = pts.first() {
            let shape = ShapeStyle::from(style.color).filled();
            c.draw_series(std::iter::once(Circle::new(q, 3, shape)))?;
        }
        return Ok(());
    }
    let shape = ShapeStyle::from(style.color).stroke_width(style.width);
    match style.dash {
        Dash::Solid => {
            c.draw_series(LineSeries::new(pts.iter().copied(), shape))?;
        }
        Dash::Dashed | Dash::Dotted => {
            // Dashes are laid out in pixels, so the pattern is even
            // whatever the axes' scales.
            let px: Vec<(i32, i32)> = pts.iter().map(|q| c.backend_coord(q)).collect::<Vec<_>>();
            let (on, off) = dash_pattern(style.dash);
            let area = c.plotting_area().strip_coord_spec();
            let (bx, by) = area.get_base_pixel();
            for seg in dashes(&px, on, off) {
                let local: Vec<(i32, i32)> = seg.iter().map(|&(a, b)| (a - bx, b - by)).collect();
                area.draw(&PathElement::new(local, shape))?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dashes_alternate_and_cover_the_line() {
        let segs = dashes(&[(0, 0), (100, 0)], 9.0, 6.0);
        // 100 px of a 15 px period: 7 dashes, the last from 90 to 99.
        assert_eq!(segs.len(), 7);
        assert_eq!(segs[0], vec![(0, 0), (9, 0)]);
        assert_eq!(segs[1], vec![(15, 0), (24, 0)]);
        assert_eq!(segs[6], vec![(90, 0), (99, 0)]);
        // A line ending inside a dash ends it there; a corner stays in the dash.
        let segs = dashes(&[(0, 0), (5, 0), (5, 90)], 9.0, 6.0);
        assert_eq!(segs[0], vec![(0, 0), (5, 0), (5, 4)]);
        assert_eq!(segs.last().unwrap().last(), Some(&(5, 90)));
    }
}
