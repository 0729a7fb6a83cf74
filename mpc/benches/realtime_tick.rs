//! Tick latency of the real-time controller on wall-clock time: our simulated Panda stepped at
//! 1 kHz of real time, the controller's `tick` timed at every step while its worker thread
//! solves Scenario 1's ToMPC problem (ADMM T = 30) as fast as it can, with the other core kept
//! busy by a spinning thread. Reports the tick's latency percentiles, the allocations made in
//! the ticking thread (a thread-local counting allocator), the MPC rate reached, the plans'
//! age and the plant's own overruns. The reach goal switches sides every 2 s so the worker
//! always has work.
//!
//! Run: `cargo bench -p tompc-mpc --bench realtime_tick` (60 s; `TICK_SECONDS=10` for less,
//! `TICK_RT_PRIORITY=0` to tick under the ordinary policy, `TICK_BUSY=0` without the load).

mod common;

use common::{scenario_one, Scene};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tompc_mpc::{ControllerSettings, FnReference, Mpc, PlantController};
use tompc_problems::panda::{TompcConfig, PANDA_Q0};
use tompc_sim::{Plant, PlantConfig};
use tompc_test_kit::thread_allocations;

tompc_test_kit::install_counting_allocator!();

fn env(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let k = ((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[k - 1]
}

/// Sleeps until `at`: coarse sleep to 200 µs before, then a spin.
fn wait_until(at: Instant) {
    let now = Instant::now();
    if at > now + Duration::from_micros(200) {
        std::thread::sleep(at - now - Duration::from_micros(200));
    }
    while Instant::now() < at {
        std::hint::spin_loop();
    }
}

fn main() {
    let seconds = env("TICK_SECONDS", 60.0);
    let priority = env("TICK_RT_PRIORITY", 80.0) as i32;
    let busy = env("TICK_BUSY", 1.0) != 0.0;
    let Scene {
        model,
        goal,
        ball,
        x0,
    } = scenario_one();
    let mut config = TompcConfig::default();
    config.task.horizon = 30;
    config.task.avoidance.margin = 0.002;
    let (mut left, right) = (goal, goal);
    left.t.y -= 0.3;
    let reference = FnReference {
        pose: move |t: f64| {
            if (t / 2.0) as u64 % 2 == 0 {
                right
            } else {
                left
            }
        },
        force: |_t: f64| [0.0; 3],
    };
    let mpc = Mpc::tompc(model.clone(), &config, vec![ball], Box::new(reference), &x0)
        .expect("controller");
    let mut controller =
        PlantController::new(mpc, ControllerSettings::realtime(0.0)).expect("real-time controller");
    let mut plant =
        Plant::new(&model, &PlantConfig::default(), &PANDA_Q0, &[0.0; 7]).expect("plant");

    let stop = Arc::new(AtomicBool::new(false));
    let spinner = busy.then(|| {
        let stop = stop.clone();
        std::thread::spawn(move || {
            let mut x = 0u64;
            while !stop.load(Ordering::Relaxed) {
                x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
            }
        })
    });
    let policy = match tompc_mpc::realtime::set_realtime_priority(priority) {
        Ok(()) if priority > 0 => format!("SCHED_FIFO {priority}"),
        Ok(()) => "ordinary".into(),
        Err(e) if priority > 0 => format!("ordinary ({e})"),
        Err(_) => "ordinary".into(),
    };

    let nv = model.nv();
    let (mut q, mut v, mut tau) = (vec![0.0; nv], vec![0.0; nv], vec![0.0; nv]);
    let steps = (seconds * 1000.0).round() as usize;
    let mut latencies = Vec::with_capacity(steps);
    let (mut overruns, mut reports, mut max_age) = (0usize, 0usize, 0.0f64);
    // the first tick waits for the cold plan: not timed
    let first = controller
        .tick_qv(0.0, &PANDA_Q0, &[0.0; 7])
        .expect("first tick");
    tau.copy_from_slice(&first.u);
    plant.step(&tau).expect("plant step");
    assert!(tompc_test_kit::alloc::is_installed());
    let start = Instant::now();
    let mut allocations = 0;
    for k in 1..steps {
        let due = start + Duration::from_micros(k as u64 * 1000);
        if Instant::now() > due + Duration::from_micros(100) {
            overruns += 1;
        }
        wait_until(due);
        let x = plant.measured_state();
        q.copy_from_slice(&x[..nv]);
        v.copy_from_slice(&x[nv..]);
        let t = plant.time();
        let allocated_before = thread_allocations();
        let before = Instant::now();
        let command = controller.tick_qv(t, &q, &v).expect("tick");
        let elapsed = before.elapsed();
        tau.copy_from_slice(&command.u);
        reports += usize::from(command.report.is_some());
        max_age = max_age.max(command.plan_age_s.unwrap_or(0.0));
        allocations += thread_allocations() - allocated_before;
        latencies.push(elapsed.as_secs_f64());
        plant.step(&tau).expect("plant step");
    }
    controller.shutdown().expect("worker joined");
    stop.store(true, Ordering::Relaxed);
    if let Some(s) = spinner {
        let _ = s.join();
    }
    let stats = controller.stats();
    latencies.sort_by(f64::total_cmp);
    let us = |p: f64| percentile(&latencies, p) * 1e6;
    println!(
        "realtime_tick: {seconds} s at 1 kHz, tick thread {policy}, other core {}",
        if busy {
            "busy (spinning thread)"
        } else {
            "idle"
        }
    );
    println!(
        "  tick latency: p50 {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs, max {:.1} µs over {} ticks",
        us(0.5),
        us(0.99),
        us(0.999),
        latencies.last().copied().unwrap_or(0.0) * 1e6,
        latencies.len()
    );
    println!(
        "  allocations in the ticking thread: {allocations} ({:.4} per tick)",
        allocations as f64 / latencies.len().max(1) as f64
    );
    println!(
        "  MPC: {} calls ({} reports taken), {:.0} Hz, warm solve mean {:.2} ms / max {:.2} ms, \
         plan age mean {:.2} ms / max {:.2} ms, refused {}, deadline {}",
        stats.mpc_calls,
        reports,
        stats.mpc_rate_hz,
        stats.avg_solve_time_s * 1e3,
        stats.max_solve_time_s * 1e3,
        stats.plan_age_mean_s * 1e3,
        max_age * 1e3,
        stats.refused_calls,
        stats.deadline_calls
    );
    println!("  plant steps started over 100 µs late: {overruns}");
}
