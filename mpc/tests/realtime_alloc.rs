//! A real-time tick allocates nothing while the worker solves: states go out and plans come in
//! through buffers made when the controller was built. Allocations are counted in the ticking
//! thread only (the worker's solves allocate little, and elsewhere).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use tompc_mpc::{Controller, ControllerSettings, MpcController};
use tompc_multibody::{forward_kinematics, frame_placement};
use tompc_problems::panda::{panda_model_from_str, TompcConfig, PANDA_Q0, PANDA_URDF};

struct ThreadCounting;

thread_local! {
    static COUNT_HERE: Cell<bool> = const { Cell::new(false) };
}
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for ThreadCounting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNT_HERE.with(|c| c.get()) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, size: usize) -> *mut u8 {
        if COUNT_HERE.with(|c| c.get()) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, size) }
    }
}

#[global_allocator]
static GLOBAL: ThreadCounting = ThreadCounting;

#[test]
fn realtime_ticks_do_not_allocate_while_plans_arrive() {
    let model = Arc::new(panda_model_from_str(PANDA_URDF).unwrap());
    let config = TompcConfig::default();
    let mut data = model.create_data();
    forward_kinematics(&model, &mut data, &PANDA_Q0).unwrap();
    let tool = model.require_frame(&config.task.tool_frame).unwrap();
    let mut goal = frame_placement(&model, &data, tool).unwrap();
    goal.t.y += 0.1;
    let x0: Vec<f64> = PANDA_Q0.iter().copied().chain([0.0; 7]).collect();
    let mpc = MpcController::new(model, &config, vec![], Box::new(goal), &x0).unwrap();
    let mut controller = Controller::new(mpc, ControllerSettings::realtime(0.0)).unwrap();
    let (q, v) = (PANDA_Q0.to_vec(), vec![0.01; 7]);
    controller.tick(0.0, &q, &v).unwrap();
    let (mut arrived, mut torque_sum) = (0, 0.0);
    ALLOCATIONS.store(0, Ordering::SeqCst);
    for k in 1..400 {
        COUNT_HERE.with(|c| c.set(true));
        let command = controller.tick(k as f64 * 1e-3, &q, &v).unwrap();
        arrived += usize::from(command.report.is_some());
        torque_sum += command.tau[1];
        COUNT_HERE.with(|c| c.set(false));
        std::thread::sleep(std::time::Duration::from_micros(250));
    }
    let allocations = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(torque_sum.is_finite());
    assert!(arrived >= 2, "plans arrived during the ticks: {arrived}");
    assert_eq!(allocations, 0, "{arrived} plans taken up over 399 ticks");
    controller.shutdown().unwrap();
}
