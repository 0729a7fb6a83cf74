//! `tompc` for Python: the native module `tompc._tompc`, re-exported by `tompc/__init__.py`.
//! One file per bound area, each a thin layer over the Rust crates: `model` (multibody models
//! and kernels), `solve` (the reach problem with iLQR/DDP/FDDP/ADMM from a TOML config),
//! `problem` (a problem built term by term and kept between solves), `pyresidual` (cost
//! residuals written in Python), `mpc_controller` (the MPC runtime over such a problem),
//! `controller` (the ToMPC controller and scenarios), `sweep` (sweeps, for `tompc.sweep`),
//! `errors` (the exception classes),
//! `convert` (numpy in and out) and `json` (reports as dicts).

mod controller;
mod convert;
mod errors;
mod json;
mod model;
mod mpc_controller;
mod observer;
mod obstacle;
mod problem;
mod pyresidual;
mod replay;
mod solve;
mod sweep;

use pyo3::prelude::*;

#[pymodule]
fn _tompc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<obstacle::PyObstacle>()?;
    m.add_class::<solve::PySolverConfig>()?;
    m.add_class::<solve::PyReachProblem>()?;
    m.add_class::<solve::PySolveResult>()?;
    m.add_class::<problem::PyProblem>()?;
    m.add_class::<controller::PyController>()?;
    m.add_class::<mpc_controller::PyMpcController>()?;
    m.add_function(wrap_pyfunction!(controller::list_scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(controller::run_scenario, m)?)?;
    sweep::register(m)?;
    m.add_function(wrap_pyfunction!(replay::replay, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
