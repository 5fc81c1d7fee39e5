//! Figures as data, drawn by plotters into SVG and PNG: a title, a legend
//! strip between the title and the panels (outside every plot area, so it
//! never covers data), and a grid of panels, each with its own axes.
//!
//! Text uses DejaVu Sans, embedded in the binary (assets/fonts, with its
//! license) and registered with plotters' `ab_glyph` text back-end, so no
//! system font discovery is involved. PNGs are drawn into an RGB buffer by
//! plotters' bitmap back-end and encoded by the `png` crate.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor;

/// The font family name every text of a figure uses.
pub const FONT: &str = "sans-serif";

/// DejaVu Sans 2.37 (assets/fonts/LICENSE-DejaVu.txt).
static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// What went wrong drawing or writing a figure.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlotError {
    #[error("the embedded font could not be loaded")]
    Font,
    #[error("drawing {0}: {1}")]
    Draw(String, String),
    #[error("cannot write {0}: {1}")]
    Write(String, String),
    #[error("{0}")]
    Input(String),
}

/// Registers the embedded font with plotters (once per process).
pub fn register_font() -> Result<(), PlotError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

/// Line pattern.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dash {
    Solid,
    Dashed,
    Dotted,
}

/// How a line is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineStyle {
    pub color: RGBColor,
    pub dash: Dash,
    pub width: u32,
}

impl LineStyle {
    pub fn solid(color: RGBColor) -> Self {
        LineStyle {
            color,
            dash: Dash::Solid,
            width: 2,
        }
    }

    pub fn dashed(color: RGBColor) -> Self {
        LineStyle {
            color,
            dash: Dash::Dashed,
            width: 2,
        }
    }
}

/// Distinguishable colours (Tableau 10), then black for references.
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The colour and pattern of the i-th series: the palette's colours, solid
/// first, then dashed, then dotted.
pub fn series_style(i: usize) -> LineStyle {
    let dash = match (i / PALETTE.len()) % 3 {
        0 => Dash::Solid,
        1 => Dash::Dashed,
        _ => Dash::Dotted,
    };
    LineStyle {
        color: PALETTE[i % PALETTE.len()],
        dash,
        width: 2,
    }
}

/// A reference curve (measured angles, inverse-dynamics moments).
pub const REFERENCE: LineStyle = LineStyle {
    color: RGBColor(0, 0, 0),
    dash: Dash::Dashed,
    width: 2,
};

/// Toe-off and heel-strike markers.
pub const EVENT: LineStyle = LineStyle {
    color: RGBColor(150, 150, 150),
    dash: Dash::Dotted,
    width: 1,
};

/// One polyline of a panel.
#[derive(Debug, Clone)]
pub struct Line {
    pub style: LineStyle,
    pub points: Vec<(f64, f64)>,
    /// A dot at every point (for few, separate measurements).
    pub markers: bool,
}

impl Line {
    pub fn new(style: LineStyle, points: Vec<(f64, f64)>) -> Self {
        Line {
            style,
            points,
            markers: false,
        }
    }
}

/// Axis scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    Linear,
    Log,
}

/// One panel: its own axes, lines, and vertical event markers.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Starts with the panel's letter, `(a) ...` (the tests count panels by it).
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x_scale: Scale,
    pub y_scale: Scale,
    pub lines: Vec<Line>,
    /// Vertical markers across the whole y range (toe-off, heel strike).
    pub events: Vec<f64>,
    /// The x range; by default the data's (and the events') with a margin.
    pub x_range: Option<(f64, f64)>,
    /// Values the y range must include (e.g. 0 for forces).
    pub include_y: Vec<f64>,
    /// Smallest y span (a flat series still gets a readable axis).
    pub min_y_span: f64,
}

impl Panel {
    pub fn new(title: String, x_label: &str, y_label: &str) -> Self {
        Panel {
            title,
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
            lines: Vec::new(),
            events: Vec::new(),
            x_range: None,
            include_y: Vec::new(),
            min_y_span: 0.0,
        }
    }
}

/// One legend entry.
#[derive(Debug, Clone)]
pub struct LegendEntry {
    pub label: String,
    pub style: LineStyle,
}

/// A figure: title, legend, panels in `cols` columns.
#[derive(Debug, Clone)]
pub struct Figure {
    pub title: String,
    pub legend: Vec<LegendEntry>,
    pub panels: Vec<Panel>,
    pub cols: usize,
    /// Pixel size of one panel (PNG; the SVG has the same user units).
    pub panel_size: (u32, u32),
}

/// Letters for panel titles: (a), (b), ...
pub fn letter(i: usize) -> String {
    let c = (b'a' + (i % 26) as u8) as char;
    if i < 26 {
        format!("({c})")
    } else {
        format!("({c}{})", i / 26)
    }
}

const TITLE_SIZE: f64 = 22.0;
const PANEL_TITLE_SIZE: f64 = 18.0;
const LABEL_SIZE: f64 = 15.0;
const TICK_SIZE: f64 = 13.0;
const LEGEND_SIZE: f64 = 15.0;
const TITLE_H: u32 = 40;
const LEGEND_ROW_H: u32 = 26;
const LEGEND_SAMPLE: i32 = 36;
const MARGIN: u32 = 12;

fn font(size: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FONT), size, FontStyle::Normal)
}

fn text_width(text: &str, size: f64) -> u32 {
    font(size).box_size(text).map(|(w, _)| w).unwrap_or(0)
}

/// The legend's entries placed in rows of at most `width` pixels: for each
/// entry its row and x offset.
fn legend_layout(entries: &[LegendEntry], width: u32) -> (Vec<(u32, i32)>, u32) {
    let mut pos = Vec::new();
    let (mut row, mut x) = (0u32, 0i32);
    for e in entries {
        let w = LEGEND_SAMPLE + 8 + text_width(&e.label, LEGEND_SIZE) as i32 + 28;
        if x > 0 && x + w > width as i32 {
            row += 1;
            x = 0;
        }
        pos.push((row, x));
        x += w;
    }
    let rows = if entries.is_empty() { 0 } else { row + 1 };
    (pos, rows)
}

impl Figure {
    fn rows(&self) -> usize {
        self.panels.len().div_ceil(self.cols.max(1))
    }

    fn width(&self) -> u32 {
        self.panel_size.0 * self.cols.max(1) as u32 + 2 * MARGIN
    }

    fn legend_height(&self) -> u32 {
        let (_, rows) = legend_layout(&self.legend, self.width() - 2 * MARGIN);
        rows * LEGEND_ROW_H + if rows > 0 { 8 } else { 0 }
    }

    /// Width and height in pixels.
    pub fn size(&self) -> (u32, u32) {
        (
            self.width(),
            TITLE_H + self.legend_height() + self.panel_size.1 * self.rows() as u32 + MARGIN,
        )
    }

    /// Draws the figure on any plotters back-end.
    pub fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let (w, _) = self.size();
        let title_style =
            TextStyle::from(font(TITLE_SIZE))
                .color(&BLACK)
                .pos(text_anchor::Pos::new(
                    text_anchor::HPos::Center,
                    text_anchor::VPos::Center,
                ));
        root.draw(&Text::new(
            self.title.clone(),
            (w as i32 / 2, TITLE_H as i32 / 2 + 2),
            title_style,
        ))
        .map_err(e)?;
        let (top, rest) = root.split_vertically(TITLE_H + self.legend_height());
        self.draw_legend(&top.margin(TITLE_H, 0, MARGIN, MARGIN))?;
        let body = rest.margin(0, MARGIN, MARGIN, MARGIN);
        let areas = body.split_evenly((self.rows(), self.cols.max(1)));
        for (panel, area) in self.panels.iter().zip(areas.iter()) {
            draw_panel(area, panel)?;
        }
        Ok(())
    }

    fn draw_legend<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        let (pos, _) = legend_layout(&self.legend, area.dim_in_pixel().0);
        let style = TextStyle::from(font(LEGEND_SIZE))
            .color(&BLACK)
            .pos(text_anchor::Pos::new(
                text_anchor::HPos::Left,
                text_anchor::VPos::Center,
            ));
        for (entry, &(row, x)) in self.legend.iter().zip(&pos) {
            let y = (row * LEGEND_ROW_H + LEGEND_ROW_H / 2) as i32;
            let sample = vec![(x, y), (x + LEGEND_SAMPLE, y)];
            draw_pixel_line(area, &sample, entry.style).map_err(e)?;
            area.draw(&Text::new(
                entry.label.clone(),
                (x + LEGEND_SAMPLE + 8, y),
                style.clone(),
            ))
            .map_err(e)?;
        }
        Ok(())
    }
}

/// A line in pixel coordinates of `area`, in the style's pattern.
fn draw_pixel_line<DB: DrawingBackend>(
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

fn finite_range(values: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in values {
        if v.is_finite() && (!log || v > 0.0) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (lo <= hi).then_some((lo, hi))
}

/// Axis range of data spanning [lo, hi]: 4 % margins (linear), a factor
/// 1.3 each way (log); a flat or empty range widened to `min_span`.
fn padded(range: Option<(f64, f64)>, scale: Scale, min_span: f64) -> (f64, f64) {
    match scale {
        Scale::Linear => {
            let (lo, hi) = range.unwrap_or((0.0, 1.0));
            let span = (hi - lo).max(min_span);
            let span = if span > 0.0 {
                span
            } else {
                lo.abs().max(1.0) * 0.1
            };
            let mid = 0.5 * (lo + hi);
            let (mut a, mut b) = (lo.min(mid - 0.5 * span), hi.max(mid + 0.5 * span));
            // Widening does not take a one-signed range across zero (a
            // bound met to a solver's tolerance, -1e-9, counts as met).
            let tol = 1e-6 * span;
            if lo >= -tol && a < lo.min(0.0) {
                (a, b) = (lo.min(0.0), lo.min(0.0) + (b - a));
            } else if hi <= tol && b > hi.max(0.0) {
                (a, b) = (hi.max(0.0) - (b - a), hi.max(0.0));
            }
            (a - 0.04 * span, b + 0.04 * span)
        }
        Scale::Log => {
            let (lo, hi) = range.unwrap_or((0.1, 10.0));
            let (lo, hi) = if hi / lo < 10.0 {
                let mid = (lo * hi).sqrt();
                (lo.min(mid / 10f64.sqrt()), hi.max(mid * 10f64.sqrt()))
            } else {
                (lo, hi)
            };
            (lo / 1.3, hi * 1.3)
        }
    }
}

/// Tick label with as many decimals as the axis' tick spacing needs.
fn tick_label(v: f64, span: f64, scale: Scale) -> String {
    match scale {
        Scale::Log => {
            let e = v.log10();
            if (e - e.round()).abs() < 1e-6 && !(-2.0..=3.0).contains(&e.round()) {
                format!("1e{}", e.round() as i32)
            } else {
                trim(format!("{v:.6}"))
            }
        }
        Scale::Linear => {
            // The fewest decimals that show the tick's value (plotters puts
            // ticks on round numbers).
            let tol = span.abs() * 1e-6;
            let mut s = format!("{v:.0}");
            for d in 0..=9 {
                s = format!("{v:.d$}");
                if s.parse::<f64>().is_ok_and(|x| (x - v).abs() <= tol) {
                    break;
                }
            }
            if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
                s[1..].to_string()
            } else {
                s
            }
        }
    }
}

fn trim(s: String) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<(), String> {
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
) -> Result<(), String>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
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

/// A polyline in data coordinates, clipped to the plot area, in its pattern.
fn draw_data_line<DB, X, Y>(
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

/// Draws the figure as `dir/stem.svg` and `dir/stem.png`.
pub fn render(fig: &Figure, dir: &Path, stem: &str) -> Result<Vec<PathBuf>, PlotError> {
    register_font()?;
    std::fs::create_dir_all(dir)
        .map_err(|e| PlotError::Write(dir.display().to_string(), e.to_string()))?;
    let (w, h) = fig.size();
    let svg_path = dir.join(format!("{stem}.svg"));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        fig.draw(&root)
            .map_err(|e| PlotError::Draw(svg_path.display().to_string(), e))?;
        root.present()
            .map_err(|e| PlotError::Draw(svg_path.display().to_string(), e.to_string()))?;
    }
    write_file(&svg_path, svg.as_bytes())?;
    let png_path = dir.join(format!("{stem}.png"));
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    {
        let backend =
            super::raster::Raster::new(&mut rgb, (w, h), FONT_BYTES).ok_or(PlotError::Font)?;
        let root = backend.into_drawing_area();
        fig.draw(&root)
            .map_err(|e| PlotError::Draw(png_path.display().to_string(), e))?;
        root.present()
            .map_err(|e| PlotError::Draw(png_path.display().to_string(), e.to_string()))?;
    }
    let png =
        encode_png(&rgb, w, h).map_err(|e| PlotError::Write(png_path.display().to_string(), e))?;
    write_file(&png_path, &png)?;
    Ok(vec![svg_path, png_path])
}

fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::High);
        let mut wr = enc.write_header().map_err(|e| e.to_string())?;
        wr.write_image_data(rgb).map_err(|e| e.to_string())?;
        wr.finish().map_err(|e| e.to_string())?;
    }
    Ok(out)
}

/// Writes a file whole: to a temporary name beside it, then renamed, so a
/// reader never sees half a figure.
fn write_file(path: &Path, bytes: &[u8]) -> Result<(), PlotError> {
    let err = |e: std::io::Error| PlotError::Write(path.display().to_string(), e.to_string());
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    crate::output::check_output_file(path)
        .map_err(|e| PlotError::Write(path.display().to_string(), e.to_string()))?;
    let tmp = path.with_file_name(format!(".{name}.tmp{}", std::process::id()));
    // Removed on every failure (a full disk must not leave a partial
    // temporary file behind).
    let r = std::fs::write(&tmp, bytes).and_then(|_| std::fs::rename(&tmp, path));
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    r.map_err(err)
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

    #[test]
    fn ranges_are_padded_and_flat_ones_widened() {
        let (lo, hi) = padded(Some((0.0, 10.0)), Scale::Linear, 0.0);
        assert!(lo < 0.0 && hi > 10.0 && hi - lo < 11.0);
        let (lo, hi) = padded(Some((5.0, 5.0)), Scale::Linear, 2.0);
        assert!(lo <= 4.0 && hi >= 6.0);
        // A small non-negative series keeps zero at the bottom.
        let (lo, hi) = padded(Some((0.0, 0.01)), Scale::Linear, 0.1);
        assert!((-0.01..0.0).contains(&lo) && hi > 0.1, "{lo} {hi}");
        let (lo, _) = padded(Some((-1e-9, 0.01)), Scale::Linear, 0.1);
        assert!((-0.01..0.0).contains(&lo), "{lo}");
        let (_, hi) = padded(Some((-20.0, 0.0)), Scale::Linear, 100.0);
        assert!((0.0..5.0).contains(&hi), "{hi}");
        let (lo, hi) = padded(Some((1e-6, 1e-2)), Scale::Log, 0.0);
        assert!(lo < 1e-6 && hi > 1e-2);
    }

    #[test]
    fn tick_labels_follow_the_spacing() {
        assert_eq!(tick_label(0.25, 1.0, Scale::Linear), "0.25");
        assert_eq!(tick_label(200.0, 1000.0, Scale::Linear), "200");
        assert_eq!(tick_label(-0.0, 1000.0, Scale::Linear), "0");
        assert_eq!(tick_label(0.1 + 0.2, 1.0, Scale::Linear), "0.3");
        assert_eq!(tick_label(1e-6, 1.0, Scale::Log), "1e-6");
        assert_eq!(tick_label(10.0, 1.0, Scale::Log), "10");
    }

    #[test]
    fn legends_wrap_into_rows() {
        let e = |s: &str| LegendEntry {
            label: s.into(),
            style: series_style(0),
        };
        register_font().unwrap();
        let entries: Vec<LegendEntry> = (0..6).map(|i| e(&format!("entry number {i}"))).collect();
        let (_, one) = legend_layout(&entries, 5000);
        let (pos, rows) = legend_layout(&entries, 400);
        assert_eq!(one, 1);
        assert!(rows > 1);
        assert!(pos.iter().all(|&(_, x)| x < 400));
    }
}
