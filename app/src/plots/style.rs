//! Look of every figure: the bundled font, text sizes, the series palette and the colormap.

use std::sync::OnceLock;

use plotters::style::{FontStyle, RGBColor};

/// DejaVu Sans (Bitstream Vera license, see `assets/fonts/LICENSE`), embedded so that no
/// system font library is needed.
static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Family name the bundled font is registered under; plotters' default family.
pub(crate) const FAMILY: &str = "sans-serif";

/// Title text size in pixels.
pub(crate) const TITLE_PX: f64 = 30.0;
/// Axis-label text size in pixels.
pub(crate) const LABEL_PX: f64 = 24.0;
/// Tick-label text size in pixels.
pub(crate) const TICK_PX: f64 = 19.0;
/// Legend text size in pixels.
pub(crate) const LEGEND_PX: f64 = 19.0;
/// Stroke width of data lines in pixels.
pub(crate) const LINE_W: u32 = 2;

/// Outcome of the one-time font registration (a `std::sync::Once` underneath).
static REGISTERED: OnceLock<bool> = OnceLock::new();

/// Registers the bundled font once per process; returns whether it is usable.
pub(crate) fn ensure_font() -> bool {
    *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT_BYTES).is_ok()
    })
}

/// Distinct, colour-blind-friendly series colours (the widely used "tab10"-style hues).
const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// Colour of the `i`-th data series.
pub(crate) fn series_color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Colour of the `i`-th horizontal reference line (dark greys, so they read as annotations).
pub(crate) fn hline_color(i: usize) -> RGBColor {
    const GREYS: [RGBColor; 3] = [
        RGBColor(40, 40, 40),
        RGBColor(110, 110, 110),
        RGBColor(70, 70, 70),
    ];
    GREYS[i % GREYS.len()]
}

/// Anchor colours of a viridis-like ramp (dark purple → blue → green → yellow), evenly spaced.
const RAMP: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (71, 45, 123),
    (59, 82, 139),
    (44, 114, 142),
    (33, 145, 140),
    (40, 174, 128),
    (94, 201, 98),
    (173, 220, 48),
    (253, 231, 37),
];

/// Perceptually ordered colour for `t` in [0, 1] (clamped; NaN maps to the low end).
pub(crate) fn colormap(t: f64) -> RGBColor {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let s = t * (RAMP.len() - 1) as f64;
    let i = (s.floor() as usize).min(RAMP.len() - 2);
    let f = s - i as f64;
    let (a, b) = (RAMP[i], RAMP[i + 1]);
    let mix = |p: u8, q: u8| (p as f64 + (q as f64 - p as f64) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}
