//! A figure written as SVG and PNG, each file put in place whole.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::{register_font, Figure, PlotError, FONT_BYTES};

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
            .map_err(|e| PlotError::Draw(svg_path.display().to_string(), e.to_string()))?;
        root.present()
            .map_err(|e| PlotError::Draw(svg_path.display().to_string(), e.to_string()))?;
    }
    write_file(&svg_path, svg.as_bytes())?;
    let png_path = dir.join(format!("{stem}.png"));
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    {
        let backend = crate::plot::raster::Raster::new(&mut rgb, (w, h), FONT_BYTES)
            .ok_or(PlotError::Font)?;
        let root = backend.into_drawing_area();
        fig.draw(&root)
            .map_err(|e| PlotError::Draw(png_path.display().to_string(), e.to_string()))?;
        root.present()
            .map_err(|e| PlotError::Draw(png_path.display().to_string(), e.to_string()))?;
    }
    let png = encode_png(&rgb, w, h)
        .map_err(|e| PlotError::Write(png_path.display().to_string(), e.to_string()))?;
    write_file(&png_path, &png)?;
    Ok(vec![svg_path, png_path])
}

fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::High);
        let mut wr = enc.write_header()?;
        wr.write_image_data(rgb)?;
        wr.finish()?;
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
