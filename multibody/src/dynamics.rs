//! Inverse and forward dynamics: RNEA, generalised gravity, nonlinear effects, CRBA, ABA, M⁻¹
//! and energies. All recursions run in the world frame (see [`Data`]).
//!
//! Equation of motion (paper (7), (9)): `M(q) q̈ + C(q, q̇) q̇ + g(q) = τ + Σ J_cᵀ F`, where each
//! external wrench `F` is a [`FrameWrench`] applied by the environment on the robot at a frame.

use crate::data::Data;
use crate::error::{check_vec, InputError};
use crate::kinematics::{fk_pass, joint_placement, ReferenceFrame};
use crate::model::{JointType, Model};
use crate::small_inverse::spd_inverse;
use crate::spatial::{ang, cross_force, cross_motion, lin, vec6, Mat6, OriginInertia, Se3, Vec6};
use crate::structure::shift_origin;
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

/// Inverse of the mass matrix into `data.minv` (CRBA, then a dense Cholesky factorisation and
/// triangular inversion, `M⁻¹ = L⁻ᵀ L⁻¹`; `data.m` is filled too). For the Panda's n = 7 this
/// is cheaper than the O(n²) articulated-body recursion, which [`aba_derivatives`] uses
/// because it gets the factors for free from its ABA pass.
///
/// [`aba_derivatives`]: crate::aba_derivatives
pub fn compute_minverse<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
) -> Result<&'a nalgebra::DMatrix<f64>, InputError> {
    check_vec("q", q, model.nq())?;
    fk_pass(model, data, q);
    crba_pass(model, data, q);
    cholesky_inverse(data).map_err(|pivot| singular(model, pivot))?;
    Ok(&data.minv)
}

/// `data.minv = data.m⁻¹` through the column-major scratch `data.chol` (no allocation). A
/// pivot that is not above `1e-13` times its diagonal entry of M (M singular to working
/// precision) is refused: `Err(pivot index)`.
pub(crate) fn cholesky_inverse(data: &mut Data) -> Result<(), usize> {
    let n = data.m.nrows();
    let (m, out) = (data.m.as_slice(), data.minv.as_mut_slice());
    // the sizes of arms and hands get loops of fixed length (see `small_inverse`)
    match n {
        1 => return spd_inverse::<1>(m, out),
        2 => return spd_inverse::<2>(m, out),
        3 => return spd_inverse::<3>(m, out),
        4 => return spd_inverse::<4>(m, out),
        5 => return spd_inverse::<5>(m, out),
        6 => return spd_inverse::<6>(m, out),
        7 => return spd_inverse::<7>(m, out),
        8 => return spd_inverse::<8>(m, out),
        9 => return spd_inverse::<9>(m, out),
        _ => {}
    }
    let l = data.chol.as_mut_slice();
    l.copy_from_slice(data.m.as_slice());
    // right-looking Cholesky on the lower triangle: column j of L, then update the trailing part
    for j in 0..n {
        let d = l[j * n + j];
        // l's diagonal entry before the elimination of column j is M's own
        if d.is_nan() || d <= 0.0 || d.is_infinite() || d <= 1e-13 * data.m.as_slice()[j * n + j] {
            return Err(j);
        }
        let djj = d.sqrt();
        let inv = 1.0 / djj;
        l[j * n + j] = djj;
        data.uu[j] = inv;
        for i in (j + 1)..n {
            l[j * n + i] *= inv;
        }
        for c in (j + 1)..n {
            let lcj = l[j * n + c];
            let (head, tail) = l.split_at_mut(c * n);
            let colj = &head[j * n + c..j * n + n];
            for (x, y) in tail[c..n].iter_mut().zip(colj) {
                *x -= lcj * y;
            }
        }
    }
    // X = L⁻¹ (lower), column by column, stored in minv
    let x = data.minv.as_mut_slice();
    x.fill(0.0);
    for c in 0..n {
        let xc = &mut x[c * n..(c + 1) * n];
        xc[c] = 1.0;
        for k in c..n {
            let xk = xc[k] * data.uu[k];
            xc[k] = xk;
            for (xi, li) in xc[(k + 1)..n]
                .iter_mut()
                .zip(&l[k * n + k + 1..(k + 1) * n])
            {
                *xi -= xk * li;
            }
        }
    }
    // M⁻¹ = Xᵀ X: entry (i, j) is the dot product of columns i and j of X (from row max(i, j));
    // the columns of X are copied into `chol` first (L is no longer needed)
    l.copy_from_slice(x);
    for j in 0..n {
        for i in 0..=j {
            let s: f64 = l[i * n + j..(i + 1) * n]
                .iter()
                .zip(&l[j * n + j..(j + 1) * n])
                .map(|(a, b)| a * b)
                .sum();
            x[j * n + i] = s;
            x[i * n + j] = s;
        }
    }
    Ok(())
}

/// `data.minv = M⁻¹` from the articulated-body factors (`data.uvec` = Uᵢ = IAᵢ Sᵢ,
/// `data.dinv` = 1/Dᵢ) of an ABA backward pass: ABA applied to the n unit torques at once,
/// with zero velocity and gravity. Backward: `uᵢ = eᵢᵀ − Sᵢᵀ Fᵢ`, `F_λ += Fᵢ + Uᵢ uᵢ/Dᵢ`;
/// forward: `M⁻¹[i, :] = (uᵢ − Uᵢᵀ A_λ)/Dᵢ`, `Aᵢ = A_λ + Sᵢ M⁻¹[i, :]`.
pub(crate) fn minv_pass(model: &Model, data: &mut Data) -> Result<(), InputError> {
    let n = model.nv();
    for (i, d) in data.dinv.iter().enumerate() {
        if !(d.is_finite() && *d > 0.0) {
            return Err(singular(model, i));
        }
    }
    // the row splits below need λ(i) < i, which `Model` guarantees (its joints cannot be
    // edited after the build); checked anyway, so a broken order is refused, never indexed
    for (i, j) in model.joints.iter().enumerate() {
        if let Some(p) = j.parent.filter(|&p| p >= i) {
            return Err(InputError::Index {
                what: "joint parent (must precede its child)",
                index: p,
                len: i,
            });
        }
    }
    for f in data.fmat.iter_mut() {
        *f = Vec6::zeros();
    }
    // row i of `fmat` (n entries from i·n) is Fᵢ during the backward sweep and Aᵢ during the
    // forward one; parents come first (λ(i) < i), so rows p and i split apart at i·n
    let minv = data.minv.as_mut_slice();
    for i in (0..n).rev() {
        let (s, u, dinv) = (data.s[i], data.uvec[i], data.dinv[i]);
        let end = model.subtree_end[i];
        let (lo, hi) = data.fmat.split_at_mut(i * n);
        let row_i = &hi[..n];
        let mut parent_row = model.joints[i].parent.map(|p| &mut lo[p * n..(p + 1) * n]);
        for k in i..end {
            let fik = row_i[k];
            let uik = if k == i { 1.0 } else { 0.0 } - s.dot(&fik);
            minv[k * n + i] = uik;
            if let Some(fp) = parent_row.as_deref_mut() {
                fp[k] += fik + u * (uik * dinv);
            }
        }
        // entries of row i outside the subtree are zero before the forward sweep
        for k in end..n {
            minv[k * n + i] = 0.0;
        }
    }
    // forward: only the upper triangle (k ≥ i); the lower one follows by symmetry, and the
    // rows of descendants never need columns k < i of Aᵢ
    for i in 0..n {
        let (s, u, dinv) = (data.s[i], data.uvec[i], data.dinv[i]);
        let (lo, hi) = data.fmat.split_at_mut(i * n);
        let row_i = &mut hi[..n];
        let parent_row = model.joints[i].parent.map(|p| &lo[p * n..(p + 1) * n]);
        for k in i..n {
            let ap = parent_row.map_or(Vec6::zeros(), |fp| fp[k]);
            let x = (minv[k * n + i] - u.dot(&ap)) * dinv;
            minv[k * n + i] = x;
            // the backward storage of row i is no longer needed: reuse it for Aᵢ
            row_i[k] = ap + s * x;
        }
        for k in 0..i {
            minv[k * n + i] = minv[i * n + k];
        }
    }
    Ok(())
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
