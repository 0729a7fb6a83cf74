//! The counting allocator in both modes, installed by the kit's macro.

use std::hint::black_box;
use tompc_test_kit::{allocations_in, thread_allocations, thread_allocations_in};

tompc_test_kit::install_counting_allocator!();

/// A thread that allocates 100 times.
fn busy_thread() {
    std::thread::spawn(|| {
        for k in 0..100 {
            black_box(vec![k as u8; 8]);
        }
    })
    .join()
    .unwrap();
}

#[test]
fn both_modes_count_and_tell_threads_apart() {
    assert!(tompc_test_kit::alloc::is_installed());
    let (n, v) = thread_allocations_in(|| {
        let mut v = black_box(Vec::<u64>::with_capacity(1));
        v.extend([1, 2, 3, 4, 5]); // a realloc
        v
    });
    assert_eq!((n, v.len()), (2, 5));
    let before = thread_allocations();
    black_box(Box::new(1.0));
    assert_eq!(thread_allocations() - before, 1);
    assert_eq!(thread_allocations_in(|| black_box(3)), (0, 3));
    assert_eq!(allocations_in(|| black_box(7)), (0, 7));
    // another thread's allocations: seen by the global count, not by this thread's
    let (here, ()) = thread_allocations_in(busy_thread);
    let (everywhere, ()) = allocations_in(busy_thread);
    assert!(here < 100 && everywhere >= 100, "{here} {everywhere}");
}
