//! The Riccati-like backward pass shared by iLQR, DDP and FDDP.
//!
//! With gaps `f̄` (zero for single shooting) the value gradient seen by knot t is
//! `V_x' = v_{x,t+1} + V_{xx,t+1} f̄_{t+1}` (Mastalli et al. 2020); DDP adds the contraction
//! `V_x' · ∇²f` to the Q-function.

use crate::workspace::{copy_mat, cost_model, KnotWs, Scratch, Workspace};
use faer::{ColRef, Mat};
use tompc_core::linalg::{
    cholesky_in_place, cholesky_solve_in_place, cholesky_solve_transposed_in_place, gemm, gemv,
    symmetrize,
};
use tompc_core::{
    Dynamics, KnotModel, Problem, QuadraticModel, SecondOrderScratch, SolveError, Trajectory,
};

/// Why a backward pass could not finish.
pub(crate) enum BackwardFailure {
    /// Quu + reg·I was not positive definite at this knot: raise the regularisation.
    NotPositiveDefinite,
    /// The dynamics' second-order term failed.
    Model(SolveError),
}

/// Runs the backward pass over knots `through` down to 0 (`through ≥ T`: the whole horizon,
/// terminal knot included); returns the stopping measure Σ_t ‖Q_u,t‖² over those knots. A
/// partial pass is valid when only the models of knots ≤ `through` changed since the last
/// full one (the later knots' V_xx is still theirs).
pub(crate) fn backward_pass<D: Dynamics>(
    problem: &mut Problem<D>,
    ws: &mut Workspace,
    traj: &Trajectory,
    reg: f64,
    second_order: Option<&mut SecondOrderScratch>,
    through: usize,
) -> Result<f64, BackwardFailure> {
    let horizon = problem.horizon();
    let ndx = problem.ndx();
    let nu = problem.nu();
    let mut second_order = second_order;
    // knots after `through` keep their factorisation (their models did not change)
    let end = through.saturating_add(1).min(horizon);
    if through >= horizon {
        let kw = &mut ws.knots[horizon];
        let c = cost_model(&kw.cost, kw.penalised, &problem.knot_data(horizon).model);
        kw.vx.copy_from_slice(&c.lx);
        copy_mat(&mut kw.vxx, &c.lxx);
        add_diagonal(&mut kw.vxx, reg);
    }
    let mut stop = 0.0;
    for t in (0..end).rev() {
        let (head, tail) = ws.knots.split_at_mut(t + 1);
        let next = &tail[0];
        let kw = &mut head[t];
        let s = &mut ws.scratch;
        let model = &problem.knot_data(t).model;
        let c = cost_model(&kw.cost, kw.penalised, model);

        q_gradients(s, next, c, model);
        q_hessians(s, &mut kw.vxx, next, c, model);
        if let Some(scratch) = second_order.as_deref_mut() {
            let (stage, data) = problem.knot_mut(t);
            stage
                .dynamics
                .second_order_contraction(
                    &mut data.dynamics,
                    &traj.xs[t],
                    &traj.us[t],
                    &s.v_plus,
                    scratch,
                    kw.vxx.as_mut(),
                    s.qux.as_mut(),
                    s.quu.as_mut(),
                )
                .map_err(|source| BackwardFailure::Model(SolveError::Model { knot: t, source }))?;
            symmetrize(kw.vxx.as_mut());
            symmetrize(s.quu.as_mut());
        }

        stop += s.qu.iter().map(|v| v * v).sum::<f64>();
        policy(s, kw, reg, ndx, nu)?;
        value_function(s, kw, reg)?;
    }
    Ok(stop)
}

/// `Q_xx` (formed in place in the knot's `V_xx`, which it becomes), `Q_ux` and `Q_uu` from the
/// next knot's `V_xx` and the dynamics' Jacobians (Gauss-Newton; DDP adds its second-order
/// term after).
#[inline(always)]
fn q_hessians(
    s: &mut Scratch,
    vxx: &mut Mat<f64>,
    next: &KnotWs,
    c: &QuadraticModel,
    model: &KnotModel,
) {
    gemm(
        s.vxx_fx.as_mut(),
        false,
        next.vxx.as_ref(),
        model.fx.as_ref(),
        1.0,
    );
    gemm(
        s.vxx_fu.as_mut(),
        false,
        next.vxx.as_ref(),
        model.fu.as_ref(),
        1.0,
    );
    // Q_xx is formed in place in this knot's V_xx, which it becomes below.
    copy_mat(vxx, &c.lxx);
    // The transposed factors are formed explicitly: faer's kernel repacks a row-major
    // left operand (and the destination) on every call, which costs more than this copy.
    transpose_into(&mut s.fx_t, &model.fx);
    transpose_into(&mut s.fu_t, &model.fu);
    gemm(vxx.as_mut(), true, s.fx_t.as_ref(), s.vxx_fx.as_ref(), 1.0);
    copy_mat(&mut s.qux, &c.lux);
    gemm(
        s.qux.as_mut(),
        true,
        s.fu_t.as_ref(),
        s.vxx_fx.as_ref(),
        1.0,
    );
    copy_mat(&mut s.quu, &c.luu);
    gemm(
        s.quu.as_mut(),
        true,
        s.fu_t.as_ref(),
        s.vxx_fu.as_ref(),
        1.0,
    );
}

/// The policy `Q_uu,reg · [k K] = −[Q_u Q_ux]`: the regularised `Q_uu` factorised (kept for
/// the LQ interface's sweeps) and solved for all 1 + ndx right-hand sides at once.
#[inline(always)]
fn policy(
    s: &mut Scratch,
    kw: &mut KnotWs,
    reg: f64,
    ndx: usize,
    nu: usize,
) -> Result<(), BackwardFailure> {
    // Policy: Quu_reg · [k K] = −[Qu Qux].
    copy_mat(&mut s.quu_factor, &s.quu);
    add_diagonal(&mut s.quu_factor, reg);
    if nu > 0 && !cholesky_in_place(s.quu_factor.as_mut()) {
        return Err(BackwardFailure::NotPositiveDefinite);
    }
    copy_mat(&mut kw.quu_chol, &s.quu_factor);
    // All 1 + ndx right-hand sides at once, transposed: column i of `rhs_t` is
    // −[Q_u,i, Q_ux[i, :]] (and Q_uxᵀ is formed on the way, for V_xx below).
    let m = ndx + 1;
    for (i, q) in s.qu.iter().enumerate() {
        s.rhs_t[i * m] = -q;
    }
    for j in 0..ndx {
        for (i, q) in s.qux.col_as_slice(j).iter().enumerate() {
            s.rhs_t[i * m + 1 + j] = -q;
        }
    }
    for i in 0..nu {
        for (t, r) in s
            .qux_t
            .col_as_slice_mut(i)
            .iter_mut()
            .zip(&s.rhs_t[i * m + 1..(i + 1) * m])
        {
            *t = -r;
        }
    }
    if cholesky_solve_transposed_in_place(s.quu_factor.as_ref(), &mut s.rhs_t, m) {
        for (i, k) in kw.k.iter_mut().enumerate() {
            *k = s.rhs_t[i * m];
        }
        for j in 0..ndx {
            for (i, g) in kw.gain.col_as_slice_mut(j).iter_mut().enumerate() {
                *g = s.rhs_t[i * m + 1 + j];
            }
        }
    } else {
        // not reached (the factor is a `Mat`, the buffer sized by the workspace)
        for (k, q) in kw.k.iter_mut().zip(&s.qu) {
            *k = -q;
        }
        cholesky_solve_in_place(
            s.quu_factor.as_ref(),
            faer::ColMut::from_slice_mut(&mut kw.k).as_mat_mut(),
        );
        for j in 0..ndx {
            for i in 0..nu {
                kw.gain[(i, j)] = -s.qux[(i, j)];
            }
        }
        cholesky_solve_in_place(s.quu_factor.as_ref(), kw.gain.as_mut());
    }
    Ok(())
}

/// The knot's value function from its policy: `V_x = Q_x + Kᵀ Q_u`, `V_xx = Q_xx + Q_uxᵀ K`
/// (symmetrised), plus `reg` on the diagonal.
#[inline(always)]
fn value_function(s: &Scratch, kw: &mut KnotWs, reg: f64) -> Result<(), BackwardFailure> {
    kw.vx.copy_from_slice(&s.qx);
    gemv(
        faer::ColMut::from_slice_mut(&mut kw.vx),
        true,
        kw.gain.transpose(),
        ColRef::from_slice(&s.qu),
        1.0,
    );
    gemm(
        kw.vxx.as_mut(),
        true,
        s.qux_t.as_ref(),
        kw.gain.as_ref(),
        1.0,
    );
    symmetrize(kw.vxx.as_mut());
    add_diagonal(&mut kw.vxx, reg);
    if !kw.vx.iter().all(|v| v.is_finite()) {
        return Err(BackwardFailure::NotPositiveDefinite);
    }
    Ok(())
}

/// The affine part of the backward pass on the factorisation of the last [`backward_pass`]:
/// with the Hessians (and so `K_t`, `Q_uu`'s factor, `V_xx`) unchanged and only the gradients
/// moved, `V_x' = v_{x,t+1} + V_xx f̄`, `Q_x = l_x + f_xᵀ V_x'`, `Q_u = l_u + f_uᵀ V_x'`,
/// `k = −Q_uu⁻¹ Q_u`, `V_x = Q_x + Kᵀ Q_u`. Returns Σ‖Q_u‖². No allocation.
pub(crate) fn affine_sweep<D: Dynamics>(problem: &Problem<D>, ws: &mut Workspace) -> f64 {
    let horizon = problem.horizon();
    {
        let kw = &mut ws.knots[horizon];
        let c = cost_model(&kw.cost, kw.penalised, &problem.knot_data(horizon).model);
        kw.vx.copy_from_slice(&c.lx);
    }
    let mut stop = 0.0;
    for t in (0..horizon).rev() {
        let (head, tail) = ws.knots.split_at_mut(t + 1);
        let next = &tail[0];
        let kw = &mut head[t];
        let s = &mut ws.scratch;
        let model = &problem.knot_data(t).model;
        let c = cost_model(&kw.cost, kw.penalised, model);
        q_gradients(s, next, c, model);
        stop += s.qu.iter().map(|v| v * v).sum::<f64>();
        for (k, q) in kw.k.iter_mut().zip(&s.qu) {
            *k = -q;
        }
        if !kw.k.is_empty() {
            cholesky_solve_in_place(
                kw.quu_chol.as_ref(),
                faer::ColMut::from_slice_mut(&mut kw.k).as_mat_mut(),
            );
        }
        kw.vx.copy_from_slice(&s.qx);
        gemv(
            faer::ColMut::from_slice_mut(&mut kw.vx),
            true,
            kw.gain.transpose(),
            ColRef::from_slice(&s.qu),
            1.0,
        );
    }
    stop
}

/// The Q-function's gradients at a knot: `V_x' = v_{x,t+1} + V_xx,t+1 f̄_{t+1}` (the gap
/// term skipped when the gap is closed), `Q_x = l_x + f_xᵀ V_x'`, `Q_u = l_u + f_uᵀ V_x'`,
/// into the scratch's `v_plus`, `qx`, `qu`.
fn q_gradients(s: &mut Scratch, next: &KnotWs, c: &QuadraticModel, model: &KnotModel) {
    s.v_plus.copy_from_slice(&next.vx);
    if next.gap.iter().any(|g| *g != 0.0) {
        gemv(
            faer::ColMut::from_slice_mut(&mut s.v_plus),
            true,
            next.vxx.as_ref(),
            ColRef::from_slice(&next.gap),
            1.0,
        );
    }
    let v_plus = ColRef::from_slice(&s.v_plus);
    s.qx.copy_from_slice(&c.lx);
    gemv(
        faer::ColMut::from_slice_mut(&mut s.qx),
        true,
        model.fx.transpose(),
        v_plus,
        1.0,
    );
    s.qu.copy_from_slice(&c.lu);
    gemv(
        faer::ColMut::from_slice_mut(&mut s.qu),
        true,
        model.fu.transpose(),
        v_plus,
        1.0,
    );
}

/// `dst = srcᵀ` (dst sized ncols × nrows of src).
fn transpose_into(dst: &mut Mat<f64>, src: &Mat<f64>) {
    assert_eq!((dst.nrows(), dst.ncols()), (src.ncols(), src.nrows()));
    // column i of dst (contiguous) from row i of src (strided iterator, no per-entry checks)
    for (i, col) in dst.col_iter_mut().enumerate() {
        for (o, v) in col.iter_mut().zip(src.row(i).iter()) {
            *o = *v;
        }
    }
}

fn add_diagonal(m: &mut Mat<f64>, v: f64) {
    for i in 0..m.nrows() {
        m[(i, i)] += v;
    }
}
