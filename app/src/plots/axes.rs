//! Axes of one chart: the coordinate system, its tick labels, grid and axis descriptions.

use std::ops::Range;

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::canvas::Area;
use super::data::{decimals_for, equalize, fmt_fixed, tick_step};
use super::style::{FAMILY, LABEL_PX, TICK_PX};
use super::PlotError;

/// Pixels reserved under the plot for x ticks and the x label.
pub(super) const X_AREA: u32 = 75;

/// Least pixels reserved left of the plot for y ticks and the y label.
pub(super) const Y_AREA_MIN: u32 = 95;

/// Most x tick labels.
pub(super) const X_TICKS: usize = 9;

/// Most y tick labels.
pub(super) const Y_TICKS: usize = 7;

/// Relative margin added around the data ranges.
pub(super) const PAD: f64 = 0.04;

pub(super) type Chart<'a> =
    ChartContext<'a, BitMapBackend<'a>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Width for the y tick labels and y label: widest tick text of any of the ranges plus room.
pub(super) fn y_area(area: &Area<'_>, ranges: &[&Range<f64>]) -> Result<u32, PlotError> {
    let font = (FAMILY, TICK_PX).into_font().color(&BLACK);
    let mut widest = 0;
    for r in ranges {
        let step = tick_step(r, Y_TICKS);
        let d = decimals_for(step);
        for v in [
            (r.start / step).ceil() * step,
            (r.end / step).floor() * step,
        ] {
            widest = widest.max(area.estimate_text_size(&fmt_fixed(v, d), &font)?.0);
        }
    }
    Ok((widest + LABEL_PX as u32 + 36).max(Y_AREA_MIN))
}

/// Builds the Cartesian coordinate system on `area` (nothing is drawn yet).
pub(super) fn build<'a>(
    area: &Area<'a>,
    xr: Range<f64>,
    yr: Range<f64>,
    x_area: u32,
    y_area: u32,
) -> Result<Chart<'a>, PlotError> {
    for r in [&xr, &yr] {
        if !(r.start.is_finite() && r.end.is_finite() && r.end > r.start) {
            return Err(PlotError::BadRange(format!("{}..{}", r.start, r.end)));
        }
    }
    Ok(ChartBuilder::on(area)
        .margin_top(12)
        .margin_bottom(8)
        .margin_left(12)
        .margin_right(35)
        .x_label_area_size(x_area)
        .y_label_area_size(y_area)
        .build_cartesian_2d(xr, yr)?)
}

/// Pixel size of the plotting rectangle `build` would produce on `area`.
pub(super) fn plot_px(area: &Area<'_>, x_area: u32, y_area: u32) -> Result<(u32, u32), PlotError> {
    Ok(build(area, 0.0..1.0, 0.0..1.0, x_area, y_area)?
        .plotting_area()
        .dim_in_pixel())
}

/// Tick labels left out (upper panels of a stacked figure).
pub(super) fn blank(_: &f64) -> String {
    String::new()
}

/// Grid, axes, tick labels (fixed decimals per axis) and axis descriptions.
pub(super) fn mesh(
    chart: &mut Chart<'_>,
    x_label: &str,
    y_label: &str,
    x_ticks: bool,
) -> Result<(), PlotError> {
    let (xr, yr) = (chart.x_range(), chart.y_range());
    let dx = decimals_for(tick_step(&xr, X_TICKS));
    let dy = decimals_for(tick_step(&yr, Y_TICKS));
    let fx = move |v: &f64| fmt_fixed(*v, dx);
    let fy = move |v: &f64| fmt_fixed(*v, dy);
    let mut m = chart.configure_mesh();
    m.y_desc(y_label)
        .label_style((FAMILY, TICK_PX).into_font().color(&BLACK))
        .axis_desc_style((FAMILY, LABEL_PX).into_font().color(&BLACK))
        .bold_line_style(RGBColor(215, 215, 215).stroke_width(1))
        .light_line_style(TRANSPARENT)
        .axis_style(BLACK.stroke_width(1))
        .x_labels(X_TICKS)
        .y_labels(Y_TICKS)
        .y_label_formatter(&fy)
        .set_all_tick_mark_size(6);
    if x_ticks {
        m.x_desc(x_label).x_label_formatter(&fx);
    } else {
        m.x_label_formatter(&blank);
    }
    m.draw()?;
    Ok(())
}

/// Equal-aspect fitting when asked for, otherwise the ranges unchanged.
pub(super) fn fit(
    xr: Range<f64>,
    yr: Range<f64>,
    px: (u32, u32),
    equal: bool,
) -> (Range<f64>, Range<f64>) {
    if equal {
        equalize(xr, yr, px)
    } else {
        (xr, yr)
    }
}
