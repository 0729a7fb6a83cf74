//! Configuration of the closed-loop plant: time step, integrator, model mismatch and an
//! optional contact surface. Readable from TOML/JSON (serde), validated before use.

use super::error::SimError;
use serde::{Deserialize, Serialize};

/// Integrator of the plant's equation of motion.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantIntegrator {
    /// `v += dt·a(q, v); q += dt·v` (one dynamics evaluation per step, symplectic for
    /// conservative systems, so energy does not drift).
    #[default]
    SemiImplicitEuler,
    /// Classic 4-stage Runge–Kutta on `(q, v)`; friction and contact are re-evaluated in each
    /// stage, the torque noise is held over the step. Fourth-order accurate.
    Rk4,
}

/// How the plant differs from the nominal model the controller uses.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Mismatch {
    /// Scale of the mass, first moment and rotational inertia of each moving body (one per
    /// joint of the model, as the model merges fixed children into their joint's body).
    /// Empty = 1 everywhere; a single value applies to every body. Must be > 0.
    pub mass_scale: Vec<f64>,
    /// Viscous joint friction (N·m·s/rad, or N·s/m for prismatic joints), per joint; empty =
    /// 0, a single value applies to every joint. Must be ≥ 0.
    pub viscous_friction: Vec<f64>,
    /// Rotor inertia reflected through the gearbox, or armature (kg·m²), added to the diagonal of
    /// the plant's mass matrix, per joint; empty = the model's own (0 for a URDF), a single
    /// value applies to every joint. Must be ≥ 0. (MuJoCo's Panda: 0.1.)
    pub armature: Vec<f64>,
    /// Coulomb joint friction level (N·m), per joint; empty = 0, a single value applies to
    /// every joint. Must be ≥ 0. Smoothed as `c·tanh(v / 0.01)` (see
    /// [`COULOMB_VELOCITY_SCALE`](super::COULOMB_VELOCITY_SCALE)) so the ODE stays well-posed.
    pub coulomb_friction: Vec<f64>,
    /// Standard deviation (N·m) of the Gaussian noise added to every joint torque, drawn
    /// independently per joint and per step; 0 = off. Must be ≥ 0.
    pub torque_noise_std: f64,
    /// Standard deviation (rad) of the Gaussian noise on the measured joint positions
    /// ([`Plant::measured_state`](super::Plant::measured_state)), independent per joint and
    /// step; the true state is not affected. 0 = off, must be ≥ 0.
    pub position_noise_std: f64,
    /// Standard deviation (rad/s) of the Gaussian noise on the measured joint velocities (as
    /// from differentiated encoders). 0 = off, must be ≥ 0.
    pub velocity_noise_std: f64,
    /// Seed of the noise generator (the same seed gives bit-identical trajectories).
    pub seed: u64,
}

/// A planar, compliant surface the robot can push on (a spring–damper normal force with
/// regularised Coulomb friction).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SurfaceConfig {
    /// A point of the plane, world frame (m).
    pub point: [f64; 3],
    /// Outward normal, world frame (normalised by the plant; must not be zero). The free side
    /// of the plane is the side it points to.
    pub normal: [f64; 3],
    /// Normal stiffness (N/m), > 0.
    pub stiffness: f64,
    /// Normal damping (N·s/m), ≥ 0.
    pub damping: f64,
    /// Coulomb friction coefficient μ, ≥ 0.
    pub friction: f64,
    /// Tangential velocity scale ε (m/s) of the friction regularisation
    /// `f_t = −μ f_n v_t / sqrt(|v_t|² + ε²)`, > 0. Near sticking this is a damper of rate
    /// `μ f_n / ε` on the contact point, which an explicit step of `dt` integrates stably only
    /// if the rate is below ~`m_eff / dt`: the plant raises ε at each evaluation to
    /// `μ f_n dt λ` when that is larger (λ: trace of the tangential block of `J M⁻¹ Jᵀ`, an
    /// upper bound of the inverse effective mass), and reports the value used in
    /// [`ContactState::friction_velocity_scale`](super::ContactState::friction_velocity_scale).
    pub friction_velocity_scale: f64,
    /// The robot frame whose origin touches the surface.
    pub frame: String,
}

impl Default for SurfaceConfig {
    fn default() -> Self {
        Self {
            point: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
            stiffness: 5000.0,
            damping: 50.0,
            friction: 0.3,
            friction_velocity_scale: 1e-3,
            frame: "panda_tcp".to_string(),
        }
    }
}

/// Everything the plant needs besides the robot model and the initial state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlantConfig {
    /// Integration step (s), > 0 (1 ms: the rate of the low-level PD loop).
    pub dt: f64,
    /// Integrator.
    pub integrator: PlantIntegrator,
    /// Model mismatch, friction and torque noise.
    pub mismatch: Mismatch,
    /// Optional contact surface.
    pub surface: Option<SurfaceConfig>,
}

impl Default for PlantConfig {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            integrator: PlantIntegrator::default(),
            mismatch: Mismatch::default(),
            surface: None,
        }
    }
}

fn invalid(name: impl Into<String>, why: impl Into<String>) -> SimError {
    SimError::InvalidConfig {
        name: name.into(),
        why: why.into(),
    }
}

fn check_list(name: &str, values: &[f64], positive: bool) -> Result<(), SimError> {
    for (i, &x) in values.iter().enumerate() {
        let ok = x.is_finite() && if positive { x > 0.0 } else { x >= 0.0 };
        if !ok {
            let need = if positive { "> 0" } else { "≥ 0" };
            return Err(invalid(
                format!("{name}[{i}]"),
                format!("{x} must be finite and {need}"),
            ));
        }
    }
    Ok(())
}

fn check_scalar(name: &str, x: f64, positive: bool) -> Result<(), SimError> {
    check_list(name, &[x], positive).map_err(|_| {
        let need = if positive { "> 0" } else { "≥ 0" };
        invalid(name, format!("{x} must be finite and {need}"))
    })
}

impl PlantConfig {
    /// Checks every parameter that does not depend on the model (ranges, finiteness, a
    /// non-zero surface normal). Lengths of the per-joint lists are checked by
    /// [`Plant::new`](super::Plant::new), which knows the model.
    pub fn validate(&self) -> Result<(), SimError> {
        check_scalar("dt", self.dt, true)?;
        let m = &self.mismatch;
        check_list("mismatch.mass_scale", &m.mass_scale, true)?;
        check_list("mismatch.viscous_friction", &m.viscous_friction, false)?;
        check_list("mismatch.coulomb_friction", &m.coulomb_friction, false)?;
        check_list("mismatch.armature", &m.armature, false)?;
        check_scalar("mismatch.torque_noise_std", m.torque_noise_std, false)?;
        check_scalar("mismatch.position_noise_std", m.position_noise_std, false)?;
        check_scalar("mismatch.velocity_noise_std", m.velocity_noise_std, false)?;
        if let Some(s) = &self.surface {
            if s.point.iter().any(|x| !x.is_finite()) {
                return Err(invalid("surface.point", "must be finite"));
            }
            let norm2: f64 = s.normal.iter().map(|x| x * x).sum();
            if !norm2.is_finite() || norm2 <= 1e-24 {
                return Err(invalid(
                    "surface.normal",
                    format!(
                        "[{}, {}, {}] must be finite and non-zero",
                        s.normal[0], s.normal[1], s.normal[2]
                    ),
                ));
            }
            check_scalar("surface.stiffness", s.stiffness, true)?;
            check_scalar("surface.damping", s.damping, false)?;
            check_scalar("surface.friction", s.friction, false)?;
            check_scalar(
                "surface.friction_velocity_scale",
                s.friction_velocity_scale,
                true,
            )?;
            if s.frame.is_empty() {
                return Err(invalid("surface.frame", "must name a frame of the robot"));
            }
        }
        Ok(())
    }
}
