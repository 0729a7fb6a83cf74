//! One knot of the split: its z, scaled duals, per-row penalty weights, and the z-step
//! (closed-form projection or the knot's QP), shared by both ADMM modes.

use crate::KnotConstraint;
use tompc_core::qp::{QpBackend, QpProblem};

/// What one knot's z-step and dual update measured.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct KnotResiduals {
    /// max_i |G_i y − z_i| / s_i over the rows in the split.
    pub primal: f64,
    /// max_i ρ_i s_i |z_i − z_prev,i| (the dual residual in the rows' scaled units).
    pub dual: f64,
    /// The QP failed (or returned no solution): z and w were kept from the last iteration.
    pub failed: bool,
    /// A row outside the split left its bound (by more than the tolerance, in row units):
    /// the caller should bring it in.
    pub escaped: bool,
}

/// Per-knot ADMM state.
pub(crate) struct KnotState<Q> {
    pub z: Vec<f64>,
    pub z_prev: Vec<f64>,
    /// Scaled duals w = λ/ρ (0 for rows outside the split).
    pub w: Vec<f64>,
    /// Multipliers λ = ρ w (filled by the certificate).
    pub lambda: Vec<f64>,
    /// G y of the current iterate.
    pub gy: Vec<f64>,
    /// Projection argument (relaxed G y + w).
    pub v: Vec<f64>,
    /// Row scale s_i: residuals are measured in units of s_i, and ρ_i = ρ / s_i².
    pub scale: Vec<f64>,
    /// The row is in the split (ρ_i > 0). Rows of box sets far from both bounds are left out.
    pub active: Vec<bool>,
    /// Current per-row ρ_i (0 outside the split).
    pub rho: Vec<f64>,
    pub qp: Option<(QpProblem, Q)>,
    /// The backend holds QP data for the current ρ and set data; `false` forces a refill.
    pub qp_valid: bool,
}

impl<Q: QpBackend> KnotState<Q> {
    pub fn new(m: usize, scale: Vec<f64>, qp: Option<(QpProblem, Q)>) -> Self {
        Self {
            z: vec![0.0; m],
            z_prev: vec![0.0; m],
            w: vec![0.0; m],
            lambda: vec![0.0; m],
            gy: vec![0.0; m],
            v: vec![0.0; m],
            scale,
            active: vec![true; m],
            rho: vec![0.0; m],
            qp,
            qp_valid: false,
        }
    }

    /// ρ_i = ρ/s_i² in the split, 0 outside (`scaled = false`: ρ on every active row, the
    /// paper's scalar penalty).
    pub fn set_rho(&mut self, rho: f64, scaled: bool) {
        let mut changed = false;
        for ((r, s), a) in self.rho.iter_mut().zip(&self.scale).zip(&self.active) {
            let new = match (*a, scaled) {
                (false, _) => 0.0,
                (true, true) => rho / (s * s),
                (true, false) => rho,
            };
            changed |= new != *r;
            *r = new;
        }
        // the backend's QP (P = H + diag ρ) is stale only if a weight moved
        if changed {
            self.qp_valid = false;
        }
    }

    /// Decides which rows of a box set are in the split, from `gy` (G y at the linearisation
    /// point): a row is in when it lies within `window · s_i` of a finite bound, or carries a
    /// dual. Returns true if the split changed. Sets without plain box bounds keep every row.
    pub fn choose_rows(&mut self, c: &KnotConstraint, window: f64) -> bool {
        let Some((lower, upper)) = c.set.box_bounds() else {
            return false;
        };
        let mut changed = false;
        for i in 0..self.z.len() {
            let reach = window * self.scale[i];
            let near = self.gy[i] - lower[i] <= reach || upper[i] - self.gy[i] <= reach;
            let keep = near || self.w[i] != 0.0;
            if keep != self.active[i] {
                changed = true;
                self.active[i] = keep;
                if !keep {
                    self.w[i] = 0.0;
                }
                self.z[i] = self.gy[i].max(lower[i]).min(upper[i]);
            }
        }
        changed
    }

    /// Brings every row back into the split (paper mode, or sets without box bounds).
    pub fn activate_all(&mut self) -> bool {
        let changed = self.active.iter().any(|a| !a);
        self.active.iter_mut().for_each(|a| *a = true);
        changed
    }

    /// Brings in the rows outside the split whose G y left its bound by more than
    /// `tolerance · s_i`. Returns true if any did.
    pub fn admit_escaped(&mut self, c: &KnotConstraint, tolerance: f64) -> bool {
        let Some((lower, upper)) = c.set.box_bounds() else {
            return false;
        };
        let mut any = false;
        for i in 0..self.z.len() {
            let out = (lower[i] - self.gy[i]).max(self.gy[i] - upper[i]);
            if !self.active[i] && out > tolerance * self.scale[i] {
                self.active[i] = true;
                self.w[i] = 0.0;
                self.z[i] = self.gy[i].max(lower[i]).min(upper[i]);
                any = true;
            }
        }
        any
    }

    /// z-step and dual update for the current `gy`, with over-relaxation `alpha`
    /// (`ŷ = α G y + (1 − α) z_prev`, OSQP's form; 1 = none). Rows outside the split follow
    /// G y. A failed QP keeps the last z and w and is reported, never papered over. With
    /// `back_off > 0` a box set's z is kept `back_off · s_i` inside each finite bound (where
    /// the box is wider than that).
    pub fn z_step(
        &mut self,
        c: &KnotConstraint,
        alpha: f64,
        tolerance: f64,
        back_off: f64,
    ) -> KnotResiduals {
        self.z_prev.copy_from_slice(&self.z);
        for ((v, gy), (z, w)) in self
            .v
            .iter_mut()
            .zip(&self.gy)
            .zip(self.z.iter().zip(&self.w))
        {
            *v = alpha * gy + (1.0 - alpha) * z + w;
        }
        let mut out = KnotResiduals::default();
        if c.set.has_closed_form() {
            c.set.project(&self.v, &self.rho, &mut self.z);
        } else if !self.solve_qp(c) {
            self.z.copy_from_slice(&self.z_prev);
            out.failed = true;
        }
        let rows = self
            .z
            .iter_mut()
            .zip(&self.z_prev)
            .zip(self.gy.iter().zip(self.w.iter_mut()))
            .zip(self.scale.iter().zip(&self.rho).zip(&self.active));
        let row = |z: &mut f64,
                   z_prev: f64,
                   gy: f64,
                   w: &mut f64,
                   s: f64,
                   rho: f64,
                   bound: Option<(f64, f64)>,
                   out: &mut KnotResiduals| {
            if let (Some((lower, upper)), false, true) = (bound, out.failed, back_off > 0.0) {
                let d = back_off * s;
                let (lo, up) = (lower + d, upper - d);
                if lo <= up {
                    *z = z.max(lo).min(up);
                }
            }
            if !out.failed {
                let relaxed = alpha * gy + (1.0 - alpha) * z_prev;
                *w += relaxed - *z;
            }
            out.primal = out.primal.max((gy - *z).abs() / s);
            out.dual = out.dual.max(rho * s * (*z - z_prev).abs());
        };
        match c.set.box_bounds() {
            Some((lower, upper)) => {
                for ((((z, z_prev), (gy, w)), ((s, rho), active)), (lo, up)) in
                    rows.zip(lower.iter().zip(upper))
                {
                    if *active {
                        row(z, *z_prev, *gy, w, *s, *rho, Some((*lo, *up)), &mut out);
                    } else {
                        *z = *gy;
                        let away = (lo - gy).max(gy - up);
                        out.escaped |= away > tolerance * s;
                    }
                }
            }
            None => {
                for (((z, z_prev), (gy, w)), ((s, rho), active)) in rows {
                    if *active {
                        row(z, *z_prev, *gy, w, *s, *rho, None, &mut out);
                    } else {
                        *z = *gy;
                    }
                }
            }
        }
        out
    }

    /// The knot's QP for `v`; true if it returned a solution.
    fn solve_qp(&mut self, c: &KnotConstraint) -> bool {
        let Some((qp, backend)) = self.qp.as_mut() else {
            return false;
        };
        // same set data and ρ as the last fill: only q moves, the backend keeps its
        // factorisation
        let updated = if self.qp_valid {
            c.set.fill_qp_q(&self.v, &self.rho, qp);
            backend.update_q(qp.q.as_ref())
        } else {
            c.set.fill_qp(&self.v, &self.rho, qp);
            backend.update(qp)
        };
        if updated.is_err() {
            self.qp_valid = false;
            return false;
        }
        self.qp_valid = true;
        match backend.solve() {
            Ok(sol) if sol.status.is_solved() && sol.x.nrows() >= self.z.len() => {
                for (i, z) in self.z.iter_mut().enumerate() {
                    *z = sol.x[i];
                }
                self.z.iter().all(|z| z.is_finite())
            }
            _ => false,
        }
    }
}
