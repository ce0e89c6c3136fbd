//! Criterion benches: one GFI iteration on tables of 10², 10³, 10⁴, 10⁵ entries (1-d task with
//! 12-d actions and 2-d task with 18-d actions, a cheap linear plant) for three configurations
//! side by side — `ours` (`GfiConfig::default()`, with the local-linear source), `paper`
//! (`GfiConfig::paper()`, which keeps goodness) and `before` (the paper's configuration with
//! rank-only combinations, the default before the local-linear source: the groups without a
//! prefix in earlier records) — and a 100k-trial RFI run with its performance evaluation. Run
//! with `cargo bench -p gfi-core --bench iteration`.

mod common;

use std::hint::black_box;
use std::time::{Duration, Instant};

use common::{Cheap, random_actions, region_1d, region_2d};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use gfi_core::rng::stream;
use gfi_core::{
    ActionBounds, CombinationWeighting, GfiConfig, Learner, LearnerConfig, Method, Penalty, Plant,
    Region, RfiConfig, query,
};

/// One GFI iteration on a table of (about) `size` entries, filled with random actions. Timed
/// steps run on a clone of the filled learner, made outside the timing, which first reserves
/// room for its steps (or its first push would copy the whole entry list) and takes up to 16
/// untimed steps (`size / 100`, at least one), so that the timed ones do not pay for the
/// clone's cold caches. A clone then serves a window of `size / 4` timed steps (at least 32,
/// at most 256), across calls of the routine, before the next clone replaces it. Every clone
/// replays the same steps, so the estimate is the mean over that fixed window: the same stage
/// of learning after the fill for every size from 10^3 on, long enough to average the index
/// merges (one per 64 insertions), and short enough that the table grows by at most about a
/// quarter (a third at 10^2). (One clone per call of the routine made criterion plan its samples from
/// the clone's cost, a few timed steps each at 10^5; a window proportional to the size timed a
/// later stage of learning on larger tables.)
fn sizes<const N: usize, const M: usize>(
    c: &mut Criterion,
    name: &str,
    gfi: GfiConfig,
    region: Region,
) {
    let mut plant = Cheap::<N, M>;
    let cfg = LearnerConfig::new(Method::Gfi(gfi), region, 1);
    let mut l = Learner::<N, M>::new(cfg, plant.bounds()).unwrap();
    let mut rng = stream(99, "bench-fill", 0);
    let mut g = c.benchmark_group(name);
    let mut filled = 0;
    for size in [100, 1_000, 10_000, 100_000] {
        l.seed(&mut plant, &random_actions::<M>(size - filled, &mut rng)).unwrap();
        filled = size;
        let warm = (size / 100).clamp(1, 16) as u64;
        let window = (size / 4).clamp(32, 256) as u64;
        // The clone in use and the timed steps it has taken.
        let mut current: Option<(Learner<N, M>, u64)> = None;
        g.bench_with_input(BenchmarkId::from_parameter(size), &size, |b, _| {
            b.iter_custom(|iters| {
                let mut p = Cheap::<N, M>;
                let mut total = Duration::ZERO;
                let mut done = 0;
                while done < iters {
                    if current.as_ref().is_none_or(|(_, taken)| *taken == window) {
                        let mut fresh = l.clone();
                        fresh.reserve((warm + window) as usize).expect("reserve");
                        fresh.run(&mut p, warm).unwrap();
                        current = Some((fresh, 0));
                    }
                    let (fresh, taken) = current.as_mut().unwrap();
                    let chunk = (iters - done).min(window - *taken);
                    let start = Instant::now();
                    for _ in 0..chunk {
                        black_box(fresh.step(&mut p).unwrap());
                    }
                    total += start.elapsed();
                    *taken += chunk;
                    done += chunk;
                }
                total
            })
        });
    }
    g.finish();
}

fn gfi_iteration(c: &mut Criterion) {
    let before = GfiConfig { weighting: CombinationWeighting::PenaltyRank, ..GfiConfig::paper() };
    for (tag, gfi) in
        [("ours", GfiConfig::default()), ("paper", GfiConfig::paper()), ("before", before)]
    {
        sizes::<1, 12>(c, &format!("{tag}_gfi_iteration_1d_m12"), gfi.clone(), region_1d());
        sizes::<2, 18>(c, &format!("{tag}_gfi_iteration_2d_m18"), gfi, region_2d());
    }
}

fn rfi_100k(c: &mut Criterion) {
    let region = region_1d();
    let grid = query::grid(&region, [101]).unwrap();
    let mut g = c.benchmark_group("rfi");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(20));
    g.bench_function("100k_trials_with_performance_1d_m12", |b| {
        b.iter(|| {
            let mut p = Cheap::<1, 12>;
            let cfg = LearnerConfig::new(
                Method::Rfi(RfiConfig { sampling: ActionBounds::uniform(12, 0.0, 3.0).unwrap() }),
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
