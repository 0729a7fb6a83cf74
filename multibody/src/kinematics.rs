//! Forward kinematics, frame placements, velocities and Jacobians, and the SE(3) log error of a
//! frame with its Jacobian (for pose-tracking costs).
//!
//! Jacobians are 6×nv, rows ordered (linear, angular), written into a caller-provided
//! `DMatrix<f64>` of that shape (allocated once by the caller). Conventions as Pinocchio:
//! * [`ReferenceFrame::World`]: twist of the frame's body at the world origin, world axes;
//! * [`ReferenceFrame::Local`]: twist at the frame origin, frame axes;
//! * [`ReferenceFrame::LocalWorldAligned`]: twist at the frame origin, world axes (the linear
//!   rows are then the velocity of the frame origin).

use crate::data::Data;
use crate::error::{check_vec, InputError};
use crate::model::{JointType, Model};
use crate::spatial::{ang, jlog6, lin, log6, vec6, Se3, Vec6};
use nalgebra::{DMatrix, Matrix6};

/// Frame in which a twist, Jacobian or wrench is expressed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReferenceFrame {
    /// At the world origin, world axes.
    World,
    /// At the frame origin, frame axes.
    Local,
    /// At the frame origin, world axes.
    LocalWorldAligned,
}

/// Position pass: joint placements `data.omi`, world motion subspaces `data.s` and each
/// revolute joint's `(sin q, cos q)` in `data.sc` (for later passes of the same call). A joint with
/// the aligned structure (see [`crate::structure`]) gets `ᵒRᵢ = (ᵒR_λ P) Rₖ(q)`: a relabelling
/// of the parent's columns and one plane rotation, no 3×3 product.
#[inline]
pub(crate) fn fk_pass(model: &Model, data: &mut Data, q: &[f64]) {
    // all angles first, two at a time: independent of each other and of the placements
    crate::trig::sin_cos_all(q, &mut data.sc);
    for (sc, j) in data.sc.iter_mut().zip(&model.joints) {
        if j.kind == JointType::Prismatic {
            *sc = (0.0, 1.0);
        }
    }
    for (i, (j, al)) in model.joints.iter().zip(&model.aligned).enumerate() {
        let (s, c) = data.sc[i];
        // the parent's placement is read in place, never copied: a copy reads it back in
        // other pieces than the previous joint stored it in, and such a load waits
        let parent = j.parent.map(|p| &data.omi[p]);
        let (omi, ax) = match al {
            Some(al) => {
                let (r, ax) = al.world_rotation(parent.map(|p| &p.r), s * al.sign, c);
                let t = parent.map_or(j.placement.t, |op| op.r * j.placement.t + op.t);
                (Se3 { r, t }, ax)
            }
            None => {
                let lmi = j.transform_sc(q[i], s, c);
                let omi = parent.map_or(lmi, |op| op.compose(&lmi));
                (omi, omi.r * j.axis)
            }
        };
        data.s[i] = match j.kind {
            JointType::Revolute => vec6(&omi.t.cross(&ax), &ax),
            JointType::Prismatic => vec6(&ax, &nalgebra::Vector3::zeros()),
        };
        data.omi[i] = omi;
    }
}

/// Forward kinematics: world placements of all joints (`data.omi`) and their motion subspaces.
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) -> Result<(), InputError> {
    check_vec("q", q, model.nq())?;
    fk_pass(model, data, q);
    Ok(())
}

/// Forward kinematics with velocities: also the world spatial velocity of every body (`data.v`).
pub fn forward_kinematics_velocity(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<(), InputError> {
    check_vec("q", q, model.nq())?;
    check_vec("v", v, model.nv())?;
    fk_pass(model, data, q);
    for (i, j) in model.joints.iter().enumerate() {
        let vp = j.parent.map_or(Vec6::zeros(), |p| data.v[p]);
        data.v[i] = vp + data.s[i] * v[i];
    }
    Ok(())
}

/// World placement of joint (`None` = fixed base) from the last kinematics pass.
#[inline]
pub(crate) fn joint_placement(data: &Data, j: Option<usize>) -> Se3 {
    j.map_or(Se3::identity(), |j| data.omi[j])
}

/// Updates `data.omf` (world placement of every frame) from the last kinematics pass.
pub fn update_frame_placements(model: &Model, data: &mut Data) {
    for (k, f) in model.frames.iter().enumerate() {
        data.omf[k] = joint_placement(data, f.parent).compose(&f.placement);
    }
}

fn check_frame(model: &Model, frame: usize) -> Result<(), InputError> {
    if frame >= model.frames.len() {
        return Err(InputError::Index {
            what: "frame",
            index: frame,
            len: model.frames.len(),
        });
    }
    Ok(())
}

/// World placement of one frame from the last kinematics pass (no need for
/// [`update_frame_placements`]).
pub fn frame_placement(model: &Model, data: &Data, frame: usize) -> Result<Se3, InputError> {
    check_frame(model, frame)?;
    let f = &model.frames[frame];
    Ok(joint_placement(data, f.parent).compose(&f.placement))
}

/// Expresses a world twist (at the world origin) in `rf` for a frame placed at `omf`.
#[inline]
pub fn twist_in(omf: &Se3, rf: ReferenceFrame, w: &Vec6) -> Vec6 {
    match rf {
        ReferenceFrame::World => *w,
        ReferenceFrame::Local => omf.act_inv_motion(w),
        ReferenceFrame::LocalWorldAligned => {
            let a = ang(w);
            vec6(&(lin(w) + a.cross(&omf.t)), &a)
        }
    }
}

/// Spatial velocity of a frame in `rf`, from the last [`forward_kinematics_velocity`] (or any
/// algorithm that computes velocities: RNEA, ABA, derivatives).
pub fn frame_velocity(
    model: &Model,
    data: &Data,
    frame: usize,
    rf: ReferenceFrame,
) -> Result<Vec6, InputError> {
    check_frame(model, frame)?;
    let f = &model.frames[frame];
    let omf = joint_placement(data, f.parent).compose(&f.placement);
    let w = f.parent.map_or(Vec6::zeros(), |j| data.v[j]);
    Ok(twist_in(&omf, rf, &w))
}

fn check_jac(model: &Model, out: &DMatrix<f64>) -> Result<(), InputError> {
    if out.nrows() != 6 || out.ncols() != model.nv() {
        return Err(InputError::Shape {
            what: "jacobian",
            expected: (6, model.nv()),
            got: out.shape(),
        });
    }
    Ok(())
}

/// Jacobian (6×nv) of a frame in `rf`, from the last kinematics pass: `twist = J q̇`.
pub fn frame_jacobian(
    model: &Model,
    data: &Data,
    frame: usize,
    rf: ReferenceFrame,
    out: &mut DMatrix<f64>,
) -> Result<(), InputError> {
    check_frame(model, frame)?;
    check_jac(model, out)?;
    out.fill(0.0);
    let f = &model.frames[frame];
    let omf = joint_placement(data, f.parent).compose(&f.placement);
    let mut j = f.parent;
    while let Some(i) = j {
        let col = twist_in(&omf, rf, &data.s[i]);
        out.fixed_view_mut::<6, 1>(0, i).copy_from(&col);
        j = model.joints[i].parent;
    }
    Ok(())
}

/// Forward kinematics followed by [`frame_jacobian`]; returns the frame placement.
pub fn compute_frame_jacobian(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    frame: usize,
    rf: ReferenceFrame,
    out: &mut DMatrix<f64>,
) -> Result<Se3, InputError> {
    forward_kinematics(model, data, q)?;
    frame_jacobian(model, data, frame, rf, out)?;
    frame_placement(model, data, frame)
}

/// Pose error of a frame w.r.t. a reference and its Jacobian, from the last kinematics pass:
/// `e = log6(X_ref⁻¹ X_frame(q))` (paper: `X_ref ⊖ X(q)`), a twist (linear, angular) in the
/// frame's own axes, and `de/dq = Jlog6(e) J_local(q)` (6×nv, written into `jac`).
pub fn frame_log_error(
    model: &Model,
    data: &Data,
    frame: usize,
    reference: &Se3,
    jac: &mut DMatrix<f64>,
) -> Result<Vec6, InputError> {
    frame_jacobian(model, data, frame, ReferenceFrame::Local, jac)?;
    let x = frame_placement(model, data, frame)?;
    let e = log6(&reference.inverse().compose(&x));
    let jl: Matrix6<f64> = jlog6(&e);
    let f = &model.frames[frame];
    let mut j = f.parent;
    while let Some(i) = j {
        let col = jl * jac.fixed_view::<6, 1>(0, i);
        jac.fixed_view_mut::<6, 1>(0, i).copy_from(&col);
        j = model.joints[i].parent;
    }
    Ok(e)
}
