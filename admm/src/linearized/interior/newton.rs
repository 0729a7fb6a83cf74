//! The arithmetic of one primal-dual interior-point step on the rows (Mehrotra's
//! predictor-corrector), apart from the LQ solve itself.
//!
//! Per finite side of a row with value `c = e·(y + δ)`: the slack equation `c − lo = s_lo`
//! (`hi − c = s_hi`), `s, λ ≥ 0` and `s λ = μ`. Eliminating the slacks' and multipliers'
//! steps leaves the LQ of the problem plus `½ Σ (e·δ⁺)²` and a linear term per row, solved for
//! the new iterate δ⁺ by the Riccati recursion ([`Rows::targets`] writes that term as the
//! penalty's target). The steps of s and λ then follow from `e·(δ⁺ − δ)`
//! ([`Rows::directions`]).

use super::rows::{RowKnot, Rows};
use tompc_core::ProblemError;

/// The smallest barrier weight of a row: a multiplier that decayed to nothing still keeps
/// the row's target finite.
const MIN_SIGMA: f64 = 1e-14;
/// The largest barrier weight a warm start gives a row: beyond it the Riccati recursion
/// loses positive definiteness to rounding.
const MAX_SIGMA: f64 = 1e10;

/// Which linear terms a step's LQ carries.
#[derive(Debug, Clone, Copy)]
pub(super) enum Phase {
    /// The affine-scaling direction (complementarity driven to 0).
    Predictor,
    /// Mehrotra's corrector for the centring target σμ (it reads the predictor's directions).
    Corrector { sigma_mu: f64 },
    /// No residual terms: the LQ whose solution is the current iterate once the QP is solved
    /// (its policy carries the nonlinear step).
    Clean,
}

/// The complementarity right-hand side of one side for `phase` (`s`, `l`: the side's slack
/// and multiplier; `ds`, `dl`: the predictor's steps).
#[inline]
fn complementarity(phase: Phase, s: f64, l: f64, ds: f64, dl: f64) -> f64 {
    match phase {
        Phase::Predictor | Phase::Clean => -s * l,
        Phase::Corrector { sigma_mu } => sigma_mu - s * l - ds * dl,
    }
}

/// Largest step in (0, 1] keeping `v + α dv ≥ 0`.
#[inline]
fn ratio(v: f64, dv: f64, alpha: f64) -> f64 {
    if dv < 0.0 {
        alpha.min(-v / dv)
    } else {
        alpha
    }
}

impl RowKnot {
    fn has_lo(&self, r: usize) -> bool {
        self.lo[r].is_finite()
    }
    fn has_hi(&self, r: usize) -> bool {
        self.hi[r].is_finite()
    }
}

impl Rows {
    /// A cold start for the QP of a new linearisation: δ = 0, slacks from e·y (at least
    /// `floor`), multipliers `mu0 / s`.
    pub(super) fn start(&mut self, floor: f64, mu0: f64) {
        self.dual_factor = 1.0;
        for k in self.knots.iter_mut().flatten() {
            for r in 0..k.len() {
                k.ed[r] = 0.0;
                (k.s_lo[r], k.l_lo[r]) = if k.has_lo(r) {
                    let s = (k.gy[r] - k.lo[r]).max(floor);
                    (s, mu0 / s)
                } else {
                    (0.0, 0.0)
                };
                (k.s_hi[r], k.l_hi[r]) = if k.has_hi(r) {
                    let s = (k.hi[r] - k.gy[r]).max(floor);
                    (s, mu0 / s)
                } else {
                    (0.0, 0.0)
                };
                k.ds_lo[r] = 0.0;
                k.ds_hi[r] = 0.0;
                k.dl_lo[r] = 0.0;
                k.dl_hi[r] = 0.0;
            }
        }
    }

    /// A warm start from the last QP's slacks' multipliers: δ = 0, slacks from e·y at the new
    /// linearisation (at least `floor`), multipliers kept (at least `floor`). Near the
    /// solution the QP's steps are then as small as the SQP's, so the multipliers keep their
    /// digits (a cold start travels back from the interior, and Σ·e·δ loses digits on
    /// rows with a large Σ).
    pub(super) fn warm_start(&mut self, floor: f64) {
        self.dual_factor = 1.0;
        for k in self.knots.iter_mut().flatten() {
            for r in 0..k.len() {
                k.ed[r] = 0.0;
                // the slack floor keeps λ/s within MAX_SIGMA
                if k.has_lo(r) {
                    k.l_lo[r] = k.l_lo[r].max(floor);
                    k.s_lo[r] = (k.gy[r] - k.lo[r]).max(floor).max(k.l_lo[r] / MAX_SIGMA);
                }
                if k.has_hi(r) {
                    k.l_hi[r] = k.l_hi[r].max(floor);
                    k.s_hi[r] = (k.hi[r] - k.gy[r]).max(floor).max(k.l_hi[r] / MAX_SIGMA);
                }
                k.ds_lo[r] = 0.0;
                k.ds_hi[r] = 0.0;
                k.dl_lo[r] = 0.0;
                k.dl_hi[r] = 0.0;
            }
        }
    }

    /// The average complementarity μ = Σ s λ / pairs after a step α along the directions
    /// (α = 0: now).
    pub(super) fn mu_after(&self, alpha: f64) -> f64 {
        let (mut sum, mut n) = (0.0, 0usize);
        for k in self.knots.iter().flatten() {
            for r in 0..k.len() {
                if k.has_lo(r) {
                    sum += (k.s_lo[r] + alpha * k.ds_lo[r]) * (k.l_lo[r] + alpha * k.dl_lo[r]);
                    n += 1;
                }
                if k.has_hi(r) {
                    sum += (k.s_hi[r] + alpha * k.ds_hi[r]) * (k.l_hi[r] + alpha * k.dl_hi[r]);
                    n += 1;
                }
            }
        }
        if n == 0 {
            0.0
        } else {
            sum / n as f64
        }
    }

    /// The largest residual of the slack equations, in row units.
    pub(super) fn slack_residual(&self) -> f64 {
        let mut worst = 0.0f64;
        for k in self.knots.iter().flatten() {
            for r in 0..k.len() {
                let c = k.gy[r] + k.ed[r];
                if k.has_lo(r) {
                    worst = worst.max((c - k.lo[r] - k.s_lo[r]).abs());
                }
                if k.has_hi(r) {
                    worst = worst.max((k.hi[r] - c - k.s_hi[r]).abs());
                }
            }
        }
        worst
    }

    /// The barrier weights Σ = λ_lo/s_lo + λ_hi/s_hi (at most `cap`) into the penalty (its
    /// Hessian changes: the LQ must be re-factorised).
    pub(super) fn weights(&mut self, cap: f64) -> Result<(), ProblemError> {
        for (k, p) in self.knots.iter_mut().zip(self.penalty.knots.iter_mut()) {
            let (Some(k), Some(p)) = (k.as_mut(), p.as_mut()) else {
                continue;
            };
            for r in 0..k.len() {
                let mut w = 0.0;
                if k.has_lo(r) {
                    w += k.l_lo[r] / k.s_lo[r];
                }
                if k.has_hi(r) {
                    w += k.l_hi[r] / k.s_hi[r];
                }
                k.sigma[r] = w.clamp(MIN_SIGMA, cap.max(MIN_SIGMA));
            }
            p.set_rho_rows(&k.sigma)?;
        }
        Ok(())
    }

    /// The penalty's targets for `phase`: the Newton step's linear term `w` per row, as the
    /// target `c = e·y − w/Σ` whose penalty gradient `Σ (e·y − c)` is `w`.
    pub(super) fn targets(&mut self, phase: Phase) {
        for (k, p) in self.knots.iter_mut().zip(self.penalty.knots.iter_mut()) {
            let (Some(k), Some(p)) = (k.as_mut(), p.as_mut()) else {
                continue;
            };
            for r in 0..k.len() {
                let c = k.gy[r] + k.ed[r];
                let mut w = k.l_hi[r] - k.l_lo[r] - k.sigma[r] * k.ed[r];
                if !matches!(phase, Phase::Clean) {
                    if k.has_lo(r) {
                        let (s, l) = (k.s_lo[r], k.l_lo[r]);
                        let rp = c - k.lo[r] - s;
                        let rc = complementarity(phase, s, l, k.ds_lo[r], k.dl_lo[r]);
                        w -= (rc - l * rp) / s;
                    }
                    if k.has_hi(r) {
                        let (s, l) = (k.s_hi[r], k.l_hi[r]);
                        let rp = k.hi[r] - c - s;
                        let rc = complementarity(phase, s, l, k.ds_hi[r], k.dl_hi[r]);
                        w += (rc - l * rp) / s;
                    }
                }
                p.target[r] = k.gy[r] - w / k.sigma[r];
            }
        }
    }

    /// The slacks' and multipliers' steps for `phase` from the LQ solution's `e·δ⁺` (in
    /// `ed_plus`); returns the largest step in (0, 1] that keeps them non-negative.
    pub(super) fn directions(&mut self, phase: Phase) -> f64 {
        let mut alpha = 1.0f64;
        for k in self.knots.iter_mut().flatten() {
            for r in 0..k.len() {
                let c = k.gy[r] + k.ed[r];
                let de = k.ed_plus[r] - k.ed[r];
                if k.has_lo(r) {
                    let (s, l) = (k.s_lo[r], k.l_lo[r]);
                    let rc = complementarity(phase, s, l, k.ds_lo[r], k.dl_lo[r]);
                    let ds = c - k.lo[r] - s + de;
                    let dl = (rc - l * ds) / s;
                    (k.ds_lo[r], k.dl_lo[r]) = (ds, dl);
                    alpha = ratio(l, dl, ratio(s, ds, alpha));
                }
                if k.has_hi(r) {
                    let (s, l) = (k.s_hi[r], k.l_hi[r]);
                    let rc = complementarity(phase, s, l, k.ds_hi[r], k.dl_hi[r]);
                    let ds = k.hi[r] - c - s - de;
                    let dl = (rc - l * ds) / s;
                    (k.ds_hi[r], k.dl_hi[r]) = (ds, dl);
                    alpha = ratio(l, dl, ratio(s, ds, alpha));
                }
            }
        }
        alpha
    }

    /// Moves the iterate by `alpha` along the directions (δ toward δ⁺).
    pub(super) fn step(&mut self, alpha: f64) {
        for k in self.knots.iter_mut().flatten() {
            for r in 0..k.len() {
                k.ed[r] += alpha * (k.ed_plus[r] - k.ed[r]);
                if k.has_lo(r) {
                    k.s_lo[r] += alpha * k.ds_lo[r];
                    k.l_lo[r] += alpha * k.dl_lo[r];
                }
                if k.has_hi(r) {
                    k.s_hi[r] += alpha * k.ds_hi[r];
                    k.l_hi[r] += alpha * k.dl_hi[r];
                }
            }
        }
    }

    /// The polish's set-up: each row whose multiplier exceeds its slack is held at that
    /// bound by the augmented-Lagrangian weight `rho` (its target the bound, ν its
    /// multiplier), the others leave the LQ. Returns the number of rows held.
    pub(super) fn polish_start(&mut self, rho: f64) -> Result<usize, ProblemError> {
        let mut held = 0;
        for (k, p) in self.knots.iter_mut().zip(self.penalty.knots.iter_mut()) {
            let (Some(k), Some(p)) = (k.as_mut(), p.as_mut()) else {
                continue;
            };
            for r in 0..k.len() {
                let hi = k.has_hi(r) && k.l_hi[r] > k.s_hi[r];
                let lo = k.has_lo(r) && k.l_lo[r] > k.s_lo[r];
                (k.sigma[r], k.nu[r], k.bound[r]) = match (lo, hi) {
                    (_, true) => (rho, k.l_hi[r], k.hi[r]),
                    (true, false) => (rho, -k.l_lo[r], k.lo[r]),
                    (false, false) => (0.0, 0.0, 0.0),
                };
                held += usize::from(lo || hi);
            }
            p.set_rho_rows(&k.sigma)?;
        }
        Ok(held)
    }

    /// Keeps the settled polish's active set, so the next linearisation's QP can start
    /// from it ([`Rows::polish_resume`]).
    pub(super) fn polish_record(&mut self) {
        for k in self.knots.iter_mut().flatten() {
            for r in 0..k.len() {
                // a degenerate row (held with no multiplier) is left free: held again, its
                // rounding-level multiplier of the wrong sign would be cleared, which costs
                // stationarity
                k.held[r] = if k.sigma[r] <= 0.0 || k.nu[r] == 0.0 {
                    0
                } else if k.has_hi(r) && k.bound[r] == k.hi[r] {
                    1
                } else {
                    -1
                };
            }
        }
        self.resumable = true;
    }

    /// The polish's set-up from the last settled polish's active set, at this
    /// linearisation's bounds, with the last QP's multipliers ν as the augmented
    /// Lagrangian's start. Returns the number of rows held.
    pub(super) fn polish_resume(&mut self, rho: f64) -> Result<usize, ProblemError> {
        let mut held = 0;
        for (k, p) in self.knots.iter_mut().zip(self.penalty.knots.iter_mut()) {
            let (Some(k), Some(p)) = (k.as_mut(), p.as_mut()) else {
                continue;
            };
            for r in 0..k.len() {
                (k.sigma[r], k.bound[r]) = match k.held[r] {
                    1 if k.has_hi(r) => (rho, k.hi[r]),
                    -1 if k.has_lo(r) => (rho, k.lo[r]),
                    _ => (0.0, 0.0),
                };
                if k.sigma[r] == 0.0 {
                    k.nu[r] = 0.0;
                }
                held += usize::from(k.sigma[r] > 0.0);
            }
            p.set_rho_rows(&k.sigma)?;
        }
        Ok(held)
    }

    /// The interior point's multipliers from ν (the last QP's, polished), for a warm start
    /// after a QP the polish settled without the interior point.
    pub(super) fn multipliers_from_nu(&mut self) {
        for k in self.knots.iter_mut().flatten() {
            for r in 0..k.len() {
                k.l_hi[r] = if k.has_hi(r) { k.nu[r].max(0.0) } else { 0.0 };
                k.l_lo[r] = if k.has_lo(r) {
                    (-k.nu[r]).max(0.0)
                } else {
                    0.0
                };
            }
        }
    }

    /// The polish's targets: `c = b − ν/ρ` on held rows (the augmented Lagrangian's).
    pub(super) fn polish_targets(&mut self) {
        for (k, p) in self.knots.iter_mut().zip(self.penalty.knots.iter_mut()) {
            let (Some(k), Some(p)) = (k.as_mut(), p.as_mut()) else {
                continue;
            };
            for r in 0..k.len() {
                p.target[r] = if k.sigma[r] > 0.0 {
                    k.bound[r] - k.nu[r] / k.sigma[r]
                } else {
                    k.gy[r]
                };
            }
        }
    }

    /// The multiplier update ν += ρ (e·(y + δ⁺) − b) on held rows after an LQ solve; returns
    /// the largest distance of a held row from its bound.
    pub(super) fn polish_update(&mut self) -> f64 {
        let mut worst = 0.0f64;
        for k in self.knots.iter_mut().flatten() {
            for r in 0..k.len() {
                if k.sigma[r] > 0.0 {
                    let d = k.gy[r] + k.ed_plus[r] - k.bound[r];
                    k.nu[r] += k.sigma[r] * d;
                    worst = worst.max(d.abs());
                }
            }
        }
        worst
    }

    /// Corrects the polish's active set after a solve: a held row whose multiplier points
    /// the wrong way (beyond `dual_tol`) is freed, a free row beyond a bound (by more than
    /// `tol`) is held there. Returns the number of rows changed (0: the polished point is
    /// the QP's solution) and the last knot with a change.
    pub(super) fn polish_correct(
        &mut self,
        rho: f64,
        tol: f64,
        dual_tol: f64,
    ) -> Result<(usize, usize), ProblemError> {
        let (mut changed, mut last) = (0, 0);
        for (t, (k, p)) in self
            .knots
            .iter_mut()
            .zip(self.penalty.knots.iter_mut())
            .enumerate()
        {
            let (Some(k), Some(p)) = (k.as_mut(), p.as_mut()) else {
                continue;
            };
            let mut edited = false;
            for r in 0..k.len() {
                let v = k.gy[r] + k.ed_plus[r];
                if k.sigma[r] > 0.0 {
                    let upper = k.has_hi(r) && k.bound[r] == k.hi[r];
                    if (upper && k.nu[r] < -dual_tol) || (!upper && k.nu[r] > dual_tol) {
                        (k.sigma[r], k.nu[r]) = (0.0, 0.0);
                        edited = true;
                    }
                } else if v > k.hi[r] + tol {
                    (k.sigma[r], k.nu[r], k.bound[r]) = (rho, 0.0, k.hi[r]);
                    edited = true;
                } else if v < k.lo[r] - tol {
                    (k.sigma[r], k.nu[r], k.bound[r]) = (rho, 0.0, k.lo[r]);
                    edited = true;
                }
                changed += usize::from(edited);
            }
            if edited {
                p.set_rho_rows(&k.sigma)?;
                last = t;
            }
        }
        Ok((changed, last))
    }

    /// Sets the multipliers of held rows that point the wrong way by no more than rounding
    /// to 0 (degenerate rows: active with a zero multiplier).
    pub(super) fn polish_clean_signs(&mut self) {
        for k in self.knots.iter_mut().flatten() {
            for r in 0..k.len() {
                if k.sigma[r] > 0.0 {
                    let upper = k.has_hi(r) && k.bound[r] == k.hi[r];
                    if (upper && k.nu[r] < 0.0) || (!upper && k.nu[r] > 0.0) {
                        k.nu[r] = 0.0;
                    }
                }
            }
        }
    }

    /// ν = λ_hi − λ_lo: the QP's multipliers, kept for the certificate.
    pub(super) fn keep_multipliers(&mut self) {
        for k in self.knots.iter_mut().flatten() {
            for r in 0..k.len() {
                k.nu[r] = k.l_hi[r] - k.l_lo[r];
            }
        }
    }
}

impl Rows {
    /// Keeps every row's ν (to undo a polish that failed).
    pub(super) fn save_nu(&mut self) {
        for k in self.knots.iter_mut().flatten() {
            k.nu_saved.copy_from_slice(&k.nu);
        }
    }

    /// Restores what [`Rows::save_nu`] kept.
    pub(super) fn restore_nu(&mut self) {
        for k in self.knots.iter_mut().flatten() {
            k.nu.copy_from_slice(&k.nu_saved);
        }
    }

    /// The largest |ν|.
    pub(super) fn largest_multiplier(&self) -> f64 {
        self.knots
            .iter()
            .flatten()
            .flat_map(|k| k.nu.iter())
            .fold(0.0f64, |a, v| a.max(v.abs()))
    }
}
