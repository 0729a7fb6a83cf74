//! `tompc.Obstacle`: the shapes `Model.distances` measures against.

use crate::convert::{rotation_in, se3_out, vector_n};
use crate::errors::input_msg;
use numpy::PyArray2;
use pyo3::prelude::*;
use tompc_multibody as mb;
use tompc_multibody::{Se3, Shape};

/// An obstacle for `Model.distances`: a sphere, box, capsule or cylinder at a world pose.
/// Capsules and cylinders lie along their local z axis.
#[pyclass(module = "tompc", name = "Obstacle", frozen)]
pub struct PyObstacle {
    pub obstacle: mb::Obstacle,
}

fn obstacle(
    name: &str,
    shape: Shape,
    position: &Bound<'_, PyAny>,
    rotation: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyObstacle> {
    shape
        .check()
        .map_err(|why| input_msg(format!("obstacle '{name}': {why}")))?;
    let p = vector_n(position, "position", 3)?;
    let r = match rotation {
        Some(r) => rotation_in(r, "rotation")?,
        None => nalgebra::Matrix3::identity(),
    };
    Ok(PyObstacle {
        obstacle: mb::Obstacle {
            name: name.to_string(),
            shape,
            pose: Se3::new(r, nalgebra::Vector3::from_column_slice(p.slice())),
        },
    })
}

#[pymethods]
impl PyObstacle {
    /// A ball of `radius` (m) centred at `position` (world).
    #[staticmethod]
    #[pyo3(signature = (radius, position, name = "sphere"))]
    fn sphere(radius: f64, position: &Bound<'_, PyAny>, name: &str) -> PyResult<Self> {
        obstacle(name, Shape::Sphere { radius }, position, None)
    }

    /// A box with `half_extents` (m) at `position`, rotated by `rotation` (3×3, default I).
    #[staticmethod]
    #[pyo3(signature = (half_extents, position, rotation = None, name = "box"))]
    fn r#box(
        half_extents: &Bound<'_, PyAny>,
        position: &Bound<'_, PyAny>,
        rotation: Option<&Bound<'_, PyAny>>,
        name: &str,
    ) -> PyResult<Self> {
        let h = vector_n(half_extents, "half_extents", 3)?;
        let shape = Shape::Box {
            half_extents: nalgebra::Vector3::from_column_slice(h.slice()),
        };
        obstacle(name, shape, position, rotation)
    }

    /// A capsule: the segment ±`half_length` along the local z swept by a ball of `radius`.
    #[staticmethod]
    #[pyo3(signature = (radius, half_length, position, rotation = None, name = "capsule"))]
    fn capsule(
        radius: f64,
        half_length: f64,
        position: &Bound<'_, PyAny>,
        rotation: Option<&Bound<'_, PyAny>>,
        name: &str,
    ) -> PyResult<Self> {
        let shape = Shape::Capsule {
            radius,
            half_length,
        };
        obstacle(name, shape, position, rotation)
    }

    /// A solid cylinder of `radius`, ±`half_length` along the local z.
    #[staticmethod]
    #[pyo3(signature = (radius, half_length, position, rotation = None, name = "cylinder"))]
    fn cylinder(
        radius: f64,
        half_length: f64,
        position: &Bound<'_, PyAny>,
        rotation: Option<&Bound<'_, PyAny>>,
        name: &str,
    ) -> PyResult<Self> {
        let shape = Shape::Cylinder {
            radius,
            half_length,
        };
        obstacle(name, shape, position, rotation)
    }

    /// The obstacle's name.
    #[getter]
    fn name(&self) -> String {
        self.obstacle.name.clone()
    }

    /// World pose (4×4).
    #[getter]
    fn pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        se3_out(py, &self.obstacle.pose)
    }

    fn __repr__(&self) -> String {
        format!(
            "Obstacle('{}', {}, position={})",
            self.obstacle.name,
            self.obstacle.shape,
            crate::convert::list_text(self.obstacle.pose.t.as_slice())
        )
    }
}
