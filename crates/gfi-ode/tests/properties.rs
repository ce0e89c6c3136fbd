//! Closed-form and property checks of the integrator: order of convergence, reversibility,
//! continuity of dense output, event times of a projectile, output at requested times, and the
//! typed errors for bad input.
// Bitwise comparisons against oracle values are the point of these tests.
#![allow(clippy::float_cmp, clippy::excessive_precision)]

use gfi_ode::{
    Control, Direction, Dopri5, Dopri5Options, EventAction, EventFunctions, EventLocator, Observer,
    OdeError, OutputAt, Step, StiffnessMode, Tolerance,
};
use proptest::prelude::*;

fn sho(_t: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
    dy[0] = y[1];
    dy[1] = -y[0];
}

/// Fixed steps of size h (huge tolerances so that nothing is rejected, max_step = h0 = h).
fn fixed_step_error(h: f64) -> f64 {
    let opts = Dopri5Options {
        h0: Some(h),
        max_step: Some(h),
        rtol: Tolerance::Scalar(1e6),
        atol: Tolerance::Scalar(1e6),
        ..Default::default()
    };
    let mut s = Dopri5::new(opts, &[0.0; 2]).unwrap();
    let mut y = [1.0, 0.0];
    let out = s.integrate(&mut sho, 0.0, &mut y, 2.0).unwrap();
    assert_eq!(out.stats.nrejct, 0);
    (y[0] - 2.0_f64.cos()).abs().max((y[1] + 2.0_f64.sin()).abs())
}

#[test]
fn fifth_order_convergence_on_the_harmonic_oscillator() {
    // Halving h divides the global error by 2^5 = 32 (exact solution cos t, -sin t).
    let hs = [0.2, 0.1, 0.05, 0.025];
    let errs: Vec<f64> = hs.iter().map(|&h| fixed_step_error(h)).collect();
    for w in errs.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!((order - 5.0).abs() < 0.25, "observed order {order} from {errs:?}");
    }
}

#[test]
fn dense_output_is_fourth_order_and_exact_at_step_ends() {
    // Dense output of y' = y over one step: error O(h^5) locally.
    let one_step = |h: f64| {
        let opts = Dopri5Options {
            h0: Some(h),
            rtol: Tolerance::Scalar(1e6),
            atol: Tolerance::Scalar(1e6),
            ..Default::default()
        };
        let mut s = Dopri5::new(opts, &[0.0]).unwrap();
        let times = [0.5 * h];
        let tpl = [0.0];
        let mut got = 0.0;
        let mut obs = OutputAt::new(&times, true, &tpl, |_t, y: &[f64; 1]| got = y[0]).unwrap();
        let mut y = [1.0];
        s.solve(
            &mut |_t: f64, y: &[f64; 1], d: &mut [f64; 1]| d[0] = y[0],
            0.0,
            &mut y,
            h,
            &mut obs,
        )
        .unwrap();
        (got - (0.5 * h).exp()).abs()
    };
    let (e1, e2) = (one_step(0.2), one_step(0.1));
    let order = (e1 / e2).log2();
    assert!(order > 4.7, "local dense-output error order {order}");
}

struct Ground;
impl EventFunctions<[f64; 4], 1> for Ground {
    fn eval(&mut self, _t: f64, y: &[f64; 4], g: &mut [f64; 1]) {
        g[0] = y[1];
    }
    fn on_event(&mut self, _i: usize, _t: f64, _y: &[f64; 4]) -> EventAction {
        EventAction::Stop
    }
}

fn projectile(_t: f64, y: &[f64; 4], d: &mut [f64; 4]) {
    d[0] = y[2];
    d[1] = y[3];
    d[2] = 0.0;
    d[3] = -9.81;
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn forward_then_backward_returns_to_the_start(
        y0 in -2.0..2.0f64, v0 in -2.0..2.0f64, t1 in 0.5..20.0f64, tol_exp in 5..10i32
    ) {
        let tol = 10f64.powi(-tol_exp);
        let mut s = Dopri5::new(Dopri5Options::with_tolerance(tol), &[0.0; 2]).unwrap();
        let mut y = [y0, v0];
        s.integrate(&mut sho, 0.0, &mut y, t1).unwrap();
        let out = s.integrate(&mut sho, t1, &mut y, 0.0).unwrap();
        prop_assert_eq!(out.t, 0.0);
        // Global error grows at most linearly in time on the oscillator.
        let bound = 100.0 * tol * (1.0 + t1) * (1.0 + y0.abs() + v0.abs());
        prop_assert!((y[0] - y0).abs() < bound && (y[1] - v0).abs() < bound,
            "returned to {:?} from {:?}", y, [y0, v0]);
    }

    #[test]
    fn dense_output_is_continuous_across_steps(y0 in -2.0..2.0f64, mu in 0.1..3.0f64) {
        // Van der Pol: at every step boundary the interpolant of the step just finished,
        // evaluated at its end, equals the next one at its start (both equal y there up to
        // rounding).
        struct Cont { prev_end: Option<[f64; 2]>, worst: f64, scratch: [f64; 2] }
        impl Observer<[f64; 2]> for Cont {
            fn wants_dense(&self) -> bool { true }
            fn step(&mut self, s: &Step<'_, [f64; 2]>) -> Control {
                let d = s.dense.unwrap();
                d.eval_into(s.t_old, &mut self.scratch);
                if let Some(p) = self.prev_end {
                    for i in 0..2 {
                        self.worst = self.worst.max((p[i] - self.scratch[i]).abs() / (1.0 + p[i].abs()));
                    }
                }
                let mut end = [0.0; 2];
                d.eval_into(s.t, &mut end);
                let y = s.y.unwrap();
                for i in 0..2 {
                    self.worst = self.worst.max((end[i] - y[i]).abs() / (1.0 + y[i].abs()));
                }
                self.prev_end = Some(end);
                Control::Continue
            }
        }
        let mut obs = Cont { prev_end: None, worst: 0.0, scratch: [0.0; 2] };
        let mut s = Dopri5::new(Dopri5Options::with_tolerance(1e-8), &[0.0; 2]).unwrap();
        let mut y = [y0, 0.0];
        let mut f = |_t: f64, y: &[f64; 2], d: &mut [f64; 2]| {
            d[0] = y[1];
            d[1] = mu * (1.0 - y[0] * y[0]) * y[1] - y[0];
        };
        s.solve(&mut f, 0.0, &mut y, 10.0, &mut obs).unwrap();
        prop_assert!(obs.worst < 1e-13, "jump {}", obs.worst);
    }

    #[test]
    fn projectile_landing_time_matches_the_closed_form(
        h0 in 0.0..3.0f64, vx in -5.0..5.0f64, vy in 0.5..15.0f64, tol_exp in 6..10i32
    ) {
        let g = 9.81;
        // y(t) = h0 + vy t - g t^2/2 = 0.
        let t_land = (vy + (vy * vy + 2.0 * g * h0).sqrt()) / g;
        let event_tol = 10f64.powi(-tol_exp);
        let tpl = [0.0; 4];
        let mut ev = EventLocator::new(Ground, [Direction::Falling], event_tol, &tpl).unwrap();
        let mut s = Dopri5::new(Dopri5Options::with_tolerance(1e-9), &tpl).unwrap();
        // Start just above the ground so the start itself is not an event.
        let mut y = [0.0, h0 + 1e-9, vx, vy];
        let out = s.solve(&mut projectile, 0.0, &mut y, 100.0, &mut ev).unwrap();
        prop_assert!(!out.reached_end);
        prop_assert_eq!(ev.count(), 1);
        // The reported time lies past the zero by at most the event tolerance (+ the 1e-9 lift).
        let dt = out.t - t_land;
        prop_assert!(dt > -1e-9 && dt <= event_tol + 1e-9, "event at {} vs {}", out.t, t_land);
        prop_assert!(y[1] <= 1e-9);
        prop_assert!((y[0] - vx * out.t).abs() < 1e-9 * (1.0 + vx.abs() * out.t));
    }
}

#[test]
fn continuing_events_are_reported_in_time_order() {
    // Zero crossings of cos t (y[0] of the oscillator) on [0, 10]: at pi/2 + k pi.
    struct Zeros(Vec<f64>);
    impl EventFunctions<[f64; 2], 1> for Zeros {
        fn eval(&mut self, _t: f64, y: &[f64; 2], g: &mut [f64; 1]) {
            g[0] = y[0];
        }
        fn on_event(&mut self, _i: usize, t: f64, _y: &[f64; 2]) -> EventAction {
            self.0.push(t);
            EventAction::Continue
        }
    }
    let tpl = [0.0; 2];
    let mut ev = EventLocator::new(Zeros(Vec::new()), [Direction::Either], 1e-10, &tpl).unwrap();
    let mut s = Dopri5::new(Dopri5Options::with_tolerance(1e-10), &tpl).unwrap();
    let mut y = [1.0, 0.0];
    let out = s.solve(&mut sho, 0.0, &mut y, 10.0, &mut ev).unwrap();
    assert!(out.reached_end);
    let zeros = ev.into_functions().0;
    assert_eq!(zeros.len(), 3);
    for (k, t) in zeros.iter().enumerate() {
        let exact = std::f64::consts::FRAC_PI_2 + k as f64 * std::f64::consts::PI;
        assert!((t - exact).abs() < 1e-8, "zero {k}: {t} vs {exact}");
    }
}

#[test]
fn output_at_requested_times_does_not_change_the_steps() {
    let times: Vec<f64> = (0..=100).map(|i| i as f64 * 0.02).collect();
    let tpl = [0.0; 2];
    let mut plain = Dopri5::new(Dopri5Options::with_tolerance(1e-8), &tpl).unwrap();
    let mut y_plain = [1.0, 0.0];
    let s_plain = plain.integrate(&mut sho, 0.0, &mut y_plain, 2.0).unwrap().stats;
    let mut got = Vec::new();
    let mut obs = OutputAt::new(&times, true, &tpl, |t, y: &[f64; 2]| got.push((t, *y))).unwrap();
    let mut s = Dopri5::new(Dopri5Options::with_tolerance(1e-8), &tpl).unwrap();
    let mut y = [1.0, 0.0];
    let s_dense = s.solve(&mut sho, 0.0, &mut y, 2.0, &mut obs).unwrap().stats;
    assert_eq!(s_plain, s_dense);
    assert_eq!(y, y_plain);
    assert_eq!(got.len(), 101);
    assert_eq!(got[100].1, y, "the output at the end time is the final state itself");
    for (t, v) in &got {
        assert!((v[0] - t.cos()).abs() < 1e-7, "t = {t}");
    }
}

#[test]
fn observer_can_stop_inside_a_step() {
    struct StopAtOne;
    impl Observer<[f64; 2]> for StopAtOne {
        fn wants_dense(&self) -> bool {
            true
        }
        fn step(&mut self, s: &Step<'_, [f64; 2]>) -> Control {
            if s.t >= 1.0 { Control::StopAt(1.0) } else { Control::Continue }
        }
    }
    let mut s = Dopri5::new(Dopri5Options::with_tolerance(1e-9), &[0.0; 2]).unwrap();
    let mut y = [1.0, 0.0];
    let out = s.solve(&mut sho, 0.0, &mut y, 5.0, &mut StopAtOne).unwrap();
    assert_eq!(out.t, 1.0);
    assert!(!out.reached_end);
    assert!((y[0] - 1.0_f64.cos()).abs() < 1e-8);
}

#[test]
fn runtime_sized_vectors_and_nalgebra_states_agree() {
    let mut sv =
        Dopri5::new(Dopri5Options::with_tolerance(1e-8), &nalgebra::Vector2::zeros()).unwrap();
    let mut y = nalgebra::Vector2::new(1.0, 0.0);
    let f = |_t: f64, y: &nalgebra::Vector2<f64>, d: &mut nalgebra::Vector2<f64>| {
        d[0] = y[1];
        d[1] = -y[0];
    };
    let a = sv.integrate(&mut { f }, 0.0, &mut y, 3.0).unwrap().stats;
    let mut dv =
        Dopri5::new(Dopri5Options::with_tolerance(1e-8), &nalgebra::DVector::zeros(2)).unwrap();
    let mut z = nalgebra::DVector::from_vec(vec![1.0, 0.0]);
    let g = |_t: f64, y: &nalgebra::DVector<f64>, d: &mut nalgebra::DVector<f64>| {
        d[0] = y[1];
        d[1] = -y[0];
    };
    let b = dv.integrate(&mut { g }, 0.0, &mut z, 3.0).unwrap().stats;
    assert_eq!(a, b);
    assert_eq!(y.as_slice(), z.as_slice());
}

#[test]
fn per_component_tolerances_are_used() {
    // Loosening the tolerance of one component alone must not change anything when it is
    // scaled the same way; tightening one must cost steps.
    let tpl = [0.0; 2];
    let run = |atol: Vec<f64>| {
        let opts = Dopri5Options {
            rtol: Tolerance::PerComponent(vec![1e-6, 1e-6]),
            atol: Tolerance::PerComponent(atol),
            ..Default::default()
        };
        let mut s = Dopri5::new(opts, &tpl).unwrap();
        let mut y = [1.0, 0.0];
        s.integrate(&mut sho, 0.0, &mut y, 10.0).unwrap().stats
    };
    let same = run(vec![1e-6, 1e-6]);
    let mut s = Dopri5::new(Dopri5Options::with_tolerance(1e-6), &tpl).unwrap();
    let mut y = [1.0, 0.0];
    assert_eq!(s.integrate(&mut sho, 0.0, &mut y, 10.0).unwrap().stats, same);
    assert!(run(vec![1e-6, 1e-10]).nstep > same.nstep);
}

#[test]
fn bad_input_gives_typed_errors_never_panics() {
    let tpl = [0.0; 2];
    // Options.
    for (opts, name) in [
        (Dopri5Options::with_tolerance(f64::NAN), "rtol"),
        (Dopri5Options::with_tolerance(-1.0), "rtol"),
        (Dopri5Options::with_tolerance(0.0), "atol"),
        (Dopri5Options { h0: Some(0.0), ..Default::default() }, "h0"),
        (Dopri5Options { h0: Some(f64::INFINITY), ..Default::default() }, "h0"),
        (Dopri5Options { max_step: Some(-1.0), ..Default::default() }, "max_step"),
        (Dopri5Options { safety: 1.5, ..Default::default() }, "safety"),
        (Dopri5Options { beta: 0.3, ..Default::default() }, "beta"),
        (Dopri5Options { fac1: 0.0, ..Default::default() }, "fac1"),
        (Dopri5Options { fac2: 0.5, ..Default::default() }, "fac2"),
        (Dopri5Options { max_steps: 0, ..Default::default() }, "max_steps"),
        (Dopri5Options { uround: 0.0, ..Default::default() }, "uround"),
    ] {
        match Dopri5::new(opts, &tpl) {
            Err(OdeError::InvalidOption { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name}: expected InvalidOption, got {other:?}"),
        }
    }
    let opts = Dopri5Options { atol: Tolerance::PerComponent(vec![1e-6]), ..Default::default() };
    assert!(matches!(
        Dopri5::new(opts, &tpl),
        Err(OdeError::DimensionMismatch { what: "atol", expected: 2, got: 1 })
    ));

    let mut s = Dopri5::new(Dopri5Options::default(), &tpl).unwrap();
    let mut y = [f64::NAN, 0.0];
    assert!(matches!(
        s.integrate(&mut sho, 0.0, &mut y, 1.0),
        Err(OdeError::NonFiniteState { index: 0, .. })
    ));
    let mut y = [1.0, 0.0];
    assert!(matches!(
        s.integrate(&mut sho, 0.0, &mut y, f64::INFINITY),
        Err(OdeError::NonFiniteTime { .. })
    ));
    let mut dynamic = Dopri5::new(Dopri5Options::default(), &vec![0.0; 2]).unwrap();
    let mut short = vec![1.0];
    let mut f = |_t: f64, y: &Vec<f64>, d: &mut Vec<f64>| d.copy_from_slice(y);
    assert!(matches!(
        dynamic.integrate(&mut f, 0.0, &mut short, 1.0),
        Err(OdeError::DimensionMismatch { what: "state", expected: 2, got: 1 })
    ));
    // A right-hand side that is NaN at the start.
    let mut nan_rhs = |_t: f64, _y: &[f64; 2], d: &mut [f64; 2]| *d = [f64::NAN, 0.0];
    assert!(matches!(
        s.integrate(&mut nan_rhs, 0.0, &mut y, 1.0),
        Err(OdeError::NonFiniteDerivative { index: 0, .. })
    ));
    // A right-hand side that turns NaN past t = 0.5: the solver cuts the step, then gives up.
    let mut y = [1.0, 0.0];
    let mut late_nan = |t: f64, y: &[f64; 2], d: &mut [f64; 2]| {
        d[0] = y[1];
        d[1] = if t > 0.5 { f64::NAN } else { -y[0] };
    };
    let e = s.integrate(&mut late_nan, 0.0, &mut y, 1.0).unwrap_err();
    assert!(
        matches!(e, OdeError::NonFiniteErrorNorm { .. } | OdeError::StepSizeTooSmall { .. }),
        "{e:?}"
    );
    assert!(y.iter().all(|v| v.is_finite()), "the last accepted state is returned");
    // Finite-time blow-up y' = y^2 from 1 (singular at t = 1): the step size underflows.
    let mut blow = Dopri5::new(Dopri5Options::with_tolerance(1e-8), &[0.0]).unwrap();
    let mut y = [1.0];
    let e = blow
        .integrate(
            &mut |_t: f64, y: &[f64; 1], d: &mut [f64; 1]| d[0] = y[0] * y[0],
            0.0,
            &mut y,
            2.0,
        )
        .unwrap_err();
    assert!(
        matches!(e, OdeError::StepSizeTooSmall { t, .. } | OdeError::NonFiniteErrorNorm { t, .. } if (t - 1.0).abs() < 1e-3),
        "{e:?}"
    );
    // The step limit.
    let few = Dopri5Options { max_steps: 10, ..Dopri5Options::with_tolerance(1e-10) };
    let mut s = Dopri5::new(few, &tpl).unwrap();
    let mut y = [1.0, 0.0];
    assert!(matches!(
        s.integrate(&mut sho, 0.0, &mut y, 100.0),
        Err(OdeError::TooManySteps { max_steps: 10, .. })
    ));
    // Events and outputs with bad settings.
    assert!(EventLocator::new(Ground, [Direction::Falling], 0.0, &[0.0; 4]).is_err());
    assert!(OutputAt::new(&[0.0, f64::NAN], true, &tpl, |_t, _y: &[f64; 2]| {}).is_err());
    assert!(OutputAt::new(&[1.0, 0.5], true, &tpl, |_t, _y: &[f64; 2]| {}).is_err());
    // Stiffness off: Van der Pol mu = 1000 runs on without a stiffness stop.
    let opts =
        Dopri5Options { stiffness: StiffnessMode::Off, ..Dopri5Options::with_tolerance(1e-6) };
    let mut s = Dopri5::new(opts, &tpl).unwrap();
    let mut y = [2.0, 0.0];
    let mut vdp = |_t: f64, y: &[f64; 2], d: &mut [f64; 2]| {
        d[0] = y[1];
        d[1] = 1000.0 * (1.0 - y[0] * y[0]) * y[1] - y[0];
    };
    assert!(s.integrate(&mut vdp, 0.0, &mut y, 2.0).unwrap().reached_end);
}

#[test]
fn zero_length_interval_returns_the_start() {
    let mut s = Dopri5::new(Dopri5Options::default(), &[0.0; 2]).unwrap();
    let mut y = [1.0, 2.0];
    let out = s.integrate(&mut sho, 3.0, &mut y, 3.0).unwrap();
    assert_eq!(out.t, 3.0);
    assert_eq!(y, [1.0, 2.0]);
    assert_eq!(out.stats.rhs_evals, 0);
}
