//! Allocations per GFI iteration, counted with a counting global allocator. Queries (the
//! penalty search, the neighbour searches of the screen and of the goodness update) run on
//! fixed-size stacks and reused buffers and allocate nothing; what remains is the table's own
//! growth (the entry list and the index's levels doubling), a fraction of an allocation per
//! iteration. Counts are per thread (the shared `alloc-count` crate), so other tests cannot disturb them.

mod common;

use common::Linear;
use gfi_core::{GfiConfig, Learner, LearnerConfig, Method, Plant, Region};

#[global_allocator]
static GLOBAL: alloc_count::Counting = alloc_count::Counting;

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
        let before = alloc_count::thread_allocations();
        l.run(&mut p, 100).unwrap();
        let n = alloc_count::thread_allocations() - before;
        per_iteration.push(n as f64 / 100.0);
    }
    let [small, large] = [per_iteration[0], per_iteration[1]];
    // Measured 2026-12-15: 0.20 and 0.20 (on 2026-12-14, before the leaf screens and split
    // records and with the index's vectors doubled while building, 0.20 and 0.26; 32.2 and
    // 46.8 with the rstar indices before that).
    assert!(small < 0.5, "allocations per iteration at 200 entries: {per_iteration:?}");
    assert!(large < 0.5, "allocations per iteration at 2000 entries: {per_iteration:?}");

    // After `reserve`, iterations allocate nothing at all.
    l.reserve(300).unwrap();
    let before = alloc_count::thread_allocations();
    l.run(&mut p, 300).unwrap();
    assert_eq!(alloc_count::thread_allocations() - before, 0, "300 reserved GFI iterations");

    // The best-entry search allocates nothing once its output buffer has its size.
    let mut out = Vec::with_capacity(32);
    let before = alloc_count::thread_allocations();
    for i in 0..1000 {
        let goal = [i as f64 * 2.5];
        gfi_core::query::best_entries(l.table(), &goal, &l.config().penalty, 32, &mut out);
        std::hint::black_box(&out);
    }
    assert_eq!(alloc_count::thread_allocations() - before, 0, "best_entries allocated");
    std::hint::black_box(per_iteration);
}
