//! A global allocator that counts allocations (and reallocations), for tests that assert a hot
//! path allocates nothing.
//!
//! Install it once in a test binary (a file of `tests/`, or a bench), at the top level:
//!
//! ```ignore
//! tompc_test_kit::install_counting_allocator!();
//! ```
//!
//! which stands for
//!
//! ```ignore
//! #[global_allocator]
//! static COUNTING_ALLOCATOR: tompc_test_kit::CountingAllocator = tompc_test_kit::CountingAllocator;
//! ```
//!
//! Then count in one of two modes:
//! - **global**, [`allocations_in`]: the allocations of every thread while a closure runs, for
//!   a call that hands work to other threads (rayon, a worker). Other tests of the same binary
//!   running at that time are counted too: such a test keeps its binary to itself, or its
//!   neighbours free of allocations.
//! - **thread-local**, [`thread_allocations_in`] and [`thread_allocations`]: the allocations of
//!   the calling thread only, whatever other threads do (tests running in parallel, or the
//!   worker thread of a real-time controller whose ticking thread is under test).
//!
//! Both panic if the allocator is not installed (rather than count nothing and pass).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The counting allocator: forwards to the system allocator and counts each `alloc`,
/// `alloc_zeroed` and `realloc` (frees are not counted). See the [module](self) for its use.
pub struct CountingAllocator;

/// Whether the global count is on ([`allocations_in`] is running).
static COUNTING_ALL: AtomicBool = AtomicBool::new(false);
/// The global count, while `COUNTING_ALL` is set.
static ALL: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// This thread's allocations since it started. A `const` thread-local `Cell` has no
    /// destructor and never allocates, so the allocator may touch it at any time.
    static THREAD: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    if COUNTING_ALL.load(Ordering::Relaxed) {
        ALL.fetch_add(1, Ordering::Relaxed);
    }
    let _ = THREAD.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: every call is forwarded unchanged to the system allocator; counting touches only
// atomics and a const-initialised thread-local `Cell`, neither of which allocates.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: the caller's contract, forwarded.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: the caller's contract, forwarded.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract, forwarded.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: the caller's contract, forwarded.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Installs [`CountingAllocator`] as the `#[global_allocator]` of the test binary (once, at
/// the top level of the file).
#[macro_export]
macro_rules! install_counting_allocator {
    () => {
        #[global_allocator]
        static COUNTING_ALLOCATOR: $crate::alloc::CountingAllocator =
            $crate::alloc::CountingAllocator;
    };
}

/// True when [`CountingAllocator`] is this binary's global allocator (it sees a probe
/// allocation).
pub fn is_installed() -> bool {
    let before = thread_allocations();
    drop(std::hint::black_box(Box::new(0u64)));
    thread_allocations() > before
}

fn assert_installed() {
    assert!(
        is_installed(),
        "the counting allocator is not installed: add `tompc_test_kit::install_counting_allocator!();` to the test file"
    );
}

/// Global mode: the allocations of every thread while `f` runs, and its result. Not
/// reentrant, and one such count at a time in a binary (they share the counter).
pub fn allocations_in<R>(f: impl FnOnce() -> R) -> (usize, R) {
    assert_installed();
    ALL.store(0, Ordering::SeqCst);
    COUNTING_ALL.store(true, Ordering::SeqCst);
    let r = f();
    COUNTING_ALL.store(false, Ordering::SeqCst);
    (ALL.load(Ordering::SeqCst), r)
}

/// Thread-local mode: the allocations of the calling thread while `f` runs, and its result.
pub fn thread_allocations_in<R>(f: impl FnOnce() -> R) -> (usize, R) {
    assert_installed();
    let before = thread_allocations();
    let r = f();
    (thread_allocations() - before, r)
}

/// Thread-local mode: the calling thread's allocations since it started (a running count,
/// for a difference around a stretch of code; 0 if the allocator is not installed).
pub fn thread_allocations() -> usize {
    THREAD.with(|c| c.get())
}
