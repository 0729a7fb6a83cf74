//! `tompc.Model` and `tompc.Obstacle`: a multibody model with its workspace and the kernels of
//! `tompc_multibody` (FK, frame placements and Jacobians, RNEA, NLE, gravity, CRBA, ABA, M⁻¹,
//! RNEA/ABA derivatives, collision distances with their Jacobians). Every kernel takes numpy
//! inputs and returns new numpy arrays; the Rust `Data` is kept inside the object and reused,
//! so a call allocates only its outputs.

use crate::convert::{mat_out, se3_out, se3_stack_out, vec_out, vector, vector_n};
use crate::errors::{input, input_msg};
use crate::obstacle::PyObstacle;
use numpy::{PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Arc;
use tompc_multibody as mb;
use tompc_multibody::{Data, FrameWrench, ReferenceFrame};

/// A fixed-base rigid-body model (from URDF) and its workspace.
///
/// Spatial vectors and Jacobian rows are ordered (linear, angular), as in Pinocchio; gravity
/// is (0, 0, -9.81). Methods that take ``q`` run the kinematics themselves.
#[pyclass(module = "tompc", name = "Model")]
pub struct PyModel {
    pub model: Arc<mb::Model>,
    data: Data,
    jacobian: nalgebra::DMatrix<f64>,
}

impl PyModel {
    /// Wraps a built model.
    pub fn wrap(model: Arc<mb::Model>) -> Self {
        let data = model.create_data();
        let jacobian = nalgebra::DMatrix::zeros(6, model.nv());
        Self {
            model,
            data,
            jacobian,
        }
    }

    fn frame(&self, frame: &Bound<'_, PyAny>) -> PyResult<usize> {
        frame_index(&self.model, frame)
    }
}

/// A frame given by index or name.
pub fn frame_index(model: &mb::Model, frame: &Bound<'_, PyAny>) -> PyResult<usize> {
    if let Ok(i) = frame.extract::<usize>() {
        if i < model.frames().len() {
            return Ok(i);
        }
        return Err(input_msg(format!(
            "frame index {i} out of range (the model has {} frames)",
            model.frames().len()
        )));
    }
    let name: String = frame
        .extract()
        .map_err(|_| input_msg("frame must be a frame name (str) or index (int)"))?;
    model
        .frame_id(&name)
        .ok_or_else(|| input_msg(format!("no frame named '{name}' (see Model.frame_names)")))
}

fn reference_frame(name: &str) -> PyResult<ReferenceFrame> {
    match name {
        "world" => Ok(ReferenceFrame::World),
        "local" => Ok(ReferenceFrame::Local),
        "local_world_aligned" => Ok(ReferenceFrame::LocalWorldAligned),
        other => Err(input_msg(format!(
            "reference must be 'world', 'local' or 'local_world_aligned', got '{other}'"
        ))),
    }
}

/// External wrenches: a sequence of `(frame, wrench[6], reference)` tuples (`reference`
/// optional, default 'local_world_aligned').
fn wrenches(model: &mb::Model, fext: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<FrameWrench>> {
    let Some(fext) = fext else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for item in fext
        .try_iter()
        .map_err(|_| input_msg("fext must be a sequence of (frame, wrench, reference) tuples"))?
    {
        let item = item?;
        let n = item.len().unwrap_or(0);
        if !(n == 2 || n == 3) {
            return Err(input_msg(
                "each fext entry must be (frame, wrench[6]) or (frame, wrench[6], reference)",
            ));
        }
        let frame = frame_index(model, &item.get_item(0)?)?;
        let w = vector_n(&item.get_item(1)?, "fext wrench", 6)?;
        let reference = if n == 3 {
            reference_frame(
                &item
                    .get_item(2)?
                    .extract::<String>()
                    .map_err(|_| input_msg("the fext reference must be a string"))?,
            )?
        } else {
            ReferenceFrame::LocalWorldAligned
        };
        out.push(FrameWrench {
            frame,
            wrench: mb::Vec6::from_column_slice(w.slice()),
            reference,
        });
    }
    Ok(out)
}

#[pymethods]
impl PyModel {
    /// Loads a URDF file (fixed joints merged; inertias checked).
    #[staticmethod]
    fn from_urdf(path: PathBuf) -> PyResult<Self> {
        Ok(Self::wrap(Arc::new(
            mb::Model::from_urdf_file(&path).map_err(input)?,
        )))
    }

    /// Builds a model from URDF text.
    #[staticmethod]
    fn from_urdf_string(urdf: &str) -> PyResult<Self> {
        Ok(Self::wrap(Arc::new(
            mb::Model::from_urdf_str(urdf).map_err(input)?,
        )))
    }

    /// The repository's Franka Panda (7 arm joints, fingers locked), compiled into the module.
    #[staticmethod]
    fn panda() -> PyResult<Self> {
        let m = tompc_problems::panda::panda_model_from_str(tompc_problems::panda::PANDA_URDF)
            .map_err(input)?;
        Ok(Self::wrap(Arc::new(m)))
    }

    /// Number of configuration coordinates.
    #[getter]
    fn nq(&self) -> usize {
        self.model.nq()
    }

    /// Number of velocity coordinates (= nq: fixed base, one DoF per joint).
    #[getter]
    fn nv(&self) -> usize {
        self.model.nv()
    }

    /// The robot's name.
    #[getter]
    fn name(&self) -> String {
        self.model.name().to_string()
    }

    /// Joint names, in the order of q, v and tau.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model.joints().iter().map(|j| j.name.clone()).collect()
    }

    /// Frame names (links, joints, extra frames), in index order.
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.model.frames().iter().map(|f| f.name.clone()).collect()
    }

    /// Collision geometry names, in the order of the rows of `distances`.
    #[getter]
    fn geometry_names(&self) -> Vec<String> {
        self.model
            .geometries()
            .iter()
            .map(|g| g.name.clone())
            .collect()
    }

    /// Lower joint position limits (rad or m).
    #[getter]
    fn lower_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.model.lower_limits())
    }

    /// Upper joint position limits.
    #[getter]
    fn upper_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.model.upper_limits())
    }

    /// Joint velocity limits.
    #[getter]
    fn velocity_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.model.velocity_limits())
    }

    /// Joint effort (torque) limits.
    #[getter]
    fn effort_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.model.effort_limits())
    }

    /// Gravity in the world frame (m/s²).
    #[getter]
    fn gravity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.model.gravity().as_slice())
    }

    /// Total mass of the moving bodies (kg).
    #[getter]
    fn total_mass(&self) -> f64 {
        self.model.total_mass()
    }

    /// Index of the frame `name`.
    fn frame_id(&self, name: &str) -> PyResult<usize> {
        self.model
            .frame_id(name)
            .ok_or_else(|| input_msg(format!("no frame named '{name}' (see Model.frame_names)")))
    }

    /// A readable summary of the model (joints, frames, geometries, warnings).
    fn summary(&self) -> String {
        self.model.summary()
    }

    /// World placement (4×4 homogeneous transform) of `frame` (name or index) at `q`.
    fn frame_placement<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        frame: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = self.frame(frame)?;
        mb::forward_kinematics(&self.model, &mut self.data, vector(q, "q")?.slice())
            .map_err(input)?;
        let x = mb::frame_placement(&self.model, &self.data, f).map_err(input)?;
        Ok(se3_out(py, &x))
    }

    /// World placements of every frame at `q`, shape (nframes, 4, 4), in `frame_names` order.
    fn frame_placements<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        mb::forward_kinematics(&self.model, &mut self.data, vector(q, "q")?.slice())
            .map_err(input)?;
        mb::update_frame_placements(&self.model, &mut self.data);
        Ok(se3_stack_out(py, &self.data.omf))
    }

    /// Jacobian (6×nv, rows linear then angular) of `frame` at `q`, in `reference`:
    /// 'local_world_aligned' (default: at the frame origin, world axes), 'local' or 'world'.
    #[pyo3(signature = (q, frame, reference = "local_world_aligned"))]
    fn frame_jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        frame: &Bound<'py, PyAny>,
        reference: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = self.frame(frame)?;
        let rf = reference_frame(reference)?;
        mb::compute_frame_jacobian(
            &self.model,
            &mut self.data,
            vector(q, "q")?.slice(),
            f,
            rf,
            &mut self.jacobian,
        )
        .map_err(input)?;
        Ok(mat_out(py, &self.jacobian))
    }

    /// Inverse dynamics (RNEA): τ = M(q) a + C(q, v) v + g(q) − Σ Jᵀ F for external wrenches
    /// `fext` = [(frame, wrench[6], reference), ...] applied by the environment on the robot.
    #[pyo3(signature = (q, v, a, fext = None))]
    fn rnea<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        a: &Bound<'py, PyAny>,
        fext: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, vv, a) = (vector(q, "q")?, vector(v, "v")?, vector(a, "a")?);
        let w = wrenches(&self.model, fext)?;
        let tau = mb::rnea(
            &self.model,
            &mut self.data,
            q.slice(),
            vv.slice(),
            a.slice(),
            &w,
        )
        .map_err(input)?;
        Ok(vec_out(py, tau.as_slice()))
    }

    /// Nonlinear effects C(q, v) v + g(q).
    fn nonlinear_effects<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, vv) = (vector(q, "q")?, vector(v, "v")?);
        let r = mb::nonlinear_effects(&self.model, &mut self.data, q.slice(), vv.slice())
            .map_err(input)?;
        Ok(vec_out(py, r.as_slice()))
    }

    /// Generalised gravity g(q).
    fn generalized_gravity<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let r = mb::generalized_gravity(&self.model, &mut self.data, vector(q, "q")?.slice())
            .map_err(input)?;
        Ok(vec_out(py, r.as_slice()))
    }

    /// Joint-space mass matrix M(q) (CRBA, both triangles, armature included).
    fn crba<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let r = mb::crba(&self.model, &mut self.data, vector(q, "q")?.slice()).map_err(input)?;
        Ok(mat_out(py, r))
    }

    /// Forward dynamics (ABA): q̈ = M⁻¹(τ + Σ Jᵀ F − C v − g).
    #[pyo3(signature = (q, v, tau, fext = None))]
    fn aba<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        fext: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, vv, tau) = (vector(q, "q")?, vector(v, "v")?, vector(tau, "tau")?);
        let w = wrenches(&self.model, fext)?;
        let r = mb::aba(
            &self.model,
            &mut self.data,
            q.slice(),
            vv.slice(),
            tau.slice(),
            &w,
        )
        .map_err(input)?;
        Ok(vec_out(py, r.as_slice()))
    }

    /// Inverse of the mass matrix M(q)⁻¹.
    fn compute_minverse<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let r = mb::compute_minverse(&self.model, &mut self.data, vector(q, "q")?.slice())
            .map_err(input)?;
        Ok(mat_out(py, r))
    }

    /// Derivatives of RNEA: (∂τ/∂q, ∂τ/∂v), each nv×nv (∂τ/∂a is `crba(q)`).
    #[pyo3(signature = (q, v, a, fext = None))]
    #[allow(clippy::type_complexity)]
    fn rnea_derivatives<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        a: &Bound<'py, PyAny>,
        fext: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
        let (q, vv, a) = (vector(q, "q")?, vector(v, "v")?, vector(a, "a")?);
        let w = wrenches(&self.model, fext)?;
        mb::rnea_derivatives(
            &self.model,
            &mut self.data,
            q.slice(),
            vv.slice(),
            a.slice(),
            &w,
        )
        .map_err(input)?;
        Ok((
            mat_out(py, &self.data.drnea_dq),
            mat_out(py, &self.data.drnea_dv),
        ))
    }

    /// Derivatives of ABA: (∂q̈/∂q, ∂q̈/∂v, ∂q̈/∂τ = M⁻¹), each nv×nv; wrenches held constant in
    /// their frames.
    #[pyo3(signature = (q, v, tau, fext = None))]
    #[allow(clippy::type_complexity)]
    fn aba_derivatives<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        fext: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
    )> {
        let (q, vv, tau) = (vector(q, "q")?, vector(v, "v")?, vector(tau, "tau")?);
        let w = wrenches(&self.model, fext)?;
        mb::aba_derivatives(
            &self.model,
            &mut self.data,
            q.slice(),
            vv.slice(),
            tau.slice(),
            &w,
        )
        .map_err(input)?;
        Ok((
            mat_out(py, &self.data.ddq_dq),
            mat_out(py, &self.data.ddq_dv),
            mat_out(py, &self.data.minv),
        ))
    }

    /// Kinetic energy ½ vᵀ M(q) v.
    fn kinetic_energy(&mut self, q: &Bound<'_, PyAny>, v: &Bound<'_, PyAny>) -> PyResult<f64> {
        let (q, vv) = (vector(q, "q")?, vector(v, "v")?);
        mb::kinetic_energy(&self.model, &mut self.data, q.slice(), vv.slice()).map_err(input)
    }

    /// Potential energy of the moving bodies (zero at the world origin).
    fn potential_energy(&mut self, q: &Bound<'_, PyAny>) -> PyResult<f64> {
        mb::potential_energy(&self.model, &mut self.data, vector(q, "q")?.slice()).map_err(input)
    }

    /// Signed distances between the model's collision geometries and `obstacles` (every
    /// geometry against every obstacle, obstacle by obstacle), plus, with `self_collision`,
    /// the pairs of non-adjacent bodies. Returns a dict: ``distance`` (npairs,), ``jacobian``
    /// (npairs × nv, ∂d/∂q), ``point_a`` / ``point_b`` (npairs × 3, witness points on the robot
    /// geometry and on the other member), ``normal`` (npairs × 3, from B to A) and ``pairs``
    /// (list of (geometry name, other name)).
    #[pyo3(signature = (q, obstacles, self_collision = false))]
    fn distances<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        obstacles: Vec<PyRef<'py, PyObstacle>>,
        self_collision: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let model = &self.model;
        let mut set = mb::CollisionSet::new(model);
        for o in &obstacles {
            set.add_obstacle(o.obstacle.clone()).map_err(input)?;
        }
        if self_collision {
            set.add_self_collision_pairs(model, &[]);
        }
        mb::forward_kinematics(model, &mut self.data, vector(q, "q")?.slice()).map_err(input)?;
        mb::compute_distances(model, &self.data, &mut set).map_err(input)?;
        let rs = &set.results;
        let pts = |f: &dyn Fn(&mb::DistanceResult) -> [f64; 3]| -> Vec<Vec<f64>> {
            rs.iter().map(|r| f(r).to_vec()).collect()
        };
        let geoms = model.geometries();
        let names: Vec<(String, String)> = set
            .pairs
            .iter()
            .map(|p| {
                let other = match p.target {
                    mb::PairTarget::Obstacle(o) => set.obstacles[o].name.clone(),
                    mb::PairTarget::Geometry(g) => geoms[g].name.clone(),
                };
                (geoms[p.geometry].name.clone(), other)
            })
            .collect();
        let d = PyDict::new(py);
        let dist: Vec<f64> = rs.iter().map(|r| r.distance).collect();
        d.set_item("distance", vec_out(py, &dist))?;
        d.set_item("jacobian", mat_out(py, &set.jacobian))?;
        d.set_item(
            "point_a",
            crate::convert::rows_out(py, &pts(&|r| r.point_a.into()), 3),
        )?;
        d.set_item(
            "point_b",
            crate::convert::rows_out(py, &pts(&|r| r.point_b.into()), 3),
        )?;
        d.set_item(
            "normal",
            crate::convert::rows_out(py, &pts(&|r| r.normal.into()), 3),
        )?;
        d.set_item("pairs", names)?;
        Ok(d)
    }

    /// Times `n` RNEA calls inside Rust (no Python in the loop): mean seconds per call. The
    /// reference of `python/bench_overhead.py` for the binding's own overhead.
    fn _rust_rnea_seconds(
        &mut self,
        q: &Bound<'_, PyAny>,
        v: &Bound<'_, PyAny>,
        a: &Bound<'_, PyAny>,
        n: usize,
    ) -> PyResult<f64> {
        let (q, vv, a) = (vector(q, "q")?, vector(v, "v")?, vector(a, "a")?);
        let (q, vv, a) = (q.slice().to_vec(), vv.slice().to_vec(), a.slice().to_vec());
        let start = std::time::Instant::now();
        for _ in 0..n.max(1) {
            let tau = mb::rnea(&self.model, &mut self.data, &q, &vv, &a, &[]).map_err(input)?;
            std::hint::black_box(tau);
        }
        Ok(start.elapsed().as_secs_f64() / n.max(1) as f64)
    }

    fn __repr__(&self) -> String {
        format!(
            "Model('{}', nq={}, frames={}, geometries={})",
            self.model.name(),
            self.model.nq(),
            self.model.frames().len(),
            self.model.geometries().len()
        )
    }
}
