//! Criterion benches: one GFI iteration on tables of 10², 10³, 10⁴, 10⁵ entries (1-d task with
//! 12-d actions and 2-d task with 18-d actions, a cheap linear plant), and a 100k-trial RFI run
//! with its performance evaluation. Run with `cargo bench -p gfi-core`.

mod common;

use std::hint::black_box;
use std::time::{Duration, Instant};

use common::Cheap;
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use gfi_core::rng::{stream, uniform};
use gfi_core::{
    ActionBounds, GfiConfig, Learner, LearnerConfig, Method, Penalty, Plant, Region, RfiConfig,
    query,
};

fn random_actions<const M: usize>(count: usize, rng: &mut gfi_core::rng::GfiRng) -> Vec<[f64; M]> {
    (0..count).map(|_| std::array::from_fn(|_| uniform(rng, 0.0, 3.0))).collect()
}

/// One GFI iteration on a table of (about) `size` entries. The learner is cloned every 32 timed
/// iterations, outside the timing, so the table grows by at most 33 during a measurement; the
/// clone reserves room for them (or its first push would copy the whole entry list) and runs
/// one untimed iteration first, so that the timed ones do not pay for the clone's cold caches.
fn sizes<const N: usize, const M: usize>(c: &mut Criterion, name: &str, region: Region) {
    let mut plant = Cheap::<N, M>;
    let cfg = LearnerConfig::new(Method::Gfi(GfiConfig::default()), region, 1);
    let mut l = Learner::<N, M>::new(cfg, plant.bounds()).unwrap();
    let mut rng = stream(99, "bench-fill", 0);
    let mut g = c.benchmark_group(name);
    let mut filled = 0;
    for size in [100, 1_000, 10_000, 100_000] {
        l.seed(&mut plant, &random_actions::<M>(size - filled, &mut rng)).unwrap();
        filled = size;
        g.bench_with_input(BenchmarkId::from_parameter(size), &size, |b, _| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                let mut done = 0;
                while done < iters {
                    let mut fresh = l.clone();
                    fresh.reserve(33);
                    let mut p = Cheap::<N, M>;
                    fresh.step(&mut p).unwrap();
                    let chunk = (iters - done).min(32);
                    let start = Instant::now();
                    for _ in 0..chunk {
                        black_box(fresh.step(&mut p).unwrap());
                    }
                    total += start.elapsed();
                    done += chunk;
                }
                total
            })
        });
    }
    g.finish();
}

fn gfi_iteration(c: &mut Criterion) {
    sizes::<1, 12>(c, "gfi_iteration_1d_m12", Region::new(vec![0.0], vec![2500.0]));
    sizes::<2, 18>(c, "gfi_iteration_2d_m18", Region::new(vec![0.0, 0.0], vec![2500.0, 1200.0]));
}

fn rfi_100k(c: &mut Criterion) {
    let region = Region::new(vec![0.0], vec![2500.0]);
    let grid = query::grid(&region, [101]).unwrap();
    let mut g = c.benchmark_group("rfi");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(20));
    g.bench_function("100k_trials_with_performance_1d_m12", |b| {
        b.iter(|| {
            let mut p = Cheap::<1, 12>;
            let cfg = LearnerConfig::new(
                Method::Rfi(RfiConfig { sampling: ActionBounds::uniform(12, 0.0, 3.0) }),
                region.clone(),
                black_box(5),
            );
            let mut l = Learner::<1, 12>::new(cfg, p.bounds()).unwrap();
            l.run(&mut p, 100_000).unwrap();
            query::performance(l.table(), &grid, &Penalty::default()).unwrap()
        })
    });
    g.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! { name = benches; config = config(); targets = gfi_iteration, rfi_100k }
criterion_main!(benches);
