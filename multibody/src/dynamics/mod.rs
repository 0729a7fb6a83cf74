//! Inverse and forward dynamics: RNEA, generalised gravity, nonlinear effects, CRBA, ABA, M⁻¹
//! and energies. All recursions run in the world frame (see [`Data`]).
//!
//! Equation of motion (paper (7), (9)): `M(q) q̈ + C(q, q̇) q̇ + g(q) = τ + Σ J_cᵀ F`, where each
//! external wrench `F` is a [`FrameWrench`] applied by the environment on the robot at a frame.
//!
//! The mass matrix ([`crba`]), the forward dynamics ([`aba`]) and the mass matrix's inverse
//! ([`compute_minverse`]) have a file each; the inverse dynamics and energies are here.

mod aba;
mod crba;
mod minverse;

pub use aba::aba;
pub(crate) use aba::{aba_backward, singular};
pub use crba::crba;
pub use minverse::compute_minverse;
pub(crate) use minverse::minv_pass;

use crate::data::Data;
use crate::error::{check_vec, InputError};
use crate::kinematics::{fk_pass, joint_placement, ReferenceFrame};
use crate::model::Model;
use crate::spatial::{ang, cross_force, cross_motion, lin, vec6, Se3, Vec6};
use nalgebra::{DVector, Vector3};

/// A wrench (force, moment) applied **by the environment on the robot** at a frame, paper (9).
/// It is held constant in its reference frame when differentiating:
/// `Local` = constant in the frame's axes at the frame origin; `LocalWorldAligned` = constant
/// world-axes force and moment at the (moving) frame origin; `World` = constant wrench at the
/// world origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameWrench {
    /// Frame index (see [`Model::frame_id`]).
    pub frame: usize,
    /// (force, moment), in `reference`.
    pub wrench: Vec6,
    /// Frame in which `wrench` is expressed.
    pub reference: ReferenceFrame,
}

/// Gravity offset of the base: `a_0 = −g` as a spatial acceleration.
#[inline]
pub(crate) fn base_acceleration(model: &Model) -> Vec6 {
    vec6(&(-model.gravity), &Vector3::zeros())
}

/// The parent body's spatial velocity and acceleration for a forward recursion; at the root,
/// rest and the base acceleration `a0`.
#[inline]
pub(crate) fn parent_motion(data: &Data, parent: Option<usize>, a0: Vec6) -> (Vec6, Vec6) {
    parent.map_or((Vec6::zeros(), a0), |p| (data.v[p], data.a[p]))
}

/// World placement of the frame of a wrench (valid after the position pass).
#[inline]
pub(crate) fn wrench_frame(model: &Model, data: &Data, w: &FrameWrench) -> Se3 {
    let f = &model.frames[w.frame];
    joint_placement(data, f.parent).compose(&f.placement)
}

/// World wrench (at the world origin) of an external wrench.
#[inline]
pub(crate) fn world_wrench(omf: &Se3, w: &FrameWrench) -> Vec6 {
    match w.reference {
        ReferenceFrame::World => w.wrench,
        ReferenceFrame::Local => omf.act_force(&w.wrench),
        ReferenceFrame::LocalWorldAligned => {
            let f = lin(&w.wrench);
            vec6(&f, &(ang(&w.wrench) + omf.t.cross(&f)))
        }
    }
}

/// Checks the external wrenches and accumulates them per joint into `data.fext` (world frame).
pub(crate) fn load_fext(
    model: &Model,
    data: &mut Data,
    fext: &[FrameWrench],
) -> Result<(), InputError> {
    // without wrenches on moving bodies `data.fext` is left as it is and not read
    // (`data.has_fext`): reading back zeros stored just before waits for the stores
    data.has_fext = false;
    if fext.is_empty() {
        return Ok(());
    }
    for v in data.fext.iter_mut() {
        *v = Vec6::zeros();
    }
    for w in fext {
        if w.frame >= model.frames.len() {
            return Err(InputError::Index {
                what: "frame of wrench",
                index: w.frame,
                len: model.frames.len(),
            });
        }
        check_vec("wrench", w.wrench.as_slice(), 6)?;
        if let Some(j) = model.frames[w.frame].parent {
            let omf = wrench_frame(model, data, w);
            data.fext[j] += world_wrench(&omf, w);
            data.has_fext = true;
        }
    }
    Ok(())
}

/// Inverse dynamics (RNEA): `τ = M q̈ + C q̇ + g − Σ J_cᵀ F` into `data.tau` (`M` with the
/// armature: the rotor torque `armature ∘ q̈` is included, as in Pinocchio).
/// Also leaves placements, velocities, accelerations and forces in `data`.
pub fn rnea<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
    fext: &[FrameWrench],
) -> Result<&'a DVector<f64>, InputError> {
    check_vec("q", q, model.nq())?;
    check_vec("v", v, model.nv())?;
    check_vec("a", a, model.nv())?;
    fk_pass(model, data, q);
    load_fext(model, data, fext)?;
    rnea_pass(model, data, v, a, true);
    Ok(&data.tau)
}

/// RNEA passes after the position pass. `gravity = false` drops g (for C q̇ alone).
pub(crate) fn rnea_pass(model: &Model, data: &mut Data, v: &[f64], a: &[f64], gravity: bool) {
    let a0 = if gravity {
        base_acceleration(model)
    } else {
        Vec6::zeros()
    };
    for (i, j) in model.joints.iter().enumerate() {
        let (vp, ap) = parent_motion(data, j.parent, a0);
        let s = data.s[i];
        let vi = vp + s * v[i];
        let ai = ap + s * a[i] + cross_motion(&vi, &s) * v[i];
        let y = j.inertia.transformed(&data.omi[i]);
        let h = y.mul_motion(&vi);
        let f = y.mul_motion(&ai) + cross_force(&vi, &h);
        data.f[i] = if data.has_fext { f - data.fext[i] } else { f };
        data.v[i] = vi;
        data.a[i] = ai;
    }
    let armature = model.armature();
    for i in (0..model.nv()).rev() {
        data.tau[i] = data.s[i].dot(&data.f[i]) + armature[i] * a[i];
        if let Some(p) = model.joints[i].parent {
            let fi = data.f[i];
            data.f[p] += fi;
        }
    }
}

/// Nonlinear effects `C(q, q̇) q̇ + g(q)` (RNEA with q̈ = 0, no external wrench) into `data.nle`.
pub fn nonlinear_effects<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<&'a DVector<f64>, InputError> {
    check_vec("q", q, model.nq())?;
    check_vec("v", v, model.nv())?;
    fk_pass(model, data, q);
    let a0 = base_acceleration(model);
    for (i, j) in model.joints.iter().enumerate() {
        let (vp, ap) = parent_motion(data, j.parent, a0);
        let s = data.s[i];
        let vi = vp + s * v[i];
        let ai = ap + cross_motion(&vi, &s) * v[i];
        let y = j.inertia.transformed(&data.omi[i]);
        let h = y.mul_motion(&vi);
        data.f[i] = y.mul_motion(&ai) + cross_force(&vi, &h);
        data.v[i] = vi;
        data.a[i] = ai;
    }
    for i in (0..model.nv()).rev() {
        data.nle[i] = data.s[i].dot(&data.f[i]);
        if let Some(p) = model.joints[i].parent {
            let fi = data.f[i];
            data.f[p] += fi;
        }
    }
    Ok(&data.nle)
}

/// Generalised gravity `g(q)` into `data.g`.
pub fn generalized_gravity<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
) -> Result<&'a DVector<f64>, InputError> {
    check_vec("q", q, model.nq())?;
    fk_pass(model, data, q);
    let g = -model.gravity;
    for (i, j) in model.joints.iter().enumerate() {
        // f = Y a0 with a0 = (−g, 0): force m(−g), moment c × m(−g)
        let c = data.omi[i].act_point(&j.inertia.com);
        let fl = g * j.inertia.mass;
        data.f[i] = vec6(&fl, &c.cross(&fl));
    }
    for i in (0..model.nv()).rev() {
        data.g[i] = data.s[i].dot(&data.f[i]);
        if let Some(p) = model.joints[i].parent {
            let fi = data.f[i];
            data.f[p] += fi;
        }
    }
    Ok(&data.g)
}

/// Kinetic energy `½ q̇ᵀ M q̇`, the rotors' `½ armature q̇²` included (also updates placements and velocities).
pub fn kinetic_energy(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<f64, InputError> {
    crate::kinematics::forward_kinematics_velocity(model, data, q, v)?;
    let mut e = 0.0;
    for (i, j) in model.joints.iter().enumerate() {
        let y = j.inertia.transformed(&data.omi[i]);
        e += 0.5 * data.v[i].dot(&y.mul_motion(&data.v[i]));
        e += 0.5 * model.armature()[i] * v[i] * v[i];
    }
    Ok(e)
}

/// Potential energy `−Σ mᵢ gᵀ cᵢ` of the moving bodies (zero at the world origin).
pub fn potential_energy(model: &Model, data: &mut Data, q: &[f64]) -> Result<f64, InputError> {
    check_vec("q", q, model.nq())?;
    fk_pass(model, data, q);
    let mut e = 0.0;
    for (i, j) in model.joints.iter().enumerate() {
        let c = data.omi[i].act_point(&j.inertia.com);
        e -= j.inertia.mass * model.gravity.dot(&c);
    }
    Ok(e)
}
