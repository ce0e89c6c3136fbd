//! The table's index (`gfi_core::index::KdForest`) side by side with its peer, rstar's R*-tree
//! (the index gfi-core used before), in one run: building by one-at-a-time insertion, the exact
//! nearest neighbour in 12 dimensions (and our budgeted search), and the K = 5 nearest
//! neighbours in 1 dimension (the goodness update's query). 10^5 points uniform in [0, 0.5]^12
//! (the iteration bench's scaled random fill) and in [0, 2500] (results).
//! Run with `cargo bench -p gfi-core --bench index`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use gfi_core::index::{KdForest, NONE, SearchScratch};
use gfi_core::rng::{stream, uniform};
use rstar::{Point, RTree};

/// rstar needs its own point type for 12 dimensions and at least 2 dimensions.
#[derive(Debug, Clone, Copy, PartialEq)]
struct P<const D: usize>([f64; D]);
impl<const D: usize> Point for P<D> {
    type Scalar = f64;
    const DIMENSIONS: usize = D;
    fn generate(generator: impl FnMut(usize) -> f64) -> Self {
        P(std::array::from_fn(generator))
    }
    fn nth(&self, index: usize) -> f64 {
        self.0[index]
    }
    fn nth_mut(&mut self, index: usize) -> &mut f64 {
        &mut self.0[index]
    }
}

const SIZE: usize = 100_000;

fn points<const D: usize>(n: usize, hi: f64, name: &str) -> Vec<[f64; D]> {
    let mut rng = stream(5, name, 0);
    (0..n).map(|_| std::array::from_fn(|_| uniform(&mut rng, 0.0, hi))).collect()
}

fn forest<const D: usize>(pts: &[[f64; D]]) -> KdForest<D> {
    let mut f = KdForest::default();
    for (i, p) in pts.iter().enumerate() {
        f.insert(i as u32, *p, 0.0, 0.0);
    }
    f
}

fn rtree<const D: usize>(pts: &[[f64; D]]) -> RTree<P<D>> {
    let mut t = RTree::new();
    for p in pts {
        t.insert(P(*p));
    }
    t
}

fn build(c: &mut Criterion) {
    let pts = points::<12>(SIZE, 0.5, "bench-index-build");
    let mut g = c.benchmark_group("build_100k_12d");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(10));
    g.bench_function("kdforest", |b| b.iter(|| forest(black_box(&pts)).len()));
    g.bench_function("rstar", |b| b.iter(|| rtree(black_box(&pts)).size()));
    g.finish();
}

fn nearest_12d(c: &mut Criterion) {
    let pts = points::<12>(SIZE, 0.5, "bench-index-nearest");
    let queries = points::<12>(256, 0.5, "bench-index-queries");
    let f = forest(&pts);
    let t = rtree(&pts);
    let mut g = c.benchmark_group("nearest_12d_100k");
    for (name, budget) in [("kdforest_exact", None), ("kdforest_budget_32", Some(32))] {
        g.bench_with_input(BenchmarkId::from_parameter(name), &budget, |b, &budget| {
            let mut i = 0;
            let mut scratch = SearchScratch::default();
            b.iter(|| {
                i = (i + 1) % queries.len();
                f.nearest(&queries[i], (NONE, f64::INFINITY), budget, &mut scratch)
            })
        });
    }
    g.bench_function("rstar", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % queries.len();
            t.nearest_neighbor(&P(queries[i])).copied()
        })
    });
    g.finish();
}

fn knn_1d(c: &mut Criterion) {
    // rstar needs two dimensions: the second coordinate is 0 for every point and query.
    let pts = points::<1>(SIZE, 2500.0, "bench-index-knn");
    let queries = points::<1>(256, 2500.0, "bench-index-knn-queries");
    let f = forest(&pts);
    let padded: Vec<[f64; 2]> = pts.iter().map(|p| [p[0], 0.0]).collect();
    let t = rtree(&padded);
    let mut g = c.benchmark_group("k5_nearest_1d_100k");
    g.bench_function("kdforest", |b| {
        let mut out = Vec::with_capacity(5);
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % queries.len();
            f.k_nearest(&queries[i], 5, NONE, &mut out);
            out.len()
        })
    });
    g.bench_function("rstar", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % queries.len();
            t.nearest_neighbor_iter(&P([queries[i][0], 0.0])).take(5).count()
        })
    });
    g.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(30)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! { name = benches; config = config(); targets = build, nearest_12d, knn_1d }
criterion_main!(benches);
