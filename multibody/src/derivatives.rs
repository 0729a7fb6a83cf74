//! Analytic derivatives of inverse and forward dynamics.
//!
//! World-frame formulation in the spirit of Carpentier & Mansard (RSS 2018), derived here as
//! follows. Moving `q_k` rotates the subtree of joint `k` about its axis `S_k`, so every
//! world-frame quantity of that subtree varies by the action of `S_k`, plus, for velocities and
//! accelerations, the terms `Ψ̇_k = v_λ(k) × S_k` and `Ψ̈_k = a_λ(k) × S_k + v_λ(k) × Ψ̇_k`:
//! `∂v_i/∂q_k = S_k × v_i + Ψ̇_k`, `∂a_i/∂q_k = S_k × a_i + Ψ̈_k + Ψ̇_k × v_i`. With the body
//! force `f_i = Y_i a_i + v_i ×* Y_i v_i − f_ext,i` and the linear map
//! `C_i u = Y_i (u × v_i) + u ×* (Y_i v_i) + v_i ×* (Y_i u)`, the invariance of the power
//! pairing gives, with composite (subtree) sums `Yᶜ`, `Cᶜ` and `F` (net joint force):
//! * `j ⪰ k`: `∂τ_j/∂q_k = S_jᵀ (Yᶜ_j Ψ̈_k + Cᶜ_j Ψ̇_k)`, `∂τ_j/∂q̇_k = S_jᵀ (Cᶜ_j S_k + 2 Yᶜ_j Ψ̇_k)`;
//! * `j ≺ k`: `∂τ_j/∂q_k = S_jᵀ (S_k ×* F_k + Yᶜ_k Ψ̈_k + Cᶜ_k Ψ̇_k)`,
//!   `∂τ_j/∂q̇_k = S_jᵀ (Cᶜ_k S_k + 2 Yᶜ_k Ψ̇_k)`.
//!
//! External wrenches held constant in the `Local` frame move rigidly with their body and are
//! covered by the `F` term; `LocalWorldAligned` and `World` wrenches get an explicit correction.
//! Forward-dynamics derivatives follow from `∂q̈/∂x = −M⁻¹ ∂τ/∂x` at `q̈ = ABA(q, q̇, τ)`, and
//! `∂q̈/∂τ = M⁻¹`. The armature adds `armature ∘ q̈` to `τ`: nothing to `∂τ/∂q` or `∂τ/∂q̇`, its
//! diagonal to `M` (and so to `M⁻¹` and the forward-dynamics derivatives).

use crate::data::Data;
use crate::dynamics::{
    aba_backward, base_acceleration, load_fext, minv_pass, parent_motion, wrench_frame, FrameWrench,
};
use crate::error::{check_vec, InputError};
use crate::kinematics::{fk_pass, ReferenceFrame};
use crate::model::Model;
use crate::spatial::{
    ang, cross_force, cross_motion, force_bar_matrix, lin, vec6, Mat6, OriginInertia, Vec6,
};
use nalgebra::DMatrix;

/// Derivatives of RNEA: `∂τ/∂q` into `data.drnea_dq`, `∂τ/∂q̇` into `data.drnea_dv`
/// (`∂τ/∂q̈ = M`, see [`crba`](crate::crba)); also `τ` into `data.tau`. External wrenches are
/// held constant in their reference frame.
pub fn rnea_derivatives(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
    fext: &[FrameWrench],
) -> Result<(), InputError> {
    check_vec("q", q, model.nq())?;
    check_vec("v", v, model.nv())?;
    check_vec("a", a, model.nv())?;
    fk_pass(model, data, q);
    load_fext(model, data, fext)?;
    rnea_derivatives_pass(model, data, v, a);
    wrench_corrections(model, data, fext);
    // the rotor torque armature ∘ q̈ depends on neither q nor q̇
    for ((t, arm), ai) in data.tau.iter_mut().zip(model.armature()).zip(a) {
        *t += arm * ai;
    }
    Ok(())
}

fn rnea_derivatives_pass(model: &Model, data: &mut Data, v: &[f64], a: &[f64]) {
    let a0 = base_acceleration(model);
    for (i, j) in model.joints.iter().enumerate() {
        let (vp, ap) = parent_motion(data, j.parent, a0);
        let s = data.s[i];
        let psid = cross_motion(&vp, &s);
        let psidd = cross_motion(&ap, &s) + cross_motion(&vp, &psid);
        let vi = vp + s * v[i];
        let ai = ap + s * a[i] + psid * v[i];
        let y = OriginInertia::from_placed(&j.inertia, &data.omi[i]);
        let h = y.mul_motion(&vi);
        let f = y.mul_motion(&ai) + cross_force(&vi, &h);
        data.f[i] = if data.has_fext { f - data.fext[i] } else { f };
        y.mul_cross_matrix_into(&vi, &mut data.yvc[i]);
        data.oc[i] = y;
        data.hc[i] = h;
        data.psid[i] = psid;
        data.psidd[i] = psidd;
        data.v[i] = vi;
        data.a[i] = ai;
    }
    rnea_derivatives_backward(model, data);
}

/// Backward half of the RNEA derivatives: from the per-body `f` (body forces), `oc` (inertias
/// Yᵢ), `hc` (momenta Yᵢvᵢ), `yvc` (Yᵢ[vᵢ×]), `psid`, `psidd` of a forward pass, the torques
/// into `data.tau` and `∂τ/∂q`, `∂τ/∂q̇` (composite sums accumulated in place).
fn rnea_derivatives_backward(model: &Model, data: &mut Data) {
    let n = model.nv();
    data.drnea_dq.fill(0.0);
    data.drnea_dv.fill(0.0);
    for i in (0..n).rev() {
        let s = data.s[i];
        let fi = data.f[i];
        data.tau[i] = s.dot(&fi);
        let yc = data.oc[i];
        // Cᶜ = [·×* h]-matrix − Y[v×] − (Y[v×])ᵀ, entry by entry (no transposed temporary)
        let fb = force_bar_matrix(&data.hc[i]);
        let yv = &data.yvc[i];
        let cc = Mat6::from_fn(|r, c| (fb[(r, c)] - yv[(r, c)]) - yv[(c, r)]);
        let (psid, psidd) = (data.psid[i], data.psidd[i]);
        data.alpha[i] = yc.mul_motion(&s);
        data.beta[i] = cc.tr_mul(&s);
        let ypsid = yc.mul_motion(&psid);
        let w: Vec6 = cross_force(&s, &fi) + yc.mul_motion(&psidd) + cc * psid;
        let z: Vec6 = cc * s + ypsid * 2.0;
        let end = model.subtree_end[i];
        // column i: rows i..end (the subtree, contiguous), then the ancestors
        let dq = &mut data.drnea_dq.as_mut_slice()[i * n..(i + 1) * n];
        let dv = &mut data.drnea_dv.as_mut_slice()[i * n..(i + 1) * n];
        for (((q, v), al), be) in dq[i..end]
            .iter_mut()
            .zip(dv[i..end].iter_mut())
            .zip(&data.alpha[i..end])
            .zip(&data.beta[i..end])
        {
            *q = al.dot(&psidd) + be.dot(&psid);
            *v = be.dot(&s) + 2.0 * al.dot(&psid);
        }
        let mut anc = model.joints[i].parent;
        while let Some(jj) = anc {
            let sj = &data.s[jj];
            dq[jj] = sj.dot(&w);
            dv[jj] = sj.dot(&z);
            anc = model.joints[jj].parent;
        }
        if let Some(p) = model.joints[i].parent {
            let (yvc, hc) = (data.yvc[i], data.hc[i]);
            data.oc[p].add_assign(&yc);
            data.yvc[p] += yvc;
            data.hc[p] += hc;
            data.f[p] += fi;
        }
    }
}

/// Non-rigid variation of `World` / `LocalWorldAligned` wrenches (see module doc).
fn wrench_corrections(model: &Model, data: &mut Data, fext: &[FrameWrench]) {
    for w in fext {
        if w.reference == ReferenceFrame::Local {
            continue;
        }
        let Some(b) = model.frames[w.frame].parent else {
            continue;
        };
        let omf = wrench_frame(model, data, w);
        let mut k = Some(b);
        while let Some(kk) = k {
            let sk = data.s[kk];
            let d = match w.reference {
                ReferenceFrame::World => -cross_force(&sk, &w.wrench),
                _ => {
                    let om = ang(&sk);
                    let wf = om.cross(&lin(&w.wrench));
                    -vec6(&wf, &(omf.t.cross(&wf) + om.cross(&ang(&w.wrench))))
                }
            };
            // τ contains −f_ext: ∂τ_j/∂q_k −= S_j · D_k for all j on the path to b
            let mut j = Some(b);
            while let Some(jj) = j {
                data.drnea_dq[(jj, kk)] -= data.s[jj].dot(&d);
                j = model.joints[jj].parent;
            }
            k = model.joints[kk].parent;
        }
    }
}

/// Derivatives of forward dynamics at `(q, q̇, τ)`: `q̈` into `data.ddq`, `∂q̈/∂q` into
/// `data.ddq_dq`, `∂q̈/∂q̇` into `data.ddq_dv`, `∂q̈/∂τ = M⁻¹` into `data.minv` (and the RNEA
/// derivatives at `q̈` into `data.drnea_*`). External wrenches are held constant
/// in their frame; for a state-dependent wrench `F(q, q̇)` (paper (8), (11)) add
/// `M⁻¹ J_cᵀ ∂F/∂x` to these. A singular mass matrix is refused as by [`aba`](crate::aba).
pub fn aba_derivatives(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    fext: &[FrameWrench],
) -> Result<(), InputError> {
    check_vec("q", q, model.nq())?;
    check_vec("v", v, model.nv())?;
    check_vec("tau", tau, model.nv())?;
    fk_pass(model, data, q);
    load_fext(model, data, fext)?;
    // One forward pass serves ABA and the RNEA derivatives at q̈ = ABA(q, q̇, τ): the velocities,
    // the body inertias Yᵢ (about the world origin), momenta, bias forces and Ψ̇ are shared
    // (RNEA's acceleration at q̈ is ABA's, so the derivative pass needs no second recursion).
    aba_derivatives_forward(model, data, v);
    aba_backward(model, data, tau)?;
    // accelerations; Ψ̈ᵢ and the completed body forces fᵢ = Yᵢaᵢ + vᵢ ×* Yᵢvᵢ − f_ext,i
    let a0 = base_acceleration(model);
    for (i, j) in model.joints.iter().enumerate() {
        let (vp, ap) = parent_motion(data, j.parent, a0);
        let s = data.s[i];
        data.psidd[i] = cross_motion(&ap, &s) + cross_motion(&vp, &data.psid[i]);
        let ap = ap + data.c[i];
        let qdd = (data.uu[i] - data.uvec[i].dot(&ap)) * data.dinv[i];
        data.ddq[i] = qdd;
        let ai = ap + s * qdd;
        data.a[i] = ai;
        let ya = data.oc[i].mul_motion(&ai);
        data.f[i] += ya;
    }
    // M⁻¹ from the articulated-body factors of this ABA pass (cheaper here than CRBA + Cholesky)
    minv_pass(model, data)?;
    rnea_derivatives_backward(model, data);
    wrench_corrections(model, data, fext);
    for ((t, arm), ai) in data.tau.iter_mut().zip(model.armature()).zip(&data.ddq) {
        *t += arm * ai;
    }
    neg_matmul(&data.minv, &data.drnea_dq, &mut data.ddq_dq);
    neg_matmul(&data.minv, &data.drnea_dv, &mut data.ddq_dv);
    Ok(())
}

/// Forward pass of [`aba_derivatives`] after the position pass: velocities `v`, `c = Ψ̇ q̇`,
/// `psid = Ψ̇ = v_λ × S`, the inertias (`oc`, and as 6×6 matrices in `ia` for ABA), momenta
/// `hc`, `yvc = Y [v×]`, and the bias forces `pa = v ×* Y v − f_ext`, also stored in `f` (the
/// body force without its `Y a` term, added once `a` is known).
fn aba_derivatives_forward(model: &Model, data: &mut Data, v: &[f64]) {
    for (i, j) in model.joints.iter().enumerate() {
        let vp = j.parent.map_or(Vec6::zeros(), |p| data.v[p]);
        let s = data.s[i];
        let psid = cross_motion(&vp, &s);
        let vi = vp + s * v[i];
        let y = OriginInertia::from_placed(&j.inertia, &data.omi[i]);
        let h = y.mul_motion(&vi);
        let pa = cross_force(&vi, &h);
        let pa = if data.has_fext { pa - data.fext[i] } else { pa };
        data.c[i] = psid * v[i];
        y.matrix_into(&mut data.ia[i]);
        data.pa[i] = pa;
        data.f[i] = pa;
        y.mul_cross_matrix_into(&vi, &mut data.yvc[i]);
        data.oc[i] = y;
        data.hc[i] = h;
        data.psid[i] = psid;
        data.v[i] = vi;
    }
}

/// `out = −a b` for square column-major matrices of equal size, without allocation, through
/// faer's small-matrix kernel (runtime-dispatched SIMD; nalgebra's `gemm` allocates packing
/// buffers for dynamic matrices).
fn neg_matmul(a: &DMatrix<f64>, b: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    let n = a.nrows();
    let a = faer::MatRef::from_column_major_slice(a.as_slice(), n, n);
    let b = faer::MatRef::from_column_major_slice(b.as_slice(), n, n);
    let out = faer::MatMut::from_column_major_slice_mut(out.as_mut_slice(), n, n);
    faer::linalg::matmul::matmul(out, faer::Accum::Replace, a, b, -1.0, faer::Par::Seq);
}
