//! Criterion benches: one schedule evaluation (all joints, closed form) per interpolation, the
//! PUMA forward kinematics, the tool state with velocity and acceleration, and the planar
//! two-link hand. Run with `cargo bench -p puma-rccl`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use puma_rccl::{Interpolation, PlanarArm, VelocitySchedule, puma760};

fn bench(c: &mut Criterion) {
    let v = [1.0, -0.5, 2.0, 2.5, -1.0, 1.5, 0.3, 0.8, -1.2, 2.0, 1.0, -0.4];
    let mut g = c.benchmark_group("schedule_eval_2_joints");
    for (name, interp) in [
        ("piecewise_constant", Interpolation::PiecewiseConstant),
        ("cubic", Interpolation::Cubic { tau: 0.05 }),
        ("quintic", Interpolation::Quintic { tau: 0.05 }),
    ] {
        let s = VelocitySchedule::paper_default(&[0.5, -0.2], &v, interp).unwrap();
        let (mut q, mut qd, mut qdd) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        let mut t = 0.0;
        g.bench_function(name, |b| {
            b.iter(|| {
                t = if t > 1.25 { -0.05 } else { t + 0.0123 };
                s.state_into(black_box(t), &mut q, &mut qd, &mut qdd).unwrap();
                black_box((q, qd, qdd))
            })
        });
    }
    g.finish();

    let arm = puma760();
    let q = [0.1, 0.35, -1.2, 0.0, 0.9, 0.0];
    let qd = [0.0, 0.5, 1.0, 0.0, -0.7, 0.0];
    let qdd = [0.0, 3.0, -2.0, 0.0, 4.0, 0.0];
    let mut g = c.benchmark_group("puma760");
    g.bench_function("frames", |b| b.iter(|| arm.frames(black_box(&q)).unwrap()));
    g.bench_function("tool_state", |b| {
        b.iter(|| arm.tool_state(black_box(&q), black_box(&qd), black_box(&qdd)).unwrap())
    });
    g.bench_function("planar_tool_state", |b| {
        b.iter(|| {
            arm.planar_tool_state(0.0, black_box(&q), black_box(&qd), black_box(&qdd)).unwrap()
        })
    });
    g.finish();

    let planar = PlanarArm { shoulder_height: 1.5, upper_arm: 0.65, forearm: 0.8 };
    c.bench_function("planar_arm_hand", |b| {
        b.iter(|| planar.hand(black_box([0.2, 2.3, 0.1]), black_box([1.0, 2.0, -1.0]), [0.0; 3]))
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
