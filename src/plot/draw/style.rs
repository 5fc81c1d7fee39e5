//! How lines look: patterns, widths and the series' colours.

use plotters::style::RGBColor;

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
