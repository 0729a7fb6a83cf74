//! Paper-style PNG figures for the closed-loop scenarios, plus a progress-bar helper.
//!
//! Everything is drawn with `plotters`' bitmap backend and a bundled DejaVu Sans font
//! (`assets/fonts/`), so no fontconfig/freetype is needed on the machine. Data come as plain
//! slices; non-finite points are skipped (a line gets a gap there), and input with no finite
//! point at all is a typed [`PlotError::NoData`] rather than a panic.
//!
//! ```no_run
//! use std::path::Path;
//! use tompc_app::plots::{line_chart, Series};
//! let t = [0.0, 0.1, 0.2];
//! let d = [0.10, 0.05, 0.03];
//! line_chart(
//!     Path::new("distance.png"),
//!     "End-effector distance to the obstacle",
//!     "time [s]",
//!     "distance [m]",
//!     &[Series { label: "d", x: &t, y: &d }],
//!     &[("d_th1 = 0.02 m", 0.02)],
//! )?;
//! # Ok::<(), tompc_app::plots::PlotError>(())
//! ```

mod axes;
mod canvas;
mod charts;
mod colored_path;
mod curves;
mod data;
mod layout;
mod legend;
mod style;

use std::path::PathBuf;

#[cfg(feature = "cli")]
use indicatif::{ProgressBar, ProgressStyle};
use plotters::drawing::DrawingAreaErrorKind;

pub use charts::{line_chart, stacked_panels, xy_path_chart};
pub use colored_path::colored_path_chart;

/// Pixel size (width, height) of every single-panel figure.
pub const FIGURE_SIZE: (u32, u32) = (1000, 600);

/// Pixel size (width, height) of a [`stacked_panels`] figure with `n` panels.
pub fn stacked_panels_size(n: usize) -> (u32, u32) {
    let n = n.clamp(1, 16) as u32;
    (
        1000,
        canvas::STACK_HEADER + n * canvas::STACK_PANEL + canvas::STACK_FOOTER,
    )
}

/// One named curve: `x[i]`, `y[i]` pairs in the units given by the axis labels.
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    /// Legend text (empty: the curve gets no legend entry).
    pub label: &'a str,
    /// Abscissae; must have the same length as `y`.
    pub x: &'a [f64],
    /// Ordinates; non-finite values leave a gap.
    pub y: &'a [f64],
}

/// One chart of a [`stacked_panels`] figure: its own y axis, curves and reference lines.
#[derive(Debug, Clone, Default)]
pub struct Panel<'a> {
    /// Y-axis label with its unit, e.g. `"torque [Nm]"`.
    pub y_label: &'a str,
    /// The curves of this panel.
    pub series: Vec<Series<'a>>,
    /// Labelled horizontal reference lines `(label, y)`, drawn dashed.
    pub hlines: Vec<(&'a str, f64)>,
}

/// Why a figure could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// There is no finite point to plot (no series, empty series, or only NaN/inf).
    #[error("nothing to plot: {0} has no finite data point")]
    NoData(String),
    /// An x slice and its y (or colour) slice have different lengths.
    #[error("{what}: x has {x} values but y has {y}")]
    LengthMismatch {
        /// Which input is inconsistent.
        what: String,
        /// Length of the x slice.
        x: usize,
        /// Length of the other slice.
        y: usize,
    },
    /// The data span cannot be drawn (an axis range overflows to infinity).
    #[error("axis range {0} cannot be drawn")]
    BadRange(String),
    /// The output file or its folder could not be created.
    #[error("cannot create {path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The bundled font could not be registered with plotters.
    #[error("the bundled font could not be loaded")]
    Font,
    /// Plotters failed while drawing or encoding the PNG.
    #[error("drawing failed: {0}")]
    Draw(String),
}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        PlotError::Draw(e.to_string())
    }
}

/// A progress bar on stderr (elapsed, bar, pos/len, eta); hidden when stderr is not a terminal.
#[cfg(feature = "cli")]
pub fn progress_bar(total: u64, message: &str) -> ProgressBar {
    let style = ProgressStyle::with_template(
        "{msg} [{elapsed_precise}] {wide_bar:.cyan/blue} {pos}/{len} (eta {eta})",
    )
    .map(|s| s.progress_chars("=> "))
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    // `ProgressBar::new` draws to stderr, and indicatif hides it when that is not a tty.
    ProgressBar::new(total)
        .with_style(style)
        .with_message(message.to_string())
}
