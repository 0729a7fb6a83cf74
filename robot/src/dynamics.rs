//! [`RobotDynamics`]: Euler-integrated rigid-body dynamics of a fixed-base multibody model
//! (paper (9)-(11)), with analytic derivatives and the knot's data collector.

use crate::error::{input_error, RobotError};
use crate::interaction::{self, InteractionModel, InteractionTerms};
use faer::reborrow::ReborrowMut;
use faer::MatMut;
use nalgebra::{DMatrix, DVector, Vector3};
use std::sync::{Arc, Mutex, RwLock};
use tompc_core::error::check_len;
use tompc_core::{Dynamics, ModelError};
use tompc_multibody::spatial::vec6;
use tompc_multibody::{
    aba, aba_derivatives, compute_distances, forward_kinematics, frame_jacobian, frame_placement,
    generalized_gravity, rnea_derivatives, CollisionSet, Data, FrameWrench, Model, ReferenceFrame,
    Se3,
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

/// Placement and local Jacobian of one tracked frame, computed once per knot by the dynamics.
#[derive(Debug, Clone)]
pub struct FrameKinematics {
    /// The frame index in the model.
    pub frame: usize,
    /// World placement `oMf(q)` (after `calc`, `calc_diff` or `calc_terminal`).
    pub placement: Se3,
    /// 6×nv Jacobian in the frame's own axes (`ReferenceFrame::Local`), after `calc_diff` or
    /// `calc_terminal`.
    pub jacobian_local: DMatrix<f64>,
}

/// Generalised gravity and its derivative, when [`RobotDynamics::with_gravity_terms`] is on.
#[derive(Debug, Clone)]
pub struct GravityTerms {
    /// `g(q)` (after `calc` or `calc_terminal`).
    pub g: DVector<f64>,
    /// `∂g/∂q`, nv × nv (after `calc_diff` or `calc_terminal`).
    pub dg_dq: DMatrix<f64>,
}

/// Workspace of one knot: what the costs read (the data collector). The multibody recursions
/// run in a workspace that the dynamics lends for the call ([`RobotDynamics`]'s pool).
#[derive(Debug, Clone)]
pub struct RobotData {
    /// q̈ = ABA(q, q̇, τ) (after `calc` or `calc_diff`).
    pub ddq: DVector<f64>,
    /// Kinematics of the tracked frames, in the order of [`RobotDynamics::tracked_frames`].
    pub frames: Vec<FrameKinematics>,
    /// Gravity terms, if enabled.
    pub gravity: Option<GravityTerms>,
    /// Interaction force of paper (8) and its derivatives, if an interaction model is set.
    pub interaction: Option<InteractionTerms>,
    /// Obstacle distances and their Jacobian at this knot's q, if the dynamics evaluates them
    /// (the FDDP-barrier baseline; ADMM linearises at the measured state instead).
    pub distances: Option<CollisionSet>,
    zeros: Vec<f64>,
    /// `u − D q̇` when the dynamics has joint damping.
    drive: Vec<f64>,
    /// The state of the last successful `calc` (NaN: none), for `calc_diff` to reuse what
    /// depends on the state only.
    evaluated_at: Vec<f64>,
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
    /// in cache misses (BENCHMARKS.md, "The house"). Every recursion overwrites what it reads,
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
        if damping.len() != self.nv() || damping.iter().any(|d| !(d.is_finite() && *d >= 0.0)) {
            return Err(RobotError::Invalid {
                name: "joint_damping",
                why: format!("needs {} finite values ≥ 0, got {damping:?}", self.nv()),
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

    fn update_placements(&self, mb: &Data, data: &mut RobotData) -> Result<(), ModelError> {
        for fk in &mut data.frames {
            fk.placement = frame_placement(&self.model, mb, fk.frame).map_err(input_error)?;
        }
        Ok(())
    }

    fn update_jacobians(&self, mb: &Data, data: &mut RobotData) -> Result<(), ModelError> {
        for fk in &mut data.frames {
            frame_jacobian(
                &self.model,
                mb,
                fk.frame,
                ReferenceFrame::Local,
                &mut fk.jacobian_local,
            )
            .map_err(input_error)?;
        }
        Ok(())
    }

    /// Gravity terms at `q` (overwrites the multibody workspace `mb`).
    fn update_gravity(
        &self,
        mb: &mut Data,
        data: &mut RobotData,
        q: &[f64],
        diff: bool,
    ) -> Result<(), ModelError> {
        let Some(gt) = data.gravity.as_mut() else {
            return Ok(());
        };
        let frozen = match self.frozen_dg_dq.read() {
            Ok(slot) => slot.as_ref().map(|m| gt.dg_dq.copy_from(m)).is_some(),
            Err(_) => false,
        };
        if diff && frozen {
            // g(q) still at this knot's q
            generalized_gravity(&self.model, mb, q).map_err(input_error)?;
            gt.g.copy_from(&mb.g);
        } else if diff {
            // ∂τ/∂q of RNEA at q̇ = q̈ = 0 is ∂g/∂q; τ is g(q).
            rnea_derivatives(&self.model, mb, q, &data.zeros, &data.zeros, &[])
                .map_err(input_error)?;
            gt.dg_dq.copy_from(&mb.drnea_dq);
            gt.g.copy_from(&mb.tau);
        } else {
            generalized_gravity(&self.model, mb, q).map_err(input_error)?;
            gt.g.copy_from(&mb.g);
        }
        Ok(())
    }

    /// The wrench of the interaction model at the kinematics in `mb` (computes the force into
    /// `data.interaction`), or `None` without a model.
    fn interaction_wrench(
        &self,
        mb: &mut Data,
        data: &mut RobotData,
        q: &[f64],
        v: &[f64],
        diff: bool,
    ) -> Result<Option<FrameWrench>, ModelError> {
        let (Some(im), Some(terms)) = (&self.interaction, data.interaction.as_mut()) else {
            return Ok(None);
        };
        forward_kinematics(&self.model, mb, q).map_err(input_error)?;
        interaction::evaluate(&self.model, mb, im, v, terms, diff)?;
        Ok(Some(FrameWrench {
            frame: im.frame,
            wrench: vec6(&terms.force, &Vector3::zeros()),
            reference: ReferenceFrame::LocalWorldAligned,
        }))
    }

    /// Distances at the kinematics in `mb` into `data.distances` (obstacle poses synced first).
    ///
    /// `reuse`: the knot's last `calc` ran at this state, so its distances stand unless an
    /// obstacle moved since (the distance query is the most expensive part of a knot).
    fn update_distances(
        &self,
        mb: &Data,
        data: &mut RobotData,
        reuse: bool,
    ) -> Result<(), ModelError> {
        let (Some(scene), Some(set)) = (&self.collision, data.distances.as_mut()) else {
            return Ok(());
        };
        let mut moved = false;
        {
            let scene = scene.read().map_err(|_| {
                ModelError::MissingData("distance scene (poisoned by a panic)".into())
            })?;
            for (mine, theirs) in set.obstacles.iter_mut().zip(&scene.obstacles) {
                moved |= mine.pose != theirs.pose;
                mine.pose = theirs.pose;
            }
        }
        if reuse && !moved {
            return Ok(());
        }
        compute_distances(&self.model, mb, set).map_err(|e| ModelError::Other(e.to_string()))
    }

    /// `f_x`, `f_u` from the ABA derivatives in `mb`, block by block (see the type's doc).
    fn fill_jacobians(&self, mb: &Data, mut fx: MatMut<'_, f64>, mut fu: MatMut<'_, f64>) {
        let (n, dt) = (self.nv(), self.dt);
        let (Some(mut fxc), Some(mut fuc)) = (
            fx.rb_mut().try_as_col_major_mut(),
            fu.rb_mut().try_as_col_major_mut(),
        ) else {
            return self.fill_jacobians_indexed(mb, fx, fu);
        };
        // contiguous columns (the solvers' `Mat`s): the entries of `fill_jacobians_indexed`,
        // column by column through slices
        let dt2 = dt * dt;
        let semi = self.integrator == Integrator::SemiImplicitEuler;
        for j in 0..2 * n {
            let col = fxc.rb_mut().col_mut(j).as_slice_mut();
            let (src, jj) = if j < n {
                (&mb.ddq_dq.as_slice()[j * n..(j + 1) * n], j)
            } else {
                (&mb.ddq_dv.as_slice()[(j - n) * n..(j - n + 1) * n], j - n)
            };
            let (top, bottom) = col.split_at_mut(n);
            for i in 0..n {
                bottom[i] = dt * src[i];
                top[i] = if semi { dt2 * src[i] } else { 0.0 };
            }
            if j < n {
                top[jj] += 1.0;
            } else {
                bottom[jj] += 1.0;
                top[jj] += dt;
            }
        }
        for j in 0..n {
            let col = fuc.rb_mut().col_mut(j).as_slice_mut();
            let src = &mb.minv.as_slice()[j * n..(j + 1) * n];
            let (top, bottom) = col.split_at_mut(n);
            for i in 0..n {
                bottom[i] = dt * src[i];
                top[i] = if semi { dt2 * src[i] } else { 0.0 };
            }
        }
    }

    /// [`fill_jacobians`](Self::fill_jacobians) for any strides, entry by entry.
    fn fill_jacobians_indexed(&self, mb: &Data, mut fx: MatMut<'_, f64>, mut fu: MatMut<'_, f64>) {
        let (n, dt) = (self.nv(), self.dt);
        let (aq, av, minv) = (&mb.ddq_dq, &mb.ddq_dv, &mb.minv);
        // bottom block row: [Δt A_q, I + Δt A_v], f_u bottom Δt M⁻¹
        for j in 0..n {
            for i in 0..n {
                fx[(n + i, j)] = dt * aq[(i, j)];
                fx[(n + i, n + j)] = dt * av[(i, j)];
                fu[(n + i, j)] = dt * minv[(i, j)];
            }
            fx[(n + j, n + j)] += 1.0;
        }
        // top block row
        match self.integrator {
            Integrator::ExplicitEuler => {
                for j in 0..n {
                    for i in 0..n {
                        fx[(i, j)] = 0.0;
                        fx[(i, n + j)] = 0.0;
                        fu[(i, j)] = 0.0;
                    }
                    fx[(j, j)] = 1.0;
                    fx[(j, n + j)] = dt;
                }
            }
            Integrator::SemiImplicitEuler => {
                let dt2 = dt * dt;
                for j in 0..n {
                    for i in 0..n {
                        fx[(i, j)] = dt2 * aq[(i, j)];
                        fx[(i, n + j)] = dt2 * av[(i, j)];
                        fu[(i, j)] = dt2 * minv[(i, j)];
                    }
                    fx[(j, j)] += 1.0;
                    fx[(j, n + j)] += dt;
                }
            }
        }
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
        let n = self.nv();
        RobotData {
            ddq: DVector::zeros(n),
            frames: self
                .frames
                .iter()
                .map(|&frame| FrameKinematics {
                    frame,
                    placement: Se3::identity(),
                    jacobian_local: DMatrix::zeros(6, n),
                })
                .collect(),
            gravity: self.gravity_terms.then(|| GravityTerms {
                g: DVector::zeros(n),
                dg_dq: DMatrix::zeros(n, n),
            }),
            interaction: self.interaction.as_ref().map(|_| InteractionTerms::new(n)),
            distances: self
                .collision
                .as_ref()
                .and_then(|scene| scene.read().ok().map(|s| s.clone())),
            zeros: vec![0.0; n],
            drive: vec![0.0; n],
            evaluated_at: vec![f64::NAN; 2 * n],
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    #[test]
    fn jacobians_through_slices_equal_the_indexed_ones() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../problems/assets/panda.urdf");
        let model = Arc::new(Model::from_urdf_file(path).expect("our Panda URDF"));
        let n = model.nv();
        let x: Vec<f64> = (0..2 * n).map(|i| 0.3 * (i as f64).sin() - 0.1).collect();
        let u: Vec<f64> = (0..n).map(|i| 2.0 * (i as f64 * 0.7).cos()).collect();
        for integrator in [Integrator::ExplicitEuler, Integrator::SemiImplicitEuler] {
            let dynamics = RobotDynamics::new(model.clone(), 0.05, integrator).unwrap();
            let mut data = dynamics.create_data();
            let mut xn = vec![0.0; 2 * n];
            dynamics.calc(&mut data, &x, &u, &mut xn).unwrap();
            // contiguous columns: the slice path
            let (mut fx, mut fu) = (Mat::zeros(2 * n, 2 * n), Mat::zeros(2 * n, n));
            dynamics
                .calc_diff(&mut data, &x, &u, fx.as_mut(), fu.as_mut())
                .unwrap();
            // row-major views (transposed storage): the indexed path
            let (mut fx_t, mut fu_t) = (Mat::zeros(2 * n, 2 * n), Mat::zeros(n, 2 * n));
            dynamics
                .calc_diff(
                    &mut data,
                    &x,
                    &u,
                    fx_t.as_mut().transpose_mut(),
                    fu_t.as_mut().transpose_mut(),
                )
                .unwrap();
            for j in 0..2 * n {
                for i in 0..2 * n {
                    assert_eq!(fx[(i, j)].to_bits(), fx_t[(j, i)].to_bits(), "fx ({i},{j})");
                }
            }
            for j in 0..n {
                for i in 0..2 * n {
                    assert_eq!(fu[(i, j)].to_bits(), fu_t[(j, i)].to_bits(), "fu ({i},{j})");
                }
            }
            // identity blocks where the integrator puts them
            let dt = 0.05;
            for j in 0..n {
                assert!((fx[(n + j, n + j)] - 1.0).abs() < 0.5);
                let top_v = fx[(j, n + j)];
                match integrator {
                    Integrator::ExplicitEuler => assert_eq!(top_v, dt),
                    Integrator::SemiImplicitEuler => assert!((top_v - dt).abs() < 0.01),
                }
            }
        }
    }
}
