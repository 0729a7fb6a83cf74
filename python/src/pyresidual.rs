//! A cost residual written in Python, for prototyping: `residual(x, u) -> r` (numpy in, numpy
//! out; `u` has length 0 at the terminal knot) and optionally `jacobian(x, u) -> ∂r/∂(x, u)`,
//! shape (dim, nx + nu); without one the Jacobian is taken by central differences, 2 (nx + nu)
//! calls of `residual` per knot and derivative evaluation. The solver calls back with the GIL
//! held (a problem with a Python term is solved without releasing it), and every call makes
//! two small numpy arrays: this residual allocates, unlike the built-in ones.
//!
//! An exception raised by the Python function, or an output of the wrong shape (a
//! `ValueError` naming the term), is kept in the problem's [`PyErrorSlot`]; the residual then
//! fails (a `ModelError`), and so does every later evaluation without calling Python again,
//! so the solve ends at once and the exception is raised in its place.

use crate::convert::shape_text;
use faer::MatMut;
use numpy::{AllowTypeChange, PyArray1, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::sync::{Arc, Mutex};
use tompc_core::{ModelError, Residual};
use tompc_robot::RobotData;

/// The first exception the Python terms of one problem raised, raised once the solve (or the
/// cost evaluation) has ended.
#[derive(Default)]
pub struct PyErrorSlot(Mutex<Option<PyErr>>);

impl PyErrorSlot {
    fn is_set(&self) -> bool {
        self.0.lock().map_or(true, |e| e.is_some())
    }

    fn keep(&self, e: PyErr) {
        if let Ok(mut slot) = self.0.lock() {
            slot.get_or_insert(e);
        }
    }

    /// The kept exception, if any (the slot is empty afterwards).
    pub fn take(&self) -> Option<PyErr> {
        self.0.lock().ok().and_then(|mut e| e.take())
    }
}

/// The Python functions of one term, shared by every knot it lives on.
pub struct PyFunctions {
    /// `residual(x, u) -> (dim,)`.
    pub residual: Py<PyAny>,
    /// `jacobian(x, u) -> (dim, nx + nu)`, or `None` for central differences.
    pub jacobian: Option<Py<PyAny>>,
}

/// Relative step of the central differences: h_j = 1e-6 · max(1, |z_j|), near the cube root
/// of the machine epsilon that balances truncation (h²) and rounding (ε/h).
const FD_STEP: f64 = 1e-6;

/// One knot's copy of a Python term (a handle on the shared functions).
pub struct PyResidual {
    name: String,
    dim: usize,
    functions: Arc<PyFunctions>,
    errors: Arc<PyErrorSlot>,
}

impl PyResidual {
    /// The term `name` of `dim` rows calling `functions`; exceptions go to `errors`.
    pub fn new(
        name: &str,
        dim: usize,
        functions: Arc<PyFunctions>,
        errors: Arc<PyErrorSlot>,
    ) -> Self {
        Self {
            name: name.to_string(),
            dim,
            functions,
            errors,
        }
    }

    /// Calls the functions once at (x, u) to check what they return (at `add_python_residual`).
    pub fn probe(&self, py: Python<'_>, x: &[f64], u: &[f64]) -> PyResult<()> {
        let mut r = vec![0.0; self.dim];
        self.call(
            py,
            &self.functions.residual,
            "residual",
            (x, u),
            &[self.dim],
            &mut r,
        )?;
        if let Some(f) = &self.functions.jacobian {
            let n = x.len() + u.len();
            let mut j = vec![0.0; self.dim * n];
            self.call(py, f, "jacobian", (x, u), &[self.dim, n], &mut j)?;
        }
        Ok(())
    }

    /// What the solver sees once the term has failed (the Python exception is raised later).
    fn failed(&self) -> ModelError {
        ModelError::Invalid {
            what: format!("Python cost '{}'", self.name),
            why: "its function raised (the exception is raised when the solve returns)".into(),
        }
    }

    /// `err` kept for Python, the solver told.
    fn fail(&self, err: PyErr) -> ModelError {
        self.errors.keep(err);
        self.failed()
    }

    /// Calls `f(x, u)` and copies its output, which must have `shape`, into `out` (row-major).
    fn call(
        &self,
        py: Python<'_>,
        f: &Py<PyAny>,
        what: &str,
        (x, u): (&[f64], &[f64]),
        shape: &[usize],
        out: &mut [f64],
    ) -> PyResult<()> {
        let value = f
            .bind(py)
            .call1((PyArray1::from_slice(py, x), PyArray1::from_slice(py, u)))?;
        let array: PyArrayLikeDyn<'_, f64, AllowTypeChange> = value.extract().map_err(|_| {
            PyValueError::new_err(format!(
                "cost '{}': {what} must return an array of floats, got {}",
                self.name,
                value
                    .get_type()
                    .name()
                    .map_or("?".into(), |n| n.to_string())
            ))
        })?;
        // a (dim,) residual may also come as (dim, 1) or (1, dim): only the count must fit
        let fits = if shape.len() == 1 {
            array.len() == shape[0] && array.shape().iter().filter(|&&n| n != 1).count() <= 1
        } else {
            array.shape() == shape
        };
        if !fits {
            return Err(PyValueError::new_err(format!(
                "cost '{}': {what} returned shape {}, expected {}",
                self.name,
                shape_text(array.shape()),
                shape_text(shape)
            )));
        }
        for (o, v) in out.iter_mut().zip(array.as_array().iter()) {
            *o = *v;
        }
        Ok(())
    }

    fn check_finite(&self, what: &str, v: &[f64]) -> Result<(), ModelError> {
        if v.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(ModelError::NonFinite(format!(
                "the {what} of Python cost '{}'",
                self.name
            )))
        }
    }
}

impl Residual<RobotData> for PyResidual {
    fn dim(&self) -> usize {
        self.dim
    }

    fn calc(&self, _: &RobotData, x: &[f64], u: &[f64], r: &mut [f64]) -> Result<(), ModelError> {
        if self.errors.is_set() {
            return Err(self.failed());
        }
        Python::attach(|py| {
            self.call(
                py,
                &self.functions.residual,
                "residual",
                (x, u),
                &[self.dim],
                r,
            )
        })
        .map_err(|e| self.fail(e))?;
        self.check_finite("residual", r)
    }

    fn calc_diff(
        &self,
        _: &RobotData,
        x: &[f64],
        u: &[f64],
        mut rx: MatMut<'_, f64>,
        mut ru: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        if self.errors.is_set() {
            return Err(self.failed());
        }
        let (nx, nu, dim) = (x.len(), u.len(), self.dim);
        let mut jac = vec![0.0; dim * (nx + nu)];
        Python::attach(|py| match &self.functions.jacobian {
            Some(f) => self.call(py, f, "jacobian", (x, u), &[dim, nx + nu], &mut jac),
            None => self.central_differences(py, x, u, &mut jac),
        })
        .map_err(|e| self.fail(e))?;
        self.check_finite("jacobian", &jac)?;
        for i in 0..dim {
            let row = &jac[i * (nx + nu)..(i + 1) * (nx + nu)];
            for j in 0..nx {
                rx[(i, j)] = row[j];
            }
            for j in 0..nu {
                ru[(i, j)] = row[nx + j];
            }
        }
        Ok(())
    }
}

impl PyResidual {
    /// ∂r/∂(x, u) by central differences into `jac` (dim × (nx + nu), row-major).
    fn central_differences(
        &self,
        py: Python<'_>,
        x: &[f64],
        u: &[f64],
        jac: &mut [f64],
    ) -> PyResult<()> {
        let (nx, n) = (x.len(), x.len() + u.len());
        let mut z: Vec<f64> = x.iter().chain(u).copied().collect();
        let (mut plus, mut minus) = (vec![0.0; self.dim], vec![0.0; self.dim]);
        let f = &self.functions.residual;
        let residual_at = |z: &[f64], out: &mut [f64]| {
            self.call(py, f, "residual", (&z[..nx], &z[nx..]), &[self.dim], out)
        };
        for j in 0..n {
            let zj = z[j];
            let h = FD_STEP * zj.abs().max(1.0);
            let (up, down) = (zj + h, zj - h);
            z[j] = up;
            residual_at(&z, &mut plus)?;
            z[j] = down;
            residual_at(&z, &mut minus)?;
            z[j] = zj;
            // the step actually taken (zj ± h rounds), not 2h
            let width = up - down;
            for i in 0..self.dim {
                jac[i * n + j] = (plus[i] - minus[i]) / width;
            }
        }
        Ok(())
    }
}
