//! Criterion benches: `Radau5` against `Dopri5` on stiff problems at rtol = atol = 1e-6:
//! Van der Pol ε = 1e-3 on [0, 2] (fixed-size `[f64; 2]`, analytic Jacobian) and a driven
//! spring–damper chain with stiff springs (k = 1e6, c = 1e3) of 12 masses (`[f64; 24]`) and of
//! 64 masses (`Vec<f64>`, n = 128) on [0, 10]. Radau5 gets the analytic Jacobian, with and
//! without Hairer's second-order structure (q' = v: linear systems of m instead of 2m unknowns);
//! Dopri5 runs with its stiffness test off. Each solver is built inside the timed loop.
//!
//! Run with `cargo bench -p gfi-ode --bench radau5`. The counts of every solve are printed once.
#![allow(clippy::print_stderr)]

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use gfi_ode::{
    Dopri5, Dopri5Options, JacobianMut, Radau5, Radau5Options, SecondOrder, State, StiffnessMode,
    WithJacobian,
};

const TOL: f64 = 1e-6;
const EPS: f64 = 1e-3;
const K: f64 = 1.0e6;
const C: f64 = 1.0e3;
const T_CHAIN: f64 = 10.0;

#[inline(always)]
fn vdp(y: &[f64], f: &mut [f64]) {
    f[0] = y[1];
    f[1] = ((1.0 - y[0] * y[0]) * y[1] - y[0]) / EPS;
}

fn vdp_jac(y: &[f64], j: &mut JacobianMut<'_>) {
    j.set(0, 1, 1.0);
    j.set(1, 0, (-2.0 * y[0] * y[1] - 1.0) / EPS);
    j.set(1, 1, (1.0 - y[0] * y[0]) / EPS);
}

/// m masses between a driven end q_0 = sin t and a fixed end q_{m+1} = 0; state (q, v).
#[inline(always)]
fn chain(t: f64, y: &[f64], f: &mut [f64]) {
    let m = y.len() / 2;
    let (q, v) = y.split_at(m);
    let (dq, dv) = f.split_at_mut(m);
    dq.copy_from_slice(v);
    let (q0, v0) = (t.sin(), t.cos());
    for i in 0..m {
        let (ql, vl) = if i == 0 { (q0, v0) } else { (q[i - 1], v[i - 1]) };
        let (qr, vr) = if i + 1 == m { (0.0, 0.0) } else { (q[i + 1], v[i + 1]) };
        dv[i] = K * (ql - 2.0 * q[i] + qr) + C * (vl - 2.0 * v[i] + vr);
    }
}

fn chain_jac(m: usize, j: &mut JacobianMut<'_>) {
    for i in 0..m {
        j.set(i, m + i, 1.0);
        j.set(m + i, i, -2.0 * K);
        j.set(m + i, m + i, -2.0 * C);
        if i > 0 {
            j.set(m + i, i - 1, K);
            j.set(m + i, m + i - 1, C);
        }
        if i + 1 < m {
            j.set(m + i, i + 1, K);
            j.set(m + i, m + i + 1, C);
        }
    }
}

fn radau_vdp() -> ([f64; 2], gfi_ode::Radau5Stats) {
    let mut s = Radau5::new(Radau5Options::with_tolerance(TOL), &[0.0; 2]).unwrap();
    let mut y = black_box([2.0, 0.0]);
    let mut sys = WithJacobian(
        |_t: f64, y: &[f64; 2], f: &mut [f64; 2]| vdp(y, f),
        |_t: f64, y: &[f64; 2], j: &mut JacobianMut<'_>| vdp_jac(y, j),
    );
    let out = s.integrate(&mut sys, 0.0, &mut y, 2.0).unwrap();
    (y, out.stats)
}

fn dopri_opts() -> Dopri5Options {
    Dopri5Options {
        stiffness: StiffnessMode::Off,
        max_steps: 10_000_000,
        ..Dopri5Options::with_tolerance(TOL)
    }
}

fn dopri_vdp() -> ([f64; 2], gfi_ode::Stats) {
    let mut s = Dopri5::new(dopri_opts(), &[0.0; 2]).unwrap();
    let mut y = black_box([2.0, 0.0]);
    let out = s.integrate(&mut |_t, y: &[f64; 2], f: &mut [f64; 2]| vdp(y, f), 0.0, &mut y, 2.0);
    (y, out.unwrap().stats)
}

/// `structured`: Hairer's second-order structure q' = v (M1 = M2 = m), linear systems of m.
fn radau_chain<S: gfi_ode::MatrixState>(tpl: &S, structured: bool) -> (S, gfi_ode::Radau5Stats) {
    let m = tpl.dim() / 2;
    let opts = Radau5Options {
        second_order: structured.then_some(SecondOrder { m1: m, m2: m }),
        ..Radau5Options::with_tolerance(TOL)
    };
    let mut s = Radau5::new(opts, tpl).unwrap();
    let mut y = black_box(tpl.clone());
    y.as_mut_slice().fill(0.0);
    let mut sys = WithJacobian(
        |t: f64, y: &S, f: &mut S| chain(t, y.as_slice(), f.as_mut_slice()),
        |_t: f64, _y: &S, j: &mut JacobianMut<'_>| chain_jac(m, j),
    );
    let out = s.integrate(&mut sys, 0.0, &mut y, T_CHAIN).unwrap();
    (y, out.stats)
}

fn dopri_chain<S: State>(tpl: &S) -> (S, gfi_ode::Stats) {
    let mut s = Dopri5::new(dopri_opts(), tpl).unwrap();
    let mut y = black_box(tpl.clone());
    y.as_mut_slice().fill(0.0);
    let mut f = |t: f64, y: &S, f: &mut S| chain(t, y.as_slice(), f.as_mut_slice());
    let out = s.integrate(&mut f, 0.0, &mut y, T_CHAIN).unwrap();
    (y, out.stats)
}

fn report() {
    let (yr, rs) = radau_vdp();
    let (yd, ds) = dopri_vdp();
    eprintln!("vdp eps=1e-3: radau5 {rs:?} y {yr:?}\n              dopri5 {ds:?} y {yd:?}");
    for structured in [false, true] {
        let (yr, rs) = radau_chain(&[0.0; 24], structured);
        eprintln!("chain 12: radau5 (second order: {structured}) {rs:?} q1 {}", yr[0]);
        let (yr, rs) = radau_chain(&vec![0.0; 128], structured);
        eprintln!("chain 64: radau5 (second order: {structured}) {rs:?} q1 {}", yr[0]);
    }
    let (yd, ds) = dopri_chain(&[0.0; 24]);
    eprintln!("chain 12: dopri5 {ds:?} q1 {}", yd[0]);
    let (yd, ds) = dopri_chain(&vec![0.0; 128]);
    eprintln!("chain 64: dopri5 {ds:?} q1 {}", yd[0]);
}

fn bench_stiff(c: &mut Criterion) {
    report();
    let mut g = c.benchmark_group("vdp_eps1e-3_1e-6");
    g.bench_function("radau5_fixed", |b| b.iter(radau_vdp));
    g.bench_function("dopri5_fixed", |b| b.iter(dopri_vdp));
    g.finish();
    let mut g = c.benchmark_group("chain12_1e-6");
    g.bench_function("radau5_fixed", |b| b.iter(|| radau_chain(&[0.0; 24], false)));
    g.bench_function("radau5_fixed_second_order", |b| b.iter(|| radau_chain(&[0.0; 24], true)));
    g.bench_function("dopri5_fixed", |b| b.iter(|| dopri_chain(&[0.0; 24])));
    g.finish();
    let mut g = c.benchmark_group("chain64_1e-6");
    g.bench_function("radau5_vec", |b| b.iter(|| radau_chain(&vec![0.0; 128], false)));
    g.bench_function("radau5_vec_second_order", |b| b.iter(|| radau_chain(&vec![0.0; 128], true)));
    g.bench_function("dopri5_vec", |b| b.iter(|| dopri_chain(&vec![0.0; 128])));
    g.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! { name = benches; config = config(); targets = bench_stiff }
criterion_main!(benches);
