//! Closed-form and property checks of `Radau5`: dense output (the collocation polynomial) on a
//! stiff linear system with a known exponential solution, event location on closed forms,
//! backward integration, observers, and one typed error per failure mode.
// Exact comparisons of step ends are the point of some of these tests.
#![allow(clippy::float_cmp)]

use gfi_ode::{
    Control, Direction, EventAction, EventFunctions, EventLocator, JacobianMut, Observer, OdeError,
    Radau5, Radau5Options, SecondOrder, Step, Tolerance, WithJacobian,
};

/// y' = A y with A = [[998, 1998], [−999, −1999]] (eigenvalues −1 and −1000): from (1, 0),
/// y = (2e^−t − e^−1000t, −e^−t + e^−1000t).
fn stiff_linear(_t: f64, y: &[f64; 2], f: &mut [f64; 2]) {
    f[0] = 998.0 * y[0] + 1998.0 * y[1];
    f[1] = -999.0 * y[0] - 1999.0 * y[1];
}

fn stiff_linear_jac(_t: f64, _y: &[f64; 2], j: &mut JacobianMut<'_>) {
    j.set(0, 0, 998.0);
    j.set(0, 1, 1998.0);
    j.set(1, 0, -999.0);
    j.set(1, 1, -1999.0);
}

fn exact(t: f64) -> [f64; 2] {
    let (a, b) = ((-t).exp(), (-1000.0 * t).exp());
    [2.0 * a - b, -a + b]
}

/// Records the dense-output error at 20 points inside every step, and the jump at step ends.
struct DenseCheck {
    worst: f64,
    worst_end: f64,
    steps: u64,
}

impl Observer<[f64; 2]> for DenseCheck {
    fn wants_dense(&self) -> bool {
        true
    }
    fn step(&mut self, s: &Step<'_, [f64; 2]>) -> Control {
        let d = s.dense.unwrap();
        let mut v = [0.0; 2];
        for k in 1..20 {
            let t = s.t_old + (s.t - s.t_old) * f64::from(k) / 20.0;
            d.eval_into(t, &mut v);
            let e = exact(t);
            for i in 0..2 {
                self.worst = self.worst.max((v[i] - e[i]).abs());
            }
        }
        // At the step's end the polynomial gives the step's own state, bit for bit.
        d.eval_into(s.t, &mut v);
        let y = s.y.unwrap();
        self.worst_end = self.worst_end.max((v[0] - y[0]).abs().max((v[1] - y[1]).abs()));
        self.steps += 1;
        Control::Continue
    }
}

fn dense_error(tol: f64) -> (f64, f64, u64) {
    let mut s = Radau5::new(Radau5Options::with_tolerance(tol), &[0.0; 2]).unwrap();
    let mut obs = DenseCheck { worst: 0.0, worst_end: 0.0, steps: 0 };
    let mut y = [1.0, 0.0];
    let mut sys = WithJacobian(stiff_linear, stiff_linear_jac);
    s.solve(&mut sys, 0.0, &mut y, 10.0, &mut obs).unwrap();
    let e = exact(10.0);
    assert!((y[0] - e[0]).abs() < 20.0 * tol && (y[1] - e[1]).abs() < 20.0 * tol);
    (obs.worst, obs.worst_end, obs.steps)
}

#[test]
fn dense_output_follows_the_exponential_solution() {
    let mut prev = f64::INFINITY;
    for tol in [1e-4, 1e-6, 1e-8] {
        let (worst, end_jump, steps) = dense_error(tol);
        assert_eq!(end_jump, 0.0);
        // Measured: 1.3e-4, 5.5e-6, 2.6e-7 over 26, 47, 94 steps (the global error of the
        // solve, 1.3, 5.5 and 26 times the tolerance, shows in the interpolant too).
        assert!(worst < 50.0 * tol, "tol {tol:e}: dense error {worst:e} over {steps} steps");
        assert!(worst < prev);
        prev = worst;
    }
}

/// g = y0 − 1 on the stiff linear system: y0 = 2e^−t − e^−1000t falls through 1 at t = ln 2
/// (the fast mode is below 1e-300 there).
struct Half {
    found: Vec<f64>,
}

impl EventFunctions<[f64; 2], 1> for Half {
    fn eval(&mut self, _t: f64, y: &[f64; 2], g: &mut [f64; 1]) {
        g[0] = y[0] - 1.0;
    }
    fn on_event(&mut self, _i: usize, t: f64, _y: &[f64; 2]) -> EventAction {
        self.found.push(t);
        EventAction::Stop
    }
}

#[test]
fn events_are_located_on_the_collocation_polynomial() {
    let tol = 1e-10;
    let mut s = Radau5::new(Radau5Options::with_tolerance(tol), &[0.0; 2]).unwrap();
    let mut ev =
        EventLocator::new(Half { found: vec![] }, [Direction::Falling], 1e-12, &[0.0; 2]).unwrap();
    let mut y = [1.0, 0.0];
    let out = s.solve(&mut WithJacobian(stiff_linear, stiff_linear_jac), 0.0, &mut y, 5.0, &mut ev);
    let out = out.unwrap();
    assert!(!out.reached_end);
    let te = out.t;
    assert_eq!(ev.functions().found, vec![te]);
    // Located to 1e-12 on a polynomial that is within ~1e-9 of the solution (g' = −1 there);
    // measured: 1.2e-9 early.
    assert!((te - 2.0_f64.ln()).abs() < 1e-8, "event at {te}, ln 2 = {}", 2.0_f64.ln());
    // The returned state is the dense output at the event time.
    assert!((y[0] - 1.0).abs() < 1e-8 && (y[1] + 0.5).abs() < 1e-8, "{y:?}");
}

/// A stiff mode beside a harmonic oscillator: y = (e^−1000t, cos t, −sin t); events at the
/// zeros of cos t, reported and passed.
fn stiff_oscillator(_t: f64, y: &[f64; 3], f: &mut [f64; 3]) {
    f[0] = -1000.0 * y[0];
    f[1] = y[2];
    f[2] = -y[1];
}

struct Zeros(Vec<(f64, f64)>);

impl EventFunctions<[f64; 3], 1> for Zeros {
    fn eval(&mut self, _t: f64, y: &[f64; 3], g: &mut [f64; 1]) {
        g[0] = y[1];
    }
    fn on_event(&mut self, _i: usize, t: f64, y: &[f64; 3]) -> EventAction {
        self.0.push((t, y[2]));
        EventAction::Continue
    }
}

#[test]
fn continuing_events_are_found_in_order_at_the_closed_form_times() {
    let mut s = Radau5::new(Radau5Options::with_tolerance(1e-9), &[0.0; 3]).unwrap();
    let mut ev = EventLocator::new(Zeros(vec![]), [Direction::Either], 1e-12, &[0.0; 3]).unwrap();
    let mut y = [1.0, 1.0, 0.0];
    let out = s.solve(&mut stiff_oscillator, 0.0, &mut y, 10.0, &mut ev).unwrap();
    assert!(out.reached_end);
    let found = &ev.functions().0;
    assert_eq!(found.len(), 3, "{found:?}");
    for (k, &(t, v)) in found.iter().enumerate() {
        let want = std::f64::consts::FRAC_PI_2 + k as f64 * std::f64::consts::PI;
        // Measured: 2.7e-11, 4.8e-10, 1.1e-9 early.
        assert!((t - want).abs() < 1e-7, "event {k} at {t}, want {want}");
        // Falling through zero at π/2 (−sin < 0), rising at 3π/2.
        assert!((v + want.sin()).abs() < 1e-7);
    }
    assert!((y[1] - 10.0_f64.cos()).abs() < 1e-7);
}

#[test]
fn backward_integration_returns_to_the_start() {
    let mut s = Radau5::new(Radau5Options::with_tolerance(1e-10), &[0.0; 3]).unwrap();
    let mut y = [0.0, 1.0, 0.0];
    let out = s.integrate(&mut stiff_oscillator, 0.0, &mut y, 3.0).unwrap();
    assert_eq!(out.t, 3.0);
    let back = s.integrate(&mut stiff_oscillator, 3.0, &mut y, 0.0).unwrap();
    assert_eq!(back.t, 0.0);
    assert!(back.reached_end && back.stats.naccpt > 5);
    assert!((y[1] - 1.0).abs() < 1e-8 && y[2].abs() < 1e-8, "{y:?}");
}

#[test]
fn observer_stops_at_a_time_inside_a_step() {
    struct At(f64);
    impl Observer<[f64; 2]> for At {
        fn step(&mut self, s: &Step<'_, [f64; 2]>) -> Control {
            if s.t >= self.0 { Control::StopAt(self.0) } else { Control::Continue }
        }
    }
    let mut s = Radau5::new(Radau5Options::with_tolerance(1e-8), &[0.0; 2]).unwrap();
    let mut y = [1.0, 0.0];
    let out = s.solve(&mut stiff_linear, 0.0, &mut y, 10.0, &mut At(0.3)).unwrap();
    assert_eq!(out.t, 0.3);
    assert!(!out.reached_end && out.stats.h_next > 0.0);
    let e = exact(0.3);
    // Measured error 1.1e-7 (the global error of the solve, about 10·tol).
    assert!((y[0] - e[0]).abs() < 5e-7 && (y[1] - e[1]).abs() < 5e-7, "{y:?} vs {e:?}");
}

#[test]
fn options_other_than_the_defaults_still_solve() {
    for opts in [
        Radau5Options { predictive: false, ..Radau5Options::with_tolerance(1e-7) },
        Radau5Options { zero_start: true, ..Radau5Options::with_tolerance(1e-7) },
        Radau5Options { thet: -1.0, ..Radau5Options::with_tolerance(1e-7) },
        Radau5Options {
            max_step: Some(0.05),
            h0: Some(1e-3),
            ..Radau5Options::with_tolerance(1e-7)
        },
        Radau5Options {
            rtol: Tolerance::PerComponent(vec![1e-7, 1e-6]),
            atol: Tolerance::PerComponent(vec![1e-9, 1e-9]),
            fnewt: Some(0.01),
            quot1: 0.99,
            quot2: 2.0,
            ..Default::default()
        },
    ] {
        let mut s = Radau5::new(opts.clone(), &[0.0; 2]).unwrap();
        let mut y = [1.0, 0.0];
        let out = s.integrate(&mut stiff_linear, 0.0, &mut y, 2.0).unwrap();
        let e = exact(2.0);
        assert!((y[0] - e[0]).abs() < 1e-5, "{opts:?}: {y:?}");
        if opts.thet < 0.0 {
            assert_eq!(out.stats.njac, out.stats.naccpt, "a Jacobian after every accepted step");
        }
        if let Some(hm) = opts.max_step {
            assert!(out.stats.naccpt as f64 >= 2.0 / hm);
        }
    }
}

#[test]
fn bad_options_give_typed_errors() {
    let d = Radau5Options::default;
    let cases: Vec<(Radau5Options, &str)> = vec![
        (Radau5Options { rtol: Tolerance::Scalar(0.0), ..d() }, "rtol"),
        (Radau5Options { rtol: Tolerance::Scalar(1e-16), ..d() }, "rtol"),
        (Radau5Options { rtol: Tolerance::Scalar(f64::NAN), ..d() }, "rtol"),
        (Radau5Options { atol: Tolerance::Scalar(0.0), ..d() }, "atol"),
        (Radau5Options { atol: Tolerance::Scalar(-1.0), ..d() }, "atol"),
        (Radau5Options { atol: Tolerance::Scalar(f64::INFINITY), ..d() }, "atol"),
        (Radau5Options { uround: 1e-20, ..d() }, "uround"),
        (Radau5Options { h0: Some(f64::NAN), ..d() }, "h0"),
        (Radau5Options { max_step: Some(0.0), ..d() }, "max_step"),
        (Radau5Options { max_steps: 0, ..d() }, "max_steps"),
        (Radau5Options { max_newton: 0, ..d() }, "max_newton"),
        (Radau5Options { safety: 1.0, ..d() }, "safety"),
        (Radau5Options { thet: 1.0, ..d() }, "thet"),
        (Radau5Options { fnewt: Some(1e-20), ..d() }, "fnewt"),
        (Radau5Options { quot1: 1.5, ..d() }, "quot1"),
        (Radau5Options { quot2: 0.5, ..d() }, "quot2"),
        (Radau5Options { fac_min: 0.0, ..d() }, "fac_min"),
        (Radau5Options { fac_max: 0.5, ..d() }, "fac_max"),
        (Radau5Options { max_newton_failures: 0, ..d() }, "max_newton_failures"),
    ];
    for (opts, name) in cases {
        match Radau5::new(opts, &[0.0; 2]) {
            Err(OdeError::InvalidOption { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name}: expected InvalidOption, got {other:?}"),
        }
    }
    for (m1, m2, name) in [
        (0, 1, "second_order.m1"),
        (2, 0, "second_order.m1"),
        (3, 2, "second_order.m1"),
        (2, 2, "second_order.m2"),
    ] {
        let opts = Radau5Options { second_order: Some(SecondOrder { m1, m2 }), ..d() };
        match Radau5::new(opts, &[0.0; 3]) {
            Err(OdeError::InvalidOption { name: n, .. }) => assert_eq!(n, name, "({m1}, {m2})"),
            other => panic!("({m1}, {m2}): expected InvalidOption, got {other:?}"),
        }
    }
    let per = Radau5Options { atol: Tolerance::PerComponent(vec![1e-6]), ..d() };
    assert!(matches!(
        Radau5::new(per, &[0.0; 2]),
        Err(OdeError::DimensionMismatch { what: "atol", expected: 2, got: 1 })
    ));
    assert!(matches!(
        Radau5::new(d(), &Vec::<f64>::new()),
        Err(OdeError::DimensionMismatch { what: "state", .. })
    ));
}

#[test]
fn bad_input_gives_typed_errors() {
    let mut s = Radau5::new(Radau5Options::default(), &[0.0; 2]).unwrap();
    let mut y = [f64::NAN, 0.0];
    assert!(matches!(
        s.integrate(&mut stiff_linear, 0.0, &mut y, 1.0),
        Err(OdeError::NonFiniteState { index: 0, .. })
    ));
    let mut y = [1.0, 0.0];
    assert!(matches!(
        s.integrate(&mut stiff_linear, 0.0, &mut y, f64::INFINITY),
        Err(OdeError::NonFiniteTime { .. })
    ));
    let mut v = Radau5::new(Radau5Options::default(), &vec![0.0; 2]).unwrap();
    let mut short = vec![1.0];
    let mut f = |_t: f64, _y: &Vec<f64>, d: &mut Vec<f64>| d.fill(0.0);
    assert!(matches!(
        v.integrate(&mut f, 0.0, &mut short, 1.0),
        Err(OdeError::DimensionMismatch { what: "state", expected: 2, got: 1 })
    ));
    // A right-hand side that is NaN at the start.
    let mut nan_rhs = |_t: f64, _y: &[f64; 2], d: &mut [f64; 2]| *d = [f64::NAN, 0.0];
    assert!(matches!(
        s.integrate(&mut nan_rhs, 0.0, &mut y, 1.0),
        Err(OdeError::NonFiniteDerivative { t: 0.0, index: 0, .. })
    ));
    // The same interval twice: returns at once.
    let out = s.integrate(&mut stiff_linear, 1.0, &mut y, 1.0).unwrap();
    assert!(out.reached_end && out.stats.nfcn == 0);
}

#[test]
fn a_right_hand_side_that_turns_nan_stops_with_a_typed_error() {
    // f is NaN beyond t = 1: the steps shrink towards t = 1 and the solve stops there.
    let mut f = |t: f64, y: &[f64; 2], d: &mut [f64; 2]| {
        stiff_linear(t, y, d);
        if t > 1.0 {
            d[1] = f64::NAN;
        }
    };
    let mut s = Radau5::new(Radau5Options::with_tolerance(1e-6), &[0.0; 2]).unwrap();
    let mut y = [1.0, 0.0];
    let e = s.integrate(&mut f, 0.0, &mut y, 2.0).unwrap_err();
    assert!(
        matches!(e, OdeError::NonFiniteErrorNorm { t, .. } | OdeError::StepSizeTooSmall { t, .. } if (t - 1.0).abs() < 1e-3),
        "{e:?}"
    );
    assert!(y.iter().all(|v| v.is_finite()), "the last accepted state is returned");
    // An infinite value from the start of the interval on: ten halvings, then the error.
    let mut g = |t: f64, y: &[f64; 2], d: &mut [f64; 2]| {
        stiff_linear(t, y, d);
        if t > 0.0 {
            d[0] = f64::INFINITY;
        }
    };
    let mut y = [1.0, 0.0];
    let e = s.integrate(&mut g, 0.0, &mut y, 2.0).unwrap_err();
    assert!(matches!(e, OdeError::NonFiniteErrorNorm { t: 0.0, attempts: 10, .. }), "{e:?}");
}

#[test]
fn a_non_finite_jacobian_is_a_typed_error() {
    let mut sys = WithJacobian(stiff_linear, |_t: f64, _y: &[f64; 2], j: &mut JacobianMut<'_>| {
        j[(1, 0)] = f64::NAN;
    });
    let mut s = Radau5::new(Radau5Options::default(), &[0.0; 2]).unwrap();
    let mut y = [1.0, 0.0];
    let e = s.integrate(&mut sys, 0.0, &mut y, 1.0).unwrap_err();
    assert!(matches!(e, OdeError::NonFiniteJacobian { t: 0.0, row: 1, col: 0, .. }), "{e:?}");
}

#[test]
fn step_size_underflow_is_a_typed_error() {
    // y' = y², y(0) = 1 blows up at t = 1.
    let mut f = |_t: f64, y: &[f64; 1], d: &mut [f64; 1]| d[0] = y[0] * y[0];
    let mut s = Radau5::new(Radau5Options::with_tolerance(1e-6), &[0.0; 1]).unwrap();
    let mut y = [1.0];
    let e = s.integrate(&mut f, 0.0, &mut y, 2.0).unwrap_err();
    assert!(matches!(e, OdeError::StepSizeTooSmall { t, .. } if (t - 1.0).abs() < 1e-3), "{e:?}");
}

#[test]
fn a_singular_iteration_matrix_is_a_typed_error() {
    // J = a·[[1, 1], [1, 1]] with a = 2^100: fac1 − a rounds to −a (and 1/a is exact), so E1 is
    // exactly singular for every step size the halvings reach.
    let a = 2.0_f64.powi(100);
    let mut sys = WithJacobian(
        move |_t: f64, y: &[f64; 2], d: &mut [f64; 2]| {
            d[0] = a * (y[0] + y[1]);
            d[1] = a * (y[0] + y[1]);
        },
        move |_t: f64, _y: &[f64; 2], j: &mut JacobianMut<'_>| {
            j.as_mut_slice().fill(a);
        },
    );
    let mut s = Radau5::new(Radau5Options::default(), &[0.0; 2]).unwrap();
    let mut y = [0.0, 0.0];
    let e = s.integrate(&mut sys, 0.0, &mut y, 1.0).unwrap_err();
    assert!(matches!(e, OdeError::SingularIterationMatrix { count: 5, .. }), "{e:?}");
    assert_eq!(s.stats().ndec, 0);
}

#[test]
fn repeated_newton_divergence_is_a_typed_error() {
    // λ = −1e20 with a (wrong) zero Jacobian: the iteration is a fixed-point iteration with
    // contraction |hλ| ≫ 1 at every step size the halvings reach.
    let mut sys = WithJacobian(
        |_t: f64, y: &[f64; 1], d: &mut [f64; 1]| d[0] = -1.0e20 * (y[0] - 1.0),
        |_t: f64, _y: &[f64; 1], _j: &mut JacobianMut<'_>| {},
    );
    let mut s = Radau5::new(Radau5Options::default(), &[0.0; 1]).unwrap();
    let mut y = [0.0];
    let e = s.integrate(&mut sys, 0.0, &mut y, 1.0).unwrap_err();
    assert!(matches!(e, OdeError::NewtonFailed { failures: 30, t: 0.0, .. }), "{e:?}");
    assert_eq!(y, [0.0]);
    // With the right Jacobian the same problem is easy.
    let mut good = WithJacobian(
        |_t: f64, y: &[f64; 1], d: &mut [f64; 1]| d[0] = -1.0e20 * (y[0] - 1.0),
        |_t: f64, _y: &[f64; 1], j: &mut JacobianMut<'_>| j.set(0, 0, -1.0e20),
    );
    let out = s.integrate(&mut good, 0.0, &mut y, 1.0).unwrap();
    assert!(out.stats.naccpt < 100 && (y[0] - 1.0).abs() < 1e-12, "{:?} {y:?}", out.stats);
}

#[test]
fn the_step_budget_bounds_every_solve() {
    let opts = Radau5Options { max_steps: 10, ..Radau5Options::with_tolerance(1e-8) };
    let mut s = Radau5::new(opts, &[0.0; 2]).unwrap();
    let mut y = [1.0, 0.0];
    let e = s.integrate(&mut stiff_linear, 0.0, &mut y, 10.0).unwrap_err();
    assert!(matches!(e, OdeError::TooManySteps { max_steps: 10, .. }), "{e:?}");
    assert_eq!(s.stats().nstep, 11);
}

/// A mass on a stiff spring–damper beside the stiff linear pair, as (q, v) with q' = v.
fn oscillator(_t: f64, y: &[f64; 4], f: &mut [f64; 4]) {
    f[0] = y[2];
    f[1] = y[3];
    f[2] = -1.0e4 * y[0] - 10.0 * y[2] + 1.0e3 * y[1];
    f[3] = -4.0 * y[1] - 0.1 * y[3];
}

#[test]
fn the_second_order_structure_gives_the_same_solution() {
    let mut results = Vec::new();
    for structured in [false, true] {
        let opts = Radau5Options {
            second_order: structured.then_some(SecondOrder { m1: 2, m2: 2 }),
            ..Radau5Options::with_tolerance(1e-9)
        };
        let mut s = Radau5::new(opts, &[0.0; 4]).unwrap();
        let mut y = [1.0, 1.0, 0.0, 0.0];
        let out = s.integrate(&mut oscillator, 0.0, &mut y, 5.0).unwrap();
        results.push((y, out.stats));
    }
    let ((a, sa), (b, sb)) = (results[0], results[1]);
    for i in 0..4 {
        assert!((a[i] - b[i]).abs() < 1e-7, "{a:?} vs {b:?}");
    }
    // The same method: the step sequences barely differ.
    assert!(sa.naccpt.abs_diff(sb.naccpt) * 20 < sa.naccpt, "{sa:?} vs {sb:?}");
}
