//! A global allocator that counts the allocations of the threads that ask for it, for
//! the no-allocation tests (`tests/urdf_alloc.rs`, `tests/generated_alloc.rs`): include
//! with `#[path = "common/counting_alloc.rs"] mod counting_alloc;`, one test per file.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Only threads that called [`count_this_thread`] count: the harness's own threads
    /// allocate when they like (e.g. to print that a test runs for over 60 s).
    static COUNTED: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if COUNTED.with(Cell::get) {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// From now on, this thread's allocations are counted.
pub fn count_this_thread() {
    COUNTED.with(|c| c.set(true));
}

/// Allocations counted so far.
pub fn allocations() -> usize {
    ALLOCS.load(Ordering::Relaxed)
}
