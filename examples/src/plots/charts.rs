//! The chart functions: layout, axes, legends and the actual drawing.

use std::ops::Range;
use std::path::Path;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::data::{
    self, bounds, check_series, decimals_for, equalize, finite, finite_runs, fmt_fixed, padded,
    tick_step,
};
use super::style::{self, FAMILY, LABEL_PX, LEGEND_PX, LINE_W, TICK_PX, TITLE_PX};
use super::{Panel, PlotError, Series, FIGURE_SIZE};

/// Height of the title band of every figure.
pub(crate) const STACK_HEADER: u32 = 60;
/// Height of one stacked panel (without the shared x axis).
pub(crate) const STACK_PANEL: u32 = 300;
/// Height of the shared x axis band under the last panel.
pub(crate) const STACK_FOOTER: u32 = 70;

/// Pixels reserved under the plot for x ticks and the x label.
const X_AREA: u32 = 75;
/// Least pixels reserved left of the plot for y ticks and the y label.
const Y_AREA_MIN: u32 = 95;
/// Most x tick labels.
const X_TICKS: usize = 9;
/// Most y tick labels.
const Y_TICKS: usize = 7;
/// Relative margin added around the data ranges.
const PAD: f64 = 0.04;

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
type Chart<'a> = ChartContext<'a, BitMapBackend<'a>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draws a white canvas of `size` with `draw` and writes it to `path` as PNG, creating the
/// parent folder if needed. Rendering goes to a memory buffer and the `png` crate encodes it,
/// which keeps the `image` crate (and its decoders) out of the build.
fn draw_png(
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
fn write_png(path: &Path, size: (u32, u32), rgb: &[u8]) -> Result<(), PlotError> {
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
fn titled<'a>(root: &Area<'a>, title: &str) -> Result<Area<'a>, PlotError> {
    let (head, rest) = root.split_vertically(STACK_HEADER);
    let (w, h) = head.dim_in_pixel();
    let font = (FAMILY, TITLE_PX)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Center, VPos::Center));
    head.draw_text(title, &font, (w as i32 / 2, h as i32 / 2 + 4))?;
    Ok(rest)
}

/// Width for the y tick labels and y label: widest tick text of any of the ranges plus room.
fn y_area(area: &Area<'_>, ranges: &[&Range<f64>]) -> Result<u32, PlotError> {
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
fn build<'a>(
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
fn plot_px(area: &Area<'_>, x_area: u32, y_area: u32) -> Result<(u32, u32), PlotError> {
    Ok(build(area, 0.0..1.0, 0.0..1.0, x_area, y_area)?
        .plotting_area()
        .dim_in_pixel())
}

/// Tick labels left out (upper panels of a stacked figure).
fn blank(_: &f64) -> String {
    String::new()
}

/// Grid, axes, tick labels (fixed decimals per axis) and axis descriptions.
fn mesh(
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

/// Pixel size of the legend box plotters will draw for these entries.
fn legend_px(area: &Area<'_>, labels: &[&str]) -> Result<(u32, u32), PlotError> {
    let font = (FAMILY, LEGEND_PX).into_font().color(&BLACK);
    let mut w = 0;
    for l in labels {
        w = w.max(area.estimate_text_size(l, &font)?.0);
    }
    let h = (labels.len() as f64 * LEGEND_PX * 1.25).ceil() as u32;
    Ok((w + 30 + 20, h + 20))
}

/// Draws the legend box at `pos` (white, slightly transparent, thin grey frame).
fn legend(chart: &mut Chart<'_>, pos: SeriesLabelPosition) -> Result<(), PlotError> {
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

/// Draws one series: its legend entry (if labelled) and a line per finite run.
fn draw_series(chart: &mut Chart<'_>, s: &Series, color: RGBColor) -> Result<(), PlotError> {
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
fn draw_hlines(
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

/// Labels that will appear in the legend, in drawing order.
fn legend_labels<'s>(series: &[Series<'s>], hlines: &[(&'s str, f64)]) -> Vec<&'s str> {
    series
        .iter()
        .map(|s| s.label)
        .chain(hlines.iter().filter(|h| h.1.is_finite()).map(|h| h.0))
        .filter(|l| !l.is_empty())
        .collect()
}

/// Finite (min, max) over all series' x values.
fn x_bounds(series: &[Series]) -> Option<(f64, f64)> {
    bounds(series.iter().flat_map(|s| {
        s.x.iter()
            .zip(s.y)
            .filter(|(a, b)| finite(**a, **b))
            .map(|(a, _)| *a)
    }))
}

/// Finite (min, max) over all series' y values and the reference lines.
fn y_bounds(series: &[Series], hlines: &[(&str, f64)]) -> Option<(f64, f64)> {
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
fn all_runs(series: &[Series]) -> Vec<Vec<(f64, f64)>> {
    series.iter().flat_map(|s| finite_runs(s.x, s.y)).collect()
}

/// Final axis ranges, legend corner and y-label width for one chart on `area`.
struct Layout {
    xr: Range<f64>,
    yr: Range<f64>,
    pos: SeriesLabelPosition,
    y_area: u32,
}

/// Fits the ranges (equal aspect if asked), then places the legend where it hides no data.
#[allow(clippy::too_many_arguments)]
fn layout(
    area: &Area<'_>,
    xr: Range<f64>,
    yr: Range<f64>,
    runs: &[Vec<(f64, f64)>],
    labels: &[&str],
    equal: bool,
    x_area: u32,
    fixed_y_area: Option<u32>,
) -> Result<Layout, PlotError> {
    let ya_for = |yr: &Range<f64>| match fixed_y_area {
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

/// Finite runs of all series plus the reference lines across `xr` (for legend placement).
fn runs_with_hlines(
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
        let l = layout(&area, xr, yr, &runs, &labels, false, X_AREA, None)?;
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
        let l = layout(
            &area,
            xr,
            yr,
            &all_runs(series),
            &labels,
            equal_aspect,
            X_AREA,
            None,
        )?;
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

/// Equal-aspect fitting when asked for, otherwise the ranges unchanged.
fn fit(xr: Range<f64>, yr: Range<f64>, px: (u32, u32), equal: bool) -> (Range<f64>, Range<f64>) {
    if equal {
        equalize(xr, yr, px)
    } else {
        (xr, yr)
    }
}

/// Width of the colour-bar band right of a [`colored_path_chart`].
const BAR_BAND: u32 = 190;

/// "Rainbow" path (1000×600, equal aspect): the x-y path as short segments coloured by `c`
/// on a viridis-like map, a colour bar labelled `c_label` with min/max ticks, and markers
/// `(x, y, reached)` as circles, filled green when reached and hollow red otherwise.
#[allow(clippy::too_many_arguments)]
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
    let cb = bounds(
        x.iter()
            .zip(y)
            .zip(c)
            .filter(|((a, b), _)| finite(**a, **b))
            .map(|(_, v)| *v),
    );

    draw_png(path, FIGURE_SIZE, |root| {
        let area = titled(root, title)?;
        let (w, _) = area.dim_in_pixel();
        let (main, bar) = area.split_horizontally(w - BAR_BAND);
        let reached = markers.iter().any(|m| m.2 && finite(m.0, m.1));
        let missed = markers.iter().any(|m| !m.2 && finite(m.0, m.1));
        let mut labels = Vec::new();
        if reached {
            labels.push("target reached");
        }
        if missed {
            labels.push("target not reached");
        }
        let mut runs = finite_runs(x, y);
        runs.extend(markers.iter().map(|m| vec![(m.0, m.1)]));
        let (xr, yr) = (padded(Some(xb), PAD), padded(yb, PAD));
        let l = layout(&main, xr, yr, &runs, &labels, true, X_AREA, None)?;
        let pos = l.pos;
        let mut chart = build(&main, l.xr, l.yr, X_AREA, l.y_area)?;
        mesh(&mut chart, x_label, y_label, true)?;

        let (c0, c1) = cb.unwrap_or((0.0, 1.0));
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

        let green = RGBColor(30, 150, 50);
        let red = RGBColor(215, 25, 28);
        let ok: Vec<(f64, f64)> = markers
            .iter()
            .filter(|m| m.2 && finite(m.0, m.1))
            .map(|m| (m.0, m.1))
            .collect();
        let bad: Vec<(f64, f64)> = markers
            .iter()
            .filter(|m| !m.2 && finite(m.0, m.1))
            .map(|m| (m.0, m.1))
            .collect();
        if reached {
            chart
                .draw_series(ok.iter().map(|&p| Circle::new(p, 9, green.filled())))?
                .label("target reached")
                .legend(move |(x, y)| {
                    EmptyElement::at((x + 12, y))
                        + Circle::new((0, 0), 9, green.filled())
                        + Circle::new((0, 0), 9, BLACK.stroke_width(1))
                });
            chart.draw_series(ok.iter().map(|&p| Circle::new(p, 9, BLACK.stroke_width(1))))?;
        }
        if missed {
            chart
                .draw_series(bad.iter().map(|&p| Circle::new(p, 9, red.stroke_width(3))))?
                .label("target not reached")
                .legend(move |(x, y)| {
                    EmptyElement::at((x + 12, y)) + Circle::new((0, 0), 9, red.stroke_width(3))
                });
        }
        if !labels.is_empty() {
            legend(&mut chart, pos)?;
        }

        // Colour bar, aligned with the plotting rectangle.
        let (_, py) = chart.plotting_area().get_pixel_range();
        let (bx, _) = bar.get_pixel_range();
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
        let label_font = (FAMILY, LABEL_PX)
            .into_font()
            .color(&BLACK)
            .transform(FontTransform::Rotate90)
            .pos(Pos::new(HPos::Center, VPos::Center));
        let lx = (x1 + 10 + widest.max(30) + 22).min(bx.end - 16);
        root.draw_text(c_label, &label_font, (lx, (y0 + y1) / 2))?;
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
            let l = layout(
                &area,
                xr.clone(),
                yr,
                &runs,
                &labels,
                false,
                x_area,
                Some(ya),
            )?;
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
