//! [`RobotDynamics`]: Euler-integrated rigid-body dynamics of a fixed-base multibody model
//! (paper (9)-(11)), with analytic derivatives and the knot's data collector.

mod data;
mod jacobians;
mod knot_terms;

pub use data::{FrameKinematics, GravityTerms, RobotData};

use crate::error::{input_error, RobotError};
use crate::interaction::{self, InteractionModel};
use faer::MatMut;
use nalgebra::DMatrix;
use std::sync::{Arc, Mutex, RwLock};
use tompc_core::error::check_len;
use tompc_core::{DimensionError, Dynamics, ModelError};
use tompc_multibody::{
    aba, aba_derivatives, forward_kinematics, rnea_derivatives, CollisionSet, Data, FrameWrench,
    Model, Se3,
};

/// Time discretisation of `q̈ = ABA(q, q̇, τ)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Paper (10): `q⁺ = q + Δt q̇`, `q̇⁺ = q̇ + Δt q̈`.
    ExplicitEuler,
    /// Crocoddyl's `IntegratedActionModelEuler`: `q̇⁺ = q̇ + Δt q̈`, `q⁺ = q + Δt q̇⁺`
    /// (`= q + Δt q̇ + Δt² q̈`).
    SemiImplicitEuler,
}

/// Discrete dynamics `x⁺ = f(x, u)` of a fixed-base robot: x = (q, q̇) ∈ R^{2 nv}, u = τ ∈ R^{nv},
/// `q̈ = ABA(q, q̇, τ [, J_cᵀ F])` integrated by an [`Integrator`] with step Δt.
///
/// Derivatives (`A_q = ∂q̈/∂q`, `A_v = ∂q̈/∂q̇`, `M⁻¹ = ∂q̈/∂τ` from the ABA derivatives):
/// explicit Euler `f_x = [I, ΔtI; ΔtA_q, I + ΔtA_v]`, `f_u = [0; ΔtM⁻¹]`; semi-implicit Euler
/// adds `Δt²[A_q, A_v]` and `Δt²M⁻¹` to the top block row.
///
/// The frames registered with [`RobotDynamics::track_frame`] get their placement computed in
/// `calc` and their local Jacobian in `calc_diff` (and both in `calc_terminal`), once per knot,
/// for the residuals to read.
#[derive(Debug, Clone)]
pub struct RobotDynamics {
    model: Arc<Model>,
    dt: f64,
    integrator: Integrator,
    frames: Vec<usize>,
    gravity_terms: bool,
    wrenches: Vec<FrameWrench>,
    interaction: Option<InteractionModel>,
    collision: Option<Arc<RwLock<CollisionSet>>>,
    /// ∂g/∂q frozen at one configuration (`freeze_gravity_derivative`): every knot's
    /// `calc_diff` copies it instead of running an RNEA-derivative pass.
    frozen_dg_dq: Arc<RwLock<Option<DMatrix<f64>>>>,
    /// Viscous joint damping D (empty: none): the joints are driven by τ − D q̇.
    damping: Vec<f64>,
    /// Multibody workspaces lent to the recursions of `calc`, `calc_diff` and `calc_terminal`,
    /// one per thread evaluating at once. Shared by all knots, so the recursions' buffers stay
    /// in cache: a workspace per knot cost 3-5 % per FDDP iteration of the Crocoddyl comparison
    /// in cache misses (bench/history/BENCHMARKS-history.md, "The house"). Every recursion overwrites what it reads,
    /// so which workspace a call gets does not matter.
    // Boxed: a `Data` is about 70 buffers' headers, so lending a box moves a pointer, not the
    // struct (measured: 1 % of an FDDP iteration).
    #[allow(clippy::vec_box)]
    workspaces: Arc<Mutex<Vec<Box<Data>>>>,
}

impl RobotDynamics {
    /// Dynamics of `model` with step `dt` (> 0, finite).
    pub fn new(model: Arc<Model>, dt: f64, integrator: Integrator) -> Result<Self, RobotError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(RobotError::Invalid {
                name: "dt",
                why: format!("must be positive and finite, got {dt}"),
            });
        }
        if model.nv() == 0 {
            return Err(RobotError::Invalid {
                name: "model",
                why: "has no movable joint".into(),
            });
        }
        Ok(Self {
            model,
            dt,
            integrator,
            frames: Vec::new(),
            gravity_terms: false,
            wrenches: Vec::new(),
            interaction: None,
            collision: None,
            frozen_dg_dq: Arc::new(RwLock::new(None)),
            damping: Vec::new(),
            workspaces: Arc::new(Mutex::new(Vec::new())),
        })
    }

    /// Adds viscous joint damping `D = diag(damping)` (one finite value ≥ 0 per joint): the
    /// joints are driven by `τ − D q̇`, so `∂q̈/∂q̇` gains `−M⁻¹ D`.
    pub fn with_joint_damping(mut self, damping: Vec<f64>) -> Result<Self, RobotError> {
        DimensionError::check(|| "joint_damping", self.nv(), damping.len())
            .map_err(ModelError::from)?;
        if let Some((i, d)) = damping
            .iter()
            .enumerate()
            .find(|(_, d)| !(d.is_finite() && **d >= 0.0))
        {
            return Err(RobotError::Invalid {
                name: "joint_damping",
                why: format!("entry {i} is {d}: each must be finite and ≥ 0"),
            });
        }
        self.damping = damping;
        Ok(self)
    }

    /// The buffer of the driving torque taken out of `data` (give it back after use), and
    /// whether it holds `u − D q̇` (with damping; otherwise drive with `u` itself).
    fn take_drive(&self, data: &mut RobotData, u: &[f64], v: &[f64]) -> (Vec<f64>, bool) {
        let mut drive = std::mem::take(&mut data.drive);
        let damped = !self.damping.is_empty() && drive.len() == u.len();
        if damped {
            for (((o, u), d), v) in drive.iter_mut().zip(u).zip(&self.damping).zip(v) {
                *o = u - d * v;
            }
        }
        (drive, damped)
    }

    /// `∂q̈/∂q̇ −= M⁻¹ D` in `mb` after the ABA derivatives (damping's share).
    fn add_damping_derivative(&self, mb: &mut Data) {
        let n = self.nv();
        for (j, d) in self.damping.iter().enumerate() {
            for i in 0..n {
                mb.ddq_dv[(i, j)] -= mb.minv[(i, j)] * d;
            }
        }
    }

    /// Freezes ∂g/∂q of the gravity terms at `q` (`None`: every knot computes its own again).
    /// An MPC call that freezes it at the measured state skips one RNEA-derivative pass per
    /// knot; ∂g/∂q enters only the Gauss-Newton model of the small `u − g(q)` term, never a
    /// cost value, so the line search and the dynamics stay exact.
    /// `workspace` is any multibody workspace of the model (its contents are overwritten).
    pub fn freeze_gravity_derivative(
        &self,
        workspace: &mut Data,
        q: Option<&[f64]>,
    ) -> Result<(), RobotError> {
        let value = match q {
            None => None,
            Some(q) => {
                let n = self.model.nv();
                let zeros = vec![0.0; n];
                rnea_derivatives(&self.model, workspace, q, &zeros, &zeros, &[])?;
                Some(workspace.drnea_dq.clone())
            }
        };
        match self.frozen_dg_dq.write() {
            Ok(mut slot) => *slot = value,
            Err(poisoned) => *poisoned.into_inner() = value,
        }
        Ok(())
    }

    /// Adds the state-dependent interaction force of paper (8) at its contact frame
    /// (`q̈ = M⁻¹(τ + J_cᵀ F(q, q̇) − C q̇ − g)`, paper (9)), with its derivatives in `f_x`.
    /// Exclusive with [`with_external_wrenches`](Self::with_external_wrenches).
    pub fn with_interaction(mut self, model: InteractionModel) -> Result<Self, RobotError> {
        model.validate(&self.model)?;
        if !self.wrenches.is_empty() {
            return Err(RobotError::Invalid {
                name: "interaction",
                why: "constant external wrenches and an interaction model are exclusive".into(),
            });
        }
        self.interaction = Some(model);
        Ok(self)
    }

    /// The interaction model, if any.
    pub fn interaction(&self) -> Option<&InteractionModel> {
        self.interaction.as_ref()
    }

    /// Evaluates the obstacle distances of `set` (made for this model) at every knot, for
    /// distance costs such as the FDDP-barrier baseline. Clones of the dynamics share the scene,
    /// so [`set_obstacle_pose`](Self::set_obstacle_pose) moves the obstacles for all knots.
    pub fn with_distances(mut self, set: CollisionSet) -> Self {
        self.collision = Some(Arc::new(RwLock::new(set)));
        self
    }

    /// Moves obstacle `k` of the distance scene (no effect without [`with_distances`](Self::with_distances)).
    pub fn set_obstacle_pose(&self, k: usize, pose: Se3) -> Result<(), RobotError> {
        let Some(scene) = &self.collision else {
            return Ok(());
        };
        let mut scene = scene.write().map_err(|_| RobotError::Invalid {
            name: "distance scene",
            why: "a thread panicked while holding it".into(),
        })?;
        scene.set_obstacle_pose(k, pose)?;
        Ok(())
    }

    /// Registers `frame` in the data collector (idempotent); returns its slot in
    /// [`RobotData::frames`].
    pub fn track_frame(&mut self, frame: usize) -> Result<usize, RobotError> {
        if frame >= self.model.frames().len() {
            return Err(RobotError::Invalid {
                name: "frame",
                why: format!(
                    "index {frame} out of range ({} frames)",
                    self.model.frames().len()
                ),
            });
        }
        if let Some(slot) = self.slot_of(frame) {
            return Ok(slot);
        }
        self.frames.push(frame);
        Ok(self.frames.len() - 1)
    }

    /// Also computes `g(q)` and `∂g/∂q` at every knot (for [`GravityCompensatedControlResidual`](crate::GravityCompensatedControlResidual)).
    pub fn with_gravity_terms(mut self, on: bool) -> Self {
        self.gravity_terms = on;
        self
    }

    /// Constant external wrenches applied by the environment on the robot (paper (9):
    /// `τ_ext = J_cᵀ F`), held constant in their frames by the derivatives.
    /// Ignored (left empty) if an interaction model is set.
    pub fn with_external_wrenches(mut self, wrenches: Vec<FrameWrench>) -> Self {
        if self.interaction.is_some() {
            return self;
        }
        self.wrenches = wrenches;
        self
    }

    /// Slot of a tracked frame in [`RobotData::frames`].
    pub fn slot_of(&self, frame: usize) -> Option<usize> {
        self.frames.iter().position(|&f| f == frame)
    }

    /// The tracked frames, in slot order.
    pub fn tracked_frames(&self) -> &[usize] {
        &self.frames
    }

    /// True if the gravity terms are computed.
    pub fn has_gravity_terms(&self) -> bool {
        self.gravity_terms
    }

    /// The multibody model.
    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    /// The time step Δt.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The integrator.
    pub fn integrator(&self) -> Integrator {
        self.integrator
    }

    fn nv(&self) -> usize {
        self.model.nv()
    }

    fn split<'a>(&self, x: &'a [f64]) -> Result<(&'a [f64], &'a [f64]), ModelError> {
        check_len("state x", 2 * self.nv(), x.len())?;
        Ok(x.split_at(self.nv()))
    }

    /// Runs `f` with a multibody workspace lent from the pool (made on first use: one per
    /// thread that evaluates knots at the same time), and returns it to the pool.
    fn with_multibody<R>(
        &self,
        data: &mut RobotData,
        f: impl FnOnce(&mut Data, &mut RobotData) -> Result<R, ModelError>,
    ) -> Result<R, ModelError> {
        let lent = match self.workspaces.lock() {
            Ok(mut pool) => pool.pop(),
            Err(poisoned) => poisoned.into_inner().pop(),
        };
        let mut mb = lent.unwrap_or_else(|| Box::new(self.model.create_data()));
        let result = f(&mut mb, data);
        match self.workspaces.lock() {
            Ok(mut pool) => pool.push(mb),
            Err(poisoned) => poisoned.into_inner().push(mb),
        }
        result
    }
}

impl Dynamics for RobotDynamics {
    type Data = RobotData;

    fn nx(&self) -> usize {
        2 * self.nv()
    }

    fn nu(&self) -> usize {
        self.nv()
    }

    fn create_data(&self) -> RobotData {
        RobotData::new(self)
    }

    fn calc(
        &self,
        data: &mut RobotData,
        x: &[f64],
        u: &[f64],
        x_next: &mut [f64],
    ) -> Result<(), ModelError> {
        let (q, v) = self.split(x)?;
        check_len("next state", x.len(), x_next.len())?;
        let (drive, damped) = self.take_drive(data, u, v);
        let tau: &[f64] = if damped { &drive } else { u };
        let result = self.with_multibody(data, |mb, data| {
            let contact = self.interaction_wrench(mb, data, q, v, false)?;
            let wrenches = match &contact {
                Some(w) => std::slice::from_ref(w),
                None => &self.wrenches,
            };
            aba(&self.model, mb, q, v, tau, wrenches).map_err(input_error)?;
            data.ddq.copy_from(&mb.ddq);
            self.update_placements(mb, data)?;
            self.update_distances(mb, data, false)?;
            self.update_gravity(mb, data, q, false)
        });
        data.drive = drive;
        if let Err(e) = result {
            data.evaluated_at.fill(f64::NAN);
            return Err(e);
        }
        data.evaluated_at.copy_from_slice(x);
        let (n, dt) = (self.nv(), self.dt);
        let a = data.ddq.as_slice();
        let (qn, vn) = x_next.split_at_mut(n);
        match self.integrator {
            Integrator::ExplicitEuler => {
                for i in 0..n {
                    qn[i] = q[i] + dt * v[i];
                    vn[i] = v[i] + dt * a[i];
                }
            }
            Integrator::SemiImplicitEuler => {
                let dt2 = dt * dt;
                for i in 0..n {
                    qn[i] = q[i] + (dt * v[i] + dt2 * a[i]);
                    vn[i] = v[i] + dt * a[i];
                }
            }
        }
        Ok(())
    }

    fn calc_diff(
        &self,
        data: &mut RobotData,
        x: &[f64],
        u: &[f64],
        fx: MatMut<'_, f64>,
        fu: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        let (q, v) = self.split(x)?;
        let (drive, damped) = self.take_drive(data, u, v);
        let tau: &[f64] = if damped { &drive } else { u };
        let reuse = data.evaluated_at.as_slice() == x;
        let result = self.with_multibody(data, |mb, data| {
            let contact = self.interaction_wrench(mb, data, q, v, true)?;
            let wrenches = match &contact {
                Some(w) => std::slice::from_ref(w),
                None => &self.wrenches,
            };
            aba_derivatives(&self.model, mb, q, v, tau, wrenches).map_err(input_error)?;
            if damped {
                self.add_damping_derivative(mb);
            }
            if let Some(terms) = data.interaction.as_mut() {
                interaction::add_force_derivatives(mb, terms);
            }
            self.fill_jacobians(mb, fx, fu);
            data.ddq.copy_from(&mb.ddq);
            self.update_placements(mb, data)?;
            self.update_jacobians(mb, data)?;
            self.update_distances(mb, data, reuse)?;
            self.update_gravity(mb, data, q, true)
        });
        data.drive = drive;
        result
    }

    fn calc_terminal(&self, data: &mut RobotData, x: &[f64]) -> Result<(), ModelError> {
        let (q, v) = self.split(x)?;
        self.with_multibody(data, |mb, data| {
            forward_kinematics(&self.model, mb, q).map_err(input_error)?;
            if let (Some(im), Some(terms)) = (&self.interaction, data.interaction.as_mut()) {
                interaction::evaluate(&self.model, mb, im, v, terms, true)?;
            }
            self.update_placements(mb, data)?;
            self.update_distances(mb, data, false)?;
            self.update_jacobians(mb, data)?;
            self.update_gravity(mb, data, q, true)
        })
    }
}
