//! The rigid throwers against closed forms and an independent path: the spec's teacher ramps,
//! ballistic flight, the general puma-rccl schedule + planar-arm evaluation, gradients against
//! finite differences, and typed errors.
#![allow(clippy::float_cmp)] // exact zeros and identities are the point of several checks.

use proptest::prelude::*;
use puma_rccl::{Interpolation, PlanarArm};
use thrower_rigid::{RigidConfig, STEPS, ThrowError, Thrower1d, Thrower2d};

fn ramp(c: f64) -> [f64; 12] {
    let mut a = [0.0; 12];
    for k in 0..STEPS {
        a[k] = c * (k + 1) as f64 / 6.0;
    }
    a
}

#[test]
fn teacher_ramps_land_where_the_spec_checked() {
    // rigid-and-gfi-spec.md §4.6: shoulder-only ramps c = −1.0, −1.5, −2.0 rad/s land at
    // 1.01 / 1.88 / 2.23 m with efforts 29 / 66 / 117; the effort is 7c²/(6T²) in closed form.
    let t = Thrower1d::new(RigidConfig::default()).unwrap();
    for (c, land_m) in [(-1.0, 1.01), (-1.5, 1.88), (-2.0, 2.23)] {
        let th = t.throw(&ramp(c)).unwrap();
        assert!(
            (th.landing_mm[0] / 1000.0 - land_m).abs() < 0.005,
            "c = {c}: {} mm",
            th.landing_mm[0]
        );
        let closed = 7.0 * c * c / 6.0 / (0.2 * 0.2);
        assert!((th.effort - closed).abs() < 1e-9, "effort {} vs {closed}", th.effort);
        assert_eq!(th.landing_mm[1], 0.0);
    }
}

#[test]
fn at_rest_the_ball_drops_from_the_start_pose() {
    // No motion: released at rest from the start pose, it falls straight down.
    let cfg = RigidConfig::default();
    let t = Thrower1d::new(cfg.clone()).unwrap();
    let th = t.throw(&[0.0; 12]).unwrap();
    let arm = cfg.arm;
    let x = (arm.upper_arm + arm.forearm) * 135f64.to_radians().cos();
    let z = arm.shoulder_height + (arm.upper_arm + arm.forearm) * 135f64.to_radians().sin();
    assert!((th.landing_mm[0] - 1000.0 * x).abs() < 1e-9);
    assert!((th.flight_time - (2.0 * z / 9.81).sqrt()).abs() < 1e-12);
    assert_eq!(th.effort, 0.0);
}

/// The same throw through puma-rccl's schedule and planar arm, and the textbook flight formula.
fn independent(cfg: &RigidConfig, a: &[f64], joints: usize) -> [f64; 2] {
    let start: Vec<f64> = if joints == 2 { cfg.start[1..].to_vec() } else { cfg.start.to_vec() };
    let s = puma_rccl::VelocitySchedule::new(&start, a, STEPS, cfg.step_time, cfg.interpolation)
        .unwrap();
    let tau = match cfg.interpolation {
        Interpolation::PiecewiseConstant => 0.0,
        Interpolation::Cubic { tau } | Interpolation::Quintic { tau } => tau,
    };
    // Just before the release instant the velocity is the last setpoint.
    let t_rel = STEPS as f64 * cfg.step_time - tau - 1e-12;
    let mut q = cfg.start;
    let mut w = [0.0; 3];
    for j in 0..joints {
        let st = s.joint_state(j, t_rel).unwrap();
        let aj = if joints == 2 { j + 1 } else { j };
        q[aj] = st.q;
        w[aj] = st.qd;
    }
    let h = cfg.arm.hand(q, w, [0.0; 3]);
    let (p, v) = (h.position, h.velocity);
    let tf = (v[2] + (v[2] * v[2] + 2.0 * cfg.gravity * p[2]).sqrt()) / cfg.gravity;
    [1000.0 * (p[0] + v[0] * tf), 1000.0 * (p[1] + v[1] * tf)]
}

fn action12() -> impl Strategy<Value = [f64; 12]> {
    prop::array::uniform12(-6.0..6.0f64)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn fast_path_equals_the_general_schedule_path(a in action12(), blend in 0usize..3) {
        let interpolation = [Interpolation::PiecewiseConstant, Interpolation::Cubic { tau: 0.05 }, Interpolation::Quintic { tau: 0.08 }][blend];
        let cfg = RigidConfig { interpolation, ..RigidConfig::default() };
        let t = Thrower1d::new(cfg.clone()).unwrap();
        let th = t.throw(&a).unwrap();
        prop_assume!(th.release_position[2] > 0.0);
        let ind = independent(&cfg, &a, 2);
        prop_assert!((th.landing_mm[0] - ind[0]).abs() < 1e-6 * (1.0 + ind[0].abs()), "{} vs {}", th.landing_mm[0], ind[0]);
        // The effort equals puma-rccl's discrete effort.
        let s = t.schedule(&a).unwrap();
        prop_assert!((th.effort - s.discrete_effort()).abs() < 1e-9 * (1.0 + th.effort));
    }

    #[test]
    fn gradients_match_finite_differences_1d(a in action12(), blend in any::<bool>()) {
        let mut cfg = RigidConfig::default();
        if blend { cfg.interpolation = Interpolation::Quintic { tau: 0.05 }; }
        cfg.v_max = 10.0; // room for the difference steps
        let t = Thrower1d::new(cfg).unwrap();
        let g = t.throw_with_gradient(&a).unwrap();
        prop_assume!(g.throw.release_position[2] > 0.01);
        let h = 1e-6;
        for i in 0..12 {
            let (mut ap, mut am) = (a, a);
            ap[i] += h;
            am[i] -= h;
            let (tp, tm) = (t.throw(&ap).unwrap(), t.throw(&am).unwrap());
            let dl = (tp.landing_mm[0] - tm.landing_mm[0]) / (2.0 * h);
            let de = (tp.effort - tm.effort) / (2.0 * h);
            prop_assert!((g.landing[0][i] - dl).abs() < 1e-4 * (1.0 + dl.abs()), "landing d/da{}: {} vs {}", i, g.landing[0][i], dl);
            prop_assert!((g.effort[i] - de).abs() < 1e-5 * (1.0 + de.abs()), "effort d/da{}: {} vs {}", i, g.effort[i], de);
        }
    }

    #[test]
    fn gradients_match_finite_differences_2d(a in prop::array::uniform18(-6.0..6.0f64)) {
        let cfg = RigidConfig { v_max: 10.0, ..RigidConfig::default() };
        let t = Thrower2d::new(cfg.clone()).unwrap();
        let g = t.throw_with_gradient(&a).unwrap();
        prop_assume!(g.throw.release_position[2] > 0.01);
        let ind = independent(&cfg, &a, 3);
        for c in 0..2 {
            prop_assert!((g.throw.landing_mm[c] - ind[c]).abs() < 1e-6 * (1.0 + ind[c].abs()));
        }
        let h = 1e-6;
        for i in 0..18 {
            let (mut ap, mut am) = (a, a);
            ap[i] += h;
            am[i] -= h;
            let (tp, tm) = (t.throw(&ap).unwrap(), t.throw(&am).unwrap());
            for c in 0..2 {
                let d = (tp.landing_mm[c] - tm.landing_mm[c]) / (2.0 * h);
                prop_assert!((g.landing[c][i] - d).abs() < 1e-4 * (1.0 + d.abs()), "c{} i{}: {} vs {}", c, i, g.landing[c][i], d);
            }
            let de = (tp.effort - tm.effort) / (2.0 * h);
            prop_assert!((g.effort[i] - de).abs() < 1e-5 * (1.0 + de.abs()));
        }
    }
}

#[test]
fn the_waist_turns_the_throw_and_keeps_its_length() {
    // A constant waist velocity turns the arm's plane; a waist motion that ends at rest (the
    // last setpoint 0) leaves the release velocity in the plane, so the landing point is the
    // 1-d one rotated by the final waist angle.
    let t1 = Thrower1d::new(RigidConfig::default()).unwrap();
    let t2 = Thrower2d::new(RigidConfig::default()).unwrap();
    let mut a2 = [0.0; 18];
    a2[..5].copy_from_slice(&[0.5, 0.5, 0.5, 0.5, 0.5]);
    a2[6..].copy_from_slice(&ramp(-1.5));
    let one = t1.throw(&ramp(-1.5)).unwrap();
    let two = t2.throw(&a2).unwrap();
    let yaw: f64 = 0.2 * 2.5;
    assert!((two.landing_mm[0] - one.landing_mm[0] * yaw.cos()).abs() < 1e-9);
    assert!((two.landing_mm[1] - one.landing_mm[0] * yaw.sin()).abs() < 1e-9);
}

#[test]
fn bad_input_gives_typed_errors() {
    let t = Thrower1d::new(RigidConfig::default()).unwrap();
    let mut a = [0.0; 12];
    a[3] = f64::NAN;
    assert!(matches!(t.throw(&a), Err(ThrowError::NonFiniteAction { index: 3, .. })));
    a[3] = f64::INFINITY;
    assert!(matches!(t.throw(&a), Err(ThrowError::NonFiniteAction { index: 3, .. })));
    a[3] = 6.5;
    assert!(
        matches!(t.throw(&a), Err(ThrowError::ActionOutOfRange { index: 3, value, limit }) if value == 6.5 && limit == 6.0)
    );
    assert!(t.throw_with_gradient(&a).is_err());
    // Without gravity a ball thrown level or upward never lands.
    let no_g = Thrower1d::new(RigidConfig { gravity: 0.0, ..RigidConfig::default() }).unwrap();
    assert!(matches!(no_g.throw(&[0.0; 12]), Err(ThrowError::NeverLands { .. })));
    // ... but one thrown downward does, at z = 0 along a straight line.
    let down = ramp(-2.0);
    let th = no_g.throw(&down).unwrap();
    let (p, v) = (th.release_position, th.release_velocity);
    assert!(v[2] < 0.0);
    assert!((th.landing_mm[0] - 1000.0 * (p[0] - v[0] * p[2] / v[2])).abs() < 1e-9);
    // Bad configurations.
    for cfg in [
        RigidConfig { gravity: -1.0, ..RigidConfig::default() },
        RigidConfig { step_time: 0.0, ..RigidConfig::default() },
        RigidConfig { v_max: f64::NAN, ..RigidConfig::default() },
        RigidConfig { start: [0.0, f64::NAN, 0.0], ..RigidConfig::default() },
        RigidConfig { interpolation: Interpolation::Cubic { tau: 0.15 }, ..RigidConfig::default() },
        RigidConfig {
            arm: PlanarArm { shoulder_height: 1.5, upper_arm: 0.0, forearm: 0.8 },
            ..RigidConfig::default()
        },
    ] {
        assert!(Thrower1d::new(cfg).is_err());
    }
    // Through the plant interface a bad action is a failure, not a panic.
    use gfi_core::Plant;
    let mut p = t.clone();
    assert!(p.execute(&[f64::NAN; 12]).is_err());
    assert!(p.execute(&ramp(-1.0)).is_ok());
    assert_eq!(p.predicted_effort(&ramp(-1.0)), Some(p.throw(&ramp(-1.0)).unwrap().effort));
}

#[test]
fn a_hand_below_the_floor_lands_where_it_is() {
    // A low shoulder and an arm swung down: the release point is under the floor.
    let cfg = RigidConfig {
        arm: PlanarArm { shoulder_height: 0.5, upper_arm: 0.65, forearm: 0.8 },
        ..RigidConfig::default()
    };
    let t = Thrower1d::new(cfg).unwrap();
    // From 135°, +0.785 rad/s for 1.2 s brings the straight arm to ~189°... swing to pointing down.
    let a = [2.0, 2.0, 2.0, 2.0, 2.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let th = t.throw(&a).unwrap();
    assert!(th.release_position[2] <= 0.0);
    assert_eq!(th.flight_time, 0.0);
    assert_eq!(th.landing_mm[0], 1000.0 * th.release_position[0]);
    let g = t.throw_with_gradient(&a).unwrap();
    assert!(g.landing[0].iter().all(|v| v.is_finite()));
}
