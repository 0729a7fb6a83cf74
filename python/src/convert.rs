//! numpy in and out. Inputs are read through `PyArrayLike` with type change allowed: a
//! contiguous float64 array is borrowed without a copy, anything else array-like (a list, an
//! int array, a strided view) is converted once. Every malformed input is a `tompc.InputError`
//! naming the argument (never a panic, never a bare `TypeError`). Outputs are new arrays: the
//! Rust workspaces they come from are overwritten by the next call.

use crate::errors::input_msg;
use nalgebra::DMatrix;
use numpy::ndarray::{Array2, Array3};
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayLikeDyn,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use tompc_multibody::Se3;

/// A float64 argument of any shape, borrowed when contiguous, copied (row-major) otherwise.
pub struct Floats<'py> {
    array: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    copy: Option<Vec<f64>>,
}

impl Floats<'_> {
    /// The values in row-major order.
    pub fn slice(&self) -> &[f64] {
        match &self.copy {
            Some(v) => v,
            None => self.array.as_slice().unwrap_or(&[]),
        }
    }

    /// The shape.
    pub fn shape(&self) -> Vec<usize> {
        self.array.shape().to_vec()
    }
}

/// Reads `obj` as float64 values; `name` is the argument's name for the error message.
pub fn floats<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Floats<'py>> {
    let array: PyArrayLikeDyn<'py, f64, AllowTypeChange> = obj.extract().map_err(|e| {
        input_msg(format!(
            "{name} must be an array of floats, got {}: {e}",
            type_name(obj)
        ))
    })?;
    let copy = match array.as_slice() {
        Ok(_) => None,
        Err(_) => Some(array.as_array().iter().copied().collect()),
    };
    Ok(Floats { array, copy })
}

/// Reads `obj` as a 1-D float64 array (a list of numbers or a 1-D array). Its length is checked
/// by the Rust call it feeds, which names the expected length.
pub fn vector<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Floats<'py>> {
    let f = floats(obj, name)?;
    if f.shape().len() != 1 {
        return Err(input_msg(format!(
            "{name} must be a 1-D array, got shape {}",
            shape_text(&f.shape())
        )));
    }
    Ok(f)
}

/// Reads `obj` as a 1-D float64 array of exactly `n` finite values.
pub fn vector_n<'py>(obj: &Bound<'py, PyAny>, name: &str, n: usize) -> PyResult<Floats<'py>> {
    let f = vector(obj, name)?;
    let s = f.slice();
    if s.len() != n {
        let e = tompc_core::DimensionError::new(name.to_owned(), n, s.len());
        return Err(input_msg(e.to_string()));
    }
    if let Some(i) = s.iter().position(|x| !x.is_finite()) {
        return Err(input_msg(format!("{name}[{i}] is not finite ({})", s[i])));
    }
    Ok(f)
}

/// Reads `obj` as a `rows × cols` matrix of finite values (row-major copy).
pub fn matrix(obj: &Bound<'_, PyAny>, name: &str, rows: usize, cols: usize) -> PyResult<Vec<f64>> {
    let f = floats(obj, name)?;
    if f.shape() != [rows, cols] {
        return Err(input_msg(format!(
            "{name} must have shape ({rows}, {cols}), got {}",
            shape_text(&f.shape())
        )));
    }
    let s = f.slice();
    if let Some(i) = s.iter().position(|x| !x.is_finite()) {
        return Err(input_msg(format!(
            "{name}[{}, {}] is not finite ({})",
            i / cols,
            i % cols,
            s[i]
        )));
    }
    Ok(s.to_vec())
}

/// Reads a homogeneous transform (4×4, last row 0 0 0 1, orthonormal rotation to 1e-6).
pub fn se3_in(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Se3> {
    let m = matrix(obj, name, 4, 4)?;
    let r = nalgebra::Matrix3::from_fn(|i, j| m[4 * i + j]);
    let t = nalgebra::Vector3::new(m[3], m[7], m[11]);
    let bottom = [m[12], m[13], m[14], m[15]];
    if bottom != [0.0, 0.0, 0.0, 1.0] {
        return Err(input_msg(format!(
            "{name}: the last row of a transform must be [0, 0, 0, 1], got {}",
            list_text(&bottom)
        )));
    }
    check_rotation(&r, name)?;
    Ok(Se3::new(r, t))
}

/// A 3×3 rotation argument (orthonormal with determinant 1, to 1e-6).
pub fn rotation_in(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<nalgebra::Matrix3<f64>> {
    let m = matrix(obj, name, 3, 3)?;
    let r = nalgebra::Matrix3::from_fn(|i, j| m[3 * i + j]);
    check_rotation(&r, name)?;
    Ok(r)
}

fn check_rotation(r: &nalgebra::Matrix3<f64>, name: &str) -> PyResult<()> {
    let err = (r.transpose() * r - nalgebra::Matrix3::identity())
        .abs()
        .max();
    if err > 1e-6 || (r.determinant() - 1.0).abs() > 1e-6 {
        return Err(input_msg(format!(
            "{name}: the rotation is not orthonormal with determinant 1 (‖RᵀR − I‖ = {err:.1e})"
        )));
    }
    Ok(())
}

/// A 1-D output array.
pub fn vec_out<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A 2-D output array (C order) from a column-major nalgebra matrix.
pub fn mat_out<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn(m.shape(), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// A 2-D output array from rows of equal length (`cols` entries each).
pub fn rows_out<'py>(py: Python<'py>, rows: &[Vec<f64>], cols: usize) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((rows.len(), cols), |(i, j)| {
        rows[i].get(j).copied().unwrap_or(f64::NAN)
    })
    .into_pyarray(py)
}

/// A 4×4 homogeneous transform.
pub fn se3_out<'py>(py: Python<'py>, x: &Se3) -> Bound<'py, PyArray2<f64>> {
    se3_array(std::slice::from_ref(x))
        .index_axis_move(numpy::ndarray::Axis(0), 0)
        .into_pyarray(py)
}

/// A stack of 4×4 transforms, shape (n, 4, 4).
pub fn se3_stack_out<'py>(py: Python<'py>, xs: &[Se3]) -> Bound<'py, PyArray3<f64>> {
    se3_array(xs).into_pyarray(py)
}

fn se3_array(xs: &[Se3]) -> Array3<f64> {
    Array3::from_shape_fn((xs.len(), 4, 4), |(k, i, j)| {
        let x = &xs[k];
        match (i, j) {
            (3, 3) => 1.0,
            (3, _) => 0.0,
            (_, 3) => x.t[i],
            _ => x.r[(i, j)],
        }
    })
}

/// `[a, b, c]` with each number about as Python prints a float (`1.0`, `0.25`, `1e-300`, `nan`).
pub fn list_text(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|&x| float_text(x)).collect();
    format!("[{}]", items.join(", "))
}

fn float_text(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.into()
    } else if x != 0.0 && !(1e-4..1e16).contains(&x.abs()) {
        format!("{x:e}")
    } else if x.fract() == 0.0 {
        format!("{x:.1}")
    } else {
        x.to_string()
    }
}

/// A shape as Python prints it: `(3,)`, `(2, 4)`.
pub fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "an object".into())
}
