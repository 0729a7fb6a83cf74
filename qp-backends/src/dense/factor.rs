//! The dense active-set method's factorisations: the Cholesky factor of P (regularised
//! when P is only semidefinite) and the unconstrained minimiser.

use super::*;

impl DenseActiveSet {
    /// Cholesky of H = P + eps·I into `chol`; `false` if a pivot is below the threshold.
    pub(super) fn cholesky(&mut self, p: MatRef<'_, f64>, eps: f64, threshold: f64) -> bool {
        let n = self.n;
        // Symmetrised lower triangle of H into `chol` (row-major), then in place.
        for j in 0..n {
            match col_slice(p, j) {
                Some(cj) => {
                    for (i, &pij) in cj.iter().enumerate().skip(j) {
                        let pji = col_slice(p, i).map_or(pij, |ci| ci[j]);
                        self.chol[i * n + j] = 0.5 * (pij + pji);
                    }
                }
                None => {
                    for i in j..n {
                        self.chol[i * n + j] = 0.5 * (p[(i, j)] + p[(j, i)]);
                    }
                }
            }
            self.chol[j * n + j] += eps;
        }
        for i in 0..n {
            let ri = i * n;
            for j in 0..=i {
                let rj = j * n;
                let s = self.chol[ri + j] - dot(&self.chol[ri..ri + j], &self.chol[rj..rj + j]);
                if i == j {
                    if s <= threshold {
                        return false;
                    }
                    self.chol[ri + i] = s.sqrt();
                } else {
                    self.chol[ri + j] = s / self.chol[rj + j];
                }
            }
        }
        true
    }

    /// Solves L z = b in place (forward).
    pub(super) fn chol_forward(chol: &[f64], n: usize, b: &mut [f64]) {
        for i in 0..n {
            let r = i * n;
            let s = b[i] - dot(&chol[r..r + i], &b[..i]);
            b[i] = s / chol[r + i];
        }
    }

    /// Solves Lᵀ z = b in place (backward).
    pub(super) fn chol_backward(chol: &[f64], n: usize, b: &mut [f64]) {
        for i in (0..n).rev() {
            let bi = b[i] / chol[i * n + i];
            b[i] = bi;
            for k in 0..i {
                b[k] -= chol[i * n + k] * bi;
            }
        }
    }

    /// Refactors H and recomputes M after a change of P or A.
    pub(super) fn factorize(&mut self, force_regularise: bool) {
        let (n, m) = (self.n, self.m);
        let Some(prob) = self.prob.take() else {
            return;
        };
        let mut scale = 1.0f64;
        for i in 0..n {
            scale = scale.max(prob.p[(i, i)].abs());
        }
        let threshold = self.settings.singular_tolerance * scale;
        self.eps = 0.0;
        if force_regularise || !self.cholesky(prob.p.as_ref(), 0.0, threshold) {
            self.eps = self.settings.proximal_weight * scale;
            // P + εI with P ⪰ 0 is positive definite; failing here means P is indefinite.
            if !self.cholesky(prob.p.as_ref(), self.eps, 0.0) {
                self.prob = Some(prob);
                self.factor_ok = false;
                self.factor_dirty = false;
                return;
            }
        }
        // M = A L⁻ᵀ column by column (contiguous axpys over the m rows):
        // M[:, j] = (A[:, j] − Σ_{k<j} L[j, k] M[:, k]) / L[j, j].
        if m > 0 {
            for j in 0..n {
                let (done, rest) = self.mcols.split_at_mut(j * m);
                let col = &mut rest[..m];
                col.copy_from_slice(prob.a.col_as_slice(j));
                for k in 0..j {
                    let ljk = self.chol[j * n + k];
                    if ljk != 0.0 {
                        axpy(-ljk, &done[k * m..(k + 1) * m], col);
                    }
                }
                let inv = 1.0 / self.chol[j * n + j];
                for c in col.iter_mut() {
                    *c *= inv;
                }
            }
        }
        for i in 0..m {
            let row = &mut self.mrows[i * n..(i + 1) * n];
            for (j, r) in row.iter_mut().enumerate() {
                *r = self.mcols[j * m + i];
            }
            let nn = dot(row, row);
            self.mnorm2[i] = nn;
            self.minv[i] = if nn > 0.0 { 1.0 / nn.sqrt() } else { 0.0 };
        }
        self.prob = Some(prob);
        self.factor_dirty = false;
        self.factor_ok = true;
        self.ldl_dirty = true;
    }

    /// Unconstrained minimiser for `qeff` and its image under A.
    pub(super) fn unconstrained(&mut self) {
        let (n, m) = (self.n, self.m);
        for j in 0..n {
            self.xu[j] = -self.qeff[j];
        }
        Self::chol_forward(&self.chol, n, &mut self.xu);
        Self::chol_backward(&self.chol, n, &mut self.xu);
        self.axu[..m].fill(0.0);
        if let Some(prob) = self.prob.as_ref() {
            for j in 0..n {
                let xj = self.xu[j];
                if xj != 0.0 {
                    axpy(xj, prob.a.col_as_slice(j), &mut self.axu[..m]);
                }
            }
        }
    }
}
