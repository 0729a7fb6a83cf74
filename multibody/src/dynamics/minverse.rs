//! The inverse of the mass matrix: CRBA, Cholesky factorisation, triangular inversion.

use super::{crba, singular};
use crate::data::Data;
use crate::error::InputError;
use crate::model::Model;
use crate::small_inverse::spd_inverse;
use crate::spatial::Vec6;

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
    crba(model, data, q)?;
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
