//! The line, x-y path and stacked-panel charts.

use std::ops::Range;
use std::path::Path;

use super::axes::y_area;
use super::axes::{build, mesh, PAD, X_AREA};
use super::canvas::{draw_png, titled, STACK_FOOTER, STACK_PANEL};
use super::curves::{draw_hlines, draw_series};
use super::data::{check_series, padded};
use super::layout::{all_runs, layout, runs_with_hlines, x_bounds, y_bounds, LayoutRequest};
use super::legend::{legend, legend_labels};
use super::style;
use super::{Panel, PlotError, Series, FIGURE_SIZE};

/// Line chart (1000×600): curves with a legend, axis labels as given (put units in them) and
/// optional dashed, labelled horizontal reference lines such as a distance threshold.
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    hlines: &[(&str, f64)],
) -> Result<(), PlotError> {
    check_series(series)?;
    let xb = x_bounds(series).ok_or_else(|| PlotError::NoData("line_chart input".into()))?;
    let xr = padded(Some(xb), 0.0);
    let yr = padded(y_bounds(series, hlines), PAD);

    draw_png(path, FIGURE_SIZE, |root| {
        let area = titled(root, title)?;
        let labels = legend_labels(series, hlines);
        let runs = runs_with_hlines(series, hlines, &xr);
        let request = LayoutRequest {
            runs: &runs,
            labels: &labels,
            equal: false,
            x_area: X_AREA,
            fixed_y_area: None,
        };
        let l = layout(&area, xr, yr, &request)?;
        let (xr, pos) = (l.xr.clone(), l.pos);
        let mut chart = build(&area, l.xr, l.yr, X_AREA, l.y_area)?;
        mesh(&mut chart, x_label, y_label, true)?;
        draw_hlines(&mut chart, hlines, &xr)?;
        for (i, s) in series.iter().enumerate() {
            draw_series(&mut chart, s, style::series_color(i))?;
        }
        if !labels.is_empty() {
            legend(&mut chart, pos)?;
        }
        Ok(())
    })
}

/// Paths in a plane (1000×600), e.g. the Cartesian X-Y path against its reference, with a
/// legend; with `equal_aspect` one unit spans the same length on both axes.
pub fn xy_path_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    equal_aspect: bool,
) -> Result<(), PlotError> {
    check_series(series)?;
    let xb = x_bounds(series).ok_or_else(|| PlotError::NoData("xy_path_chart input".into()))?;
    draw_png(path, FIGURE_SIZE, |root| {
        let area = titled(root, title)?;
        let (xr, yr) = (padded(Some(xb), PAD), padded(y_bounds(series, &[]), PAD));
        let labels = legend_labels(series, &[]);
        let runs = all_runs(series);
        let request = LayoutRequest {
            runs: &runs,
            labels: &labels,
            equal: equal_aspect,
            x_area: X_AREA,
            fixed_y_area: None,
        };
        let l = layout(&area, xr, yr, &request)?;
        let pos = l.pos;
        let mut chart = build(&area, l.xr, l.yr, X_AREA, l.y_area)?;
        mesh(&mut chart, x_label, y_label, true)?;
        for (i, s) in series.iter().enumerate() {
            draw_series(&mut chart, s, style::series_color(i))?;
        }
        if !labels.is_empty() {
            legend(&mut chart, pos)?;
        }
        Ok(())
    })
}

/// 2–3 (any n ≥ 1) charts stacked vertically with a shared x range and x label, each with its
/// own y label, curves, dashed reference lines and legend; size from `stacked_panels_size`.
pub fn stacked_panels(
    path: &Path,
    title: &str,
    x_label: &str,
    panels: &[Panel],
) -> Result<(), PlotError> {
    for p in panels {
        check_series(&p.series)?;
    }
    let all: Vec<Series> = panels
        .iter()
        .flat_map(|p| p.series.iter().copied())
        .collect();
    let xb = x_bounds(&all).ok_or_else(|| PlotError::NoData("stacked_panels input".into()))?;
    let xr = padded(Some(xb), 0.0);

    let size = super::stacked_panels_size(panels.len());
    draw_png(path, size, |root| {
        let mut rest = titled(root, title)?;
        let ranges: Vec<Range<f64>> = panels
            .iter()
            .map(|p| padded(y_bounds(&p.series, &p.hlines), PAD))
            .collect();
        // One y-label width for all panels, so the plots line up.
        let ya = y_area(root, &ranges.iter().collect::<Vec<_>>())?;
        for (k, (p, yr)) in panels.iter().zip(ranges).enumerate() {
            let last = k + 1 == panels.len();
            let (area, below) = if last {
                (rest.clone(), rest.clone())
            } else {
                rest.split_vertically(STACK_PANEL)
            };
            rest = below;
            let x_area = if last { STACK_FOOTER + 6 } else { 6 };
            let labels = legend_labels(&p.series, &p.hlines);
            let runs = runs_with_hlines(&p.series, &p.hlines, &xr);
            let request = LayoutRequest {
                runs: &runs,
                labels: &labels,
                equal: false,
                x_area,
                fixed_y_area: Some(ya),
            };
            let l = layout(&area, xr.clone(), yr, &request)?;
            let pos = l.pos;
            let mut chart = build(&area, l.xr, l.yr, x_area, ya)?;
            mesh(&mut chart, x_label, p.y_label, last)?;
            draw_hlines(&mut chart, &p.hlines, &xr)?;
            for (i, s) in p.series.iter().enumerate() {
                draw_series(&mut chart, s, style::series_color(i))?;
            }
            if !labels.is_empty() {
                legend(&mut chart, pos)?;
            }
        }
        Ok(())
    })
}
