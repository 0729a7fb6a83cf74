//! Latency compensation: where the robot will be when a plan takes effect. A plan made from
//! the state measured at `t` is followed from `t + L`; planning from the measured state would
//! start the plan `L` in the past. The predictor rolls the measured state forward through the
//! model for `L`, under the command the robot gets meanwhile (the PD law (34) around the plan
//! in force), so the plan starts where the robot will be.

use crate::pd::{pd_torque, PdMode, PlanFollower};
use crate::problem::StatePredictor;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use tompc_multibody::{aba, Data, Model};

/// The running estimate of the latency, shared by the tick (which sees when each plan is
/// taken up) and the worker (which plans ahead by it). One atomic word: no lock.
#[derive(Debug)]
pub(crate) struct LatencyEstimate {
    bits: AtomicU64,
}

/// Weight of the newest observation in the running estimate.
const SMOOTHING: f64 = 0.25;

impl LatencyEstimate {
    pub(crate) fn new(initial_s: f64) -> Arc<Self> {
        Arc::new(Self {
            bits: AtomicU64::new(initial_s.to_bits()),
        })
    }

    /// The expected latency (s).
    pub(crate) fn expected(&self) -> f64 {
        f64::from_bits(self.bits.load(Ordering::Relaxed))
    }

    /// Folds in one observed latency (s; only the tick writes).
    pub(crate) fn observe(&self, latency_s: f64) {
        let old = self.expected();
        let new = if old > 0.0 {
            old + SMOOTHING * (latency_s - old)
        } else {
            latency_s
        };
        self.bits.store(new.to_bits(), Ordering::Relaxed);
    }
}

/// Rolls a state forward under the PD law around the last plan (semi-implicit Euler at the
/// plant step, as our plant integrates). Buffers are made once.
pub(crate) struct Predictor {
    model: Arc<Model>,
    data: Data,
    follower: PlanFollower,
    has_plan: bool,
    kp: Vec<f64>,
    kd: Vec<f64>,
    tau_max: Vec<f64>,
    step: f64,
    tau: Vec<f64>,
    tau_pd: Vec<f64>,
    x: Vec<f64>,
}

/// What the predictor needs to know of the controller.
pub(crate) struct PredictorSetup {
    pub model: Arc<Model>,
    pub horizon: usize,
    pub knot_dt: f64,
    pub pd_mode: PdMode,
    pub kp: Vec<f64>,
    pub kd: Vec<f64>,
    pub tau_max: Vec<f64>,
    pub plant_dt: f64,
}

impl Predictor {
    pub(crate) fn new(s: PredictorSetup) -> Self {
        let nv = s.model.nv();
        Self {
            data: s.model.create_data(),
            follower: PlanFollower::new(nv, s.horizon, s.knot_dt, s.pd_mode),
            model: s.model,
            has_plan: false,
            kp: s.kp,
            kd: s.kd,
            tau_max: s.tau_max,
            step: s.plant_dt,
            tau: vec![0.0; nv],
            tau_pd: vec![0.0; nv],
            x: vec![0.0; 2 * nv],
        }
    }

    /// The plan the robot will follow until the next one (the last one made).
    fn set_plan_inner(&mut self, t0: f64, xs: &[Vec<f64>], us: &[Vec<f64>]) {
        self.follower.set_plan(t0, xs, us);
        self.has_plan = true;
    }

    /// The state `x` measured at `t`, rolled forward by `latency` (rounded up to plant steps;
    /// none before the first plan or when it rounds to zero steps). Returns the time of the
    /// prediction and the predicted state, or `None` when the measured state is the answer (or
    /// the model refused the roll-out, whose error the MPC call will meet and report).
    fn predict_inner(&mut self, t: f64, x: &[f64], latency: f64) -> Option<(f64, &[f64])> {
        let steps = (latency / self.step - 1e-9).ceil();
        if !self.has_plan || steps.is_nan() || steps < 1.0 {
            return None;
        }
        let steps = steps.min(1e6) as usize;
        let nv = self.model.nv();
        self.x.copy_from_slice(x);
        for k in 0..steps {
            let now = t + k as f64 * self.step;
            let (q, v) = self.x.split_at_mut(nv);
            let (q_des, v_des, tau_ff) = self.follower.desired(now);
            pd_torque(
                &self.kp,
                &self.kd,
                q_des,
                v_des,
                tau_ff,
                q,
                v,
                &self.tau_max,
                &mut self.tau,
                &mut self.tau_pd,
            );
            let a = aba(&self.model, &mut self.data, q, v, &self.tau, &[]).ok()?;
            for i in 0..nv {
                v[i] += self.step * a[i];
                q[i] += self.step * v[i];
            }
        }
        if !self.x.iter().all(|v| v.is_finite()) {
            return None;
        }
        Some((t + steps as f64 * self.step, &self.x))
    }
}

impl StatePredictor for Predictor {
    fn set_plan(&mut self, t0: f64, xs: &[Vec<f64>], us: &[Vec<f64>]) {
        self.set_plan_inner(t0, xs, us);
    }

    fn predict(&mut self, t: f64, x: &[f64], latency: f64) -> Option<(f64, &[f64])> {
        self.predict_inner(t, x, latency)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tompc_problems::panda::{panda_model_from_str, PANDA_Q0, PANDA_URDF};
    use tompc_sim::{Plant, PlantConfig};

    /// The prediction is what our plant (no mismatch, semi-implicit Euler at the same step)
    /// does under the same PD law around the same plan: an independent integrator of the same
    /// equations, stepped here by hand.
    #[test]
    fn the_prediction_is_the_plant_under_the_pd_law_around_the_plan() {
        let model = Arc::new(panda_model_from_str(PANDA_URDF).unwrap());
        let (nv, horizon, knot_dt) = (model.nv(), 3, 0.05);
        let kp = vec![400.0; nv];
        let kd = vec![40.0; nv];
        let tau_max = vec![87.0; nv];
        let mut predictor = Predictor::new(PredictorSetup {
            model: model.clone(),
            horizon,
            knot_dt,
            pd_mode: PdMode::Interpolate,
            kp: kp.clone(),
            kd: kd.clone(),
            tau_max: tau_max.clone(),
            plant_dt: 1e-3,
        });
        // a plan that moves joint 2 and holds the gravity torque of the start
        let mut data = model.create_data();
        let g = tompc_multibody::generalized_gravity(&model, &mut data, &PANDA_Q0)
            .unwrap()
            .as_slice()
            .to_vec();
        let xs: Vec<Vec<f64>> = (0..=horizon)
            .map(|k| {
                let mut x: Vec<f64> = PANDA_Q0.iter().copied().chain([0.0; 7]).collect();
                x[1] += 0.02 * k as f64;
                x[nv + 1] = 0.4;
                x
            })
            .collect();
        let us = vec![g.clone(); horizon];
        let x0: Vec<f64> = PANDA_Q0.iter().copied().chain([0.0; 7]).collect();
        assert!(predictor.predict(0.3, &x0, 0.004).is_none(), "no plan yet");
        predictor.set_plan(0.3, &xs, &us);
        assert!(predictor.predict(0.3, &x0, 0.0).is_none(), "no latency");
        let (t, x) = predictor.predict(0.3, &x0, 0.0042).unwrap();
        assert!(
            (t - 0.305).abs() < 1e-12,
            "rounded up to whole plant steps: {t}"
        );
        let x = x.to_vec();

        let mut plant = Plant::new(&model, &PlantConfig::default(), &PANDA_Q0, &[0.0; 7]).unwrap();
        let mut follower = PlanFollower::new(nv, horizon, knot_dt, PdMode::Interpolate);
        follower.set_plan(0.3, &xs, &us);
        let (mut tau, mut tau_pd) = (vec![0.0; nv], vec![0.0; nv]);
        for k in 0..5 {
            let (q, v) = (plant.q().to_vec(), plant.v().to_vec());
            let (q_des, v_des, ff) = follower.desired(0.3 + k as f64 * 1e-3);
            pd_torque(
                &kp,
                &kd,
                q_des,
                v_des,
                ff,
                &q,
                &v,
                &tau_max,
                &mut tau,
                &mut tau_pd,
            );
            plant.step(&tau).unwrap();
        }
        let truth: Vec<f64> = plant.q().iter().chain(plant.v()).copied().collect();
        let moved = (truth[nv + 1] - x0[nv + 1]).abs();
        assert!(moved > 1e-3, "the PD moved joint 2: {moved}");
        for (i, (a, b)) in x.iter().zip(&truth).enumerate() {
            assert!((a - b).abs() < 1e-9, "entry {i}: predicted {a}, plant {b}");
        }
    }

    #[test]
    fn the_latency_estimate_starts_at_the_first_observation_and_smooths() {
        let l = LatencyEstimate::new(0.0);
        assert_eq!(l.expected(), 0.0);
        l.observe(0.004);
        assert_eq!(l.expected(), 0.004);
        l.observe(0.008);
        assert!((l.expected() - 0.005).abs() < 1e-15);
    }
}
