//! Layout of one chart: the data's bounds, the final axis ranges and where the legend goes.

use std::ops::Range;

use plotters::prelude::*;

use super::axes::{fit, plot_px, y_area};
use super::canvas::Area;
use super::data::{self, bounds, finite, finite_runs};
use super::legend::legend_px;
use super::{PlotError, Series};

/// Finite (min, max) over all series' x values.
pub(super) fn x_bounds(series: &[Series]) -> Option<(f64, f64)> {
    bounds(series.iter().flat_map(|s| {
        s.x.iter()
            .zip(s.y)
            .filter(|(a, b)| finite(**a, **b))
            .map(|(a, _)| *a)
    }))
}

/// Finite (min, max) over all series' y values and the reference lines.
pub(super) fn y_bounds(series: &[Series], hlines: &[(&str, f64)]) -> Option<(f64, f64)> {
    bounds(
        series
            .iter()
            .flat_map(|s| {
                s.x.iter()
                    .zip(s.y)
                    .filter(|(a, b)| finite(**a, **b))
                    .map(|(_, b)| *b)
            })
            .chain(hlines.iter().map(|h| h.1)),
    )
}

/// All finite runs of all series (for legend placement).
pub(super) fn all_runs(series: &[Series]) -> Vec<Vec<(f64, f64)>> {
    series.iter().flat_map(|s| finite_runs(s.x, s.y)).collect()
}

/// Finite runs of all series plus the reference lines across `xr` (for legend placement).
pub(super) fn runs_with_hlines(
    series: &[Series],
    hlines: &[(&str, f64)],
    xr: &Range<f64>,
) -> Vec<Vec<(f64, f64)>> {
    let mut runs = all_runs(series);
    runs.extend(
        hlines
            .iter()
            .filter(|h| h.1.is_finite())
            .map(|h| vec![(xr.start, h.1), (xr.end, h.1)]),
    );
    runs
}

/// Final axis ranges, legend corner and y-label width for one chart on `area`.
pub(super) struct Layout {
    pub(super) xr: Range<f64>,
    pub(super) yr: Range<f64>,
    pub(super) pos: SeriesLabelPosition,
    pub(super) y_area: u32,
}

/// What a layout must keep clear and how: the drawn runs and legend labels, equal aspect or
/// not, the x-axis band, and a y-label width shared with other panels (or `None` to fit).
pub(super) struct LayoutRequest<'a> {
    pub(super) runs: &'a [Vec<(f64, f64)>],
    pub(super) labels: &'a [&'a str],
    pub(super) equal: bool,
    pub(super) x_area: u32,
    pub(super) fixed_y_area: Option<u32>,
}

/// Fits the ranges (equal aspect if asked), then places the legend where it hides no data.
pub(super) fn layout(
    area: &Area<'_>,
    xr: Range<f64>,
    yr: Range<f64>,
    req: &LayoutRequest<'_>,
) -> Result<Layout, PlotError> {
    let (runs, labels, equal, x_area) = (req.runs, req.labels, req.equal, req.x_area);
    let ya_for = |yr: &Range<f64>| match req.fixed_y_area {
        Some(w) => Ok(w),
        None => y_area(area, &[yr]),
    };
    let mut ya = ya_for(&yr)?;
    let (mut xr, mut yr) = fit(xr, yr, plot_px(area, x_area, ya)?, equal);
    let mut pos = SeriesLabelPosition::UpperRight;
    if !labels.is_empty() {
        let px = plot_px(area, x_area, ya)?;
        let (p, grown) = data::place_legend(runs, &xr, yr.clone(), px, legend_px(area, labels)?);
        pos = p;
        if grown != yr {
            (xr, yr) = fit(xr, grown, px, equal);
        }
    }
    let ya2 = ya_for(&yr)?;
    if ya2 != ya {
        ya = ya2;
        (xr, yr) = fit(xr, yr, plot_px(area, x_area, ya)?, equal);
    }
    Ok(Layout {
        xr,
        yr,
        pos,
        y_area: ya,
    })
}
