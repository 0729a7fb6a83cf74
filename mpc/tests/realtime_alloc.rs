//! A real-time tick allocates nothing while the worker solves: states go out and plans come in
//! through buffers made when the controller was built. Allocations are counted in the ticking
//! thread only (the worker's solves allocate little, and elsewhere).

mod common;
use common::*;
use tompc_mpc::{ControllerSettings, Mpc, PlantController};
use tompc_problems::panda::{TompcConfig, PANDA_Q0};
use tompc_test_kit::thread_allocations_in;

tompc_test_kit::install_counting_allocator!();

#[test]
fn realtime_ticks_do_not_allocate_while_plans_arrive() {
    let model = panda();
    let mut goal = tool_start(&model);
    goal.t.y += 0.1;
    let config = TompcConfig::default();
    let mpc = Mpc::tompc(model, &config, vec![], Box::new(goal), &x0()).unwrap();
    let mut controller = PlantController::new(mpc, ControllerSettings::realtime(0.0)).unwrap();
    let (q, v) = (PANDA_Q0.to_vec(), vec![0.01; 7]);
    controller.tick_qv(0.0, &q, &v).unwrap();
    let (mut arrived, mut torque_sum, mut allocations) = (0, 0.0, 0);
    for k in 1..400 {
        let (n, command) = thread_allocations_in(|| controller.tick_qv(k as f64 * 1e-3, &q, &v));
        let command = command.unwrap();
        allocations += n;
        arrived += usize::from(command.report.is_some());
        torque_sum += command.u[1];
        std::thread::sleep(std::time::Duration::from_micros(250));
    }
    assert!(torque_sum.is_finite());
    assert!(arrived >= 2, "plans arrived during the ticks: {arrived}");
    assert_eq!(allocations, 0, "{arrived} plans taken up over 399 ticks");
    controller.shutdown().unwrap();
}
