//! Figures as data, drawn by plotters into SVG and PNG: a title, a legend
//! strip between the title and the panels (outside every plot area, so it
//! never covers data), and a grid of panels, each with its own axes.
//!
//! Text uses DejaVu Sans, embedded in the binary (assets/fonts, with its
//! license) and registered with plotters' `ab_glyph` text back-end, so no
//! system font discovery is involved. PNGs are drawn into an RGB buffer by
//! plotters' bitmap back-end and encoded by the `png` crate.

mod axes;
mod figure;
mod file;
mod lines;
mod panel;
mod style;

use std::sync::OnceLock;

use plotters::prelude::*;

pub use file::render;
pub use style::{series_style, Dash, LineStyle, EVENT, PALETTE, REFERENCE};

/// The font family name every text of a figure uses.
pub const FONT: &str = "sans-serif";

/// DejaVu Sans 2.37 (assets/fonts/LICENSE-DejaVu.txt).
static FONT_BYTES: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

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

/// A plotters back-end's error while drawing, as its message (the
/// back-ends' error types differ; [`PlotError::Draw`] names the file).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct DrawingError(String);

impl DrawingError {
    fn of<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> Self {
        DrawingError(e.to_string())
    }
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
