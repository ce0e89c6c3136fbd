//! Allocations per GFI iteration, counted with a counting global allocator. Queries (the
//! penalty search, the neighbour searches of the screen and of the goodness update) run on
//! fixed-size stacks and reused buffers and allocate nothing; what remains is the table's own
//! growth (the entry list and the index's levels doubling), a fraction of an allocation per
//! iteration. One test in this file, so no other test thread allocates while it counts.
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
    // Measured 2026-12-15: 0.20 and 0.20 (on 2026-12-14, before the leaf screens and split
    // records and with the index's vectors doubled while building, 0.20 and 0.26; 32.2 and
    // 46.8 with the rstar indices before that).
    assert!(small < 0.5, "allocations per iteration at 200 entries: {per_iteration:?}");
    assert!(large < 0.5, "allocations per iteration at 2000 entries: {per_iteration:?}");

    // After `reserve`, iterations allocate nothing at all.
    l.reserve(300);
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    l.run(&mut p, 300).unwrap();
    assert_eq!(ALLOCATIONS.load(Ordering::SeqCst) - before, 0, "300 reserved GFI iterations");

    // The best-entry search allocates nothing once its output buffer has its size.
    let mut out = Vec::with_capacity(32);
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for i in 0..1000 {
        let goal = [i as f64 * 2.5];
        gfi_core::query::best_entries(l.table(), &goal, &l.config().penalty, 32, &mut out);
        std::hint::black_box(&out);
    }
    assert_eq!(ALLOCATIONS.load(Ordering::SeqCst) - before, 0, "best_entries allocated");
    std::hint::black_box(per_iteration);
}
