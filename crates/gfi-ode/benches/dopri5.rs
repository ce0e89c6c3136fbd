//! Criterion benches: our DOPRI5 (fixed-size `[f64; N]` and runtime-sized `Vec<f64>` paths)
//! side by side with the `ode_solvers` crate (`SVector` and `DVector`), in one run, on the
//! Arenstorf orbit at 1e-7 and Lorenz-96 (N = 40, t in [0, 5]) at 1e-6 and 1e-9.
//!
//! Run with `cargo bench -p gfi-ode`. `ode_solvers` is set up with its cheapest output mode:
//! dense output with one output interval spanning the whole solve.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use gfi_ode::{Dopri5, Dopri5Options};
use ode_solvers::{DVector, SVector, System};

const AMU: f64 = 0.012277471;
const AMUP: f64 = 1.0 - AMU;
const AREN_Y0: [f64; 4] = [0.994, 0.0, 0.0, -2.001_585_106_379_082_5];
const AREN_T: f64 = 17.065_216_560_157_964;

#[inline(always)]
fn arenstorf(y: &[f64], dy: &mut [f64]) {
    let a = y[0] + AMU;
    let b = y[0] - AMUP;
    let mut r1 = a * a + y[1] * y[1];
    r1 = r1 * r1.sqrt();
    let mut r2 = b * b + y[1] * y[1];
    r2 = r2 * r2.sqrt();
    dy[0] = y[2];
    dy[1] = y[3];
    dy[2] = y[0] + 2.0 * y[3] - AMUP * (y[0] + AMU) / r1 - AMU * (y[0] - AMUP) / r2;
    dy[3] = y[1] - 2.0 * y[2] - AMUP * y[1] / r1 - AMU * y[1] / r2;
}

const L96: usize = 40;

#[inline(always)]
fn lorenz96(x: &[f64], d: &mut [f64]) {
    let n = x.len();
    for i in 0..n {
        let ip1 = if i + 1 == n { 0 } else { i + 1 };
        let im1 = if i == 0 { n - 1 } else { i - 1 };
        let im2 = if i < 2 { n + i - 2 } else { i - 2 };
        d[i] = (x[ip1] - x[im2]) * x[im1] - x[i] + 8.0;
    }
}

fn l96_y0() -> [f64; L96] {
    let mut y = [8.0; L96];
    y[19] += 0.01;
    y
}

struct ArenS;
impl System<f64, SVector<f64, 4>> for ArenS {
    fn system(&self, _x: f64, y: &SVector<f64, 4>, dy: &mut SVector<f64, 4>) {
        arenstorf(y.as_slice(), dy.as_mut_slice());
    }
}
struct ArenD;
impl System<f64, DVector<f64>> for ArenD {
    fn system(&self, _x: f64, y: &DVector<f64>, dy: &mut DVector<f64>) {
        arenstorf(y.as_slice(), dy.as_mut_slice());
    }
}
struct L96S;
impl System<f64, SVector<f64, L96>> for L96S {
    fn system(&self, _x: f64, y: &SVector<f64, L96>, dy: &mut SVector<f64, L96>) {
        lorenz96(y.as_slice(), dy.as_mut_slice());
    }
}
struct L96D;
impl System<f64, DVector<f64>> for L96D {
    fn system(&self, _x: f64, y: &DVector<f64>, dy: &mut DVector<f64>) {
        lorenz96(y.as_slice(), dy.as_mut_slice());
    }
}

fn bench_arenstorf(c: &mut Criterion) {
    let tol = 1e-7;
    let mut g = c.benchmark_group("arenstorf_1e-7");
    // Our solvers are built inside the timed loop, like ode_solvers' (which has no reuse).
    g.bench_function("gfi_fixed_array", |b| {
        b.iter(|| {
            let mut fixed = Dopri5::new(Dopri5Options::with_tolerance(tol), &[0.0; 4]).unwrap();
            let mut y = black_box(AREN_Y0);
            let mut f = |_t: f64, y: &[f64; 4], d: &mut [f64; 4]| arenstorf(y, d);
            fixed.integrate(&mut f, 0.0, &mut y, AREN_T).unwrap();
            y
        })
    });
    g.bench_function("gfi_runtime_vec", |b| {
        b.iter(|| {
            let mut yv = black_box(&AREN_Y0).to_vec();
            let mut dynamic = Dopri5::new(Dopri5Options::with_tolerance(tol), &yv).unwrap();
            let mut f = |_t: f64, y: &Vec<f64>, d: &mut Vec<f64>| arenstorf(y, d);
            dynamic.integrate(&mut f, 0.0, &mut yv, AREN_T).unwrap();
            yv
        })
    });
    g.bench_function("ode_solvers_svector", |b| {
        b.iter(|| {
            let y0 = SVector::<f64, 4>::from_column_slice(black_box(&AREN_Y0));
            let mut s = ode_solvers::Dopri5::new(ArenS, 0.0, AREN_T, AREN_T, y0, tol, tol);
            s.integrate().unwrap();
            s
        })
    });
    g.bench_function("ode_solvers_dvector", |b| {
        b.iter(|| {
            let y0 = DVector::<f64>::from_column_slice(black_box(&AREN_Y0));
            let mut s = ode_solvers::Dopri5::new(ArenD, 0.0, AREN_T, AREN_T, y0, tol, tol);
            s.integrate().unwrap();
            s
        })
    });
    g.finish();
}

fn bench_lorenz(c: &mut Criterion) {
    for (name, tol) in [("lorenz96_n40_1e-6", 1e-6), ("lorenz96_n40_1e-9", 1e-9)] {
        let mut g = c.benchmark_group(name);
        let t1 = 5.0;
        let y0 = l96_y0();
        g.bench_function("gfi_fixed_array", |b| {
            b.iter(|| {
                let mut fixed =
                    Dopri5::new(Dopri5Options::with_tolerance(tol), &[0.0; L96]).unwrap();
                let mut y = black_box(y0);
                let mut f = |_t: f64, y: &[f64; L96], d: &mut [f64; L96]| lorenz96(y, d);
                fixed.integrate(&mut f, 0.0, &mut y, t1).unwrap();
                y
            })
        });
        g.bench_function("gfi_runtime_vec", |b| {
            b.iter(|| {
                let mut yv = black_box(&y0).to_vec();
                let mut dynamic = Dopri5::new(Dopri5Options::with_tolerance(tol), &yv).unwrap();
                let mut f = |_t: f64, y: &Vec<f64>, d: &mut Vec<f64>| lorenz96(y, d);
                dynamic.integrate(&mut f, 0.0, &mut yv, t1).unwrap();
                yv
            })
        });
        g.bench_function("ode_solvers_svector", |b| {
            b.iter(|| {
                let y = SVector::<f64, L96>::from_column_slice(black_box(&y0));
                let mut s = ode_solvers::Dopri5::new(L96S, 0.0, t1, t1, y, tol, tol);
                s.integrate().unwrap();
                s
            })
        });
        g.bench_function("ode_solvers_dvector", |b| {
            b.iter(|| {
                let y = DVector::<f64>::from_column_slice(black_box(&y0));
                let mut s = ode_solvers::Dopri5::new(L96D, 0.0, t1, t1, y, tol, tol);
                s.integrate().unwrap();
                s
            })
        });
        g.finish();
    }
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(40)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
}

criterion_group! { name = benches; config = config(); targets = bench_arenstorf, bench_lorenz }
criterion_main!(benches);
