//! Composite rigid-body algorithm: the joint-space mass matrix.

use crate::data::Data;
use crate::error::{check_vec, InputError};
use crate::kinematics::fk_pass;
use crate::model::{JointType, Model};
use crate::spatial::{vec6, OriginInertia, Se3};
use crate::structure::shift_origin;
use nalgebra::Vector3;

/// Composite rigid-body algorithm: joint-space mass matrix into `data.m` (both triangles),
/// the armature added to its diagonal.
pub fn crba<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
) -> Result<&'a nalgebra::DMatrix<f64>, InputError> {
    check_vec("q", q, model.nq())?;
    fk_pass(model, data, q);
    crba_pass(model, data, q);
    Ok(&data.m)
}

/// CRBA after the position pass. Composite inertias are accumulated in each joint's own frame,
/// about its origin (`data.oc`), where the body inertias are constants of the model: moving a
/// composite to the parent is, for an aligned joint, a plane rotation, a relabelling and a
/// shift (no 3×3 products, no world-frame rebuild of each body). Column i of M:
/// `Fᵢ = Iᶜᵢ Sᵢ` in joint axes, expressed once in the world and paired with the world motion
/// subspaces of the ancestors.
pub(crate) fn crba_pass(model: &Model, data: &mut Data, q: &[f64]) {
    let n = model.nv();
    let m = data.m.as_mut_slice();
    // in a serial chain every entry of M is written below
    if !model.serial {
        m.fill(0.0);
    }
    // `oc[i]` holds what children other than joint i + 1 add to joint i (only for joints with
    // such children); the composite moved from joint i + 1 to its parent i stays in `acc` for
    // the next iteration instead (storing it and reading it back at once stalls the load), and
    // `acc` is updated in place: no composite is copied around
    if !model.serial {
        for (y, &side) in data.oc.iter_mut().zip(&model.side_child) {
            if side {
                *y = OriginInertia::zero();
            }
        }
    }
    // `acc` = the composite of joint i; in a chain it arrives from joint i + 1 with joint i's
    // own body already added (`carried`)
    let mut acc = OriginInertia::zero();
    let mut carried = false;
    let armature = model.armature();
    for i in (0..n).rev() {
        let j = &model.joints[i];
        if !carried {
            acc = model.body[i];
        }
        if model.side_child[i] {
            acc.add_assign(&data.oc[i]);
        }
        let (s, c) = data.sc[i];
        let al = model.aligned[i].as_ref();
        // Sᵢᵀ Iᶜᵢ Sᵢ is frame-invariant: the diagonal entry from the local force
        let (fl, mii) = match al {
            Some(al) => al.inertia_times_axis(&acc),
            None => {
                let sl = match j.kind {
                    JointType::Revolute => vec6(&Vector3::zeros(), &j.axis),
                    JointType::Prismatic => vec6(&j.axis, &Vector3::zeros()),
                };
                let fl = acc.mul_motion(&sl);
                (fl, sl.dot(&fl))
            }
        };
        m[i * n + i] = mii + armature[i];
        let Some(p) = j.parent else {
            carried = false;
            continue;
        };
        let fw = data.omi[i].act_force(&fl);
        let mut a = Some(p);
        while let Some(k) = a {
            let mki = data.s[k].dot(&fw);
            m[i * n + k] = mki;
            m[k * n + i] = mki;
            a = model.joints[k].parent;
        }
        carried = p + 1 == i;
        let zero = OriginInertia::zero();
        let base = if carried { &model.body[p] } else { &zero };
        let y = match al {
            Some(al) => al.inertia_to_parent(&acc, s * al.sign, c, &j.placement.t, base),
            None => inertia_to_parent(&acc, &j.transform_sc(q[i], s, c), base),
        };
        if carried {
            acc = y;
        } else {
            data.oc[p].add_assign(&y);
        }
    }
}

/// A composite inertia about a joint's origin (joint axes) expressed about its parent's origin
/// (parent axes), through the general joint placement `x`.
fn inertia_to_parent(y: &OriginInertia, x: &Se3, base: &OriginInertia) -> OriginInertia {
    let h = x.r * y.h;
    let io = x.r * y.io * x.r.transpose();
    shift_origin(y.m, &h, &io, &x.t, base)
}
