//! The stiff integrator (Radau IIA, [`Integrator::Radau5`]) against the explicit one: the same
//! throws land at the same place to within their tolerances, for the paper's model and for
//! finer chains; the run-time thrower covers every supported N and refuses the others with a
//! typed error; a throw that cannot be finished within its step budget is a typed failure.
#![allow(clippy::float_cmp)] // determinism is checked bit for bit on purpose.

use gfi_ode::StiffnessMode;
use thrower_flex::{
    ACTION_DIM, AnyFlexThrower, FlexConfig, FlexError, FlexThrower, Integrator, JacobianKind,
    MAX_SEGMENTS, SUPPORTED_SEGMENTS, Variant,
};

fn limits() -> [f64; 2] {
    FlexConfig::default().velocity_limits
}

fn ramp(frac: f64) -> [f64; ACTION_DIM] {
    let v = limits();
    std::array::from_fn(|i| frac * v[i / 6] * ((i % 6) + 1) as f64 / 6.0)
}

fn whip() -> [f64; ACTION_DIM] {
    let v = limits();
    let shape = [0.9, 0.9, -0.6, -0.6, 1.0, 1.0];
    std::array::from_fn(|i| shape[i % 6] * v[i / 6])
}

fn config(segments: usize, variant: Variant, integrator: Integrator, tol: f64) -> FlexConfig {
    let mut c = FlexConfig::default();
    c.stick.segments = segments;
    c.stick.variant = variant;
    c.integrator = integrator;
    c.tolerance = tol;
    c.stiffness = StiffnessMode::Off;
    c.max_steps = 2_000_000;
    c
}

fn landing(c: FlexConfig, a: &[f64; ACTION_DIM]) -> f64 {
    AnyFlexThrower::new(c).unwrap().throw(a).unwrap().landing_mm
}

#[test]
fn radau_and_dopri_land_together_on_the_paper_model_and_finer_chains() {
    // Tight tolerances on both: the two methods' landings must agree far below a millimetre.
    for (n, variant) in [(3, Variant::P), (4, Variant::C), (6, Variant::C2k), (12, Variant::C2k)] {
        for (name, a) in [("ramp", ramp(0.6)), ("whip", whip())] {
            let explicit = landing(config(n, variant, Integrator::Dopri5, 1e-10), &a);
            let stiff = landing(config(n, variant, Integrator::Radau5, 1e-10), &a);
            assert!(
                (explicit - stiff).abs() < 0.05,
                "N = {n} {variant:?} {name}: Dopri5 {explicit} mm, Radau5 {stiff} mm"
            );
        }
    }
}

#[test]
fn the_stiff_landing_converges_in_tolerance() {
    // At N = 16 (beyond the explicit method's reach) the landing at the loose tolerance of the
    // converged preset is within 1 mm of the landing at a 10⁵ times tighter one.
    let a = whip();
    let tight = landing(config(16, Variant::C2k, Integrator::Radau5, 1e-9), &a);
    let loose = landing(config(16, Variant::C2k, Integrator::Radau5, 1e-4), &a);
    assert!((tight - loose).abs() < 1.0, "tight {tight} mm, loose {loose} mm");
}

#[test]
fn the_analytic_and_the_finite_difference_jacobian_land_together() {
    // The Jacobian only steers the simplified Newton iteration: the landings of the two agree
    // far below a millimetre (measured: ≤ 1.1e-2 mm, N = 32 ramp; ≤ 1.5e-4 mm
    // on the others), on every variant, with a cup with walls
    // (the sliding phase keeps finite differences) and with a ball of radius 1 cm (seated off
    // the tip, finite differences too), and the analytic one saves right-hand sides.
    let cases = [
        (3, Variant::P, 0.0, 0.0),
        (6, Variant::C, 0.0, 0.0),
        (8, Variant::C2k, 0.0, 0.0),
        (16, Variant::C2k, 0.0, 0.0),
        (32, Variant::C2k, 0.0, 0.0),
        (12, Variant::P, 0.02, 0.0),
        (12, Variant::C2k, 0.02, 0.01),
    ];
    for (n, variant, depth, ball_radius) in cases {
        for (name, a) in [("ramp", ramp(0.6)), ("whip", whip())] {
            let mut c = config(n, variant, Integrator::Radau5, 1e-5);
            c.cup.depth = depth;
            c.cup.ball_radius = ball_radius;
            c.horizon = 3.0;
            let mut fd = c.clone();
            fd.jacobian = JacobianKind::FiniteDifference;
            let an = AnyFlexThrower::new(c).unwrap().throw(&a).unwrap();
            let fd = AnyFlexThrower::new(fd).unwrap().throw(&a).unwrap();
            assert!(
                (an.landing_mm - fd.landing_mm).abs() < 0.05,
                "N = {n} {variant:?} depth {depth} {name}: analytic {} mm, finite differences {} mm",
                an.landing_mm,
                fd.landing_mm
            );
            assert_eq!(
                (an.releases, an.recaptures, an.lifts, an.reseats),
                (fd.releases, fd.recaptures, fd.lifts, fd.reseats),
                "N = {n} {variant:?} depth {depth} {name}"
            );
            assert!(an.stats.rhs_evals < fd.stats.rhs_evals, "N = {n} {variant:?} {name}");
        }
    }
}

#[test]
fn the_stiff_integrator_takes_far_fewer_right_hand_sides_at_large_n() {
    let a = ramp(0.6);
    let mut explicit =
        AnyFlexThrower::new(config(12, Variant::C2k, Integrator::Dopri5, 1e-6)).unwrap();
    let mut stiff =
        AnyFlexThrower::new(config(12, Variant::C2k, Integrator::Radau5, 1e-6)).unwrap();
    let e = explicit.throw(&a).unwrap().stats;
    let s = stiff.throw(&a).unwrap().stats;
    assert!(s.jacobians > 0 && s.factorisations > 0 && e.jacobians == 0);
    assert!(
        5 * s.rhs_evals < e.rhs_evals,
        "Radau5 {} vs Dopri5 {} evaluations",
        s.rhs_evals,
        e.rhs_evals
    );
}

#[test]
fn radau_throws_are_bit_reproducible_and_the_fixed_and_runtime_throwers_agree() {
    let c = config(16, Variant::C2k, Integrator::Radau5, 1e-5);
    let mut fixed = FlexThrower::<16>::new(c.clone()).unwrap();
    let mut any = AnyFlexThrower::new(c).unwrap();
    let a = whip();
    let r1 = fixed.throw(&a).unwrap();
    let r2 = fixed.throw(&a).unwrap();
    let r3 = any.throw(&a).unwrap();
    assert_eq!(r1.landing_mm.to_bits(), r2.landing_mm.to_bits());
    assert_eq!(r1.landing_mm.to_bits(), r3.landing_mm.to_bits());
    assert_eq!(r1.stats, r3.stats);
    assert_eq!(any.segments(), 16);
}

#[test]
fn every_supported_segment_count_builds_and_others_are_typed_errors() {
    for &n in &SUPPORTED_SEGMENTS {
        let variant = if n < 2 { Variant::C2k } else { Variant::P };
        let t = AnyFlexThrower::new(config(n, variant, Integrator::Radau5, 1e-5)).unwrap();
        assert_eq!(t.segments(), n);
    }
    assert_eq!(*SUPPORTED_SEGMENTS.last().unwrap(), MAX_SEGMENTS);
    for n in [0, 5, 7, 63, MAX_SEGMENTS + 1, 1000] {
        match AnyFlexThrower::new(config(n, Variant::C2k, Integrator::Radau5, 1e-5)) {
            Err(FlexError::InvalidSegments { segments, .. }) => assert_eq!(segments, n),
            other => panic!("N = {n}: expected InvalidSegments, got {other:?}"),
        }
    }
    // Variant P needs a free segment.
    match AnyFlexThrower::new(config(1, Variant::P, Integrator::Radau5, 1e-5)) {
        Err(FlexError::InvalidSegments { segments: 1, .. }) => {}
        other => panic!("expected InvalidSegments, got {other:?}"),
    }
}

#[test]
fn a_stiff_throw_over_its_step_budget_is_a_typed_failure() {
    let mut c = config(32, Variant::C2k, Integrator::Radau5, 1e-6);
    c.max_steps = 20;
    let mut t = AnyFlexThrower::new(c).unwrap();
    match t.throw(&whip()) {
        Err(FlexError::Integration { source: gfi_ode::OdeError::TooManySteps { .. }, .. }) => {}
        other => panic!("expected a step-budget failure, got {other:?}"),
    }
}

#[test]
fn a_horizon_shorter_than_the_command_is_a_typed_failure_of_the_throw() {
    // The command lasts 6 x 0.2 s; a horizon of 0.5 s ends while the ball is still in the cup
    // (the explicit path's own tests cover the same for N = 3).
    let mut c = FlexConfig::converged();
    c.horizon = 0.5;
    let mut t = AnyFlexThrower::new(c).unwrap();
    match t.throw(&whip()) {
        Err(FlexError::NeverReleased { horizon, .. }) => assert_eq!(horizon, 0.5),
        other => panic!("expected NeverReleased, got {other:?}"),
    }
}
