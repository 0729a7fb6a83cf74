//! Where the MPC calls run: inline in the tick (with the latency model on simulated time) or in
//! a worker thread, and how states and plans get across.

use super::tick::TickSide;
use super::types::{ControllerError, ControllerSettings, Execution, Latency};
use super::worker::{run_worker, PlanMsg, Schedule, StateMsg, Worker};
use super::CallReport;
use crate::controller::Mpc;
use crate::exchange::{exchange, Publisher, Subscriber};
use crate::problem::{MpcProblem, PlantLaw};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;
use tompc_multibody::{InputError, Se3};
use tompc_robot::RobotError;

pub(super) enum Engine<P: MpcProblem> {
    Inline(Box<Inline<P>>),
    Threaded(Threaded),
}

/// The MPC in the caller's thread. A call's plan takes effect after the latency model's delay;
/// until then the previous plan is followed.
pub(super) struct Inline<P: MpcProblem> {
    worker: Worker<P>,
    schedule: Schedule,
    latency: Latency,
    plant_dt: f64,
    state: StateMsg,
    /// Finished calls waiting for their time to take effect, oldest first.
    in_flight: VecDeque<(f64, PlanMsg)>,
    spare: Vec<PlanMsg>,
    template: PlanMsg,
}

/// The MPC in a worker thread; the tick talks to it through two exchanges.
pub(super) struct Threaded {
    states: Publisher<StateMsg>,
    plans: Subscriber<PlanMsg>,
    handle: Option<JoinHandle<()>>,
    stop: Arc<AtomicBool>,
    started: bool,
    /// Obstacle poses handed to every state once the caller has given any.
    staged: Vec<Se3>,
    staged_given: bool,
    worker_gone: bool,
}

fn state_template<P: MpcProblem>(worker: &Worker<P>) -> StateMsg {
    let problem = worker.mpc.problem();
    StateMsg {
        t: f64::NAN,
        x: vec![0.0; problem.nx()],
        obstacles: problem.obstacles().iter().map(|o| o.pose).collect(),
        obstacles_given: false,
    }
}

impl<P: MpcProblem> Engine<P> {
    /// The engine of `worker`; plans carry feedback gains if `gains` (the law reads them).
    pub(super) fn new(
        worker: Worker<P>,
        settings: &ControllerSettings,
        gains: bool,
    ) -> Result<Self, ControllerError> {
        let p = worker.mpc.problem();
        let template = PlanMsg::new(p.nx(), p.nu(), p.horizon(), gains.then(|| p.ndx()));
        let state = state_template(&worker);
        let schedule = Schedule::new(settings.mpc_period);
        match settings.execution {
            Execution::Synchronous => Ok(Engine::Inline(Box::new(Inline {
                schedule,
                latency: settings.latency,
                plant_dt: settings.plant_dt,
                state,
                in_flight: VecDeque::with_capacity(8),
                spare: Vec::with_capacity(8),
                template,
                worker,
            }))),
            Execution::Realtime => {
                let staged = state.obstacles.clone();
                let (states, state_rx) = exchange(state);
                let (plan_tx, plans) = exchange(template);
                let stop = Arc::new(AtomicBool::new(false));
                let stop_worker = stop.clone();
                let handle = std::thread::Builder::new()
                    .name("tompc-mpc".into())
                    .spawn(move || run_worker(worker, state_rx, plan_tx, schedule, stop_worker))
                    .map_err(ControllerError::WorkerStart)?;
                Ok(Engine::Threaded(Threaded {
                    states,
                    plans,
                    handle: Some(handle),
                    stop,
                    started: false,
                    staged,
                    staged_given: false,
                    worker_gone: false,
                }))
            }
        }
    }

    pub(super) fn mpc(&self) -> Option<&Mpc<P>> {
        match self {
            Engine::Inline(i) => Some(&i.worker.mpc),
            Engine::Threaded(_) => None,
        }
    }

    pub(super) fn mpc_mut(&mut self) -> Option<&mut Mpc<P>> {
        match self {
            Engine::Inline(i) => Some(&mut i.worker.mpc),
            Engine::Threaded(_) => None,
        }
    }

    pub(super) fn due(&self, t: f64) -> bool {
        match self {
            Engine::Inline(i) => i.free() && i.schedule.due(t),
            Engine::Threaded(_) => true,
        }
    }

    /// Keeps `poses` for the next call (checked here, so that a bad pose is the caller's
    /// error and not a refused call).
    pub(super) fn stage_obstacles(
        &mut self,
        poses: impl IntoIterator<Item = Se3>,
        count: usize,
    ) -> Result<(), RobotError> {
        let (buffer, given) = match self {
            Engine::Inline(i) => (&mut i.state.obstacles, &mut i.state.obstacles_given),
            Engine::Threaded(t) => (&mut t.staged, &mut t.staged_given),
        };
        for (k, pose) in poses.into_iter().enumerate() {
            if k >= count {
                return Err(InputError::Index {
                    what: "obstacle",
                    index: k,
                    len: count,
                }
                .into());
            }
            if !pose.t.iter().chain(pose.r.iter()).all(|v| v.is_finite()) {
                return Err(InputError::InvalidObstacle {
                    name: format!("#{k}"),
                    reason: "the pose is not finite".into(),
                }
                .into());
            }
            buffer[k] = pose;
        }
        *given = true;
        Ok(())
    }

    /// The tick's exchange with the MPC at time `t`: hand over the state if a call is due (or,
    /// in real time, always), and take up the newest finished call.
    pub(super) fn exchange<L: PlantLaw>(
        &mut self,
        t: f64,
        tick: &mut TickSide<L>,
    ) -> Result<(), ControllerError> {
        match self {
            Engine::Inline(i) => {
                i.exchange(t, tick);
                Ok(())
            }
            Engine::Threaded(th) => th.exchange(t, tick),
        }
    }

    pub(super) fn shutdown(&mut self) -> Result<(), ControllerError> {
        match self {
            Engine::Inline(_) => Ok(()),
            Engine::Threaded(th) => th.shutdown(),
        }
    }
}

impl<P: MpcProblem> Inline<P> {
    /// False while a call of the measured-latency model is still "solving" (in flight).
    fn free(&self) -> bool {
        self.latency != Latency::Measured || self.in_flight.is_empty()
    }

    fn exchange<L: PlantLaw>(&mut self, t: f64, tick: &mut TickSide<L>) {
        if self.free() && self.schedule.due(t) {
            self.schedule.called(t);
            self.state.t = t;
            self.state.x.copy_from_slice(tick.x_mpc());
            let mut msg = self.spare.pop().unwrap_or_else(|| self.template.clone());
            self.worker.call(&self.state, &mut msg);
            self.state.obstacles_given = false;
            let delay = match self.latency {
                Latency::None => 0.0,
                Latency::Measured => {
                    let steps = (msg.report.solve_time_s / self.plant_dt - 1e-9).ceil();
                    steps.max(1.0) * self.plant_dt
                }
                Latency::Fixed(s) => s,
            };
            self.in_flight.push_back((t + delay, msg));
        }
        let tolerance = 1e-6 * self.plant_dt;
        while self
            .in_flight
            .front()
            .is_some_and(|(at, _)| *at <= t + tolerance)
        {
            if let Some((_, mut msg)) = self.in_flight.pop_front() {
                tick.take(&mut msg, t);
                self.spare.push(msg);
            }
        }
    }
}

impl Threaded {
    fn exchange<L: PlantLaw>(
        &mut self,
        t: f64,
        tick: &mut TickSide<L>,
    ) -> Result<(), ControllerError> {
        let slot = self.states.slot();
        slot.t = t;
        slot.x.copy_from_slice(tick.x_mpc());
        slot.obstacles_given = self.staged_given;
        if self.staged_given {
            slot.obstacles.copy_from_slice(&self.staged);
        }
        self.states.publish();
        let Some(handle) = self.handle.as_ref() else {
            return Err(ControllerError::Worker("the worker was shut down".into()));
        };
        handle.thread().unpark();
        if !self.started {
            // the one wait: the cold-started first plan
            while !self.plans.refresh() {
                if handle.is_finished() {
                    break;
                }
                std::thread::sleep(Duration::from_micros(50));
            }
            self.started = true;
        } else if !self.plans.refresh() {
            if handle.is_finished() && !self.worker_gone {
                self.worker_gone = true;
                let report = CallReport {
                    error: Some("the MPC worker thread stopped".into()),
                    state_t: t,
                    plan_t: t,
                    ..CallReport::empty()
                };
                tick.fail(report);
            }
            return Ok(());
        }
        if self.plans.current().report.state_t.is_finite() {
            tick.take(self.plans.current(), t);
        }
        Ok(())
    }

    fn shutdown(&mut self) -> Result<(), ControllerError> {
        self.stop.store(true, Ordering::Release);
        let Some(handle) = self.handle.take() else {
            return Ok(());
        };
        handle.thread().unpark();
        handle
            .join()
            .map_err(|_| ControllerError::Worker("the worker thread panicked".into()))
    }
}

impl Drop for Threaded {
    fn drop(&mut self) {
        let _ = self.shutdown();
    }
}
