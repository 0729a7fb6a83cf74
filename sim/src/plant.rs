//! The plant: state, forces (friction, noise, contact) and the integrators.

use super::config::{PlantConfig, PlantIntegrator, SurfaceConfig};
use super::error::{check_finite, check_input, SimError};
use super::rng::GaussianRng;
use nalgebra::{DMatrix, Vector3};
use tompc_multibody::{
    aba, compute_minverse, forward_kinematics_velocity, frame_jacobian, frame_placement,
    frame_velocity, Data, FrameWrench, Model, ReferenceFrame, Se3, Vec6,
};

/// Velocity scale [rad/s] of the smoothed Coulomb friction `c·tanh(q̇ / scale)`: above a few
/// hundredths of a rad/s the friction is at its full level, through zero it is smooth.
pub const COULOMB_VELOCITY_SCALE: f64 = 0.01;

/// The contact between the surface and the robot at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactState {
    /// Force the surface applies on the robot, world axes [N] (normal plus friction).
    pub force_world: [f64; 3],
    /// Normal component of that force [N], ≥ 0 (the surface never pulls).
    pub normal_force: f64,
    /// Penetration depth `δ = (point − p)·n` [m], > 0 while in contact.
    pub penetration: f64,
    /// World position of the contact frame's origin `p`, where the force is applied [m].
    pub point: [f64; 3],
    /// Velocity scale ε [m/s] of the friction regularisation actually used: the configured
    /// one, raised where the explicit integrators need it to stay stable (see
    /// [`SurfaceConfig::friction_velocity_scale`]).
    pub friction_velocity_scale: f64,
}

/// Copy of `model` whose moving bodies have their mass, first moment and rotational inertia
/// scaled (the centre of mass stays put: the same geometry made of a denser material), so
/// `g(q)` and `M(q)` of body `i` scale by `mass_scale[i]`. `mass_scale` has one entry per
/// joint of the model (each joint carries one body), a single entry for all, or none (an
/// unchanged copy). The plant runs on this copy while the controller keeps the nominal model.
pub fn perturbed_model(model: &Model, mass_scale: &[f64]) -> Result<Model, SimError> {
    let scale = expand("mismatch.mass_scale", mass_scale, model.joints().len(), 1.0)?;
    let mut out = model.clone();
    for (i, &s) in scale.iter().enumerate() {
        if !(s.is_finite() && s > 0.0) {
            return Err(SimError::InvalidConfig {
                name: format!("mismatch.mass_scale[{i}]"),
                why: format!("{s} must be finite and > 0"),
            });
        }
        out.scale_body_inertia(i, s)
            .map_err(|e| SimError::InvalidConfig {
                name: format!("mismatch.mass_scale[{i}]"),
                why: e.to_string(),
            })?;
    }
    Ok(out)
}

/// A per-joint list from a config: empty = `default` everywhere, one value = that value
/// everywhere, otherwise exactly `n` values.
fn expand(
    what: &'static str,
    values: &[f64],
    n: usize,
    default: f64,
) -> Result<Vec<f64>, SimError> {
    match values.len() {
        0 => Ok(vec![default; n]),
        1 => Ok(vec![values[0]; n]),
        len if len == n => Ok(values.to_vec()),
        len => Err(SimError::Dimension {
            what,
            expected: n,
            got: len,
        }),
    }
}

/// The surface with its normal normalised and its frame resolved.
#[derive(Clone, Debug)]
struct Surface {
    point: Vector3<f64>,
    normal: Vector3<f64>,
    stiffness: f64,
    damping: f64,
    friction: f64,
    eps: f64,
    frame: usize,
}

impl Surface {
    fn new(model: &Model, s: &SurfaceConfig) -> Result<Self, SimError> {
        let frame = model
            .frame_id(&s.frame)
            .ok_or_else(|| SimError::UnknownFrame {
                name: s.frame.clone(),
            })?;
        let n = Vector3::from(s.normal);
        let norm = n.norm();
        if !(norm.is_finite() && norm > 1e-12) {
            return Err(SimError::InvalidConfig {
                name: "surface.normal".into(),
                why: format!("{:?} must be finite and non-zero", s.normal),
            });
        }
        Ok(Self {
            point: Vector3::from(s.point),
            normal: n / norm,
            stiffness: s.stiffness,
            damping: s.damping,
            friction: s.friction,
            eps: s.friction_velocity_scale,
            frame,
        })
    }

    /// Contact at `(q, v)`, whose velocity kinematics must be the last pass in `data`, with
    /// the wrench to hand to ABA; `None` while the frame is on the free side of the plane.
    /// `jac` is a 6×nv scratch; `dt` sets the stability bound of the friction regularisation.
    fn evaluate(
        &self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        jac: &mut DMatrix<f64>,
        dt: f64,
    ) -> Result<Option<(ContactState, FrameWrench)>, SimError> {
        let p = frame_placement(model, data, self.frame)?.t;
        let n = self.normal;
        let penetration = (self.point - p).dot(&n);
        if penetration <= 0.0 {
            return Ok(None);
        }
        let twist = frame_velocity(model, data, self.frame, ReferenceFrame::LocalWorldAligned)?;
        let vel = Vector3::new(twist[0], twist[1], twist[2]);
        let vn = vel.dot(&n);
        let normal_force = (self.stiffness * penetration - self.damping * vn).max(0.0);
        let vt = vel - n * vn;
        let mut eps = self.eps;
        let mu_fn = self.friction * normal_force;
        if mu_fn > 0.0 {
            // Near sticking the regularised friction is a damper of rate μ f_n / ε on the
            // contact point; an explicit step is stable only if rate·dt·λ < 2, λ the largest
            // inverse effective mass in the tangent plane. Bound λ by the trace of the
            // tangential block of J M⁻¹ Jᵀ and raise ε so that rate·dt·λ ≤ 1.
            let lambda = tangential_inverse_mass(model, data, q, self.frame, &n, jac)?;
            eps = eps.max(mu_fn * dt * lambda);
        }
        let ft = vt * (-mu_fn / (vt.norm_squared() + eps * eps).sqrt());
        let f = n * normal_force + ft;
        let state = ContactState {
            force_world: [f.x, f.y, f.z],
            normal_force,
            penetration,
            point: [p.x, p.y, p.z],
            friction_velocity_scale: eps,
        };
        let wrench = FrameWrench {
            frame: self.frame,
            wrench: Vec6::new(f.x, f.y, f.z, 0.0, 0.0, 0.0),
            reference: ReferenceFrame::LocalWorldAligned,
        };
        Ok(Some((state, wrench)))
    }
}

/// Trace of the tangent-plane block of `W = J M⁻¹ Jᵀ` (J the linear world-axes Jacobian of
/// `frame`), an upper bound of the largest inverse effective mass of the contact point in
/// the plane normal to `n`. Redoes the position pass of `data` at `q` (velocities untouched).
fn tangential_inverse_mass(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    frame: usize,
    n: &Vector3<f64>,
    jac: &mut DMatrix<f64>,
) -> Result<f64, SimError> {
    compute_minverse(model, data, q)?;
    frame_jacobian(model, data, frame, ReferenceFrame::LocalWorldAligned, jac)?;
    let nv = model.nv();
    let mut w = nalgebra::Matrix3::<f64>::zeros();
    for a in 0..3 {
        for b in a..3 {
            let mut sum = 0.0;
            for i in 0..nv {
                let mut row = 0.0;
                for j in 0..nv {
                    row += data.minv[(i, j)] * jac[(b, j)];
                }
                sum += jac[(a, i)] * row;
            }
            w[(a, b)] = sum;
            w[(b, a)] = sum;
        }
    }
    Ok((w.trace() - n.dot(&(w * n))).max(0.0))
}

/// The state-dependent forces: joint friction and the surface.
#[derive(Clone, Debug)]
struct Forces {
    viscous: Vec<f64>,
    coulomb: Vec<f64>,
    surface: Option<Surface>,
}

impl Forces {
    /// Torque of the joint friction on the joints (opposes the motion).
    #[inline]
    fn friction(&self, i: usize, vi: f64) -> f64 {
        -self.viscous[i] * vi - self.coulomb[i] * (vi / COULOMB_VELOCITY_SCALE).tanh()
    }
}

/// One evaluation of the equation of motion at `(q, v)`: the applied torque
/// `τ_cmd + noise − friction(v)` into `tau`, the acceleration into `acc`; returns the contact.
#[allow(clippy::too_many_arguments)]
fn evaluate(
    model: &Model,
    data: &mut Data,
    forces: &Forces,
    q: &[f64],
    v: &[f64],
    tau_cmd: &[f64],
    noise: &[f64],
    tau: &mut [f64],
    acc: &mut [f64],
    jac: &mut DMatrix<f64>,
    dt: f64,
) -> Result<Option<ContactState>, SimError> {
    for i in 0..tau.len() {
        tau[i] = tau_cmd[i] + noise[i] + forces.friction(i, v[i]);
    }
    let contact = match &forces.surface {
        Some(s) => {
            forward_kinematics_velocity(model, data, q, v)?;
            s.evaluate(model, data, q, jac, dt)?
        }
        None => None,
    };
    let fext: &[FrameWrench] = match &contact {
        Some((_, w)) => std::slice::from_ref(w),
        None => &[],
    };
    let a = aba(model, data, q, v, tau, fext)?;
    acc.copy_from_slice(a.as_slice());
    Ok(contact.map(|(c, _)| c))
}

/// Preallocated buffers of one step.
#[derive(Clone, Debug)]
struct Workspace {
    /// Stage velocities (the `q` slopes of RK4).
    kq: [Vec<f64>; 4],
    /// Stage accelerations.
    kv: [Vec<f64>; 4],
    /// Stage state.
    q_s: Vec<f64>,
    v_s: Vec<f64>,
    /// Applied torque of stages 2–4 (stage 1's is the reported one).
    tau_s: Vec<f64>,
    /// Integrated state, committed only when finite.
    q_new: Vec<f64>,
    v_new: Vec<f64>,
    /// Contact-frame Jacobian (6×nv).
    jac: DMatrix<f64>,
}

impl Workspace {
    fn new(n: usize) -> Self {
        Self {
            kq: std::array::from_fn(|_| vec![0.0; n]),
            kv: std::array::from_fn(|_| vec![0.0; n]),
            q_s: vec![0.0; n],
            v_s: vec![0.0; n],
            tau_s: vec![0.0; n],
            q_new: vec![0.0; n],
            v_new: vec![0.0; n],
            jac: DMatrix::zeros(6, n),
        }
    }
}

/// The simulated robot: integrates the (perturbed) rigid-body dynamics under commanded
/// torques, joint friction, torque noise and surface contact, one `dt` per [`step`](Self::step).
#[derive(Clone, Debug)]
pub struct Plant {
    model: Model,
    data: Data,
    config: PlantConfig,
    forces: Forces,
    rng: GaussianRng,
    sensor_rng: GaussianRng,
    steps: u64,
    measured: Vec<f64>,
    q: Vec<f64>,
    v: Vec<f64>,
    tau_cmd: Vec<f64>,
    tau_applied: Vec<f64>,
    noise: Vec<f64>,
    contact: Option<ContactState>,
    ws: Workspace,
}

/// The sensor noise has its own stream so that switching it on leaves the torque noise as it was.
fn sensor_seed(seed: u64) -> u64 {
    seed ^ 0x5e75_0a11_c0de_d00d
}

impl Plant {
    /// Plant of `model` (the nominal model: the plant works on the [`perturbed_model`] copy
    /// given by `config.mismatch.mass_scale`) starting at `(q0, v0)` at time 0. Validates the
    /// config against the model (list lengths, the contact frame's name).
    pub fn new(
        model: &Model,
        config: &PlantConfig,
        q0: &[f64],
        v0: &[f64],
    ) -> Result<Self, SimError> {
        config.validate()?;
        let n = model.nv();
        check_input("q0", q0, model.nq())?;
        check_input("v0", v0, n)?;
        let m = &config.mismatch;
        let mut plant_model = perturbed_model(model, &m.mass_scale)?;
        if !m.armature.is_empty() {
            let armature = expand("mismatch.armature", &m.armature, n, 0.0)?;
            plant_model
                .set_armature(&armature)
                .map_err(|e| SimError::InvalidConfig {
                    name: "mismatch.armature".into(),
                    why: e.to_string(),
                })?;
        }
        let forces = Forces {
            viscous: expand("mismatch.viscous_friction", &m.viscous_friction, n, 0.0)?,
            coulomb: expand("mismatch.coulomb_friction", &m.coulomb_friction, n, 0.0)?,
            surface: match &config.surface {
                Some(s) => Some(Surface::new(&plant_model, s)?),
                None => None,
            },
        };
        let data = plant_model.create_data();
        let mut plant = Self {
            model: plant_model,
            data,
            config: config.clone(),
            forces,
            rng: GaussianRng::new(m.seed),
            sensor_rng: GaussianRng::new(sensor_seed(m.seed)),
            steps: 0,
            measured: vec![0.0; 2 * n],
            q: q0.to_vec(),
            v: v0.to_vec(),
            tau_cmd: vec![0.0; n],
            tau_applied: vec![0.0; n],
            noise: vec![0.0; n],
            contact: None,
            ws: Workspace::new(n),
        };
        plant.sync()?;
        Ok(plant)
    }

    /// Puts the plant back at `(q, v)` at time 0, as freshly built: commanded, applied and
    /// noise torques are zeroed and the noise generator restarts from the seed, so a reset
    /// run repeats a fresh one bit for bit.
    pub fn reset(&mut self, q: &[f64], v: &[f64]) -> Result<(), SimError> {
        check_input("q", q, self.model.nq())?;
        check_input("v", v, self.model.nv())?;
        self.q.copy_from_slice(q);
        self.v.copy_from_slice(v);
        self.steps = 0;
        self.rng = GaussianRng::new(self.config.mismatch.seed);
        self.sensor_rng = GaussianRng::new(sensor_seed(self.config.mismatch.seed));
        self.tau_cmd.fill(0.0);
        self.tau_applied.fill(0.0);
        self.noise.fill(0.0);
        self.sync()
    }

    /// Advances the plant by one `dt` under the commanded torque `tau_cmd` (not clamped).
    /// Draws the step's torque noise, then integrates with the configured integrator; the
    /// friction and the contact are evaluated at each stage's state. Errors (wrong length or
    /// non-finite torque, a state that would become non-finite) leave the state unchanged.
    /// Allocates nothing.
    pub fn step(&mut self, tau_cmd: &[f64]) -> Result<(), SimError> {
        check_input("tau_cmd", tau_cmd, self.model.nv())?;
        self.tau_cmd.copy_from_slice(tau_cmd);
        let std = self.config.mismatch.torque_noise_std;
        if std > 0.0 {
            for e in self.noise.iter_mut() {
                *e = std * self.rng.normal();
            }
        }
        if let Err(e) = self.integrate() {
            // the state is untouched; bring the kinematics back to it
            self.sync()?;
            return Err(e);
        }
        std::mem::swap(&mut self.q, &mut self.ws.q_new);
        std::mem::swap(&mut self.v, &mut self.ws.v_new);
        self.steps += 1;
        self.sync()
    }

    /// Integrates one step from `(q, v)` into `ws.q_new`, `ws.v_new` (checked finite).
    fn integrate(&mut self) -> Result<(), SimError> {
        let dt = self.config.dt;
        let n = self.q.len();
        let ws = &mut self.ws;
        // stage 1 (the only one of semi-implicit Euler): the reported applied torque
        evaluate(
            &self.model,
            &mut self.data,
            &self.forces,
            &self.q,
            &self.v,
            &self.tau_cmd,
            &self.noise,
            &mut self.tau_applied,
            &mut ws.kv[0],
            &mut ws.jac,
            dt,
        )?;
        match self.config.integrator {
            PlantIntegrator::SemiImplicitEuler => {
                for i in 0..n {
                    ws.v_new[i] = self.v[i] + dt * ws.kv[0][i];
                    ws.q_new[i] = self.q[i] + dt * ws.v_new[i];
                }
            }
            PlantIntegrator::Rk4 => {
                ws.kq[0].copy_from_slice(&self.v);
                for (stage, h) in [(1, 0.5 * dt), (2, 0.5 * dt), (3, dt)] {
                    for i in 0..n {
                        ws.q_s[i] = self.q[i] + h * ws.kq[stage - 1][i];
                        ws.v_s[i] = self.v[i] + h * ws.kv[stage - 1][i];
                    }
                    check_finite("q (RK4 stage)", &ws.q_s)?;
                    check_finite("v (RK4 stage)", &ws.v_s)?;
                    evaluate(
                        &self.model,
                        &mut self.data,
                        &self.forces,
                        &ws.q_s,
                        &ws.v_s,
                        &self.tau_cmd,
                        &self.noise,
                        &mut ws.tau_s,
                        &mut ws.kv[stage],
                        &mut ws.jac,
                        dt,
                    )?;
                    ws.kq[stage].copy_from_slice(&ws.v_s);
                }
                let c = dt / 6.0;
                for i in 0..n {
                    ws.q_new[i] = self.q[i]
                        + c * (ws.kq[0][i] + 2.0 * ws.kq[1][i] + 2.0 * ws.kq[2][i] + ws.kq[3][i]);
                    ws.v_new[i] = self.v[i]
                        + c * (ws.kv[0][i] + 2.0 * ws.kv[1][i] + 2.0 * ws.kv[2][i] + ws.kv[3][i]);
                }
            }
        }
        check_finite("q (integrated)", &ws.q_new)?;
        check_finite("v (integrated)", &ws.v_new)?;
        Ok(())
    }

    /// Kinematics and contact at the current state (what the accessors read).
    fn sync(&mut self) -> Result<(), SimError> {
        forward_kinematics_velocity(&self.model, &mut self.data, &self.q, &self.v)?;
        let contact = match &self.forces.surface {
            Some(s) => s
                .evaluate(
                    &self.model,
                    &mut self.data,
                    &self.q,
                    &mut self.ws.jac,
                    self.config.dt,
                )?
                .map(|(c, _)| c),
            None => None,
        };
        // (the contact evaluation redoes the position pass at the same q, so `data` still
        // holds the kinematics of the current state for the accessors)
        self.contact = contact;
        self.measure();
        Ok(())
    }

    /// Draws the measurement of the current state (sensor noise of the mismatch).
    fn measure(&mut self) {
        let n = self.v.len();
        let (sq, sv) = (
            self.config.mismatch.position_noise_std,
            self.config.mismatch.velocity_noise_std,
        );
        for i in 0..n {
            let eq = if sq > 0.0 {
                sq * self.sensor_rng.normal()
            } else {
                0.0
            };
            let ev = if sv > 0.0 {
                sv * self.sensor_rng.normal()
            } else {
                0.0
            };
            self.measured[i] = self.q[i] + eq;
            self.measured[n + i] = self.v[i] + ev;
        }
    }

    /// Joint friction torque acting on the joints at velocity `v`, `−b v − c tanh(v / 0.01)`,
    /// into `out` (what the plant subtracts from the commanded torque; useful for friction
    /// compensation or identification).
    pub fn friction_torque(&self, v: &[f64], out: &mut [f64]) -> Result<(), SimError> {
        let n = self.model.nv();
        check_input("v", v, n)?;
        if out.len() != n {
            return Err(SimError::Dimension {
                what: "friction torque output",
                expected: n,
                got: out.len(),
            });
        }
        for i in 0..n {
            out[i] = self.forces.friction(i, v[i]);
        }
        Ok(())
    }

    /// Simulated time [s]: number of steps since construction or reset times `dt`.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.config.dt
    }

    /// Integration step [s].
    pub fn dt(&self) -> f64 {
        self.config.dt
    }

    /// Number of steps since construction or the last reset.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Joint positions.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// Joint velocities.
    pub fn v(&self) -> &[f64] {
        &self.v
    }

    /// What the joint sensors report at the current step: `(q, v)` stacked with the
    /// measurement noise of [`Mismatch`](super::Mismatch) (drawn once per step; equal to the
    /// true state when the noise is off). Controllers read this; the truth is [`Plant::q`],
    /// [`Plant::v`].
    pub fn measured_state(&self) -> &[f64] {
        &self.measured
    }

    /// State `(q, v)` stacked, as the MPC's state vector.
    pub fn state(&self) -> Vec<f64> {
        let mut x = self.q.clone();
        x.extend_from_slice(&self.v);
        x
    }

    /// Torque commanded for the last step (zero before the first).
    pub fn tau_commanded(&self) -> &[f64] {
        &self.tau_cmd
    }

    /// Torque the motors delivered to the rigid body during the last step:
    /// `τ_cmd + noise − friction(q̇)` at the step's initial state (the "measured torque" of the
    /// paper's Fig. 7). Zero before the first step.
    pub fn tau_applied(&self) -> &[f64] {
        &self.tau_applied
    }

    /// Torque noise of the last step (held constant over it); zero when the noise is off.
    pub fn torque_noise(&self) -> &[f64] {
        &self.noise
    }

    /// Contact with the surface at the current state, `None` when there is no surface or the
    /// contact frame is on its free side.
    pub fn contact_force(&self) -> Option<ContactState> {
        self.contact
    }

    /// World placement of frame `frame` of the plant model at the current `q`.
    pub fn frame_pose(&self, frame: usize) -> Result<Se3, SimError> {
        Ok(frame_placement(&self.model, &self.data, frame)?)
    }

    /// Index of the frame named `name` in the plant model (the same as in the nominal one).
    pub fn frame_id(&self, name: &str) -> Result<usize, SimError> {
        self.model
            .frame_id(name)
            .ok_or_else(|| SimError::UnknownFrame { name: name.into() })
    }

    /// The plant's (perturbed) model, on which it integrates.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The configuration the plant was built with.
    pub fn config(&self) -> &PlantConfig {
        &self.config
    }
}
