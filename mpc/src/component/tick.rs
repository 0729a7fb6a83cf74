//! The plant-rate side of the controller: input checks, the state handed to the MPC, the plan
//! followed by the PD law (34), the hold with gravity compensation, and the per-tick figures.
//! Everything here runs on buffers made once: a tick allocates nothing.

use super::predict::LatencyEstimate;
use super::types::ControllerStats;
use super::types::{CallReport, CallStatus, Command, ControllerError, ControllerSettings};
use super::worker::{CallSums, PlanMsg};
use crate::pd::{pd_torque, PlanFollower};
use std::sync::Arc;
use tompc_core::DimensionError;
use tompc_multibody::{generalized_gravity, Data, Model};
use tompc_problems::panda::TompcProblem;
use tompc_robot::RobotError;

pub(super) struct TickSide {
    nv: usize,
    follower: PlanFollower,
    velocity_filter_hz: Option<f64>,
    /// The MPC's start state: measured q, q̇ through the optional low-pass.
    x_mpc: Vec<f64>,
    last_t: Option<f64>,
    first_t: Option<f64>,
    /// Last accepted q (the hold of a bad input).
    last_q: Vec<f64>,
    /// The position held after a refused call, while `holding`.
    hold_q: Vec<f64>,
    holding: bool,
    /// When the plan followed starts (`None` before the first).
    plan_t: Option<f64>,
    command: Command,
    kp: Vec<f64>,
    kd: Vec<f64>,
    tau_max: Vec<f64>,
    model: Arc<Model>,
    data: Data,
    latency: Arc<LatencyEstimate>,
    sums: TickSums,
}

/// Running sums behind the tick's share of [`ControllerStats`].
#[derive(Default)]
struct TickSums {
    ticks: usize,
    rejected: usize,
    torque_clamps: Vec<usize>,
    share: f64,
    share_n: usize,
    plans_taken: usize,
    age: f64,
    age_max: f64,
    age_n: usize,
    latency: f64,
    latency_max: f64,
    latency_n: usize,
}

impl TickSide {
    pub(super) fn new(
        tp: &TompcProblem,
        settings: &ControllerSettings,
        latency: Arc<LatencyEstimate>,
    ) -> Self {
        let nv = tp.nv();
        let task = &tp.config.task;
        let vector = vec![0.0; nv];
        Self {
            nv,
            follower: PlanFollower::new(nv, task.horizon, task.dt, settings.pd_mode),
            velocity_filter_hz: settings.mpc_velocity_filter_hz,
            x_mpc: vec![0.0; 2 * nv],
            last_t: None,
            first_t: None,
            last_q: tp.problem.x0()[..nv].to_vec(),
            hold_q: vector.clone(),
            holding: false,
            plan_t: None,
            command: Command {
                t: 0.0,
                tau: vector.clone(),
                tau_mpc: vector.clone(),
                tau_pd: vector.clone(),
                q_des: vector.clone(),
                v_des: vector,
                holding: false,
                plan_age_s: None,
                mpc_rate_hz: 0.0,
                report: None,
            },
            kp: task.pd.kp.clone(),
            kd: task.pd.kd.clone(),
            tau_max: tp.limits.tau_max.clone(),
            data: tp.model.create_data(),
            model: tp.model.clone(),
            latency,
            sums: TickSums {
                torque_clamps: vec![0; nv],
                ..Default::default()
            },
        }
    }

    pub(super) fn nv(&self) -> usize {
        self.nv
    }

    /// The state the MPC plans from, as of the last accepted tick.
    pub(super) fn x_mpc(&self) -> &[f64] {
        &self.x_mpc
    }

    /// Checks a tick's input and updates the MPC's start state from it.
    pub(super) fn accept(&mut self, t: f64, q: &[f64], v: &[f64]) -> Result<(), ControllerError> {
        if let Err(e) = self.check_input(t, q, v) {
            self.sums.rejected += 1;
            return Err(e);
        }
        let nv = self.nv;
        self.x_mpc[..nv].copy_from_slice(q);
        match (self.velocity_filter_hz, self.last_t) {
            (Some(hz), Some(last)) => {
                let a = 1.0 - (-std::f64::consts::TAU * hz * (t - last)).exp();
                for (f, v) in self.x_mpc[nv..].iter_mut().zip(v) {
                    *f += a * (v - *f);
                }
            }
            _ => self.x_mpc[nv..].copy_from_slice(v),
        }
        self.sums.ticks += 1;
        self.first_t.get_or_insert(t);
        self.command.report = None;
        // the position a refusal at this tick holds
        if !self.holding {
            self.hold_q.copy_from_slice(q);
        }
        Ok(())
    }

    /// Takes up the result of an MPC call at tick time `t`: its plan is followed from now on
    /// (a refusal holds the position of this tick; a deadline keeps the plan followed), and
    /// its report becomes this tick's.
    pub(super) fn take(&mut self, msg: &mut PlanMsg, t: f64) {
        let report = &mut msg.report;
        report.latency_s = t - report.state_t;
        self.sums.plans_taken += 1;
        if report.latency_s.is_finite() {
            self.latency.observe(report.latency_s);
            if self.sums.plans_taken > 1 {
                let s = &mut self.sums;
                s.latency += report.latency_s;
                s.latency_max = s.latency_max.max(report.latency_s);
                s.latency_n += 1;
            }
        }
        match report.status {
            CallStatus::Refused => self.holding = true,
            CallStatus::Deadline => {}
            _ => {
                self.follower.set_plan(report.plan_t, &msg.xs, &msg.us);
                self.plan_t = Some(report.plan_t);
                self.holding = false;
            }
        }
        self.command.report = Some(std::mem::replace(report, CallReport::empty()));
    }

    /// Makes this tick hold after the MPC worker stopped, with `report` saying why.
    pub(super) fn fail(&mut self, report: CallReport) {
        self.holding = true;
        self.command.report = Some(report);
    }

    /// τ_des of (34) from the plan, or the hold with gravity compensation.
    pub(super) fn command(
        &mut self,
        t: f64,
        q: &[f64],
        v: &[f64],
    ) -> Result<&Command, ControllerError> {
        let c = &mut self.command;
        c.t = t;
        if self.holding || self.plan_t.is_none() {
            let g =
                generalized_gravity(&self.model, &mut self.data, q).map_err(RobotError::from)?;
            c.q_des.copy_from_slice(&self.hold_q);
            c.v_des.fill(0.0);
            c.tau_mpc.copy_from_slice(g.as_slice());
            c.holding = true;
        } else {
            let (q_des, v_des, tau_ff) = self.follower.desired(t);
            c.q_des.copy_from_slice(q_des);
            c.v_des.copy_from_slice(v_des);
            c.tau_mpc.copy_from_slice(tau_ff);
            c.holding = false;
        }
        pd_torque(
            &self.kp,
            &self.kd,
            &c.q_des,
            &c.v_des,
            &c.tau_mpc,
            q,
            v,
            &self.tau_max,
            &mut c.tau,
            &mut c.tau_pd,
        );
        c.plan_age_s = self.plan_t.map(|p| t - p);
        let s = &mut self.sums;
        if let (Some(age), false) = (c.plan_age_s, c.holding) {
            s.age += age;
            s.age_max = s.age_max.max(age);
            s.age_n += 1;
        }
        let elapsed = t - self.first_t.unwrap_or(t);
        c.mpc_rate_hz = if elapsed > 0.0 {
            s.plans_taken as f64 / elapsed
        } else {
            0.0
        };
        for i in 0..self.nv {
            if (c.tau_mpc[i] + c.tau_pd[i]).abs() > self.tau_max[i] {
                s.torque_clamps[i] += 1;
            }
        }
        if !c.holding && self.nv > 1 {
            let (a, b) = (c.tau_mpc[1].abs(), c.tau_pd[1].abs());
            if a + b > 1e-9 {
                s.share += a / (a + b);
                s.share_n += 1;
            }
        }
        self.last_t = Some(t);
        self.last_q.copy_from_slice(q);
        Ok(&self.command)
    }

    /// The command for a tick whose input was refused: gravity compensation at the last
    /// accepted q (the start state before any), no PD (the state is not known).
    pub(super) fn hold(&mut self) -> Result<&Command, ControllerError> {
        let g = generalized_gravity(&self.model, &mut self.data, &self.last_q)
            .map_err(RobotError::from)?;
        let c = &mut self.command;
        c.t = self.last_t.unwrap_or(0.0);
        c.tau_mpc.copy_from_slice(g.as_slice());
        for ((tau, g), limit) in c.tau.iter_mut().zip(g.iter()).zip(&self.tau_max) {
            *tau = g.clamp(-limit, *limit);
        }
        c.tau_pd.fill(0.0);
        c.q_des.copy_from_slice(&self.last_q);
        c.v_des.fill(0.0);
        c.holding = true;
        c.report = None;
        Ok(&self.command)
    }

    /// The run's statistics: the calls' (`calls`) and the ticks'.
    pub(super) fn stats(&self, calls: &CallSums) -> ControllerStats {
        let s = &self.sums;
        let warm = calls.warm.max(1) as f64;
        let mut times = calls.warm_times.clone();
        times.sort_by(f64::total_cmp);
        let p99 = times.len().checked_sub(1).map_or(0.0, |last| {
            let k = ((0.99 * times.len() as f64).ceil() as usize).saturating_sub(1);
            times[k.min(last)]
        });
        let elapsed = match (self.first_t, self.last_t) {
            (Some(a), Some(b)) if b > a => b - a,
            _ => 0.0,
        };
        ControllerStats {
            ticks: s.ticks,
            rejected_inputs: s.rejected,
            mpc_calls: calls.calls,
            refused_calls: calls.refused,
            deadline_calls: calls.deadline,
            first_error: calls.first_error.clone(),
            first_solve_time_s: calls.first_solve_time_s,
            avg_solve_time_s: calls.solve / warm,
            max_solve_time_s: calls.max_solve,
            p99_solve_time_s: p99,
            avg_iterations: calls.iterations as f64 / warm,
            max_iterations_per_call: calls.max_iterations,
            capped_calls: calls.capped,
            max_converged_plan_violation: calls.max_violation,
            avg_timing: calls.timing.scaled(1.0 / warm),
            feedforward_share_joint2: s.share / s.share_n.max(1) as f64,
            torque_clamps: s.torque_clamps.clone(),
            mpc_rate_hz: if elapsed > 0.0 {
                s.plans_taken as f64 / elapsed
            } else {
                0.0
            },
            plan_age_mean_s: s.age / s.age_n.max(1) as f64,
            plan_age_max_s: s.age_max,
            latency_mean_s: s.latency / s.latency_n.max(1) as f64,
            latency_max_s: s.latency_max,
        }
    }

    fn check_input(&self, t: f64, q: &[f64], v: &[f64]) -> Result<(), ControllerError> {
        let nv = self.nv;
        for (name, x) in [("q", q), ("v", v)] {
            DimensionError::check(|| name, nv, x.len())
                .map_err(|e| ControllerError::BadInput(e.to_string()))?;
        }
        if let Some(i) = q.iter().chain(v).position(|x| !x.is_finite()) {
            let name = if i < nv { "q" } else { "v" };
            return Err(ControllerError::BadInput(format!(
                "{name}[{}] is not finite",
                i % nv
            )));
        }
        if !t.is_finite() {
            return Err(ControllerError::BadInput(format!("t = {t} is not finite")));
        }
        if let Some(last) = self.last_t {
            if t <= last {
                return Err(ControllerError::BadInput(format!(
                    "t = {t} is not after the last tick's t = {last}"
                )));
            }
        }
        Ok(())
    }
}
