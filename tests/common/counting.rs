//! A counting global allocator for the no-allocation tests: a test binary declares
//! `#[global_allocator] static GLOBAL: Counting = Counting;` and reads [`allocations`].
//!
//! Allocations are counted per thread: the test harness' own threads (its main thread waits
//! for the test's thread and may allocate meanwhile, now and then) do not count against the
//! code under test, which runs on the thread that reads [`allocations`].

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// The system allocator, counting allocations and reallocations of each thread.
pub struct Counting;

thread_local! {
    // Const-initialized and without a destructor: reading it never allocates, also while
    // the thread is being torn down.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

/// Allocations (and reallocations) so far on the calling thread.
pub fn allocations() -> usize {
    ALLOCATIONS.try_with(Cell::get).unwrap_or(0)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Fails unless an allocation on this thread is counted (the checks are not vacuous).
pub fn assert_counting() {
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 8]);
    assert!(
        allocations() > before,
        "the counting allocator is not installed"
    );
    drop(v);
}
