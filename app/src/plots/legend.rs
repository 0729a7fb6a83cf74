//! The legend: which labels it lists, how big its box is, and drawing it.

use plotters::prelude::*;

use super::axes::Chart;
use super::canvas::Area;
use super::style::{FAMILY, LEGEND_PX};
use super::{PlotError, Series};

/// Labels that will appear in the legend, in drawing order.
pub(super) fn legend_labels<'s>(series: &[Series<'s>], hlines: &[(&'s str, f64)]) -> Vec<&'s str> {
    series
        .iter()
        .map(|s| s.label)
        .chain(hlines.iter().filter(|h| h.1.is_finite()).map(|h| h.0))
        .filter(|l| !l.is_empty())
        .collect()
}

/// Pixel size of the legend box plotters will draw for these entries.
pub(super) fn legend_px(area: &Area<'_>, labels: &[&str]) -> Result<(u32, u32), PlotError> {
    let font = (FAMILY, LEGEND_PX).into_font().color(&BLACK);
    let mut w = 0;
    for l in labels {
        w = w.max(area.estimate_text_size(l, &font)?.0);
    }
    let h = (labels.len() as f64 * LEGEND_PX * 1.25).ceil() as u32;
    Ok((w + 30 + 20, h + 20))
}

/// Draws the legend box at `pos` (white, slightly transparent, thin grey frame).
pub(super) fn legend(chart: &mut Chart<'_>, pos: SeriesLabelPosition) -> Result<(), PlotError> {
    chart
        .configure_series_labels()
        .position(pos)
        .margin(10)
        .legend_area_size(30)
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(150, 150, 150))
        .label_font((FAMILY, LEGEND_PX).into_font().color(&BLACK))
        .draw()?;
    Ok(())
}
