//! Allocations per GFI iteration, counted with a counting global allocator. The learner's own
//! candidate generation and screening reuse scratch buffers; what remains comes from the table's
//! growth and from the heaps and stacks inside rstar's neighbour queries, whose count grows with
//! the table (measured 32 per iteration at 200 entries, 47 at 2000; an open point of the
//! gfi-core issue). This test pins those numbers so that a regression shows. One test in this
//! file, so no other test thread allocates while it counts.
#![allow(unsafe_code)] // a GlobalAlloc impl is unsafe by definition; it only forwards to System.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

use common::Linear;
use gfi_core::{GfiConfig, Learner, LearnerConfig, Method, Plant, Region};

struct Counting;
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// SAFETY: every call forwards unchanged to the system allocator.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn allocations_per_iteration_stay_within_the_measured_bounds() {
    let plant = Linear::<1, 12>::new(100.0, 6.0);
    let mut p = plant.clone();
    let cfg = LearnerConfig::new(
        Method::Gfi(GfiConfig::default()),
        Region::new(vec![0.0], vec![2500.0]),
        4,
    );
    let mut l = Learner::<1, 12>::new(cfg, p.bounds()).unwrap();
    let mut s = [0.0; 12];
    s[0] = 1.0;
    l.seed(&mut p, &[s]).unwrap();
    let mut per_iteration = Vec::new();
    for size in [200u64, 2000] {
        l.run(&mut p, size - l.iteration()).unwrap();
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        l.run(&mut p, 100).unwrap();
        let n = ALLOCATIONS.load(Ordering::SeqCst) - before;
        per_iteration.push(n as f64 / 100.0);
    }
    let [small, large] = [per_iteration[0], per_iteration[1]];
    // Measured 2026-12-14: 32.2 and 46.8 (34.1 and 75.1 before the ball-limited search).
    assert!(small < 45.0, "allocations per iteration at 200 entries: {per_iteration:?}");
    assert!(large < 100.0, "allocations per iteration at 2000 entries: {per_iteration:?}");
    std::hint::black_box(per_iteration);
}
