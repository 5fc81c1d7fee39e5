//! A figure's layout (title, legend rows, the grid of panels) and its
//! drawing on any plotters back-end.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor;

use super::lines::draw_pixel_line;
use super::panel::draw_panel;
use super::{font, text_width, DrawingError, Figure, LegendEntry};
use super::{LEGEND_ROW_H, LEGEND_SAMPLE, LEGEND_SIZE, MARGIN, TITLE_H, TITLE_SIZE};

/// The legend's entries placed in rows of at most `width` pixels: for each
/// entry its row and x offset.
pub(super) fn legend_layout(entries: &[LegendEntry], width: u32) -> (Vec<(u32, i32)>, u32) {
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
    pub fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingError> {
        let e = DrawingError::of::<DB::ErrorType>;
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

    fn draw_legend<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingError> {
        let e = DrawingError::of::<DB::ErrorType>;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::draw::{register_font, series_style};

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
