//! Rust reports (anything `Serialize`) as Python dicts and lists, through `json.loads`: the
//! field names are the Rust ones, which the protocol doc and the JSON summaries already use.
//! Only reports go this way (MPC call reports, stats, logs), never the per-tick arrays.

use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;

static LOADS: PyOnceLock<Py<PyAny>> = PyOnceLock::new();

/// `value` as a Python object (dict, list, float, ...; NaN/inf become None, as in JSON).
pub fn to_py<'py>(py: Python<'py>, value: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value)
        .map_err(|e| crate::errors::TompcError::new_err(format!("serialising a report: {e}")))?;
    let loads = LOADS.get_or_try_init(py, || -> PyResult<Py<PyAny>> {
        Ok(py.import("json")?.getattr("loads")?.unbind())
    })?;
    loads.bind(py).call1((text,))
}
