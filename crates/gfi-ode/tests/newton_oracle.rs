//! The damped Newton solver against `fixtures/newton_oracle.json` (reference implementations in
//! Python of plain, Armijo and Deuflhard-damped Newton, and MINPACK hybrj), plus closed forms.
// Bitwise comparisons against oracle values are the point of these tests.
#![allow(clippy::float_cmp, clippy::excessive_precision)]

mod common;

use common::fixture;
use gfi_ode::newton::{self, FnSystem, FnSystemWithJacobian};
use gfi_ode::{Damping, NewtonExit, NewtonOptions, OdeError};
use nalgebra::{SMatrix, SVector};

type V<const N: usize> = SVector<f64, N>;
type M<const N: usize> = SMatrix<f64, N, N>;

fn oracle(name: &str) -> serde_json::Value {
    let all = fixture("newton_oracle.json");
    all["results"].as_array().unwrap().iter().find(|r| r["name"] == name).unwrap().clone()
}

fn iters(v: &serde_json::Value) -> (u32, u32) {
    (v["iters"].as_u64().unwrap() as u32, v["nfev"].as_u64().unwrap() as u32)
}

fn plain() -> NewtonOptions {
    NewtonOptions { damping: Damping::None, ..NewtonOptions::default() }
}

fn rosenbrock() -> impl newton::NonlinearSystem<2> {
    FnSystemWithJacobian(
        |x: &V<2>, f: &mut V<2>| {
            f[0] = 10.0 * (x[1] - x[0] * x[0]);
            f[1] = 1.0 - x[0];
        },
        |x: &V<2>, j: &mut M<2>| {
            *j = M::<2>::new(-20.0 * x[0], 10.0, -1.0, 0.0);
        },
    )
}

#[test]
fn rosenbrock_within_three_iterations() {
    let o = oracle("rosenbrock");
    let (nleq_iters, _) = iters(&o["nleq_newton"]);
    assert_eq!(nleq_iters, 3);
    let s = newton::solve(&mut rosenbrock(), V::<2>::new(-1.2, 1.0), &NewtonOptions::default())
        .unwrap();
    assert!(s.stats.iterations <= nleq_iters, "{:?}", s.stats);
    assert!((s.x - V::<2>::new(1.0, 1.0)).norm() < 1e-12);
    // Plain Newton: the oracle's count exactly.
    let p = newton::solve(&mut rosenbrock(), V::<2>::new(-1.2, 1.0), &plain()).unwrap();
    assert_eq!((p.stats.iterations, p.stats.residual_evals), iters(&o["plain_newton"]));
}

fn powell_badly_scaled() -> impl newton::NonlinearSystem<2> {
    FnSystemWithJacobian(
        |x: &V<2>, f: &mut V<2>| {
            f[0] = 1e4 * x[0] * x[1] - 1.0;
            f[1] = (-x[0]).exp() + (-x[1]).exp() - 1.0001;
        },
        |x: &V<2>, j: &mut M<2>| {
            *j = M::<2>::new(1e4 * x[1], 1e4 * x[0], -(-x[0]).exp(), -(-x[1]).exp());
        },
    )
}

#[test]
fn powell_badly_scaled_within_13_iterations_and_14_evaluations() {
    let o = oracle("powell_badly_scaled");
    let (it, nfev) = iters(&o["nleq_newton"]);
    assert_eq!((it, nfev), (13, 14));
    let s =
        newton::solve(&mut powell_badly_scaled(), V::<2>::new(0.0, 1.0), &NewtonOptions::default())
            .unwrap();
    assert!(s.stats.iterations <= it && s.stats.residual_evals <= nfev, "{:?}", s.stats);
    let root: Vec<f64> =
        o["nleq_newton"]["x"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert!((s.x[0] - root[0]).abs() < 1e-15 && (s.x[1] - root[1]).abs() < 1e-9, "{}", s.x);
    assert_eq!(s.stats.damped_steps, 0);
}

#[test]
fn helical_valley_converges_to_known_root() {
    let o = oracle("helical_valley");
    let theta = |x1: f64, x2: f64| {
        let t = if x1 != 0.0 {
            (x2 / x1).atan() / (2.0 * std::f64::consts::PI)
        } else {
            0.25 * x2.signum()
        };
        if x1 < 0.0 { t + 0.5 } else { t }
    };
    let mut sys = FnSystemWithJacobian(
        |x: &V<3>, f: &mut V<3>| {
            f[0] = 10.0 * (x[2] - 10.0 * theta(x[0], x[1]));
            f[1] = 10.0 * (x[0].hypot(x[1]) - 1.0);
            f[2] = x[2];
        },
        |x: &V<3>, j: &mut M<3>| {
            let r2 = x[0] * x[0] + x[1] * x[1];
            let r = x[0].hypot(x[1]);
            let tp = 2.0 * std::f64::consts::PI;
            *j = M::<3>::new(
                100.0 * x[1] / (tp * r2),
                -100.0 * x[0] / (tp * r2),
                10.0,
                10.0 * x[0] / r,
                10.0 * x[1] / r,
                0.0,
                0.0,
                0.0,
                1.0,
            );
        },
    );
    let s =
        newton::solve(&mut sys, V::<3>::new(-1.0, 0.0, 0.0), &NewtonOptions::default()).unwrap();
    let (it, _) = iters(&o["nleq_newton"]);
    assert!(s.stats.iterations <= it, "{:?}", s.stats);
    assert!((s.x - V::<3>::new(1.0, 0.0, 0.0)).norm() < 1e-12);
}

#[test]
fn powell_singular_converges_linearly_and_stops_on_the_step_test() {
    let s5 = 5f64.sqrt();
    let s10 = 10f64.sqrt();
    let mut sys = FnSystemWithJacobian(
        move |x: &V<4>, f: &mut V<4>| {
            let a = x[1] - 2.0 * x[2];
            let b = x[0] - x[3];
            f[0] = x[0] + 10.0 * x[1];
            f[1] = s5 * (x[2] - x[3]);
            f[2] = a * a;
            f[3] = s10 * b * b;
        },
        move |x: &V<4>, j: &mut M<4>| {
            let a = x[1] - 2.0 * x[2];
            let b = x[0] - x[3];
            *j = M::<4>::new(
                1.0,
                10.0,
                0.0,
                0.0,
                0.0,
                0.0,
                s5,
                -s5,
                0.0,
                2.0 * a,
                -4.0 * a,
                0.0,
                2.0 * s10 * b,
                0.0,
                0.0,
                -2.0 * s10 * b,
            );
        },
    );
    // With the residual test off, the Deuflhard variant must reproduce the oracle's 41
    // iterations (linear convergence at rate 1/2 toward a root with a singular Jacobian).
    let o = oracle("powell_singular");
    let opts = NewtonOptions { ftol: 0.0, ..NewtonOptions::default() };
    let s = newton::solve(&mut sys, V::<4>::new(3.0, -1.0, 0.0, 1.0), &opts).unwrap();
    assert_eq!(s.stats.exit, NewtonExit::StepSmall);
    assert_eq!(s.stats.iterations, iters(&o["nleq_newton"]).0);
    assert!(s.x.norm() < 1e-11);
}

#[test]
fn freudenstein_roth_never_reports_a_false_root() {
    let mut sys = FnSystemWithJacobian(
        |x: &V<2>, f: &mut V<2>| {
            f[0] = -13.0 + x[0] + ((5.0 - x[1]) * x[1] - 2.0) * x[1];
            f[1] = -29.0 + x[0] + ((x[1] + 1.0) * x[1] - 14.0) * x[1];
        },
        |x: &V<2>, j: &mut M<2>| {
            *j = M::<2>::new(
                1.0,
                10.0 * x[1] - 3.0 * x[1] * x[1] - 2.0,
                1.0,
                3.0 * x[1] * x[1] + 2.0 * x[1] - 14.0,
            );
        },
    );
    for damping in [Damping::Deuflhard, Damping::None] {
        let opts = NewtonOptions { damping, ..NewtonOptions::default() };
        match newton::solve(&mut sys, V::<2>::new(0.5, -2.0), &opts) {
            Ok(s) => {
                let mut f = V::<2>::zeros();
                newton::NonlinearSystem::residual(&mut sys, &s.x, &mut f);
                assert!(f.amax() < 1e-10, "claimed root {} has |F| = {}", s.x, f.amax());
                assert!((s.x - V::<2>::new(5.0, 4.0)).norm() < 1e-10);
            }
            Err(e) => assert!(
                matches!(e, OdeError::DampingFailed { .. } | OdeError::NewtonNotConverged { .. }),
                "{e:?}"
            ),
        }
    }
    // The oracle's Deuflhard run reaches the true root in 6 iterations.
    let o = oracle("freudenstein_roth");
    assert_eq!(o["nleq_newton"]["status"], "converged");
}

#[test]
fn broyden_tridiagonal_n10_matches_oracle_root() {
    let o = oracle("broyden_tridiagonal_n10");
    let root: Vec<f64> =
        o["nleq_newton"]["x"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    let mut sys = FnSystemWithJacobian(
        |x: &V<10>, f: &mut V<10>| {
            for i in 0..10 {
                let prev = if i > 0 { x[i - 1] } else { 0.0 };
                let next = if i < 9 { x[i + 1] } else { 0.0 };
                f[i] = (3.0 - 2.0 * x[i]) * x[i] - prev - 2.0 * next + 1.0;
            }
        },
        |x: &V<10>, j: &mut M<10>| {
            j.fill(0.0);
            for i in 0..10 {
                j[(i, i)] = 3.0 - 4.0 * x[i];
                if i > 0 {
                    j[(i, i - 1)] = -1.0;
                }
                if i < 9 {
                    j[(i, i + 1)] = -2.0;
                }
            }
        },
    );
    let s = newton::solve(&mut sys, V::<10>::repeat(-1.0), &NewtonOptions::default()).unwrap();
    assert!(s.stats.iterations <= iters(&o["nleq_newton"]).0);
    for i in 0..10 {
        assert!((s.x[i] - root[i]).abs() < 1e-14, "x{i}");
    }
}

#[test]
fn atan_converges_damped_and_diverges_undamped() {
    let o = oracle("atan_x0_1.5");
    let mut sys = FnSystemWithJacobian(
        |x: &V<1>, f: &mut V<1>| f[0] = x[0].atan(),
        |x: &V<1>, j: &mut M<1>| j[(0, 0)] = 1.0 / (1.0 + x[0] * x[0]),
    );
    let s = newton::solve(&mut sys, V::<1>::new(1.5), &NewtonOptions::default()).unwrap();
    assert!(s.x[0].abs() < 1e-12);
    assert!(s.stats.iterations <= iters(&o["nleq_newton"]).0);
    assert!(s.stats.damped_steps >= 1);
    let e = newton::solve(&mut sys, V::<1>::new(1.5), &plain()).unwrap_err();
    assert_eq!(o["plain_newton"]["status"], "diverged");
    let OdeError::NewtonDiverged { iteration, .. } = e else { panic!("{e:?}") };
    assert_eq!(iteration, iters(&o["plain_newton"]).0);
}

#[test]
fn wallis_cubic_in_four_iterations_quadratically() {
    let o = oracle("cubic_wallis");
    let want = o["known_root"][0].as_f64().unwrap();
    let mut sys = FnSystemWithJacobian(
        |x: &V<1>, f: &mut V<1>| f[0] = x[0] * x[0] * x[0] - 2.0 * x[0] - 5.0,
        |x: &V<1>, j: &mut M<1>| j[(0, 0)] = 3.0 * x[0] * x[0] - 2.0,
    );
    for opts in [NewtonOptions::default(), plain()] {
        let s = newton::solve(&mut sys, V::<1>::new(2.0), &opts).unwrap();
        assert_eq!(s.stats.iterations, 4);
        assert!((s.x[0] - want).abs() <= 4.0 * f64::EPSILON * want);
    }
}

#[test]
fn finite_difference_jacobian_solves_like_the_analytic_one() {
    let mut fd = FnSystem(|x: &V<2>, f: &mut V<2>| {
        f[0] = 10.0 * (x[1] - x[0] * x[0]);
        f[1] = 1.0 - x[0];
    });
    let s = newton::solve(&mut fd, V::<2>::new(-1.2, 1.0), &NewtonOptions::default()).unwrap();
    assert!((s.x - V::<2>::new(1.0, 1.0)).norm() < 1e-10);
    // Two extra residual evaluations per finite-difference Jacobian.
    assert!(s.stats.residual_evals >= 2 * s.stats.jacobian_evals);
    // cos x = x, root 0.7390851332151607.
    let mut c = FnSystem(|x: &V<1>, f: &mut V<1>| f[0] = x[0].cos() - x[0]);
    let s = newton::solve(&mut c, V::<1>::new(1.0), &NewtonOptions::default()).unwrap();
    assert!((s.x[0] - 0.7390851332151607).abs() < 1e-15);
}

#[test]
fn bad_input_gives_typed_errors() {
    let mut sing = FnSystem(|x: &V<2>, f: &mut V<2>| {
        f[0] = x[0] + x[1] - 1.0;
        f[1] = 2.0 * x[0] + 2.0 * x[1] - 3.0;
    });
    let e = newton::solve(&mut sing, V::<2>::zeros(), &NewtonOptions::default()).unwrap_err();
    assert!(matches!(e, OdeError::SingularJacobian { iteration: 0, .. }), "{e:?}");

    let mut nan = FnSystem(|x: &V<1>, f: &mut V<1>| f[0] = (x[0] - 2.0).sqrt());
    let e = newton::solve(&mut nan, V::<1>::new(1.0), &NewtonOptions::default()).unwrap_err();
    assert_eq!(e, OdeError::NonFiniteResidual { index: 0 });

    let e = newton::solve(&mut nan, V::<1>::new(f64::NAN), &NewtonOptions::default()).unwrap_err();
    assert!(matches!(e, OdeError::NonFiniteState { index: 0, .. }));

    let bad = NewtonOptions { max_iter: 0, ..NewtonOptions::default() };
    let e = newton::solve(&mut nan, V::<1>::new(3.0), &bad).unwrap_err();
    assert!(matches!(e, OdeError::InvalidOption { name: "max_iter", .. }));

    // x² = -1 has no real root: never a success, never a panic.
    let mut none = FnSystem(|x: &V<1>, f: &mut V<1>| f[0] = x[0] * x[0] + 1.0);
    let e = newton::solve(&mut none, V::<1>::new(0.5), &NewtonOptions::default()).unwrap_err();
    assert!(
        matches!(
            e,
            OdeError::DampingFailed { .. }
                | OdeError::SingularJacobian { .. }
                | OdeError::NewtonNotConverged { .. }
        ),
        "{e:?}"
    );

    let few = NewtonOptions { max_iter: 2, ..NewtonOptions::default() };
    let e = newton::solve(&mut powell_badly_scaled(), V::<2>::new(0.0, 1.0), &few).unwrap_err();
    assert!(matches!(e, OdeError::NewtonNotConverged { max_iter: 2, .. }), "{e:?}");
}

#[test]
fn small_linear_solves_against_a_hand_computed_system() {
    // [[2, 1], [1, 3]] x = [3, 5]: x = (4/5, 7/5), det = 5.
    let a = M::<2>::new(2.0, 1.0, 1.0, 3.0);
    let (x, det) = newton::solve_linear(&a, &V::<2>::new(3.0, 5.0)).unwrap();
    assert!((x[0] - 0.8).abs() < 1e-15 && (x[1] - 1.4).abs() < 1e-15);
    assert!((det - 5.0).abs() < 1e-14);
    // A row swap flips the sign of the determinant bookkeeping correctly.
    let b = M::<2>::new(1.0, 3.0, 2.0, 1.0);
    let (_, det) = newton::solve_linear(&b, &V::<2>::new(5.0, 3.0)).unwrap();
    assert!((det + 5.0).abs() < 1e-14);
    assert!(matches!(
        newton::solve_linear(&M::<2>::new(1.0, 2.0, 2.0, 4.0), &V::<2>::zeros()),
        Err(OdeError::SingularJacobian { .. })
    ));
    assert!(newton::solve_linear(&M::<2>::new(f64::NAN, 0.0, 0.0, 1.0), &V::<2>::zeros()).is_err());
}
