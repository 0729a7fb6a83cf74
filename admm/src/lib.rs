//! ADMM for tompc (paper Section IV, Algorithm 1): pairs any [`ShootingSolver`] with any
//! [`QpBackend`] to enforce hard constraints on a shooting problem.
//!
//! Splitting (27): `y` is the shooting trajectory, `z_t = G_t (x_t, u_t)` must lie in the knot's
//! [`ConstraintSet`](tompc_core::ConstraintSet), `w_t = λ_t/ρ` are the scaled duals. Each iteration:
//! 1. y-step (29)-(30): minimise the cost plus `½Σρ_i(G_t y_t − z_t + w_t)_i²` over y;
//! 2. z-step (31)-(32): per knot `z_t = argmin h(z) + ½Σρ_i(z_i − v_i)² s.t. z ∈ Z_t`,
//!    in closed form for boxes, through the knot's own QP backend otherwise;
//! 3. dual update `w_t += G_t y_t − z_t`.
//!
//! Three modes ([`AdmmMode`]):
//! - `InteriorPoint` (the default, [`AdmmSettings::default`]): SQP whose QP, the constrained
//!   LQ of each linearisation, is solved by a stage-wise primal-dual interior point on the
//!   shooting solver's Riccati recursion and polished on its active set; no ADMM splitting
//!   (the QP backends are not called). For sets with a row form; others run the linearized
//!   mode.
//! - `Paper` ([`AdmmSettings::paper`]): the paper's scheme. The y-step is `shooting_iterations` iterations of the
//!   shooting solver on the nonlinear problem (inexact ADMM); one scalar ρ on every row.
//! - `Linearized` (ToMPC's default): the SQP / real-time-iteration pattern. Each linearisation
//!   evaluates the model and its derivatives once and factorises the LQ subproblem with the
//!   penalty's Hessian; the inner ADMM iterations then re-solve only that LQ for new targets
//!   (an affine backward sweep and a linear rollout of [`tompc_core::lq::Riccati`], on the
//!   buffers the solver lends through [`ShootingSolver::lq_workspace`]), with per-row ρ (row
//!   scaling), rows of boxes and polytopes far from their bounds left out of the split, and
//!   over-relaxation. One nonlinear step along the policy then keeps the dynamics exact; a
//!   bounded number of linearisations per solve.
//!
//! `Converged` is a certificate in both modes: the plan meets the KKT conditions of the
//! constrained problem to tolerance (stationarity of the Lagrangian with the ADMM's duals,
//! feasibility of the sets and the dynamics); a plan that only meets the ADMM's residual
//! tolerances reports `QpConverged`.
//!
//! Beyond the paper in both modes: adaptive ρ by residual balancing, a wall-clock deadline, a
//! per-iteration log, reported y-step and z-step failures, and warm starts shifted by one knot
//! for MPC.

#![warn(missing_docs)]
// `!(a >= b)` is deliberate: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod certificate;
mod knot;
mod linearized;
mod paper;
mod report;
mod settings;

pub use report::AdmmError;
pub use settings::{AdmmMode, AdmmSettings};
pub use tompc_core::bounds::{stack_boxes, state_and_control_bounds, through_backend, Bound};
/// Re-exported: the constraint type lives in `tompc-core` so that problems can be built
/// without the ADMM crate.
pub use tompc_core::KnotConstraint;
pub use tompc_core::RowLinearization;
pub use tompc_core::{AdmmIteration, KktResiduals, Solution, SolveReport, SolveTiming, Status};

use knot::{KnotResiduals, KnotState};
use rayon::prelude::*;
use std::ops::ControlFlow;
use std::time::{Duration, Instant};
use tompc_core::qp::{QpBackend, QpError, QpProblem};
use tompc_core::{
    DimensionError, Dynamics, Iteration, KktScratch, KnotDuals, KnotPenalty, Observer, Penalty,
    Problem, ProblemError, ShootingSolver, SolveStart, Trajectory,
};

/// ADMM over a shooting solver `S` and a QP backend `Q` (one backend instance per QP knot).
pub struct Admm<S: ShootingSolver, Q: QpBackend> {
    shooting: S,
    settings: AdmmSettings,
    /// The options of the solve in progress (`settings`, or those given to `solve_with`).
    active: AdmmSettings,
    constraints: Vec<Option<KnotConstraint>>,
    knots: Vec<Option<KnotState<Q>>>,
    penalty: Penalty,
    rho: f64,
    log: Vec<AdmmIteration>,
    /// z has not been set from a trajectory yet (Algorithm 1, line 2: z⁰ = G y⁰).
    fresh: bool,
    /// The maps G of these knots were edited (`constraint_mut`): the penalty must follow.
    map_dirty: Vec<bool>,
    /// The LQ prediction y + δ of the linearized mode (sized on the first solve).
    y_lin: Option<Trajectory>,
    /// Rows that depend nonlinearly on (x, u), re-linearised at every linearisation.
    row_linearization: Option<Box<dyn RowLinearization>>,
    /// G y of one knot, for violation checks (sized at construction).
    scratch: Vec<f64>,
    /// Workspace of the optimality certificate.
    kkt_scratch: KktScratch,
    /// The interior-point mode's rows (built on its first solve).
    interior: Option<linearized::interior::Rows>,
}

fn check_constraint(t: usize, c: &KnotConstraint) -> Result<(), ProblemError> {
    c.set.validate()?;
    let m = c.set.dim();
    let dim = |what: &str, got: usize| {
        if got == m {
            Ok(())
        } else {
            Err(ProblemError::Dimension(DimensionError::new(
                format!("constraint {t}: {what}"),
                m,
                got,
            )))
        }
    };
    dim("rows of gx", c.gx.nrows())?;
    dim("rows of gu", c.gu.nrows())?;
    dim("row_scale entries", c.row_scale.len())?;
    if c.row_scale.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(ProblemError::InvalidSetting {
            name: "row_scale",
            why: format!("constraint {t}: row scales must be positive and finite"),
        });
    }
    let finite = (0..c.gx.ncols()).all(|j| c.gx.col_as_slice(j).iter().all(|v| v.is_finite()))
        && (0..c.gu.ncols()).all(|j| c.gu.col_as_slice(j).iter().all(|v| v.is_finite()));
    if !finite {
        return Err(ProblemError::NonFinite(format!("constraint {t}: G")));
    }
    Ok(())
}

impl<S: ShootingSolver, Q: QpBackend> Admm<S, Q> {
    /// Sets up ADMM for the hard constraints that `problem`'s knots carry (the problem keeps
    /// them: edit them there between solves, [`Problem::constraint_mut`]; the ADMM reads them
    /// for the length of each solve). `make_backend` is called once per knot whose set needs
    /// a QP. Sets are validated here: an empty set is an error. Later solves need a problem of
    /// the same horizon whose knots have constraints of the same sizes.
    pub fn new<D: Dynamics>(
        shooting: S,
        mut make_backend: impl FnMut() -> Result<Q, QpError>,
        problem: &Problem<D>,
        settings: AdmmSettings,
    ) -> Result<Self, AdmmError> {
        let constraints: Vec<Option<&KnotConstraint>> = (0..=problem.horizon())
            .map(|t| problem.constraint(t))
            .collect();
        settings.validate()?;
        let mut knots = Vec::with_capacity(constraints.len());
        let mut penalty = Penalty::default();
        for (t, c) in constraints.iter().enumerate() {
            let Some(c) = *c else {
                knots.push(None);
                penalty.knots.push(None);
                continue;
            };
            check_constraint(t, c)?;
            let m = c.set.dim();
            let ones = vec![settings.rho; m];
            let qp = if c.set.has_closed_form() {
                None
            } else {
                let mut qp = QpProblem::new(m, c.set.qp_rows());
                c.set.fill_qp(&vec![0.0; m], &ones, &mut qp);
                let mut backend =
                    make_backend().map_err(|source| AdmmError::Qp { knot: t, source })?;
                backend
                    .setup(&qp)
                    .map_err(|source| AdmmError::Qp { knot: t, source })?;
                Some((qp, backend))
            };
            knots.push(Some(KnotState::new(m, c.row_scale.clone(), qp)));
            penalty.knots.push(Some(KnotPenalty::new(
                c.gx.clone(),
                c.gu.clone(),
                vec![settings.rho; m],
            )?));
        }
        let n = constraints.len();
        let log = Vec::with_capacity(settings.max_iterations.min(1000));
        let widest = constraints
            .iter()
            .flatten()
            .map(|c| c.set.dim())
            .max()
            .unwrap_or(0);
        Ok(Self {
            shooting,
            rho: settings.rho,
            settings,
            active: settings,
            constraints: (0..n).map(|_| None).collect(),
            knots,
            penalty,
            log,
            fresh: true,
            map_dirty: vec![false; n],
            y_lin: None,
            row_linearization: None,
            scratch: vec![0.0; widest],
            kkt_scratch: KktScratch::default(),
            interior: None,
        })
    }

    /// The ADMM log of the last solve.
    pub fn log(&self) -> &[AdmmIteration] {
        &self.log
    }

    /// The shooting solver (e.g. to read its own log).
    pub fn shooting(&self) -> &S {
        &self.shooting
    }

    /// The settings.
    pub fn settings(&self) -> &AdmmSettings {
        &self.settings
    }

    /// Mutable settings (checked at the next solve).
    pub fn settings_mut(&mut self) -> &mut AdmmSettings {
        &mut self.settings
    }

    /// Rewrites the nonlinear rows about `y` (if any) and brings the penalty's maps along.
    fn relinearize_rows(&mut self, y: &Trajectory) -> Result<(), ProblemError> {
        let Some(rows) = self.row_linearization.as_mut() else {
            return Ok(());
        };
        let horizon = y.horizon();
        for (t, c) in self.constraints.iter_mut().enumerate() {
            let Some(c) = c.as_mut() else { continue };
            let u: &[f64] = if t < horizon { &y.us[t] } else { &[] };
            if rows.linearize(t, &y.xs[t], u, c)? {
                check_constraint(t, c)?;
                if let Some(p) = self.penalty.knots[t].as_mut() {
                    p.set_map(&c.gx, &c.gu)?;
                }
                if let Some(k) = self.knots[t].as_mut() {
                    k.qp_valid = false;
                }
            }
        }
        Ok(())
    }

    /// Appends a log line and shows it to `observer`, who may stop the solve.
    fn record(&mut self, line: AdmmIteration, observer: &mut dyn Observer) -> ControlFlow<()> {
        self.log.push(line);
        observer.iteration(Iteration::Admm(&line))
    }

    /// Knots whose z-step goes through the QP backend (the others are closed-form
    /// projections, e.g. boxes): 0 means the configured backend is never called, so a
    /// config's backend choice has no effect (restate boxes with
    /// [`through_backend`] to use it).
    pub fn qp_knots(&self) -> usize {
        self.knots
            .iter()
            .flatten()
            .filter(|k| k.qp.is_some())
            .count()
    }

    /// Whether the linearized mode may solve a z-step QP of a set without cost by a guessed
    /// active set (the rows G y + w leaves and those the last z held), checked against the
    /// QP's KKT conditions, before it asks the backend (on by default: after the first
    /// iterations the guess holds and the backend is rarely called). Off, every z-step whose
    /// v leaves the set goes through the backend (to check a backend inside the ADMM).
    pub fn set_active_set_guess(&mut self, on: bool) {
        for k in self.knots.iter_mut().flatten() {
            k.guess_enabled = on;
        }
    }

    /// Number of knots with a constraint entry (T + 1).
    pub fn knots(&self) -> usize {
        self.knots.len()
    }

    /// Forgets z and the duals: the next solve starts from z = G y of its warm start and
    /// λ = 0 (e.g. after the plan was reset).
    pub fn reset_duals(&mut self) {
        for k in self.knots.iter_mut().flatten() {
            k.w.iter_mut().for_each(|w| *w = 0.0);
            k.lambda.iter_mut().for_each(|l| *l = 0.0);
        }
        self.fresh = true;
    }

    /// The z of knot `t` (None if the knot has no constraint).
    pub fn z(&self, t: usize) -> Option<&[f64]> {
        self.knots.get(t)?.as_ref().map(|k| k.z.as_slice())
    }

    /// Unscaled multipliers λ_t = ρ_t w_t of knot `t` as the last solve left them (0 for
    /// rows outside the split).
    pub fn multipliers(&self, t: usize) -> Option<&[f64]> {
        self.knots.get(t)?.as_ref().map(|k| k.lambda.as_slice())
    }

    /// Shifts z and the duals one knot earlier (MPC warm start; `y` is shifted by
    /// [`Trajectory::shift`]). The last knot keeps its values.
    pub fn shift_warm_start(&mut self) {
        let n = self.knots.len();
        for t in 0..n.saturating_sub(1) {
            let (head, tail) = self.knots.split_at_mut(t + 1);
            if let (Some(a), Some(b)) = (head[t].as_mut(), tail[0].as_ref()) {
                if a.z.len() == b.z.len() {
                    a.z.copy_from_slice(&b.z);
                    a.w.copy_from_slice(&b.w);
                    a.lambda.copy_from_slice(&b.lambda);
                    a.active.copy_from_slice(&b.active);
                }
            }
        }
    }

    /// Solves `problem` subject to the constraints, from the warm start `y` (and the z, λ of the
    /// previous solve). `y` holds the result, always finite; the returned [`Solution`]
    /// borrows it with the shooting solver's gains and this solver's z and λ.
    pub fn solve<'a, D: Dynamics>(
        &'a mut self,
        problem: &mut Problem<D>,
        y: &'a mut Trajectory,
    ) -> Result<Solution<'a>, AdmmError> {
        let options = self.settings;
        self.solve_with(problem, y, &options, &mut ())
    }

    /// [`Admm::solve`] with `options` for this solve only (e.g. a larger budget for an MPC's
    /// cold first call; the solver's own settings are not touched), telling `observer` about
    /// its start, every ADMM iteration and every y-step iteration (paper mode), and its end;
    /// the observer may stop it ([`Status::Stopped`]).
    pub fn solve_with<'a, D: Dynamics>(
        &'a mut self,
        problem: &mut Problem<D>,
        y: &'a mut Trajectory,
        options: &AdmmSettings,
        observer: &mut dyn Observer,
    ) -> Result<Solution<'a>, AdmmError> {
        let start = Instant::now();
        options.validate()?;
        self.hold_constraints(problem)?;
        let result = self.check_held().and_then(|()| {
            observer.start(&SolveStart {
                solver: "admm",
                horizon: problem.horizon(),
                max_iterations: options.max_iterations,
            });
            self.solve_held(problem, y, options, start, observer)
        });
        self.give_back_constraints(problem);
        let report = result?;
        self.store_multipliers();
        observer.end(&report);
        Ok(Solution::new(report, y, Some(&self.shooting), Some(&*self)))
    }

    /// λ = ρ w of every knot, kept for [`Admm::multipliers`], the [`Solution`] and the
    /// certificate; returns the largest |λ|.
    pub(crate) fn store_multipliers(&mut self) -> f64 {
        let mut largest = 0.0f64;
        for k in self.knots.iter_mut().flatten() {
            for ((l, w), r) in k.lambda.iter_mut().zip(&k.w).zip(&k.rho) {
                *l = w * r;
                largest = largest.max(l.abs());
            }
        }
        largest
    }

    /// Takes `problem`'s constraints (and its nonlinear rows) for the length of a solve: one
    /// swap per knot, no allocation. Refuses a problem of another horizon.
    fn hold_constraints<D: Dynamics>(&mut self, problem: &mut Problem<D>) -> Result<(), AdmmError> {
        let knots = problem.horizon() + 1;
        if self.constraints.len() != knots {
            return Err(ProblemError::Dimension(DimensionError::new(
                "knots of the problem (T + 1) against those the ADMM was built for",
                self.constraints.len(),
                knots,
            ))
            .into());
        }
        self.swap_constraints(problem);
        for (t, dirty) in self.map_dirty.iter_mut().enumerate() {
            *dirty |= problem.take_constraint_edited(t);
        }
        Ok(())
    }

    /// Gives the constraints taken by [`Admm::hold_constraints`] back to `problem`.
    fn give_back_constraints<D: Dynamics>(&mut self, problem: &mut Problem<D>) {
        self.swap_constraints(problem);
    }

    /// Swaps the held constraints and nonlinear rows with `problem`'s (the same horizon).
    fn swap_constraints<D: Dynamics>(&mut self, problem: &mut Problem<D>) {
        for (t, held) in self.constraints.iter_mut().enumerate() {
            if let Some(slot) = problem.constraint_slot(t) {
                std::mem::swap(held, slot);
            }
        }
        std::mem::swap(
            &mut self.row_linearization,
            problem.row_linearization_slot(),
        );
    }

    /// The held constraints have the sizes the ADMM was built for (a knot gained or lost its
    /// constraint, or a set changed its dimension: build a new ADMM).
    fn check_held(&self) -> Result<(), AdmmError> {
        for (t, (k, c)) in self.knots.iter().zip(&self.constraints).enumerate() {
            let (built, now) = (
                k.as_ref().map(|k| k.z.len()),
                c.as_ref().map(|c| c.set.dim()),
            );
            if built != now {
                return Err(ProblemError::Dimension(DimensionError::new(
                    format!("constraint {t}: rows (0 = none) against the ADMM's"),
                    built.unwrap_or(0),
                    now.unwrap_or(0),
                ))
                .into());
            }
        }
        Ok(())
    }

    /// [`Admm::solve_with`] once the constraints are held.
    fn solve_held<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        options: &AdmmSettings,
        start: Instant,
        observer: &mut dyn Observer,
    ) -> Result<SolveReport, AdmmError> {
        self.active = *options;
        // the per-solve options set the deadline (an MPC gives every call its own)
        let deadline = options
            .deadline_ms
            .map(|ms| start + Duration::from_secs_f64(ms / 1e3));
        let horizon = problem.horizon();
        problem.check_trajectory(y, "ADMM warm start")?;
        self.log.clear();
        // the sets and maps may have been edited since the last solve
        for (t, (k, c)) in self.knots.iter_mut().zip(&self.constraints).enumerate() {
            let (Some(k), Some(c)) = (k.as_mut(), c.as_ref()) else {
                continue;
            };
            k.qp_valid = false;
            if self.map_dirty[t] {
                check_constraint(t, c)?;
                if let Some(p) = self.penalty.knots[t].as_mut() {
                    p.set_map(&c.gx, &c.gu)?;
                }
                self.map_dirty[t] = false;
            }
        }
        if self.fresh {
            for (t, (k, c)) in self.knots.iter_mut().zip(&self.constraints).enumerate() {
                if let (Some(k), Some(c)) = (k.as_mut(), c.as_ref()) {
                    let u: &[f64] = if t < horizon { &y.us[t] } else { &[] };
                    c.apply(&y.xs[t], u, &mut k.z);
                }
            }
            self.fresh = false;
        }
        match self.active.mode {
            AdmmMode::Paper => self.solve_paper(problem, y, deadline, observer),
            AdmmMode::Linearized => self.solve_linearized(problem, y, deadline, observer),
            AdmmMode::InteriorPoint => self.solve_interior(problem, y, deadline, observer),
        }
    }

    /// G y of every knot into the knots' `gy`.
    fn compute_gy(&mut self, y: &Trajectory) {
        let horizon = y.horizon();
        for (t, k) in self.knots.iter_mut().enumerate() {
            let (Some(k), Some(p)) = (k.as_mut(), self.penalty.knots[t].as_ref()) else {
                continue;
            };
            let u: &[f64] = if t < horizon { &y.us[t] } else { &[] };
            p.apply(&y.xs[t], u, &mut k.gy);
        }
    }

    /// Penalty targets c = z − w of every knot.
    fn load_targets(&mut self) {
        for (k, p) in self.knots.iter().zip(self.penalty.knots.iter_mut()) {
            if let (Some(k), Some(p)) = (k, p) {
                for ((c, z), w) in p.target.iter_mut().zip(&k.z).zip(&k.w) {
                    *c = z - w;
                }
            }
        }
    }

    /// Writes every knot's per-row ρ into the knots and the penalty.
    fn push_rho(&mut self, scaled: bool) -> Result<(), ProblemError> {
        let rho = self.rho;
        for (k, p) in self.knots.iter_mut().zip(self.penalty.knots.iter_mut()) {
            if let (Some(k), Some(p)) = (k.as_mut(), p.as_mut()) {
                k.set_rho(rho, scaled);
                p.set_rho_rows(&k.rho)?;
            }
        }
        Ok(())
    }

    /// z-step and dual update of every knot from its `gy`; returns (r, s, failures, escaped).
    fn z_steps(&mut self, alpha: f64) -> (f64, f64, usize, bool) {
        let tolerance = self.active.primal_tolerance;
        // a real-time iteration aims inside the boxes by a fraction of the tolerance, so the
        // nonlinear step's linearisation error does not push the plan out of them
        let s = &self.active;
        let back_off = if s.mode == AdmmMode::Linearized && s.real_time_iteration {
            s.back_off * tolerance
        } else {
            0.0
        };
        let work = |(k, c): (&mut Option<KnotState<Q>>, &Option<KnotConstraint>)| match (
            k.as_mut(),
            c.as_ref(),
        ) {
            (Some(k), Some(c)) => k.z_step(c, alpha, tolerance, back_off),
            _ => KnotResiduals::default(),
        };
        let fold = |a: (f64, f64, usize, bool), b: KnotResiduals| {
            (
                a.0.max(b.primal),
                a.1.max(b.dual),
                a.2 + usize::from(b.failed),
                a.3 || b.escaped,
            )
        };
        if self.active.parallel_z_step {
            self.knots
                .par_iter_mut()
                .zip(self.constraints.par_iter())
                .map(work)
                .fold(|| (0.0, 0.0, 0, false), fold)
                .reduce(
                    || (0.0, 0.0, 0, false),
                    |a, b| (a.0.max(b.0), a.1.max(b.1), a.2 + b.2, a.3 || b.3),
                )
        } else {
            self.knots
                .iter_mut()
                .zip(self.constraints.iter())
                .map(work)
                .fold((0.0, 0.0, 0, false), fold)
        }
    }

    /// Adaptive ρ: the factor to apply after an iteration with residuals (r, s), if any.
    fn rho_change(&self, r: f64, s: f64) -> Option<f64> {
        if !self.active.adaptive_rho {
            return None;
        }
        let (ratio, factor) = (
            self.active.adaptive_rho_ratio,
            self.active.adaptive_rho_factor,
        );
        if r > ratio * s {
            Some(factor)
        } else if s > ratio * r {
            Some(1.0 / factor)
        } else {
            None
        }
    }

    /// ρ ← factor·ρ; the scaled duals w = λ/ρ shrink by the same factor so λ is unchanged.
    fn rescale_rho(&mut self, factor: f64, scaled: bool) -> Result<(), ProblemError> {
        for k in self.knots.iter_mut().flatten() {
            k.w.iter_mut().for_each(|w| *w /= factor);
        }
        self.rho *= factor;
        self.push_rho(scaled)
    }
}

impl<S: ShootingSolver, Q: QpBackend> KnotDuals for Admm<S, Q> {
    fn z(&self, t: usize) -> Option<&[f64]> {
        Admm::z(self, t)
    }
    fn multipliers(&self, t: usize) -> Option<&[f64]> {
        Admm::multipliers(self, t)
    }
}
