//! The exceptions of `tompc`: `TompcError` (base), `InputError` (bad shape, NaN, bad URDF,
//! config or scenario) and `SolverError` (a solve that failed). Each carries the Rust error
//! chain as its message, so a Python user reads what the Rust side would print.

use pyo3::exceptions::PyException;
use pyo3::prelude::*;

pyo3::create_exception!(
    tompc,
    TompcError,
    PyException,
    "Base class of every error raised by tompc."
);
pyo3::create_exception!(
    tompc,
    InputError,
    TompcError,
    "Bad input: wrong shape or length, NaN/inf, unknown name, bad URDF, config or scenario."
);
pyo3::create_exception!(
    tompc,
    SolverError,
    TompcError,
    "A solver failed (no finite iterate, singular model, backend failure)."
);

/// `e` and its causes in one line, `outer: inner: ...`, each cause once (the application's
/// rule, [`tompc_app::error_chain`]).
pub fn chain(e: &(dyn std::error::Error + 'static)) -> String {
    tompc_app::error_chain(e)
}

/// A `tompc.InputError` with the chain of `e`.
pub fn input(e: impl std::error::Error + 'static) -> PyErr {
    InputError::new_err(chain(&e))
}

/// A `tompc.SolverError` with the chain of `e`.
pub fn solver(e: impl std::error::Error + 'static) -> PyErr {
    SolverError::new_err(chain(&e))
}

/// A `tompc.InputError` with the chain of an `anyhow` error (scenario files, run setup).
pub fn input_anyhow(e: anyhow::Error) -> PyErr {
    InputError::new_err(chain(e.as_ref()))
}

/// A `tompc.InputError` with a message of our own.
pub fn input_msg(message: impl Into<String>) -> PyErr {
    InputError::new_err(message.into())
}

/// Registers the exception classes on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("TompcError", py.get_type::<TompcError>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("SolverError", py.get_type::<SolverError>())?;
    Ok(())
}
