//! The "rainbow" path chart: an x-y path coloured by a third quantity, with a colour bar and
//! target markers.

use std::ops::Range;
use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::axes::{build, mesh, Chart, PAD, X_AREA};
use super::canvas::{draw_png, titled, Area};
use super::data::{bounds, decimals_for, finite, finite_runs, fmt_fixed, padded, tick_step};
use super::layout::{layout, LayoutRequest};
use super::legend::legend;
use super::style::{self, FAMILY, LABEL_PX, TICK_PX};
use super::{PlotError, FIGURE_SIZE};

/// Width of the colour-bar band right of a [`colored_path_chart`].
const BAR_BAND: u32 = 190;
/// Fill of a reached target.
const GREEN: RGBColor = RGBColor(30, 150, 50);
/// Ring of a missed target.
const RED: RGBColor = RGBColor(215, 25, 28);

/// "Rainbow" path (1000×600, equal aspect): the x-y path as short segments coloured by `c`
/// on a viridis-like map, a colour bar labelled `c_label` with min/max ticks, and markers
/// `(x, y, reached)` as circles, filled green when reached and hollow red otherwise.
#[allow(clippy::too_many_arguments)] // public signature: the figure code calls it as is
pub fn colored_path_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    x: &[f64],
    y: &[f64],
    c: &[f64],
    c_label: &str,
    markers: &[(f64, f64, bool)],
) -> Result<(), PlotError> {
    check_lengths(x, y, c)?;
    let pts = || {
        x.iter()
            .zip(y)
            .map(|(a, b)| (*a, *b))
            .chain(markers.iter().map(|m| (m.0, m.1)))
            .filter(|p| finite(p.0, p.1))
    };
    let xb = bounds(pts().map(|p| p.0))
        .ok_or_else(|| PlotError::NoData("colored_path_chart input".into()))?;
    let yb = bounds(pts().map(|p| p.1));
    let bar = ColourBar {
        range: bounds(
            x.iter()
                .zip(y)
                .zip(c)
                .filter(|((a, b), _)| finite(**a, **b))
                .map(|(_, v)| *v),
        ),
        label: c_label,
    };

    draw_png(path, FIGURE_SIZE, |root| {
        let area = titled(root, title)?;
        let (w, _) = area.dim_in_pixel();
        let (main, bar_area) = area.split_horizontally(w - BAR_BAND);
        let targets = Targets::new(markers);
        let labels = targets.labels();
        let mut runs = finite_runs(x, y);
        runs.extend(markers.iter().map(|m| vec![(m.0, m.1)]));
        let (xr, yr) = (padded(Some(xb), PAD), padded(yb, PAD));
        let request = LayoutRequest {
            runs: &runs,
            labels: &labels,
            equal: true,
            x_area: X_AREA,
            fixed_y_area: None,
        };
        let l = layout(&main, xr, yr, &request)?;
        let pos = l.pos;
        let mut chart = build(&main, l.xr, l.yr, X_AREA, l.y_area)?;
        mesh(&mut chart, x_label, y_label, true)?;
        draw_segments(&mut chart, x, y, c, bar.range)?;
        targets.draw(&mut chart)?;
        if !labels.is_empty() {
            legend(&mut chart, pos)?;
        }
        // Colour bar, aligned with the plotting rectangle.
        let (_, py) = chart.plotting_area().get_pixel_range();
        let (bx, _) = bar_area.get_pixel_range();
        bar.draw(root, py, bx)
    })
}

/// x, y and c must have one length.
fn check_lengths(x: &[f64], y: &[f64], c: &[f64]) -> Result<(), PlotError> {
    if x.len() != y.len() {
        return Err(PlotError::LengthMismatch {
            what: "colored path x/y".into(),
            x: x.len(),
            y: y.len(),
        });
    }
    if c.len() != x.len() {
        return Err(PlotError::LengthMismatch {
            what: "colored path x/c".into(),
            x: x.len(),
            y: c.len(),
        });
    }
    Ok(())
}

/// The path as segments between consecutive finite points, each coloured by the mean of its
/// ends' `c` on the map scaled to `range` (grey where neither end has a finite `c`).
fn draw_segments(
    chart: &mut Chart<'_>,
    x: &[f64],
    y: &[f64],
    c: &[f64],
    range: Option<(f64, f64)>,
) -> Result<(), PlotError> {
    let (c0, c1) = range.unwrap_or((0.0, 1.0));
    let norm = |v: f64| if c1 > c0 { (v - c0) / (c1 - c0) } else { 0.5 };
    let seg_color = |i: usize| {
        let v = match (c[i].is_finite(), c[i + 1].is_finite()) {
            (true, true) => 0.5 * (c[i] + c[i + 1]),
            (true, false) => c[i],
            (false, true) => c[i + 1],
            (false, false) => return RGBColor(160, 160, 160),
        };
        style::colormap(norm(v))
    };
    chart.draw_series(
        (0..x.len().saturating_sub(1))
            .filter(|&i| finite(x[i], y[i]) && finite(x[i + 1], y[i + 1]))
            .map(|i| {
                PathElement::new(
                    vec![(x[i], y[i]), (x[i + 1], y[i + 1])],
                    seg_color(i).stroke_width(4),
                )
            }),
    )?;
    Ok(())
}

/// The finite target markers, split into reached and missed.
struct Targets {
    reached: Vec<(f64, f64)>,
    missed: Vec<(f64, f64)>,
}

impl Targets {
    fn new(markers: &[(f64, f64, bool)]) -> Self {
        let pick = |reached: bool| {
            markers
                .iter()
                .filter(|m| m.2 == reached && finite(m.0, m.1))
                .map(|m| (m.0, m.1))
                .collect()
        };
        Self {
            reached: pick(true),
            missed: pick(false),
        }
    }

    /// Legend labels of the kinds present, in drawing order.
    fn labels(&self) -> Vec<&'static str> {
        let mut labels = Vec::new();
        if !self.reached.is_empty() {
            labels.push("target reached");
        }
        if !self.missed.is_empty() {
            labels.push("target not reached");
        }
        labels
    }

    /// Reached targets as green discs with a black rim, missed ones as red rings.
    fn draw(&self, chart: &mut Chart<'_>) -> Result<(), PlotError> {
        let ok = &self.reached;
        let bad = &self.missed;
        if !ok.is_empty() {
            chart
                .draw_series(ok.iter().map(|&p| Circle::new(p, 9, GREEN.filled())))?
                .label("target reached")
                .legend(move |(x, y)| {
                    EmptyElement::at((x + 12, y))
                        + Circle::new((0, 0), 9, GREEN.filled())
                        + Circle::new((0, 0), 9, BLACK.stroke_width(1))
                });
            chart.draw_series(ok.iter().map(|&p| Circle::new(p, 9, BLACK.stroke_width(1))))?;
        }
        if !bad.is_empty() {
            chart
                .draw_series(bad.iter().map(|&p| Circle::new(p, 9, RED.stroke_width(3))))?
                .label("target not reached")
                .legend(move |(x, y)| {
                    EmptyElement::at((x + 12, y)) + Circle::new((0, 0), 9, RED.stroke_width(3))
                });
        }
        Ok(())
    }
}

/// The colour bar: the finite range of the colouring quantity and its label.
struct ColourBar<'a> {
    range: Option<(f64, f64)>,
    label: &'a str,
}

impl ColourBar<'_> {
    /// Draws the bar on `root` in the band whose x pixels are `bx`, spanning the y pixels `py`
    /// of the plotting rectangle, with its ticks and rotated label.
    fn draw(&self, root: &Area<'_>, py: Range<i32>, bx: Range<i32>) -> Result<(), PlotError> {
        let (x0, x1) = (bx.start + 10, bx.start + 40);
        let (y0, y1) = (py.start, py.end - 1);
        let steps = (y1 - y0).max(1);
        for k in 0..steps {
            let t = 1.0 - k as f64 / steps as f64;
            root.draw(&Rectangle::new(
                [(x0, y0 + k), (x1, y0 + k + 1)],
                style::colormap(t).filled(),
            ))?;
        }
        root.draw(&Rectangle::new([(x0, y0), (x1, y1)], BLACK.stroke_width(1)))?;
        let widest = self.draw_ticks(root, x1, y0, y1)?;
        let label_font = (FAMILY, LABEL_PX)
            .into_font()
            .color(&BLACK)
            .transform(FontTransform::Rotate90)
            .pos(Pos::new(HPos::Center, VPos::Center));
        let lx = (x1 + 10 + widest.max(30) + 22).min(bx.end - 16);
        root.draw_text(self.label, &label_font, (lx, (y0 + y1) / 2))?;
        Ok(())
    }

    /// Min, middle and max ticks right of the bar's edge `x1`; returns the widest tick text.
    fn draw_ticks(&self, root: &Area<'_>, x1: i32, y0: i32, y1: i32) -> Result<i32, PlotError> {
        let cb = self.range;
        let tick_font = (FAMILY, TICK_PX).into_font().color(&BLACK);
        let ticks: Vec<(i32, f64)> = match cb {
            Some((lo, hi)) if hi > lo => vec![(y1, lo), ((y0 + y1) / 2, 0.5 * (lo + hi)), (y0, hi)],
            Some((lo, _)) => vec![((y0 + y1) / 2, lo)],
            None => vec![],
        };
        let d = cb.map_or(0, |(lo, hi)| decimals_for(tick_step(&(lo..hi), 5)) + 1);
        let mut widest = 0;
        for (ty, v) in ticks {
            root.draw(&PathElement::new(
                vec![(x1, ty), (x1 + 6, ty)],
                BLACK.stroke_width(1),
            ))?;
            let text = fmt_fixed(v, d);
            widest = widest.max(root.estimate_text_size(&text, &tick_font)?.0 as i32);
            root.draw_text(
                &text,
                &tick_font.pos(Pos::new(HPos::Left, VPos::Center)),
                (x1 + 10, ty),
            )?;
        }
        Ok(widest)
    }
}
