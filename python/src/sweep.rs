//! Sweeps from Python: one run of a sweep file (what a Ray task computes), the whole sweep
//! on Rust's thread pool (what `tompc sweep` runs), and the outputs written from rows
//! gathered elsewhere. `tompc/sweeps.py` builds `tompc.sweep` on these.

use crate::errors::{input, input_msg, TompcError};
use crate::json::to_py;
use pyo3::prelude::*;
use std::path::{Path, PathBuf};
use tompc_app::sweep::{self, SweepFile, SweepRow};

fn load(file: &Path) -> PyResult<SweepFile> {
    SweepFile::load(file).map_err(input)
}

/// The sweep file's layout: name, number of runs, base scenario, methods (run labels), the
/// varied keys, the collected figures and which of them are wall-clock times.
#[pyfunction]
pub fn _sweep_info<'py>(py: Python<'py>, file: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let f = load(&file)?;
    let keys: Vec<&str> = f.vary.iter().map(|v| v.key.as_str()).collect();
    to_py(
        py,
        &serde_json::json!({
            "name": f.name,
            "runs": f.samples,
            "base": f.base.origin,
            "methods": f.labels,
            "keys": keys,
            "collect": f.collect,
            "timing": sweep::TIMING_FIGURES,
        }),
    )
}

/// Run `index` of the sweep: its rows (one per method) as dicts, computed on this thread.
#[pyfunction]
pub fn _sweep_run<'py>(
    py: Python<'py>,
    file: PathBuf,
    index: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let f = load(&file)?;
    let rows = py.detach(|| sweep::run_sample(&f, index)).map_err(input)?;
    to_py(py, &rows)
}

/// The whole sweep on Rust's thread pool (`threads` = 0: one per core), as `tompc sweep`
/// runs it: every row in run order, as dicts.
#[pyfunction]
#[pyo3(signature = (file, threads = 0))]
pub fn _sweep_local<'py>(
    py: Python<'py>,
    file: PathBuf,
    threads: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let f = load(&file)?;
    let rows = py
        .detach(|| sweep::run_sweep(&f, threads, &|_| {}))
        .map_err(input)?;
    to_py(py, &rows)
}

/// Writes sweep.csv, summary.json (and no figures: the wheel has no plotting) into `out_dir`
/// from rows gathered elsewhere (a Ray sweep), given as the JSON text of the list of rows.
#[pyfunction]
pub fn _sweep_write(file: PathBuf, rows_json: &str, out_dir: PathBuf) -> PyResult<()> {
    let f = load(&file)?;
    let rows: Vec<SweepRow> = serde_json::from_str(rows_json)
        .map_err(|e| input_msg(format!("rows: not the rows of a sweep: {e}")))?;
    sweep::write_outputs(&f, &rows, &out_dir)
        .map(|_| ())
        .map_err(|e| TompcError::new_err(format!("writing {}: {e:#}", out_dir.display())))
}

/// Registers the sweep functions on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(_sweep_info, m)?)?;
    m.add_function(wrap_pyfunction!(_sweep_run, m)?)?;
    m.add_function(wrap_pyfunction!(_sweep_local, m)?)?;
    m.add_function(wrap_pyfunction!(_sweep_write, m)?)?;
    Ok(())
}
