//! One knot of the split: its z, scaled duals, per-row penalty weights, and the z-step
//! (closed-form projection or the knot's QP), shared by both ADMM modes.

use crate::KnotConstraint;
use faer::ColRef;
use tompc_core::qp::{ActiveBound, QpBackend, QpProblem, WarmStart};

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

/// The rows `l ≤ A z ≤ u` of a knot's QP (a polytope's box rows and its half-spaces) as the
/// linearized mode uses them: each normalised to its row unit σ_k = ‖A_k diag(s)‖₂ (so a
/// change of one row scale s_j in z_j moves it by at most one unit: for the identity rows of a
/// restated box σ_k is that row's s_k), and each in or out of the QP, the polytope analogue
/// of the box rows' split. Empty for closed-form sets.
#[derive(Default)]
pub(crate) struct QpRows {
    /// σ_k (1 for a zero row).
    sigma: Vec<f64>,
    /// The normalised bounds l_k/σ_k and u_k/σ_k (the QP's A holds A_k/σ_k).
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// Row k is in the QP; a row out of it has infinite bounds there, and the z-step checks
    /// it afterwards.
    inside: Vec<bool>,
    /// Row k, out of the QP, was left by the last z-step's z by more than the tolerance.
    escaped: Vec<bool>,
    /// Zero duals, the warm start after a z-step without the backend.
    zeros: Vec<f64>,
    /// The QP holds the normalised rows of the current set data (linearized mode).
    ready: bool,
    /// The side of its bound row k held at the last z (−1 lower, +1 upper, 2 equality,
    /// 0 neither): the active-set guess of the next z-step.
    side: Vec<i8>,
    /// The guessed active set: (row, side, bound) of its first `w` entries ...
    guess: Vec<(usize, i8, f64)>,
    /// ... its Gram matrix Â_W R⁻¹ Â_Wᵀ (row-major, n × n at most) and multipliers.
    gram: Vec<f64>,
    mu: Vec<f64>,
    /// Scratch: the candidate z.
    trial: Vec<f64>,
    /// `side` as a backend's active set (its warm start after a z-step without it).
    bounds: Vec<ActiveBound>,
}

/// Rounds of the active-set guess (add the rows the candidate leaves, drop the rows whose
/// multiplier has the wrong sign) before the z-step asks the backend.
const GUESS_ROUNDS: usize = 4;
/// A row whose normalised value is within this of a bound holds it (for the next guess).
const ON_BOUND: f64 = 1e-9;

impl QpRows {
    fn new(n: usize, m: usize) -> Self {
        Self {
            sigma: vec![1.0; m],
            lower: vec![f64::NEG_INFINITY; m],
            upper: vec![f64::INFINITY; m],
            inside: vec![true; m],
            escaped: vec![false; m],
            zeros: vec![0.0; m],
            ready: false,
            side: vec![0; m],
            guess: Vec::with_capacity(m),
            gram: vec![0.0; n * n],
            mu: vec![0.0; n],
            trial: vec![0.0; n],
            bounds: vec![ActiveBound::Inactive; m],
        }
    }

    /// The sides held by `z` (after a z-step).
    fn record_sides(&mut self, qp: &QpProblem, z: &[f64]) {
        for k in 0..self.side.len() {
            let (lo, up) = (self.lower[k], self.upper[k]);
            if !self.inside[k] || !(lo.is_finite() || up.is_finite()) {
                self.side[k] = 0;
                continue;
            }
            let az = row_dot(qp, k, z);
            self.side[k] = if lo == up {
                2
            } else if (az - up).abs() <= ON_BOUND {
                1
            } else if (az - lo).abs() <= ON_BOUND {
                -1
            } else {
                0
            };
        }
    }

    /// The z-step QP `min ½ Σ ρ_i (z_i − v_i)² s.t. the rows in the QP` (a set without cost)
    /// by a guessed active set: the rows v leaves and those the last z held, as equalities
    /// (z = v − R⁻¹ Â_Wᵀ μ, (Â_W R⁻¹ Â_Wᵀ) μ = Â_W v − b_W), corrected for a few rounds.
    /// Writes z and returns true only when the KKT conditions hold: every row in the QP
    /// within its bounds and every multiplier of the right sign (the QP is strictly convex,
    /// so that is its solution); false leaves the z-step to the backend.
    fn guess(&mut self, qp: &QpProblem, v: &[f64], rho: &[f64], z: &mut [f64]) -> bool {
        let (n, m) = (qp.n(), qp.m());
        if rho.iter().any(|r| !(*r > 0.0)) {
            return false;
        }
        self.guess.clear();
        for k in 0..m {
            if !self.inside[k] {
                continue;
            }
            let av = row_dot(qp, k, v);
            let (lo, up) = (self.lower[k], self.upper[k]);
            if lo == up {
                self.guess.push((k, 2, up));
            } else if av > up || (self.side[k] == 1 && av >= lo) {
                self.guess.push((k, 1, up));
            } else if av < lo || self.side[k] == -1 {
                self.guess.push((k, -1, lo));
            }
        }
        for _ in 0..GUESS_ROUNDS {
            let w = self.guess.len();
            if w > n || !self.solve_guess(qp, v, rho) {
                return false;
            }
            // drop the rows pulled the wrong way, add the rows the candidate leaves
            let before = self.guess.len();
            let mu = &self.mu;
            let mut i = 0;
            self.guess.retain(|&(_, side, _)| {
                let keep = match side {
                    1 => mu[i] >= 0.0,
                    -1 => mu[i] <= 0.0,
                    _ => true,
                };
                i += 1;
                keep
            });
            let mut changed = self.guess.len() != before;
            for k in 0..m {
                if !self.inside[k] || self.guess.iter().any(|g| g.0 == k) {
                    continue;
                }
                let az = row_dot(qp, k, &self.trial);
                if az > self.upper[k] {
                    self.guess.push((k, 1, self.upper[k]));
                    changed = true;
                } else if az < self.lower[k] {
                    self.guess.push((k, -1, self.lower[k]));
                    changed = true;
                }
            }
            if !changed {
                z.copy_from_slice(&self.trial);
                return z.iter().all(|x| x.is_finite());
            }
        }
        false
    }

    /// The candidate of the current guess into `trial` and its multipliers into `mu`; false
    /// if the guessed rows are (numerically) dependent.
    fn solve_guess(&mut self, qp: &QpProblem, v: &[f64], rho: &[f64]) -> bool {
        let w = self.guess.len();
        let n = qp.n();
        // G = Â_W R⁻¹ Â_Wᵀ, right-hand side Â_W v − b_W
        for a in 0..w {
            let ka = self.guess[a].0;
            for b in 0..=a {
                let kb = self.guess[b].0;
                let g: f64 = (0..n).map(|j| qp.a[(ka, j)] * qp.a[(kb, j)] / rho[j]).sum();
                self.gram[a * n + b] = g;
            }
            self.mu[a] = row_dot(qp, ka, v) - self.guess[a].2;
        }
        // Cholesky in place (lower triangle), then the two triangular solves
        let largest = (0..w).fold(0.0f64, |x, a| x.max(self.gram[a * n + a]));
        for a in 0..w {
            for b in 0..=a {
                let mut sum = self.gram[a * n + b];
                for c in 0..b {
                    sum -= self.gram[a * n + c] * self.gram[b * n + c];
                }
                if a == b {
                    if !(sum > 1e-12 * largest) {
                        return false;
                    }
                    self.gram[a * n + a] = sum.sqrt();
                } else {
                    self.gram[a * n + b] = sum / self.gram[b * n + b];
                }
            }
        }
        for a in 0..w {
            let mut sum = self.mu[a];
            for c in 0..a {
                sum -= self.gram[a * n + c] * self.mu[c];
            }
            self.mu[a] = sum / self.gram[a * n + a];
        }
        for a in (0..w).rev() {
            let mut sum = self.mu[a];
            for c in a + 1..w {
                sum -= self.gram[c * n + a] * self.mu[c];
            }
            self.mu[a] = sum / self.gram[a * n + a];
        }
        for j in 0..n {
            let pull: f64 = (0..w)
                .map(|a| qp.a[(self.guess[a].0, j)] * self.mu[a])
                .sum();
            self.trial[j] = v[j] - pull / rho[j];
        }
        true
    }
}

/// Â_k x for the QP's (normalised) row k.
fn row_dot(qp: &QpProblem, k: usize, x: &[f64]) -> f64 {
    x.iter().enumerate().map(|(j, xj)| qp.a[(k, j)] * xj).sum()
}

/// Fills `qp` for `v` and the QP weights; in the linearized mode the rows are normalised to
/// their units and the rows out of the QP get infinite bounds (the paper mode fills the set's
/// QP as it is).
fn fill_qp(
    c: &KnotConstraint,
    v: &[f64],
    qp_rho: &[f64],
    scale: &[f64],
    rows: &mut QpRows,
    linearized: bool,
    qp: &mut QpProblem,
) {
    c.set.fill_qp(v, qp_rho, qp);
    rows.ready = linearized && rows.sigma.len() == qp.m() && scale.len() == qp.n();
    if !rows.ready {
        return;
    }
    for k in 0..qp.m() {
        let norm = scale
            .iter()
            .enumerate()
            .map(|(j, s)| (qp.a[(k, j)] * s).powi(2))
            .sum::<f64>()
            .sqrt();
        let sigma = if norm > 0.0 && norm.is_finite() {
            norm
        } else {
            1.0
        };
        for j in 0..qp.n() {
            qp.a[(k, j)] /= sigma;
        }
        rows.sigma[k] = sigma;
        rows.lower[k] = qp.l[k] / sigma;
        rows.upper[k] = qp.u[k] / sigma;
        (qp.l[k], qp.u[k]) = if rows.inside[k] {
            (rows.lower[k], rows.upper[k])
        } else {
            (f64::NEG_INFINITY, f64::INFINITY)
        };
    }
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
    /// The weights of the z-step QP: ρ_i, also on rows outside the split (every QP row that
    /// touches such a z_i is out of the QP, so it is decoupled there, and it follows G y).
    qp_rho: Vec<f64>,
    pub qp: Option<(QpProblem, Q)>,
    /// The backend holds QP data for the current ρ and set data; `false` forces a refill.
    pub qp_valid: bool,
    /// The linearized mode's z-step (per-row ρ): QP rows normalised, rows out of the QP, the
    /// QP skipped when v lies inside the set. Off in the paper mode, whose z-steps stay the
    /// set's QP as it is.
    linearized: bool,
    /// The QP's rows in that mode.
    rows: QpRows,
    /// The backend's last answer is not the knot's last z (that z-step was skipped): the
    /// next QP solve is warm-started from z with no active row.
    stale: bool,
    /// z-steps whose QP was skipped since the knot was built (v inside the set) ...
    pub skips: usize,
    /// ... or solved by the guessed active set (no backend call).
    pub guessed: usize,
    /// The linearized mode may solve the z-step by a guessed active set (on by default).
    pub guess_enabled: bool,
}

impl<Q: QpBackend> KnotState<Q> {
    pub fn new(m: usize, scale: Vec<f64>, qp: Option<(QpProblem, Q)>) -> Self {
        let rows = qp
            .as_ref()
            .map_or_else(QpRows::default, |(p, _)| QpRows::new(p.n(), p.m()));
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
            qp_rho: vec![0.0; m],
            qp,
            qp_valid: false,
            linearized: false,
            rows,
            stale: false,
            skips: 0,
            guessed: 0,
            guess_enabled: true,
        }
    }

    /// ρ_i = ρ/s_i² in the split, 0 outside (`scaled = false`: ρ on every active row, the
    /// paper's scalar penalty).
    pub fn set_rho(&mut self, rho: f64, scaled: bool) {
        self.linearized = scaled;
        let mut changed = false;
        for (((r, q), s), a) in self
            .rho
            .iter_mut()
            .zip(self.qp_rho.iter_mut())
            .zip(&self.scale)
            .zip(&self.active)
        {
            let weight = if scaled { rho / (s * s) } else { rho };
            changed |= weight != *q;
            *q = weight;
            *r = if *a { weight } else { 0.0 };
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
            return self.choose_qp_rows(c, window);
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

    /// The linearized mode's view of the knot's QP rows for the set's current data (their
    /// units σ_k depend on the row scales: call after these are set). The backend is refilled
    /// at the next z-step.
    pub fn refresh_rows(&mut self, c: &KnotConstraint) {
        self.linearized = true;
        if let Some((qp, _)) = self.qp.as_mut() {
            fill_qp(
                c,
                &self.v,
                &self.qp_rho,
                &self.scale,
                &mut self.rows,
                true,
                qp,
            );
            self.qp_valid = false;
        }
    }

    /// The split of a QP set (after [`refresh_rows`](Self::refresh_rows)): a QP row is in when
    /// G y or z (where an active row holds z) lies within `window` row units of one of its
    /// bounds; a z_i is in when a row in the QP touches it or it carries a dual. Sets with a
    /// cost keep every row. Returns true if the split of z changed.
    fn choose_qp_rows(&mut self, c: &KnotConstraint, window: f64) -> bool {
        let Some((qp, _)) = self.qp.as_ref() else {
            return false;
        };
        if !self.rows.ready || c.set.has_cost() {
            return self.activate_all();
        }
        let rows = &mut self.rows;
        for k in 0..qp.m() {
            let (lo, up) = (rows.lower[k], rows.upper[k]);
            let near = |x: f64| x - lo <= window || up - x <= window;
            let keep = near(row_dot(qp, k, &self.gy)) || near(row_dot(qp, k, &self.z));
            if keep != rows.inside[k] {
                rows.inside[k] = keep;
                self.qp_valid = false;
            }
            rows.escaped[k] = false;
        }
        let mut changed = false;
        for i in 0..self.z.len() {
            let touched = (0..qp.m()).any(|k| rows.inside[k] && qp.a[(k, i)] != 0.0);
            let keep = touched || self.w[i] != 0.0;
            if keep != self.active[i] {
                changed = true;
                self.active[i] = keep;
                if !keep {
                    self.w[i] = 0.0;
                }
                self.z[i] = self.gy[i];
            }
        }
        changed
    }

    /// Brings every row back into the split (paper mode, or sets without box bounds), and
    /// every QP row into the QP.
    pub fn activate_all(&mut self) -> bool {
        let changed = self.active.iter().any(|a| !a);
        self.active.iter_mut().for_each(|a| *a = true);
        if self.rows.inside.iter().any(|a| !a) {
            self.rows.inside.iter_mut().for_each(|a| *a = true);
            self.qp_valid = false;
        }
        self.rows.escaped.iter_mut().for_each(|e| *e = false);
        changed
    }

    /// The QP rows that the last z-step's z left (flagged by it) enter the QP, and the z_i
    /// they touch the split. Returns true if any did.
    fn admit_escaped_qp_rows(&mut self) -> bool {
        let Some((qp, _)) = self.qp.as_ref() else {
            return false;
        };
        let mut any = false;
        for k in 0..qp.m() {
            if !self.rows.escaped[k] {
                continue;
            }
            self.rows.escaped[k] = false;
            self.rows.inside[k] = true;
            any = true;
            for i in 0..self.z.len() {
                if qp.a[(k, i)] != 0.0 && !self.active[i] {
                    // z_i followed G y outside the split
                    self.active[i] = true;
                    self.w[i] = 0.0;
                }
            }
        }
        if any {
            self.qp_valid = false;
        }
        any
    }

    /// The z-step by the guessed active set ([`QpRows::guess`]); true if it holds.
    fn guess_qp(&mut self) -> bool {
        let Some((qp, _)) = self.qp.as_ref() else {
            return false;
        };
        self.rows.guess(qp, &self.v, &self.qp_rho, &mut self.z)
    }

    /// Whether `x` holds every QP row in the QP (normalised data current).
    fn inside_qp_rows(&self, x: &[f64]) -> bool {
        let Some((qp, _)) = self.qp.as_ref() else {
            return false;
        };
        (0..qp.m()).all(|k| {
            let free = !(self.rows.lower[k].is_finite() || self.rows.upper[k].is_finite());
            if !self.rows.inside[k] || free {
                return true;
            }
            let ax = row_dot(qp, k, x);
            ax >= self.rows.lower[k] && ax <= self.rows.upper[k]
        })
    }

    /// Flags the QP rows out of the QP that z leaves by more than `tolerance` row units;
    /// returns true if any.
    fn flag_escaped_qp_rows(&mut self, tolerance: f64) -> bool {
        let Some((qp, _)) = self.qp.as_ref() else {
            return false;
        };
        let mut any = false;
        for k in 0..qp.m() {
            let free = !(self.rows.lower[k].is_finite() || self.rows.upper[k].is_finite());
            if self.rows.inside[k] || free {
                continue;
            }
            let az = row_dot(qp, k, &self.z);
            let away = (self.rows.lower[k] - az).max(az - self.rows.upper[k]);
            if away > tolerance {
                self.rows.escaped[k] = true;
                any = true;
            }
        }
        any
    }

    /// The largest violation of the QP rows by `x` in row units, if the linearized mode's
    /// normalised rows are current (`None`: measure in the set's own units).
    pub fn row_violation(&self, x: &[f64]) -> Option<f64> {
        let (qp, _) = self.qp.as_ref()?;
        if !(self.linearized && self.rows.ready) {
            return None;
        }
        Some((0..qp.m()).fold(0.0f64, |worst, k| {
            if !(self.rows.lower[k].is_finite() || self.rows.upper[k].is_finite()) {
                return worst;
            }
            let ax = row_dot(qp, k, x);
            worst
                .max(self.rows.lower[k] - ax)
                .max(ax - self.rows.upper[k])
        }))
    }

    /// Brings in the rows outside the split whose G y left its bound by more than
    /// `tolerance · s_i`. Returns true if any did.
    pub fn admit_escaped(&mut self, c: &KnotConstraint, tolerance: f64) -> bool {
        let Some((lower, upper)) = c.set.box_bounds() else {
            return self.admit_escaped_qp_rows();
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
        // the linearized mode's shortcuts of a set without cost: v inside is its own
        // projection, else the guessed active set if it checks out
        let fast =
            !c.set.has_closed_form() && self.linearized && self.rows.ready && !c.set.has_cost();
        if c.set.has_closed_form() {
            c.set.project(&self.v, &self.rho, &mut self.z);
        } else if fast && self.inside_qp_rows(&self.v) {
            self.z.copy_from_slice(&self.v);
            self.stale = true;
            self.skips += 1;
        } else if fast && self.guess_enabled && self.guess_qp() {
            self.stale = true;
            self.guessed += 1;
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
                if self.linearized && self.rows.ready && !out.failed {
                    out.escaped |= self.flag_escaped_qp_rows(tolerance);
                    if let Some((qp, _)) = self.qp.as_ref() {
                        self.rows.record_sides(qp, &self.z);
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
            c.set.fill_qp_q(&self.v, &self.qp_rho, qp);
            backend.update_q(qp.q.as_ref())
        } else {
            fill_qp(
                c,
                &self.v,
                &self.qp_rho,
                &self.scale,
                &mut self.rows,
                self.linearized,
                qp,
            );
            backend.update(qp)
        };
        if updated.is_err() {
            self.qp_valid = false;
            return false;
        }
        self.qp_valid = true;
        if self.stale {
            // the last z came without the backend: start from it and the rows it held
            self.stale = false;
            for (b, side) in self.rows.bounds.iter_mut().zip(&self.rows.side) {
                *b = match side {
                    1 => ActiveBound::Upper,
                    -1 => ActiveBound::Lower,
                    2 => ActiveBound::Equality,
                    _ => ActiveBound::Inactive,
                };
            }
            let warm = WarmStart {
                x: Some(ColRef::from_slice(&self.z_prev)),
                y: Some(ColRef::from_slice(&self.rows.zeros)),
                active_set: Some(&self.rows.bounds),
            };
            if backend.warm_start(warm).is_err() {
                backend.cold_start();
            }
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;
    use tompc_core::PolytopeSet;
    use tompc_qp_backends::DenseActiveSet;

    /// `z = I (x) ∈ {lower ≤ C z ≤ upper}` on 3 entries (no box on z itself).
    fn constraint(rows: Mat<f64>, lower: Vec<f64>, upper: Vec<f64>) -> KnotConstraint {
        let n = rows.ncols();
        let set = PolytopeSet {
            lower: vec![f64::NEG_INFINITY; n],
            upper: vec![f64::INFINITY; n],
            rows,
            row_lower: lower,
            row_upper: upper,
            cost: None,
        };
        KnotConstraint::new(Mat::identity(n, n), Mat::zeros(n, 0), Box::new(set))
    }

    fn knot(c: &KnotConstraint) -> KnotState<DenseActiveSet> {
        let m = c.set.dim();
        let mut qp = QpProblem::new(m, c.set.qp_rows());
        c.set.fill_qp(&vec![0.0; m], &vec![1.0; m], &mut qp);
        let mut backend = DenseActiveSet::new();
        backend.setup(&qp).unwrap();
        KnotState::new(m, c.row_scale.clone(), Some((qp, backend)))
    }

    /// A knot of the linearized mode at G y = `gy`, its split chosen with window 0.25.
    fn linearized(c: &KnotConstraint, gy: &[f64]) -> KnotState<DenseActiveSet> {
        let mut k = knot(c);
        k.gy.copy_from_slice(gy);
        k.z.copy_from_slice(gy);
        k.refresh_rows(c);
        k.choose_rows(c, 0.25);
        k.set_rho(2.0, true);
        k
    }

    /// The same knot as the paper mode runs it: every row in, the backend on every z-step.
    fn paper(c: &KnotConstraint, gy: &[f64]) -> KnotState<DenseActiveSet> {
        let mut k = knot(c);
        k.gy.copy_from_slice(gy);
        k.z.copy_from_slice(gy);
        k.activate_all();
        k.set_rho(2.0, false);
        k
    }

    fn coupled() -> KnotConstraint {
        // z0 + z1 ≤ 1 and z2 ≤ 10
        let rows = Mat::from_fn(2, 3, |i, j| match (i, j) {
            (0, 0) | (0, 1) | (1, 2) => 1.0,
            _ => 0.0,
        });
        constraint(rows, vec![f64::NEG_INFINITY; 2], vec![1.0, 10.0])
    }

    #[test]
    fn polytope_rows_near_their_bound_enter_the_split() {
        let c = coupled();
        // row 0 is 0.05 (0.035 row units: σ = √2) from its bound, row 1 is 9.5 away
        let k = linearized(&c, &[0.45, 0.5, 0.5]);
        // the QP's rows: three free box rows, then the two half-spaces
        assert_eq!(k.rows.inside, [false, false, false, true, false]);
        assert_eq!(k.active, [true, true, false]);
        assert_eq!(k.rho, [2.0, 2.0, 0.0]);
        assert!((k.rows.sigma[3] - 2f64.sqrt()).abs() < 1e-15);
        // a dual keeps z2 in although its row is far
        let mut k = knot(&c);
        k.gy.copy_from_slice(&[0.45, 0.5, 0.5]);
        k.z.copy_from_slice(&k.gy.clone());
        k.w[2] = 0.1;
        k.refresh_rows(&c);
        k.choose_rows(&c, 0.25);
        assert_eq!(k.active, [true, true, true]);
        // far from every bound: nothing is in
        let k = linearized(&c, &[0.0, 0.0, 0.0]);
        assert!(k.active.iter().all(|a| !a));
        assert!(k.rows.inside.iter().all(|a| !a));
    }

    #[test]
    fn a_skipped_projection_is_the_backends_answer() {
        let c = coupled();
        let gy = [0.45, 0.5, 0.5];
        let mut fast = linearized(&c, &gy);
        // the paper knot's ρ is 2 on every row as well (row scales 1)
        let mut slow = paper(&c, &gy);
        let a = fast.z_step(&c, 1.0, 1e-9, 0.0);
        let b = slow.z_step(&c, 1.0, 1e-9, 0.0);
        assert_eq!((fast.skips, slow.skips), (1, 0));
        assert!(!a.failed && !b.failed && !a.escaped);
        for (x, y) in fast.z.iter().zip(&slow.z) {
            assert!((x - y).abs() <= 1e-12, "{x} vs {y}");
        }
        assert_eq!(fast.z, gy);
    }

    #[test]
    fn a_guessed_active_set_is_the_backends_answer() {
        // coupled rows, v outside: the guess (with its corrections) against the backend
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut draw = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut guessed = 0;
        for _ in 0..200 {
            let rows = Mat::from_fn(3, 4, |_, _| draw());
            let lower: Vec<f64> = (0..3).map(|_| -0.2 - draw().abs()).collect();
            let upper: Vec<f64> = (0..3).map(|_| 0.2 + draw().abs()).collect();
            let c = constraint(rows, lower, upper);
            let gy: Vec<f64> = (0..4).map(|_| 2.0 * draw()).collect();
            let mut fast = linearized(&c, &gy);
            let mut slow = paper(&c, &gy);
            // every row in both (the split would drop a far one)
            fast.activate_all();
            fast.set_rho(2.0, true);
            fast.refresh_rows(&c);
            fast.z_step(&c, 1.0, 1e-9, 0.0);
            slow.z_step(&c, 1.0, 1e-9, 0.0);
            guessed += fast.guessed;
            for (x, y) in fast.z.iter().zip(&slow.z) {
                assert!((x - y).abs() <= 1e-9, "{x} vs {y}");
            }
            assert!(c.set.violation(&fast.z) <= 1e-12);
        }
        // most of them need no backend
        assert!(guessed > 100, "{guessed}");
    }

    #[test]
    fn a_row_out_of_the_qp_that_z_leaves_enters_it() {
        let c = coupled();
        let mut k = linearized(&c, &[0.0, 0.0, 0.0]);
        assert!(k.active.iter().all(|a| !a));
        // the LQ iterate jumps past row 1 (z2 ≤ 10)
        k.gy.copy_from_slice(&[0.0, 0.0, 10.5]);
        let out = k.z_step(&c, 1.0, 1e-9, 0.0);
        assert!(out.escaped);
        assert!(k.admit_escaped(&c, 1e-9));
        assert_eq!(k.active, [false, false, true]);
        assert_eq!(k.rows.inside, [false, false, false, false, true]);
        k.set_rho(2.0, true);
        let out = k.z_step(&c, 1.0, 1e-9, 0.0);
        assert!(!out.escaped && !out.failed);
        assert!((k.z[2] - 10.0).abs() <= 1e-12, "{}", k.z[2]);
    }
}
