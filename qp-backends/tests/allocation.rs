//! The dense backend allocates nothing after `setup`: data updates and solves (cold, hot,
//! after P/A changes) run with a counting global allocator that must see no allocation on
//! this thread.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use common::zstep_qp;
use tompc_core::qp::{QpBackend, QpStatus};
use tompc_qp_backends::DenseActiveSet;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; only counts (a const-initialised thread local
// `Cell` never allocates).
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

#[test]
fn dense_update_and_solve_do_not_allocate() {
    // The counter works.
    let probe = allocations();
    let v = std::hint::black_box(vec![1u8; 16]);
    assert!(allocations() > probe && v.len() == 16);
    let first = zstep_qp(1, 14, 8);
    let second = zstep_qp(2, 14, 8);
    let mut backend = DenseActiveSet::new();
    backend.setup(&first).expect("setup");
    let mut q = first.q.clone();
    let before = allocations();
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
    let after = allocations();
    assert_eq!(solved, 200);
    assert_eq!(after - before, 0, "allocations during update/solve");
}
