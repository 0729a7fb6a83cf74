//! `tompc.replay`: the 3D replay page of a replay log, as `tompc replay LOG` writes it.

use crate::errors::input_anyhow;
use pyo3::prelude::*;
use std::path::PathBuf;

/// Writes the self-contained 3D replay page (`replay.html`) of the replay log `log` (the
/// `replay.json` a scenario's outputs hold, or one written by another plant in that format)
/// to `out` (default: `replay.html` beside the log); `file` is the scenario file when the
/// log's scenario is not a shipped one. Returns the page's path.
#[pyfunction]
#[pyo3(signature = (log, out = None, file = None))]
pub fn replay(
    py: Python<'_>,
    log: PathBuf,
    out: Option<PathBuf>,
    file: Option<PathBuf>,
) -> PyResult<String> {
    py.detach(|| tompc_app::replay::write_page(&log, file.as_deref(), out.as_deref()))
        .map(|p| p.display().to_string())
        .map_err(input_anyhow)
}
