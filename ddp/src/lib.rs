//! Shooting solvers for tompc: iLQR, DDP and FDDP over one backward/forward machinery.
//!
//! - [`Ilqr`]: Gauss-Newton, single-shooting rollout with line search.
//! - [`Ddp`]: iLQR plus the second-order dynamics contraction `V_x'·∇²f` when the dynamics
//!   provide it analytically. Otherwise (the Panda) DDP is Gauss-Newton, the same backward pass
//!   as iLQR, unless `ShootingSettings::finite_difference_second_order` asks for central finite
//!   differences of the first derivatives: measured on the constrained Panda reach, those cost
//!   about 20× an iteration, and the indefinite Hessian they give made the linearized ADMM
//!   stop at +11 % (torque bounds) or diverge (q₃ bound) where Gauss-Newton reaches the optimum.
//! - [`Fddp`]: feasibility-driven DDP (Mastalli et al., ICRA 2020): multiple shooting, gaps
//!   carried through the backward pass and closed by the nonlinear rollout.
//!
//! All three implement [`tompc_core::ShootingSolver`] and accept the ADMM penalty hook.
//! [`ShootingKind`] and [`AnyShooting`] pick one at run time from a config file.

#![allow(clippy::needless_range_loop)]

mod backward;
mod engine;
mod forward;
mod workspace;

use engine::{Engine, Variant};
use serde::{Deserialize, Serialize};
use tompc_core::{
    Dynamics, IterationLog, LqStep, LqTrial, Penalty, Problem, ShootingSettings, ShootingSolver,
    SolveError, SolveReport, Trajectory,
};

macro_rules! shooting_solver {
    ($(#[$doc:meta])* $name:ident, $variant:expr, $label:literal) => {
        $(#[$doc])*
        pub struct $name {
            engine: Engine,
        }

        impl $name {
            /// A solver with the given settings; its workspace is sized on the first solve.
            pub fn new(settings: ShootingSettings) -> Self {
                Self {
                    engine: Engine::new($variant, settings),
                }
            }
        }

        impl Default for $name {
            fn default() -> Self {
                Self::new(ShootingSettings::default())
            }
        }

        impl ShootingSolver for $name {
            fn name(&self) -> &'static str {
                $label
            }
            fn settings(&self) -> &ShootingSettings {
                &self.engine.settings
            }
            fn settings_mut(&mut self) -> &mut ShootingSettings {
                &mut self.engine.settings
            }
            fn solve<D: Dynamics>(
                &mut self,
                problem: &mut Problem<D>,
                penalty: Option<&Penalty>,
                warm: &mut Trajectory,
            ) -> Result<SolveReport, SolveError> {
                self.engine.solve(problem, penalty, warm)
            }
            fn log(&self) -> &[IterationLog] {
                &self.engine.log
            }
            fn lq_linearize<D: Dynamics>(
                &mut self,
                problem: &mut Problem<D>,
                penalty: Option<&Penalty>,
                y: &mut Trajectory,
                evaluate: bool,
            ) -> Result<f64, SolveError> {
                self.engine.lq_linearize(problem, penalty, y, evaluate)
            }
            fn lq_refactor<D: Dynamics>(
                &mut self,
                problem: &mut Problem<D>,
                penalty: Option<&Penalty>,
                y: &Trajectory,
            ) -> Result<(), SolveError> {
                self.engine.lq_refactor(problem, penalty, y)
            }
            fn lq_refactor_through<D: Dynamics>(
                &mut self,
                problem: &mut Problem<D>,
                penalty: Option<&Penalty>,
                y: &Trajectory,
                through: usize,
            ) -> Result<(), SolveError> {
                self.engine.lq_refactor_through(problem, penalty, y, through)
            }
            fn lq_solve<D: Dynamics>(
                &mut self,
                problem: &Problem<D>,
                penalty: Option<&Penalty>,
                y: &Trajectory,
                out: &mut Trajectory,
            ) -> Result<f64, SolveError> {
                self.engine.lq_solve(problem, penalty, y, out)
            }
            fn lq_step<D: Dynamics>(
                &mut self,
                problem: &mut Problem<D>,
                y: &mut Trajectory,
                accept: &mut dyn FnMut(LqTrial<'_>) -> bool,
            ) -> Result<LqStep, SolveError> {
                self.engine.lq_step(problem, y, accept)
            }
            fn feedback_gain(&self, t: usize) -> Option<&faer::Mat<f64>> {
                self.engine.gain(t)
            }
        }
    };
}

shooting_solver!(
    /// Iterative LQR: Gauss-Newton backward pass, single-shooting line search.
    Ilqr,
    Variant::Ilqr,
    "ilqr"
);
shooting_solver!(
    /// Differential dynamic programming: iLQR plus second-order dynamics terms.
    Ddp,
    Variant::Ddp,
    "ddp"
);
shooting_solver!(
    /// Feasibility-driven DDP: multiple shooting with gap closing (the paper's solver).
    Fddp,
    Variant::Fddp,
    "fddp"
);

/// The shooting solver named in a config file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShootingKind {
    /// [`Fddp`].
    Fddp,
    /// [`Ddp`].
    Ddp,
    /// [`Ilqr`].
    Ilqr,
}

/// Any of the three solvers, chosen at run time.
pub enum AnyShooting {
    /// iLQR.
    Ilqr(Ilqr),
    /// DDP.
    Ddp(Ddp),
    /// FDDP.
    Fddp(Fddp),
}

impl AnyShooting {
    /// Builds the solver of `kind` with `settings`.
    pub fn new(kind: ShootingKind, settings: ShootingSettings) -> Self {
        match kind {
            ShootingKind::Ilqr => AnyShooting::Ilqr(Ilqr::new(settings)),
            ShootingKind::Ddp => AnyShooting::Ddp(Ddp::new(settings)),
            ShootingKind::Fddp => AnyShooting::Fddp(Fddp::new(settings)),
        }
    }

    fn inner(&self) -> &dyn InnerRef {
        match self {
            AnyShooting::Ilqr(s) => s,
            AnyShooting::Ddp(s) => s,
            AnyShooting::Fddp(s) => s,
        }
    }
}

/// Object-safe part of [`ShootingSolver`], for [`AnyShooting`]'s dispatch.
trait InnerRef {
    fn engine(&self) -> &Engine;
}
impl InnerRef for Ilqr {
    fn engine(&self) -> &Engine {
        &self.engine
    }
}
impl InnerRef for Ddp {
    fn engine(&self) -> &Engine {
        &self.engine
    }
}
impl InnerRef for Fddp {
    fn engine(&self) -> &Engine {
        &self.engine
    }
}

/// The same call on whichever solver `AnyShooting` holds.
macro_rules! on_each {
    ($self:expr, $s:ident => $call:expr) => {
        match $self {
            AnyShooting::Ilqr($s) => $call,
            AnyShooting::Ddp($s) => $call,
            AnyShooting::Fddp($s) => $call,
        }
    };
}

impl ShootingSolver for AnyShooting {
    fn name(&self) -> &'static str {
        on_each!(self, s => s.name())
    }
    fn settings(&self) -> &ShootingSettings {
        &self.inner().engine().settings
    }
    fn settings_mut(&mut self) -> &mut ShootingSettings {
        on_each!(self, s => s.settings_mut())
    }
    fn solve<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        penalty: Option<&Penalty>,
        warm: &mut Trajectory,
    ) -> Result<SolveReport, SolveError> {
        on_each!(self, s => s.solve(problem, penalty, warm))
    }
    fn log(&self) -> &[IterationLog] {
        &self.inner().engine().log
    }
    fn lq_linearize<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        penalty: Option<&Penalty>,
        y: &mut Trajectory,
        evaluate: bool,
    ) -> Result<f64, SolveError> {
        on_each!(self, s => s.lq_linearize(problem, penalty, y, evaluate))
    }
    fn lq_refactor<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        penalty: Option<&Penalty>,
        y: &Trajectory,
    ) -> Result<(), SolveError> {
        on_each!(self, s => s.lq_refactor(problem, penalty, y))
    }
    fn lq_refactor_through<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        penalty: Option<&Penalty>,
        y: &Trajectory,
        through: usize,
    ) -> Result<(), SolveError> {
        on_each!(self, s => s.lq_refactor_through(problem, penalty, y, through))
    }
    fn lq_solve<D: Dynamics>(
        &mut self,
        problem: &Problem<D>,
        penalty: Option<&Penalty>,
        y: &Trajectory,
        out: &mut Trajectory,
    ) -> Result<f64, SolveError> {
        on_each!(self, s => s.lq_solve(problem, penalty, y, out))
    }
    fn lq_step<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        accept: &mut dyn FnMut(LqTrial<'_>) -> bool,
    ) -> Result<LqStep, SolveError> {
        on_each!(self, s => s.lq_step(problem, y, accept))
    }
    fn feedback_gain(&self, t: usize) -> Option<&faer::Mat<f64>> {
        self.inner().engine().gain(t)
    }
}
