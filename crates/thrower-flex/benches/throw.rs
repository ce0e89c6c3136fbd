//! Criterion benches of the flexible thrower, with the named peer in the same run:
//!
//! - one full throw at N = 3, variant P, tolerance 1e-6 (the default) and 1e-8: a ramp, a
//!   whip, and random commands (a fixed set of 64, cycled);
//! - the ball-attached phase of a whip over the 2 s horizon with no events, by gfi-ode's
//!   `Dopri5` (on `[f64; 4]`, and on the crate's own `ChainState`) and by `ode_solvers`'
//!   `Dopri5` on its `SVector<f64, 4>`, through the same right-hand-side function on slices
//!   (solvers built inside the timed loop, as `ode_solvers` has no reuse);
//! - one right-hand-side evaluation at N = 3, 8 and 32 (clamp state given; and with the PUMA
//!   clamp evaluated);
//! - throws per second for a batch of 10 000 random commands, on one thread and with rayon on
//!   every core.
//!
//! Run with `cargo bench -p thrower-flex`. Diagnostics (step counts, how many random commands
//! land) go to stderr.
#![allow(clippy::print_stderr)]

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gfi_ode::{Dopri5, Dopri5Options};
use ode_solvers::{SVector, System};
use rayon::prelude::*;
use thrower_flex::{
    ACTION_DIM, BaseMotion, Chain, ChainSpec, ChainState, CupFace, FlexConfig, FlexThrower,
    PumaBase, StickParams, Variant,
};

fn limits() -> [f64; 2] {
    FlexConfig::default().velocity_limits
}

fn ramp() -> [f64; ACTION_DIM] {
    let v = limits();
    std::array::from_fn(|i| v[i / 6] * ((i % 6) + 1) as f64 / 6.0)
}

fn whip() -> [f64; ACTION_DIM] {
    let v = limits();
    let shape = [0.9, 0.9, -0.6, -0.6, 1.0, 1.0];
    std::array::from_fn(|i| shape[i % 6] * v[i / 6])
}

/// Random commands in the notes' forward-biased box [−0.25·v_max, v_max] that land (the
/// default reject policy refuses some; those are skipped so every timed throw is a whole one).
fn random_commands(t: &mut FlexThrower<3>, n: usize) -> Vec<[f64; ACTION_DIM]> {
    let v = limits();
    let mut rng = gfi_core::rng::stream(42, "thrower-flex bench", 0);
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let a: [f64; ACTION_DIM] =
            std::array::from_fn(|i| gfi_core::rng::uniform(&mut rng, -0.25 * v[i / 6], v[i / 6]));
        if t.throw(&a).is_ok() {
            out.push(a);
        }
    }
    out
}

fn bench_throws(c: &mut Criterion) {
    for (name, tol) in [("throw_n3_p_1e-6", 1e-6), ("throw_n3_p_1e-8", 1e-8)] {
        let mut t =
            FlexThrower::<3>::new(FlexConfig { tolerance: tol, ..FlexConfig::default() }).unwrap();
        let random = random_commands(&mut t, 64);
        let mut g = c.benchmark_group(name);
        for (label, a) in [("ramp", ramp()), ("whip", whip())] {
            g.bench_function(label, |b| b.iter(|| t.throw(black_box(&a)).unwrap()));
        }
        let mut k = 0;
        g.bench_function("random", |b| {
            b.iter(|| {
                k = (k + 1) % random.len();
                t.throw(black_box(&random[k])).unwrap()
            })
        });
        g.finish();
    }
}

/// The attached-phase right-hand side on slices of the 4 free states of N = 3, variant P
/// (θ₂, θ₃, θ̇₂, θ̇₃), in the time s = t − t₀ from the start of the motion (`ode_solvers`' dense
/// output compares |x|, so its times must not be negative).
struct Attached<'a> {
    chain: &'a Chain<3>,
    base: &'a PumaBase,
    first: usize,
    t0: f64,
}

impl Attached<'_> {
    #[inline(always)]
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        let mut s = ChainState::<3>::new(self.first, &[0.0; 3], &[0.0; 3]);
        s.set_theta(1, y[0]);
        s.set_theta(2, y[1]);
        s.set_omega(1, y[2]);
        s.set_omega(2, y[3]);
        let mut ds = s;
        self.chain.rhs(&self.base.state(t + self.t0), &s, &mut ds, true);
        dy[0] = ds.theta(1);
        dy[1] = ds.theta(2);
        dy[2] = ds.omega(1);
        dy[3] = ds.omega(2);
    }
}

impl System<f64, SVector<f64, 4>> for Attached<'_> {
    fn system(&self, x: f64, y: &SVector<f64, 4>, dy: &mut SVector<f64, 4>) {
        self.rhs(x, y.as_slice(), dy.as_mut_slice());
    }
}

fn bench_attached_phase(c: &mut Criterion) {
    let mut t = FlexThrower::<3>::new(FlexConfig::default()).unwrap();
    t.throw(&whip()).unwrap();
    let chain = t.chain().clone();
    let base = t.base().clone();
    let (t0, _) = base.span();
    let sys = Attached { chain: &chain, base: &base, first: chain.first(), t0 };
    let y0s = t.initial_state();
    let y0a = [y0s.theta(1), y0s.theta(2), 0.0, 0.0];
    let y0 = SVector::<f64, 4>::from_column_slice(&y0a);
    let (s0, s1) = (0.0, 2.0);
    let tol = 1e-6;
    {
        // Once, outside the timing: the step counts of both, and their solutions at the 20 ms
        // output times (ode_solvers' value at the end of a single output interval is not
        // usable, so both are compared on the paper's output grid).
        let times: Vec<f64> = (1..=100).map(|k| 0.02 * f64::from(k)).collect();
        let mut ours_out = Vec::new();
        let mut y = y0a;
        let mut s = Dopri5::new(Dopri5Options::with_tolerance(tol), &y).unwrap();
        let mut f = |x: f64, y: &[f64; 4], dy: &mut [f64; 4]| sys.rhs(x, y, dy);
        let mut obs =
            gfi_ode::OutputAt::new(&times, true, &y, |_t, y: &[f64; 4]| ours_out.push(*y)).unwrap();
        let ours = s.solve(&mut f, s0, &mut y, s1, &mut obs).unwrap().stats;
        let mut o = ode_solvers::Dopri5::new(
            Attached { chain: &chain, base: &base, first: chain.first(), t0 },
            s0,
            s1,
            0.02,
            y0,
            tol,
            tol,
        );
        let theirs = o.integrate().unwrap();
        let diff = o
            .y_out()
            .iter()
            .skip(1)
            .zip(&ours_out)
            .map(|(a, b)| (0..4).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max))
            .fold(0.0, f64::max);
        eprintln!(
            "attached phase: gfi-ode {} RHS calls, {} accepted, {} rejected; ode_solvers {} RHS calls, {} accepted, {} rejected; largest difference at the 20 ms outputs {diff:e}",
            ours.rhs_evals,
            ours.naccpt,
            ours.nrejct,
            theirs.num_eval,
            theirs.accepted_steps,
            theirs.rejected_steps,
        );
    }
    let mut g = c.benchmark_group("attached_phase_whip_2s_1e-6");
    g.bench_function("gfi_ode_array", |b| {
        b.iter(|| {
            let mut y = black_box(y0a);
            let mut s = Dopri5::new(Dopri5Options::with_tolerance(tol), &y).unwrap();
            let mut f = |x: f64, y: &[f64; 4], dy: &mut [f64; 4]| sys.rhs(x, y, dy);
            s.integrate(&mut f, s0, &mut y, s1).unwrap();
            y
        })
    });
    g.bench_function("gfi_ode_chain_state", |b| {
        b.iter(|| {
            let mut y = black_box(y0s);
            let mut s = Dopri5::new(Dopri5Options::with_tolerance(tol), &y).unwrap();
            let mut f = |x: f64, y: &ChainState<3>, dy: &mut ChainState<3>| {
                chain.rhs(&base.state(x + t0), y, dy, true);
            };
            s.integrate(&mut f, s0, &mut y, s1).unwrap();
            y
        })
    });
    g.bench_function("ode_solvers_svector", |b| {
        b.iter(|| {
            let mut s = ode_solvers::Dopri5::new(
                Attached { chain: &chain, base: &base, first: chain.first(), t0 },
                s0,
                s1,
                s1 - s0,
                black_box(y0),
                tol,
                tol,
            );
            s.integrate().unwrap();
            s
        })
    });
    g.finish();
}

fn rhs_case<const N: usize>(c: &mut Criterion, variant: Variant) {
    let config = FlexConfig {
        stick: StickParams { segments: N, variant, ..StickParams::default() },
        ..FlexConfig::default()
    };
    let spec = ChainSpec::new(config.stick, config.ball_mass, config.gravity).unwrap();
    let chain = Chain::<N>::new(&spec, CupFace::Forward).unwrap();
    let mut t = FlexThrower::<N>::new(config).unwrap();
    t.throw(&whip()).ok();
    let base = t.base().clone();
    let mut theta = t.sag().theta;
    let mut omega = [0.0; N];
    for j in 0..N {
        theta[j] += 0.05 * j as f64;
        omega[j] = 0.3 * j as f64;
    }
    let y = ChainState::<N>::new(spec.first(), &theta, &omega);
    let b0 = base.state(0.5);
    let mut g = c.benchmark_group(format!("rhs_n{N}_{variant:?}"));
    g.bench_function("chain", |b| {
        let mut dy = y;
        b.iter(|| chain.rhs(black_box(&b0), black_box(&y), &mut dy, true))
    });
    g.bench_function("chain_and_puma_clamp", |b| {
        let mut dy = y;
        let mut k = 0u32;
        b.iter(|| {
            k = (k + 1) % 1000;
            let tt = 0.1 + 0.001 * f64::from(k);
            chain.rhs(&base.state(black_box(tt)), black_box(&y), &mut dy, true)
        })
    });
    g.finish();
}

fn bench_rhs(c: &mut Criterion) {
    rhs_case::<3>(c, Variant::P);
    rhs_case::<3>(c, Variant::C2k);
    rhs_case::<8>(c, Variant::P);
    rhs_case::<32>(c, Variant::P);
}

fn bench_batch(c: &mut Criterion) {
    let mut t = FlexThrower::<3>::new(FlexConfig::default()).unwrap();
    let v = limits();
    let mut rng = gfi_core::rng::stream(7, "thrower-flex batch", 0);
    let cmds: Vec<[f64; ACTION_DIM]> = (0..10_000)
        .map(|_| {
            std::array::from_fn(|i| gfi_core::rng::uniform(&mut rng, -0.25 * v[i / 6], v[i / 6]))
        })
        .collect();
    let landed = cmds.iter().filter(|a| t.throw(a).is_ok()).count();
    eprintln!("batch: {landed} of {} random commands land", cmds.len());
    let mut g = c.benchmark_group("batch_10000_random");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(20))
        .warm_up_time(Duration::from_secs(2));
    g.throughput(Throughput::Elements(cmds.len() as u64));
    g.bench_function("one_thread", |b| {
        b.iter(|| cmds.iter().map(|a| t.throw(a).map(|r| r.landing_mm).ok()).collect::<Vec<_>>())
    });
    let proto = FlexThrower::<3>::new(FlexConfig::default()).unwrap();
    g.bench_function(format!("rayon_{}_threads", rayon::current_num_threads()), |b| {
        b.iter(|| {
            cmds.par_iter()
                .map_init(|| proto.clone(), |t, a| t.throw(a).map(|r| r.landing_mm).ok())
                .collect::<Vec<_>>()
        })
    });
    g.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(50)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
}

criterion_group! { name = benches; config = config(); targets = bench_throws, bench_attached_phase, bench_rhs, bench_batch }
criterion_main!(benches);
