//! A counting global allocator: solves on fixed-size states allocate nothing, solves on
//! runtime-sized states allocate nothing after the solver is built, Newton on fixed sizes
//! allocates nothing. The same for `Dopri5` and `Radau5`.
//!
//! Counts are per thread (the shared `alloc-count` crate), so other tests cannot disturb them.
// Bitwise comparisons against oracle values are the point of these tests.
#![allow(clippy::float_cmp, clippy::excessive_precision)]

use gfi_ode::newton::{self, FnSystemWithJacobian};
mod common;

use common::stiff::{HIRES_T, HIRES_Y0, hires, robertson, robertson_jac};
use gfi_ode::{
    Direction, Dopri5, Dopri5Options, EventAction, EventFunctions, EventLocator, JacobianMut,
    NewtonOptions, OutputAt, Radau5, Radau5Options, WithJacobian,
};
use nalgebra::{SMatrix, SVector};

#[global_allocator]
static GLOBAL: alloc_count::Counting = alloc_count::Counting;

use alloc_count::count;

fn lorenz96<const N: usize>(_t: f64, x: &[f64], d: &mut [f64]) {
    for i in 0..N {
        let ip1 = (i + 1) % N;
        let im1 = (i + N - 1) % N;
        let im2 = (i + N - 2) % N;
        d[i] = (x[ip1] - x[im2]) * x[im1] - x[i] + 8.0;
    }
}

struct Zero;
impl EventFunctions<[f64; 40], 1> for Zero {
    fn eval(&mut self, _t: f64, y: &[f64; 40], g: &mut [f64; 1]) {
        g[0] = y[0] - 8.0;
    }
    fn on_event(&mut self, _i: usize, _t: f64, _y: &[f64; 40]) -> EventAction {
        EventAction::Continue
    }
}

#[test]
fn solves_do_not_allocate() {
    // The counter works: a Vec allocates.
    let (v, n) = count(|| vec![0.0_f64; 3]);
    assert_eq!((v.len(), n), (3, 1));

    let mut y0 = [8.0; 40];
    y0[19] += 0.01;

    // Fixed size: building and solving allocate nothing.
    let (_, n) = count(|| {
        let mut s = Dopri5::new(Dopri5Options::with_tolerance(1e-6), &[0.0; 40]).unwrap();
        let mut y = y0;
        let out = s
            .integrate(
                &mut |t, y: &[f64; 40], d: &mut [f64; 40]| lorenz96::<40>(t, y, d),
                0.0,
                &mut y,
                5.0,
            )
            .unwrap();
        assert!(out.stats.naccpt > 100);
    });
    assert_eq!(n, 0, "fixed-size build + solve allocated {n} times");

    // Fixed size with dense output at 100 times and an event locator.
    let times: Vec<f64> = (1..=100).map(|i| i as f64 * 0.05).collect();
    let tpl = [0.0; 40];
    let mut sum = 0.0;
    let (_, n) = count(|| {
        let mut s = Dopri5::new(Dopri5Options::with_tolerance(1e-6), &tpl).unwrap();
        let mut out = OutputAt::new(&times, true, &tpl, |_t, y: &[f64; 40]| sum += y[0]).unwrap();
        let mut ev = EventLocator::new(Zero, [Direction::Either], 1e-10, &tpl).unwrap();
        let mut both = (&mut ev, &mut out);
        let mut y = y0;
        s.solve(
            &mut |t, y: &[f64; 40], d: &mut [f64; 40]| lorenz96::<40>(t, y, d),
            0.0,
            &mut y,
            5.0,
            &mut both,
        )
        .unwrap();
        assert!(ev.count() > 0);
        assert_eq!(out.emitted(), 100);
    });
    assert_eq!(n, 0, "fixed-size solve with observers allocated {n} times");
    assert!(sum.is_finite());

    // Runtime size: the solver allocates when built, never while solving.
    let mut s = Dopri5::new(Dopri5Options::with_tolerance(1e-6), &vec![0.0; 40]).unwrap();
    let mut y = y0.to_vec();
    let mut f = |t, y: &Vec<f64>, d: &mut Vec<f64>| lorenz96::<40>(t, y, d);
    let (_, n) = count(|| {
        s.integrate(&mut f, 0.0, &mut y, 5.0).unwrap();
        s.integrate(&mut f, 5.0, &mut y, 0.0).unwrap();
    });
    assert_eq!(n, 0, "runtime-sized solves allocated {n} times");

    // Newton on a fixed size.
    let (_, n) = count(|| {
        let mut sys = FnSystemWithJacobian(
            |x: &SVector<f64, 2>, f: &mut SVector<f64, 2>| {
                f[0] = 1e4 * x[0] * x[1] - 1.0;
                f[1] = (-x[0]).exp() + (-x[1]).exp() - 1.0001;
            },
            |x: &SVector<f64, 2>, j: &mut SMatrix<f64, 2, 2>| {
                *j = SMatrix::<f64, 2, 2>::new(
                    1e4 * x[1],
                    1e4 * x[0],
                    -(-x[0]).exp(),
                    -(-x[1]).exp(),
                );
            },
        );
        newton::solve(&mut sys, SVector::<f64, 2>::new(0.0, 1.0), &NewtonOptions::default())
            .unwrap()
    });
    assert_eq!(n, 0, "fixed-size Newton allocated {n} times");
}

struct Hires6;
impl EventFunctions<[f64; 8], 1> for Hires6 {
    fn eval(&mut self, _t: f64, y: &[f64; 8], g: &mut [f64; 1]) {
        g[0] = y[5] - 0.1;
    }
    fn on_event(&mut self, _i: usize, _t: f64, _y: &[f64; 8]) -> EventAction {
        EventAction::Continue
    }
}

#[test]
fn radau5_solves_do_not_allocate() {
    // Fixed size, finite-difference Jacobian, dense output at 50 times and an event locator:
    // building and solving allocate nothing.
    let times: Vec<f64> = (1..=50).map(|i| f64::from(i) * 6.0).collect();
    let tpl = [0.0; 8];
    let mut sum = 0.0;
    let (_, n) = count(|| {
        let mut s = Radau5::new(Radau5Options::with_tolerances(1e-6, 1e-10), &tpl).unwrap();
        let mut out = OutputAt::new(&times, true, &tpl, |_t, y: &[f64; 8]| sum += y[7]).unwrap();
        let mut ev = EventLocator::new(Hires6, [Direction::Either], 1e-10, &tpl).unwrap();
        let mut both = (&mut ev, &mut out);
        let mut y = HIRES_Y0;
        let mut f = |_t: f64, y: &[f64; 8], d: &mut [f64; 8]| hires(y, d);
        let o = s.solve(&mut f, 0.0, &mut y, HIRES_T, &mut both).unwrap();
        assert!(o.stats.naccpt > 50);
        assert!(ev.count() > 0);
        assert_eq!(out.emitted(), 50);
    });
    assert_eq!(n, 0, "fixed-size Radau5 build + solve allocated {n} times");
    assert!(sum.is_finite());

    // Runtime size with an analytic Jacobian: allocation when built, none while solving.
    let mut s = Radau5::new(Radau5Options::with_tolerances(1e-6, 1e-12), &vec![0.0; 3]).unwrap();
    let mut sys = WithJacobian(
        |_t: f64, y: &Vec<f64>, d: &mut Vec<f64>| robertson(y, d),
        |_t: f64, y: &Vec<f64>, j: &mut JacobianMut<'_>| robertson_jac(y, j),
    );
    let mut y = vec![1.0, 0.0, 0.0];
    let (_, n) = count(|| {
        s.integrate(&mut sys, 0.0, &mut y, 4.0e6).unwrap();
        s.integrate(&mut sys, 4.0e6, &mut y, 8.0e6).unwrap();
    });
    assert_eq!(n, 0, "runtime-sized Radau5 solves allocated {n} times");
}
