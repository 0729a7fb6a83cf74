//! The canvas of every figure: a white PNG of a given size with a title band on top.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::style::{self, FAMILY, TITLE_PX};
use super::PlotError;

/// Height of the title band of every figure.
pub(super) const STACK_HEADER: u32 = 60;

/// Height of one stacked panel (without the shared x axis).
pub(super) const STACK_PANEL: u32 = 300;

/// Height of the shared x axis band under the last panel.
pub(super) const STACK_FOOTER: u32 = 70;

pub(super) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// Draws a white canvas of `size` with `draw` and writes it to `path` as PNG, creating the
/// parent folder if needed. Rendering goes to a memory buffer and the `png` crate encodes it,
/// which keeps the `image` crate (and its decoders) out of the build.
pub(super) fn draw_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Area<'_>) -> Result<(), PlotError>,
) -> Result<(), PlotError> {
    if !style::ensure_font() {
        return Err(PlotError::Font);
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        root.fill(&WHITE)?;
        draw(&root)?;
        root.present()?;
    }
    write_png(path, size, &rgb)
}

/// Encodes an 8-bit RGB buffer as a PNG file.
pub(super) fn write_png(path: &Path, size: (u32, u32), rgb: &[u8]) -> Result<(), PlotError> {
    let io = |source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), size.0, size.1);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let encode = |e: png::EncodingError| PlotError::Draw(format!("PNG encoding: {e}"));
    let mut writer = encoder.write_header().map_err(encode)?;
    writer.write_image_data(rgb).map_err(encode)?;
    writer.finish().map_err(encode)
}

/// Draws the title centred in a band at the top and returns the area below it.
pub(super) fn titled<'a>(root: &Area<'a>, title: &str) -> Result<Area<'a>, PlotError> {
    let (head, rest) = root.split_vertically(STACK_HEADER);
    let (w, h) = head.dim_in_pixel();
    let font = (FAMILY, TITLE_PX)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Center, VPos::Center));
    head.draw_text(title, &font, (w as i32 / 2, h as i32 / 2 + 4))?;
    Ok(rest)
}
