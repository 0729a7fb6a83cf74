//! The dense backend allocates nothing after `setup`: data updates and solves (cold, hot,
//! after P/A changes) run with a counting global allocator that must see no allocation on
//! this thread.

mod common;

use common::zstep_qp;
use tompc_core::qp::{QpBackend, QpStatus};
use tompc_qp_backends::DenseActiveSet;
use tompc_test_kit::thread_allocations_in;

tompc_test_kit::install_counting_allocator!();

#[test]
fn dense_update_and_solve_do_not_allocate() {
    let first = zstep_qp(1, 14, 8);
    let second = zstep_qp(2, 14, 8);
    let mut backend = DenseActiveSet::new();
    backend.setup(&first).expect("setup");
    let mut q = first.q.clone();
    let (during, solved) = thread_allocations_in(|| {
        let mut solved = 0;
        for k in 0..200 {
            q[k % 14] += 0.01;
            backend.update_q(q.as_ref()).expect("update q");
            if k % 50 == 0 {
                backend.cold_start();
            }
            if k % 20 == 10 {
                let data = if k % 40 == 10 { &second } else { &first };
                backend.update(data).expect("update all");
            }
            if backend.solve().expect("solve").status == QpStatus::Solved {
                solved += 1;
            }
        }
        solved
    });
    assert_eq!(solved, 200);
    assert_eq!(during, 0, "allocations during update/solve");
}
