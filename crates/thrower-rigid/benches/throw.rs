//! Criterion benches: one throw (landing point and effort) and one throw with its gradient, 1-d
//! and 2-d. Run with `cargo bench -p thrower-rigid`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use thrower_rigid::{RigidConfig, Thrower1d, Thrower2d};

fn bench(c: &mut Criterion) {
    let t1 = Thrower1d::new(RigidConfig::default()).unwrap();
    let t2 = Thrower2d::new(RigidConfig::default()).unwrap();
    let a1 = [-0.2, -0.5, -0.9, -1.2, -1.6, -2.0, 0.1, 0.3, 0.2, -0.4, -0.8, -1.0];
    let mut a2 = [0.0; 18];
    a2[..6].copy_from_slice(&[0.1, 0.2, 0.3, 0.3, 0.2, 0.1]);
    a2[6..].copy_from_slice(&a1);
    c.bench_function("throw_1d", |b| b.iter(|| t1.throw(black_box(&a1)).unwrap()));
    c.bench_function("throw_1d_with_gradient", |b| {
        b.iter(|| t1.throw_with_gradient(black_box(&a1)).unwrap())
    });
    c.bench_function("throw_2d", |b| b.iter(|| t2.throw(black_box(&a2)).unwrap()));
    c.bench_function("throw_2d_with_gradient", |b| {
        b.iter(|| t2.throw_with_gradient(black_box(&a2)).unwrap())
    });
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(50)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! { name = benches; config = config(); targets = bench }
criterion_main!(benches);
