//! The optimality certificate: a solve reports `Converged` only where the plan satisfies the
//! constrained problem's first-order (KKT) conditions to tolerance, with the ADMM's duals as
//! the multipliers (see `tompc_core::kkt` for the measures).
//!
//! Dual feasibility and complementarity hold at z by construction (the z-step is a projection,
//! so λ = ρ w lies in the normal cone of the set at z); what is left to check is the consensus
//! G y = z (the primal measure), the dynamics gaps and stationarity.

use crate::{Admm, KktResiduals};
use tompc_core::kkt::{max_gap, stationarity};
use tompc_core::qp::QpBackend;
use tompc_core::{Dynamics, Problem, ShootingSolver, Trajectory};

/// A row counts as active when its multiplier exceeds this (relative to the largest, with a
/// floor): a QP backend's duals are not exactly 0 on inactive rows.
pub(crate) fn active_threshold(largest: f64) -> f64 {
    (1e-6 * largest).max(1e-9)
}

impl<S: ShootingSolver, Q: QpBackend> Admm<S, Q> {
    /// KKT residuals of `y` after the problem's last `calc` and `calc_diff` were at `y`, with
    /// `primal` the plan's violation of the sets (as the mode measures it) and the knots' `gy`
    /// at `y`.
    pub(crate) fn certificate<D: Dynamics>(
        &mut self,
        problem: &Problem<D>,
        y: &Trajectory,
        primal: f64,
    ) -> KktResiduals {
        let largest = self.store_multipliers();
        let (knots, penalty) = (&self.knots, &self.penalty);
        let stat = stationarity(problem, &mut self.kkt_scratch, |t, gx, gu| {
            if let (Some(k), Some(p)) = (knots[t].as_ref(), penalty.knots[t].as_ref()) {
                p.add_transpose(&k.lambda, gx, gu);
            }
        });
        let gap = max_gap(problem, y, &mut self.kkt_scratch);
        let threshold = active_threshold(largest);
        let (mut complementarity, mut active_rows) = (0.0f64, 0usize);
        for k in self.knots.iter().flatten() {
            for ((l, gy), z) in k.lambda.iter().zip(&k.gy).zip(&k.z) {
                complementarity = complementarity.max(l.abs() * (gy - z).abs());
                active_rows += usize::from(l.abs() > threshold);
            }
        }
        KktResiduals {
            stationarity: stat,
            primal,
            gap,
            complementarity,
            active_rows,
        }
    }

    /// The rows whose multiplier is nonzero after the last solve, as (knot, row, λ): the
    /// active set the solve found.
    pub fn active_set(&self) -> Vec<(usize, usize, f64)> {
        let largest = self
            .knots
            .iter()
            .flatten()
            .flat_map(|k| k.w.iter().zip(&k.rho).map(|(w, r)| (w * r).abs()))
            .fold(0.0f64, f64::max);
        let threshold = active_threshold(largest);
        let mut out = Vec::new();
        for (t, k) in self.knots.iter().enumerate() {
            let Some(k) = k else { continue };
            for (i, (w, r)) in k.w.iter().zip(&k.rho).enumerate() {
                if (w * r).abs() > threshold {
                    out.push((t, i, w * r));
                }
            }
        }
        out
    }

    /// True when `kkt` certifies a constrained stationary point under the settings.
    pub(crate) fn certified(&self, kkt: &KktResiduals) -> bool {
        kkt.primal <= self.active.primal_tolerance
            && kkt.gap <= self.active.primal_tolerance
            && kkt.stationarity <= self.active.stationarity_tolerance
    }
}
