//! Data checks and layout arithmetic shared by the charts: validation, finite runs, ranges,
//! equal-aspect fitting and legend placement.

use std::ops::Range;

use plotters::chart::SeriesLabelPosition;

use super::{PlotError, Series};

/// Checks that every series has matching x/y lengths.
pub(crate) fn check_series(series: &[Series]) -> Result<(), PlotError> {
    for s in series {
        if s.x.len() != s.y.len() {
            return Err(PlotError::LengthMismatch {
                what: format!("series `{}`", s.label),
                x: s.x.len(),
                y: s.y.len(),
            });
        }
    }
    Ok(())
}

/// Whether a point can be drawn (both coordinates finite).
pub(crate) fn finite(x: f64, y: f64) -> bool {
    x.is_finite() && y.is_finite()
}

/// Splits a polyline into maximal runs of finite points, so NaN/inf leave a gap.
pub(crate) fn finite_runs(x: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut cur = Vec::new();
    for (&a, &b) in x.iter().zip(y) {
        if finite(a, b) {
            cur.push((a, b));
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

/// Finite (min, max) of the values, or `None` when there are none.
pub(crate) fn bounds(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Axis range around (lo, hi) with `frac` margin on both sides; a flat range is widened.
pub(crate) fn padded(b: Option<(f64, f64)>, frac: f64) -> Range<f64> {
    let (lo, hi) = b.unwrap_or((0.0, 1.0));
    let span = hi - lo;
    if span <= f64::EPSILON * lo.abs().max(hi.abs()).max(1e-300) {
        let w = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        return (lo - w)..(hi + w);
    }
    (lo - frac * span)..(hi + frac * span)
}

/// Widens the shorter range so one data unit spans the same pixels on both axes.
pub(crate) fn equalize(
    xr: Range<f64>,
    yr: Range<f64>,
    (w, h): (u32, u32),
) -> (Range<f64>, Range<f64>) {
    let (w, h) = (w.max(1) as f64, h.max(1) as f64);
    let (sx, sy) = (xr.end - xr.start, yr.end - yr.start);
    // Data units per pixel needed on each axis; use the larger on both.
    let upp = (sx / w).max(sy / h);
    let (cx, cy) = ((xr.start + xr.end) / 2.0, (yr.start + yr.end) / 2.0);
    let (hx, hy) = (upp * w / 2.0, upp * h / 2.0);
    ((cx - hx)..(cx + hx), (cy - hy)..(cy + hy))
}

/// Legend placement: the corner whose box covers the fewest data points; if every corner
/// covers some, the y range grows at the top so the upper-right corner is free.
pub(crate) fn place_legend(
    runs: &[Vec<(f64, f64)>],
    xr: &Range<f64>,
    yr: Range<f64>,
    plot_px: (u32, u32),
    legend_px: (u32, u32),
) -> (SeriesLabelPosition, Range<f64>) {
    use SeriesLabelPosition::*;
    let (w, h) = (plot_px.0 as f64, plot_px.1 as f64);
    let (lw, lh) = (legend_px.0 as f64 + 10.0, legend_px.1 as f64 + 10.0);
    let to_px = |(x, y): (f64, f64), yr: &Range<f64>| {
        (
            (x - xr.start) / (xr.end - xr.start) * w,
            (yr.end - y) / (yr.end - yr.start) * h,
        )
    };
    let corners = [
        (UpperRight, (w - lw, 0.0)),
        (UpperLeft, (0.0, 0.0)),
        (LowerRight, (w - lw, h - lh)),
        (LowerLeft, (0.0, h - lh)),
    ];
    let mut counts = [0usize; 4];
    for run in runs {
        // Sample each segment, so a sparse line crossing a corner still counts.
        let mut prev: Option<(f64, f64)> = None;
        for &p in run {
            let q = to_px(p, &yr);
            let samples: Vec<(f64, f64)> = match prev {
                Some(a) => {
                    let len = ((q.0 - a.0).abs() + (q.1 - a.1).abs()).min(1e4);
                    let n = (len / 4.0).ceil().max(1.0) as usize;
                    (1..=n)
                        .map(|k| {
                            let t = k as f64 / n as f64;
                            (a.0 + t * (q.0 - a.0), a.1 + t * (q.1 - a.1))
                        })
                        .collect()
                }
                None => vec![q],
            };
            for (px, py) in samples {
                for (c, (_, (x0, y0))) in counts.iter_mut().zip(&corners) {
                    if px >= *x0 && px <= x0 + lw && py >= *y0 && py <= y0 + lh {
                        *c += 1;
                    }
                }
            }
            prev = Some(q);
        }
    }
    let best = (0..4).min_by_key(|&i| counts[i]).unwrap_or(0);
    if counts[best] == 0 || lh >= h * 0.6 {
        let pos = match best {
            0 => UpperRight,
            1 => UpperLeft,
            2 => LowerRight,
            _ => LowerLeft,
        };
        return (pos, yr);
    }
    // Headroom: after growing, data occupies only the lower (h - lh) pixels.
    let span = yr.end - yr.start;
    let grown = yr.start..(yr.end + span * lh / (h - lh));
    (UpperRight, grown)
}

/// Tick spacing plotters will use: the finest 1/2/5×10^k step giving at most `max` ticks.
pub(crate) fn tick_step(r: &Range<f64>, max: usize) -> f64 {
    let span = (r.end - r.start).abs();
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let mut step = 10f64.powf((span / max.max(1) as f64).log10().floor() - 1.0);
    loop {
        for m in [1.0, 2.0, 5.0] {
            let s = step * m;
            let n = (r.end / s).floor() - (r.start / s).ceil() + 1.0;
            if n <= max as f64 {
                return s;
            }
        }
        step *= 10.0;
    }
}

/// Decimals needed to print multiples of `step` exactly.
pub(crate) fn decimals_for(step: f64) -> usize {
    if step.is_finite() && step > 0.0 {
        (-(step.log10() + 1e-9).floor()).clamp(0.0, 12.0) as usize
    } else {
        0
    }
}

/// Tick text with fixed decimals and no "-0".
pub(crate) fn fmt_fixed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_split_at_nan() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = [0.0, f64::NAN, 2.0, 3.0, f64::INFINITY];
        assert_eq!(
            finite_runs(&x, &y),
            vec![vec![(0.0, 0.0)], vec![(2.0, 2.0), (3.0, 3.0)]]
        );
    }

    #[test]
    fn flat_range_is_widened() {
        let r = padded(Some((2.0, 2.0)), 0.05);
        assert!(r.start < 2.0 && r.end > 2.0);
        let r = padded(None, 0.05);
        assert!(r.end > r.start);
    }

    #[test]
    fn ticks_are_round() {
        assert_eq!(tick_step(&(0.0..4.0), 9), 0.5);
        assert_eq!(decimals_for(0.5), 1);
        assert_eq!(decimals_for(0.02), 2);
        assert_eq!(decimals_for(5.0), 0);
        assert_eq!(fmt_fixed(-0.0001, 2), "0.00");
        assert_eq!(fmt_fixed(-0.25, 2), "-0.25");
    }

    #[test]
    fn equalize_gives_same_scale() {
        let (xr, yr) = equalize(0.0..4.0, 0.0..1.0, (800, 400));
        let sx = (xr.end - xr.start) / 800.0;
        let sy = (yr.end - yr.start) / 400.0;
        assert!((sx - sy).abs() < 1e-12);
    }
}
