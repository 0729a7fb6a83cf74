//! The equation of motion at one state: joint friction, the commanded and noise torques, the
//! surface contact, and the forward dynamics.

use super::contact::{ContactState, Surface};
use crate::error::SimError;
use nalgebra::DMatrix;
use tompc_multibody::{aba, forward_kinematics_velocity, Data, FrameWrench, Model};

/// Velocity scale (rad/s) of the smoothed Coulomb friction `c·tanh(q̇ / scale)`: above a few
/// hundredths of a rad/s the friction is at its full level, through zero it is smooth.
pub const COULOMB_VELOCITY_SCALE: f64 = 0.01;

/// The state-dependent forces: joint friction and the surface.
#[derive(Clone, Debug)]
pub(super) struct Forces {
    pub(super) viscous: Vec<f64>,
    pub(super) coulomb: Vec<f64>,
    pub(super) surface: Option<Surface>,
}

impl Forces {
    /// Torque of the joint friction on the joints (opposes the motion).
    #[inline]
    pub(super) fn friction(&self, i: usize, vi: f64) -> f64 {
        -self.viscous[i] * vi - self.coulomb[i] * (vi / COULOMB_VELOCITY_SCALE).tanh()
    }
}

/// What stays fixed over one step while its stages are evaluated: the plant model and its
/// forces, the commanded torque, the step's noise, and `dt` (it bounds the friction
/// regularisation, see [`Surface::evaluate`]).
pub(super) struct Drive<'a> {
    pub(super) model: &'a Model,
    pub(super) forces: &'a Forces,
    pub(super) tau_cmd: &'a [f64],
    pub(super) noise: &'a [f64],
    pub(super) dt: f64,
}

impl Drive<'_> {
    /// One evaluation of the equation of motion at `(q, v)`: the applied torque
    /// `τ_cmd + noise − friction(v)` into `tau`, the acceleration into `acc`; returns the
    /// contact. `jac` is the contact's 6×nv scratch.
    pub(super) fn evaluate(
        &self,
        data: &mut Data,
        q: &[f64],
        v: &[f64],
        tau: &mut [f64],
        acc: &mut [f64],
        jac: &mut DMatrix<f64>,
    ) -> Result<Option<ContactState>, SimError> {
        let (model, forces) = (self.model, self.forces);
        for i in 0..tau.len() {
            tau[i] = self.tau_cmd[i] + self.noise[i] + forces.friction(i, v[i]);
        }
        let contact = match &forces.surface {
            Some(s) => {
                forward_kinematics_velocity(model, data, q, v)?;
                s.evaluate(model, data, q, jac, self.dt)?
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
}
