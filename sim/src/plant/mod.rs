//! The plant: its state, the sensor noise and the accessors; the forces, the contact and the
//! integrators live in the submodules.

mod contact;
mod dynamics;
mod integrator;
mod mismatch;

pub use contact::ContactState;
pub use dynamics::COULOMB_VELOCITY_SCALE;
pub use mismatch::perturbed_model;

use super::config::PlantConfig;
use super::error::{check_input, SimError};
use super::rng::GaussianRng;
use contact::Surface;
use dynamics::Forces;
use integrator::Workspace;
use mismatch::expand;
use tompc_multibody::{
    forward_kinematics_velocity, frame_placement, Data, DimensionError, Model, Se3,
};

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
                .map_err(|source| SimError::Model {
                    name: "mismatch.armature".into(),
                    source,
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
            return Err(DimensionError::new("friction torque output", n, out.len()).into());
        }
        for i in 0..n {
            out[i] = self.forces.friction(i, v[i]);
        }
        Ok(())
    }

    /// Simulated time (s): number of steps since construction or reset times `dt`.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.config.dt
    }

    /// Integration step (s).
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
