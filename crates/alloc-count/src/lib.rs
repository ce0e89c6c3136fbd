//! A counting global allocator for allocation tests (dev-only; no library crate depends on it
//! outside `[dev-dependencies]`).
//!
//! Every allocation and reallocation made while [`Counting`] is the global allocator bumps two
//! counters: one for the whole process and one for the calling thread. Tests measure the
//! calling thread with [`count`], so several tests in one file may run in parallel without
//! disturbing each other's counts (the harness's own threads allocate on their own counters).
//! Deallocations are not counted: the invariant the tests check is "no new heap memory".
//!
//! ```ignore
//! #[global_allocator]
//! static GLOBAL: alloc_count::Counting = alloc_count::Counting;
//!
//! let (value, allocations) = alloc_count::count(|| work());
//! assert_eq!(allocations, 0);
//! ```
#![allow(unsafe_code)] // a GlobalAlloc impl is unsafe by definition; it only forwards to System.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

/// The counting allocator: forwards every call unchanged to [`System`].
#[derive(Debug, Clone, Copy, Default)]
pub struct Counting;

static TOTAL: AtomicU64 = AtomicU64::new(0);

thread_local! {
    // `const` initialisation: no lazy setup and no destructor, so touching it from inside the
    // allocator can neither allocate nor recurse.
    static THREAD: Cell<u64> = const { Cell::new(0) };
}

fn bump() {
    TOTAL.fetch_add(1, Ordering::Relaxed);
    // `try_with` fails only while the thread is being torn down; those allocations are not
    // part of any measurement.
    let _ = THREAD.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: every call forwards unchanged to the system allocator; the counters are plain
// atomics and a const-initialised thread-local cell, neither of which allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Allocations (and reallocations) made so far by the calling thread.
pub fn thread_allocations() -> u64 {
    THREAD.try_with(Cell::get).unwrap_or(0)
}

/// Allocations (and reallocations) made so far by the whole process.
pub fn total_allocations() -> u64 {
    TOTAL.load(Ordering::Relaxed)
}

/// Runs `f` and returns its value with the number of allocations the calling thread made
/// during it. Work that `f` hands to other threads is not counted; use
/// [`total_allocations`] around it instead (and keep such a test alone in its file).
pub fn count<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let before = thread_allocations();
    let r = f();
    (r, thread_allocations() - before)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[global_allocator]
    static GLOBAL: Counting = Counting;

    #[test]
    fn counts_the_allocations_of_the_calling_thread() {
        let ((), none) = count(|| {
            std::hint::black_box([0u8; 64]);
        });
        assert_eq!(none, 0);
        let (v, one) = count(|| std::hint::black_box(Vec::<u64>::with_capacity(8)));
        assert_eq!(one, 1);
        // Growing past the capacity reallocates: one more.
        let (_, grow) = count(move || {
            let mut v = v;
            v.extend(0..9u64);
            v
        });
        assert_eq!(grow, 1);
        let (_, boxed) = count(|| std::hint::black_box(Box::new([1u8; 3])));
        assert_eq!(boxed, 1);
        assert!(total_allocations() >= 3);
    }

    #[test]
    fn other_threads_do_not_count_here() {
        let ((), parent) = count(|| {
            let child = std::thread::spawn(|| {
                count(|| (0..1000).map(|i| std::hint::black_box(vec![i; 10]).len()).sum::<usize>())
            });
            let (sum, in_child) = child.join().unwrap();
            assert_eq!(sum, 10_000);
            // The child counted its own 1000 vectors on its own counter...
            assert!(in_child >= 1000, "child counted {in_child}");
        });
        // ...and none of them landed on this thread's (spawning costs a handful).
        assert!(parent < 100, "child allocations leaked into the parent: {parent}");
    }
}
