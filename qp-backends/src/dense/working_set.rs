//! The working set of the dense active-set method: its rows, the LDLᵀ factor of their
//! projected Gram matrix, and adding and removing rows.

use super::*;

impl DenseActiveSet {
    /// G entry between working-set positions (by row and sign) — a dot of two M rows.
    #[inline]
    pub(super) fn g_entry(&self, row_a: usize, sign_a: f64, row_b: usize, sign_b: f64) -> f64 {
        let n = self.n;
        sign_a
            * sign_b
            * dot(
                &self.mrows[row_a * n..(row_a + 1) * n],
                &self.mrows[row_b * n..(row_b + 1) * n],
            )
    }

    /// Computes row `pos` of the LDLᵀ factor from rows `< pos` for the constraint
    /// (row, sign); writes L[pos, ..pos] (= l) and returns (d_new, ‖m‖²). Also leaves
    /// t = D l in `t1[..pos]`.
    pub(super) fn ldl_row(&mut self, pos: usize, row: usize, sign: f64) -> f64 {
        let n = self.n;
        // g_k = G[pos, k]
        for k in 0..pos {
            self.t1[k] = self.g_entry(row, sign, self.w_row[k], self.w_sign[k]);
        }
        // Forward: L t = g (unit lower).
        for k in 0..pos {
            let r = k * n;
            let s = self.t1[k] - dot(&self.ldl[r..r + k], &self.t1[..k]);
            self.t1[k] = s;
        }
        let mut d = self.mnorm2[row];
        let r = pos * n;
        for k in 0..pos {
            let lk = self.t1[k] / self.ldl_d[k];
            self.ldl[r + k] = lk;
            d -= lk * self.t1[k];
        }
        d
    }

    /// Removes working-set position `pos` and refactors the trailing rows.
    pub(super) fn remove(&mut self, pos: usize) {
        let row = self.w_row[pos];
        self.state[row] = 0;
        for k in pos..self.w - 1 {
            self.w_row[k] = self.w_row[k + 1];
            self.w_sign[k] = self.w_sign[k + 1];
            self.w_eq[k] = self.w_eq[k + 1];
            self.lam[k] = self.lam[k + 1];
        }
        self.w -= 1;
        for k in pos..self.w {
            let (r, s) = (self.w_row[k], self.w_sign[k]);
            let d = self.ldl_row(k, r, s);
            // A subset of an independent set stays independent; guard against round-off.
            self.ldl_d[k] = d.max(self.settings.dependency_tolerance * self.mnorm2[r]);
        }
    }

    /// Appends (row, sign) if independent of W. Returns `Err(())` with the null direction in
    /// `t2[..w]` (G_W p = −g) when dependent.
    pub(super) fn try_append(
        &mut self,
        row: usize,
        sign: f64,
        eq: bool,
        lam0: f64,
    ) -> Result<(), ()> {
        let pos = self.w;
        let d = self.ldl_row(pos, row, sign);
        if pos >= self.n
            || d <= self.settings.dependency_tolerance * self.mnorm2[row]
            || self.mnorm2[row] == 0.0
        {
            // p = −L⁻ᵀ l.
            let n = self.n;
            for k in 0..pos {
                self.t2[k] = -self.ldl[pos * n + k];
            }
            for i in (0..pos).rev() {
                let pi = self.t2[i];
                for k in 0..i {
                    self.t2[k] -= self.ldl[i * n + k] * pi;
                }
            }
            return Err(());
        }
        self.ldl_d[pos] = d;
        self.w_row[pos] = row;
        self.w_sign[pos] = sign;
        self.w_eq[pos] = eq;
        self.lam[pos] = lam0;
        self.state[row] = if sign > 0.0 { 1 } else { -1 };
        self.w += 1;
        Ok(())
    }

    /// Adds the violated (row, sign), resolving linear dependence by swapping out a blocking
    /// inequality. Returns `false` if the dependence proves primal infeasibility.
    pub(super) fn add(&mut self, row: usize, sign: f64, eq: bool) -> bool {
        let mut lam_j = 0.0;
        loop {
            if self.try_append(row, sign, eq, lam_j).is_ok() {
                return true;
            }
            // Move along the null direction (λ_W += α p, λ_j += α) until a multiplier vanishes.
            let mut best = f64::INFINITY;
            let mut block = usize::MAX;
            for k in 0..self.w {
                let p = self.t2[k];
                if !self.w_eq[k] && p < -1e-14 {
                    let ratio = self.lam[k].max(0.0) / -p;
                    if ratio < best {
                        best = ratio;
                        block = k;
                    }
                }
            }
            if block == usize::MAX {
                return false;
            }
            for k in 0..self.w {
                self.lam[k] += best * self.t2[k];
            }
            lam_j += best;
            self.lam[block] = 0.0;
            self.remove(block);
            self.iterations += 1;
            if self.iterations >= self.max_iterations {
                return true;
            }
        }
    }

    /// Bound of working-set entry k.
    #[inline]
    pub(super) fn bound(prob: &QpProblem, row: usize, sign: f64) -> f64 {
        if sign > 0.0 {
            prob.u[row]
        } else {
            prob.l[row]
        }
    }

    /// Drops working-set entries whose side no longer exists and refreshes equality flags.
    /// Rebuilds the LDLᵀ when `rebuild`. Equality rows are not forced in: like inequalities they
    /// enter when violated, most violated first, which keeps nearly dependent equality sets
    /// (redundant rows through the same point) out of the factorisation.
    pub(super) fn prepare_working_set(&mut self, rebuild: bool) {
        let Some(prob) = self.prob.take() else {
            return;
        };
        // Filter in place.
        let old_w = self.w;
        let mut kept = 0;
        for k in 0..old_w {
            let (row, sign) = (self.w_row[k], self.w_sign[k]);
            let b = Self::bound(&prob, row, sign);
            if b.is_finite() && self.mnorm2[row] > 0.0 {
                self.w_row[kept] = row;
                self.w_sign[kept] = sign;
                self.w_eq[kept] = prob.l[row] == prob.u[row];
                self.lam[kept] = if self.w_eq[kept] {
                    self.lam[k]
                } else {
                    self.lam[k].max(0.0)
                };
                kept += 1;
            } else {
                self.state[row] = 0;
            }
        }
        let changed = kept != old_w;
        self.w = kept;
        if rebuild || changed {
            // Re-add one by one, skipping dependent entries.
            let count = self.w;
            self.w = 0;
            for k in 0..count {
                let (row, sign, eq, lam) =
                    (self.w_row[k], self.w_sign[k], self.w_eq[k], self.lam[k]);
                self.state[row] = 0;
                // Writing position self.w ≤ k never overwrites unread entries.
                if self.try_append(row, sign, eq, lam).is_err() {
                    self.state[row] = 0;
                }
            }
        }
        self.prob = Some(prob);
    }
}
