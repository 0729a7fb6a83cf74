//! The curves of a chart: data series (a line per finite run) and dashed reference lines.

use std::ops::Range;

use plotters::prelude::*;

use super::axes::Chart;
use super::data::finite_runs;
use super::style::{self, LINE_W};
use super::{PlotError, Series};

/// Draws one series: its legend entry (if labelled) and a line per finite run.
pub(super) fn draw_series(
    chart: &mut Chart<'_>,
    s: &Series,
    color: RGBColor,
) -> Result<(), PlotError> {
    let st = color.stroke_width(LINE_W);
    let anno = chart.draw_series(LineSeries::new(std::iter::empty::<(f64, f64)>(), st))?;
    if !s.label.is_empty() {
        anno.label(s.label).legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
        });
    }
    for run in finite_runs(s.x, s.y) {
        if run.len() == 1 {
            chart.draw_series(std::iter::once(Circle::new(run[0], 2, color.filled())))?;
        } else {
            chart.draw_series(LineSeries::new(run, st))?;
        }
    }
    Ok(())
}

/// Draws the dashed, labelled horizontal reference lines across the x range.
pub(super) fn draw_hlines(
    chart: &mut Chart<'_>,
    hlines: &[(&str, f64)],
    xr: &Range<f64>,
) -> Result<(), PlotError> {
    for (i, &(label, v)) in hlines.iter().enumerate().filter(|(_, h)| h.1.is_finite()) {
        let color = style::hline_color(i);
        let st = color.stroke_width(2);
        let anno = chart.draw_series(DashedLineSeries::new(
            vec![(xr.start, v), (xr.end, v)],
            10,
            6,
            st,
        ))?;
        if !label.is_empty() {
            anno.label(label).legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (9, 0)], st)
                    + PathElement::new(vec![(15, 0), (24, 0)], st)
            });
        }
    }
    Ok(())
}
