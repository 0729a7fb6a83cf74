//! Articulated-body algorithm: forward dynamics, and its backward sweep shared with the
//! derivatives.

use super::{base_acceleration, load_fext, FrameWrench};
use crate::data::Data;
use crate::error::{check_vec, InputError};
use crate::kinematics::fk_pass;
use crate::model::Model;
use crate::spatial::{ang, cross_force, cross_motion, lin, vec6, Mat6, OriginInertia, Se3, Vec6};
use nalgebra::{DVector, Vector3};

/// Articulated-body algorithm: forward dynamics `q̈ = M⁻¹(τ + Σ J_cᵀ F − C q̇ − g)` into `data.ddq`.
/// A singular mass matrix (a massless moving subtree without armature) is refused with
/// [`InputError::NotPositiveDefinite`] naming the joint, never turned into NaN.
pub fn aba<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    fext: &[FrameWrench],
) -> Result<&'a DVector<f64>, InputError> {
    check_vec("q", q, model.nq())?;
    check_vec("v", v, model.nv())?;
    check_vec("tau", tau, model.nv())?;
    fk_pass(model, data, q);
    load_fext(model, data, fext)?;
    // The recursion is referred to the centroid `o` of the joint origins rather than to the
    // world origin: about a point at distance d from the bodies the articulated inertias grow
    // as m d² and the bias moments as d |f|, and the pivots recover joint-sized quantities from
    // them by cancellation (rounding error ∝ d²). Shifting every quantity by one constant
    // point costs a cross product per vector; the outputs are moved back to the world origin.
    let o = centroid(&data.omi);
    if data.has_fext {
        for f in data.fext.iter_mut() {
            *f = force_about(f, &o);
        }
    }
    for (i, j) in model.joints.iter().enumerate() {
        let vp = j.parent.map_or(Vec6::zeros(), |p| data.v[p]);
        let s = motion_at(&data.s[i], &o);
        data.hc[i] = s;
        let vi = vp + s * v[i];
        data.c[i] = cross_motion(&vi, &s) * v[i];
        let y = OriginInertia::from_placed_about(&j.inertia, &data.omi[i], &o);
        y.matrix_into(&mut data.ia[i]);
        let h = y.mul_motion(&vi);
        let pa = cross_force(&vi, &h);
        data.pa[i] = if data.has_fext { pa - data.fext[i] } else { pa };
        data.v[i] = vi;
    }
    // the backward pass reads `data.s`: the shifted subspaces are swapped in (no copy)
    std::mem::swap(&mut data.s, &mut data.hc);
    let backward = aba_backward(model, data, tau);
    std::mem::swap(&mut data.s, &mut data.hc);
    backward?;
    let a0 = base_acceleration(model);
    let neg = -o;
    for (i, j) in model.joints.iter().enumerate() {
        // `c` holds, once visited, the acceleration about `o` (children read it there)
        let ap = j.parent.map_or(a0, |p| data.c[p]) + data.c[i];
        let qdd = (data.uu[i] - data.uvec[i].dot(&ap)) * data.dinv[i];
        data.ddq[i] = qdd;
        let ai = ap + data.hc[i] * qdd;
        data.c[i] = ai;
        data.a[i] = motion_at(&ai, &neg);
        data.v[i] = motion_at(&data.v[i], &neg);
    }
    Ok(&data.ddq)
}

/// Mean of the joint origins (the world origin for a model without joints).
#[inline]
fn centroid(omi: &[Se3]) -> Vector3<f64> {
    let sum = omi.iter().fold(Vector3::zeros(), |acc, x| acc + x.t);
    sum / (omi.len().max(1) as f64)
}

/// A twist taken at the world origin, taken at the point `o` instead: `v + ω × o`.
#[inline]
fn motion_at(m: &Vec6, o: &Vector3<f64>) -> Vec6 {
    let w = ang(m);
    vec6(&(lin(m) + w.cross(o)), &w)
}

/// A wrench taken at the world origin, taken at the point `o` instead: `n − o × f`.
#[inline]
fn force_about(f: &Vec6, o: &Vector3<f64>) -> Vec6 {
    let fl = lin(f);
    vec6(&fl, &(ang(f) - o.cross(&fl)))
}

/// ABA backward pass: articulated inertias `ia` and bias forces `pa` (both accumulated into the
/// parents), `uvec` = Uᵢ = IAᵢSᵢ, `dinv` = 1/Dᵢ with Dᵢ = SᵢᵀUᵢ + armatureᵢ, `uu` = uᵢ = τᵢ − Sᵢᵀpaᵢ.
///
/// A pivot `Dᵢ` that is not positive relative to the articulated inertia's size (below
/// `1e-13 · max diag(IAᵢ) · |Sᵢ|²`, which is 0 for a massless subtree) means that M is
/// singular: the pass stops with [`InputError::NotPositiveDefinite`].
pub(crate) fn aba_backward(model: &Model, data: &mut Data, tau: &[f64]) -> Result<(), InputError> {
    let n = model.nv();
    let armature = model.armature();
    for i in (0..n).rev() {
        let s = data.s[i];
        let u: Vec6 = data.ia[i] * s;
        let d = s.dot(&u) + armature[i];
        let ia = &data.ia[i];
        let size = (0..6).fold(0.0f64, |m, k| m.max(ia[(k, k)])) * s.norm_squared();
        if d.is_nan() || d <= 1e-13 * size.max(0.0) || d.is_infinite() {
            return Err(singular(model, i));
        }
        let dinv = 1.0 / d;
        let ui = tau[i] - s.dot(&data.pa[i]);
        data.uvec[i] = u;
        data.dinv[i] = dinv;
        data.uu[i] = ui;
        if let Some(p) = model.joints[i].parent {
            let ia: Mat6 = data.ia[i] - u * (u.transpose() * dinv);
            let pa = data.pa[i] + ia * data.c[i] + u * (ui * dinv);
            data.ia[p] += ia;
            data.pa[p] += pa;
        }
    }
    Ok(())
}

/// The error of a singular mass matrix at joint `i`.
#[cold]
pub(crate) fn singular(model: &Model, i: usize) -> InputError {
    InputError::NotPositiveDefinite {
        pivot: i,
        joint: model
            .joints
            .get(i)
            .map_or_else(String::new, |j| j.name.clone()),
    }
}
