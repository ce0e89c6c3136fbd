//! Properties of the kinematics and the schedules: derivatives against finite differences,
//! closed-form schedule identities, effort against quadrature, limits, and typed errors.
#![allow(clippy::float_cmp)] // exact equalities below are the point (closed-form identities).

use proptest::prelude::*;
use puma_rccl::{
    Interpolation, JointLimits, LimitPolicy, PlanarArm, PumaError, VelocitySchedule,
    peak_blend_slope, puma560, puma760,
};

fn interp_strategy() -> impl Strategy<Value = Interpolation> {
    prop_oneof![
        Just(Interpolation::PiecewiseConstant),
        (0.01..0.1f64).prop_map(|tau| Interpolation::Cubic { tau }),
        (0.01..0.1f64).prop_map(|tau| Interpolation::Quintic { tau }),
    ]
}

fn q6() -> impl Strategy<Value = [f64; 6]> {
    prop::array::uniform6(-2.0..2.0f64)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn tool_velocity_and_acceleration_match_finite_differences(
        q in q6(), qd in q6(), qdd in q6(), use_760 in any::<bool>()
    ) {
        let arm = if use_760 { puma760() } else { puma560() };
        // Along q(t) = q + qd t + qdd t²/2 at t = 0.
        let at = |t: f64| {
            let qt: [f64; 6] = std::array::from_fn(|i| q[i] + qd[i] * t + 0.5 * qdd[i] * t * t);
            arm.tool_state(&qt, &[0.0; 6], &[0.0; 6]).unwrap().position
        };
        let s = arm.tool_state(&q, &qd, &qdd).unwrap();
        let h = 1e-4;
        let v_fd = (at(h) - at(-h)) / (2.0 * h);
        let a_fd = (at(h) - 2.0 * at(0.0) + at(-h)) / (h * h);
        prop_assert!((s.velocity - v_fd).norm() < 1e-6 * (1.0 + v_fd.norm()), "v {} vs {}", s.velocity, v_fd);
        prop_assert!((s.acceleration - a_fd).norm() < 1e-4 * (1.0 + a_fd.norm()), "a {} vs {}", s.acceleration, a_fd);
        // Angular velocity: R' R^T = [w]x.
        let rot = |t: f64| {
            let qt: [f64; 6] = std::array::from_fn(|i| q[i] + qd[i] * t + 0.5 * qdd[i] * t * t);
            arm.pose(&qt).unwrap().fixed_view::<3, 3>(0, 0).into_owned()
        };
        let rdot = (rot(h) - rot(-h)) / (2.0 * h);
        let wx = rdot * rot(0.0).transpose();
        let w_fd = nalgebra::Vector3::new(wx[(2, 1)], wx[(0, 2)], wx[(1, 0)]);
        prop_assert!((s.angular_velocity - w_fd).norm() < 1e-6 * (1.0 + w_fd.norm()));
    }

    #[test]
    fn planar_angle_rate_and_acceleration_match_finite_differences(
        q in q6(), qd in q6(), qdd in q6()
    ) {
        // The flexible thrower's reduction: q1 = q4 = q6 = 0 and not moving.
        let mut q = q; let mut qd = qd; let mut qdd = qdd;
        for i in [0, 3, 5] { q[i] = 0.0; qd[i] = 0.0; qdd[i] = 0.0; }
        let arm = puma760();
        let at = |t: f64| {
            let qt: [f64; 6] = std::array::from_fn(|i| q[i] + qd[i] * t + 0.5 * qdd[i] * t * t);
            arm.planar_tool_state(0.0, &qt, &[0.0; 6], &[0.0; 6]).unwrap()
        };
        let s = arm.planar_tool_state(0.0, &q, &qd, &qdd).unwrap();
        prop_assert!((s.angle_rate - (qd[1] + qd[2] + qd[4])).abs() < 1e-12);
        prop_assert!((s.angle_accel - (qdd[1] + qdd[2] + qdd[4])).abs() < 1e-12);
        let h = 1e-4;
        let rd = (at(h).r - at(-h).r) / (2.0 * h);
        let zdd = (at(h).z - 2.0 * at(0.0).z + at(-h).z) / (h * h);
        prop_assert!((s.r_dot - rd).abs() < 1e-6 * (1.0 + rd.abs()));
        prop_assert!((s.z_ddot - zdd).abs() < 1e-4 * (1.0 + zdd.abs()));
    }

    #[test]
    fn planar_arm_derivatives_match_finite_differences(
        q in prop::array::uniform3(-3.0..3.0f64),
        qd in prop::array::uniform3(-6.0..6.0f64),
        qdd in prop::array::uniform3(-30.0..30.0f64),
    ) {
        let arm = PlanarArm { shoulder_height: 1.5, upper_arm: 0.65, forearm: 0.8 };
        let at = |t: f64| {
            let qt: [f64; 3] = std::array::from_fn(|i| q[i] + qd[i] * t + 0.5 * qdd[i] * t * t);
            arm.hand(qt, [0.0; 3], [0.0; 3]).position
        };
        let s = arm.hand(q, qd, qdd);
        let h = 1e-4;
        let hv = 1e-5;
        for k in 0..3 {
            let v = (at(hv)[k] - at(-hv)[k]) / (2.0 * hv);
            let a = (at(h)[k] - 2.0 * at(0.0)[k] + at(-h)[k]) / (h * h);
            prop_assert!((s.velocity[k] - v).abs() < 1e-6 * (1.0 + v.abs()), "v{}", k);
            prop_assert!((s.acceleration[k] - a).abs() < 2e-3 * (1.0 + a.abs()), "a{}", k);
        }
    }

    #[test]
    fn final_position_is_start_plus_t_sum_exactly_for_every_blend(
        v in prop::collection::vec(-6.0..6.0f64, 12), q0 in prop::array::uniform2(-3.0..3.0f64),
        interp in interp_strategy()
    ) {
        let s = VelocitySchedule::paper_default(&q0, &v, interp).unwrap();
        let (_, t_end) = s.span();
        for j in 0..2 {
            let mut sum = 0.0;
            for k in 0..6 { sum += v[j * 6 + k]; }
            let want = q0[j] + 0.2 * sum;
            prop_assert_eq!(s.final_position(j).unwrap(), want);
            prop_assert_eq!(s.joint_state(j, t_end).unwrap().q, want);
            prop_assert_eq!(s.joint_state(j, t_end + 1.0).unwrap().q, want);
            prop_assert_eq!(s.joint_state(j, t_end + 1.0).unwrap().qd, 0.0);
        }
    }

    #[test]
    fn smooth_blends_are_continuous_and_consistent(
        v in prop::collection::vec(-6.0..6.0f64, 12), tau in 0.02..0.1f64, quintic in any::<bool>()
    ) {
        let interp = if quintic { Interpolation::Quintic { tau } } else { Interpolation::Cubic { tau } };
        let s = VelocitySchedule::paper_default(&[0.3, -0.2], &v, interp).unwrap();
        let (t0, t1) = s.span();
        let n = 4000;
        let dt = (t1 - t0 + 0.2) / n as f64;
        let eps = 1e-7;
        for j in 0..2 {
            let scale = 1.0 + v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            // |dv| <= 2 scale at a boundary; max of the blend's 1st, 2nd, 3rd derivatives: 15/8, 6, 60.
            let peak_a = 2.0 * scale * 1.875 / (2.0 * tau);
            for i in 0..=n {
                let t = t0 - 0.1 + i as f64 * dt;
                let (a, b) = (s.joint_state(j, t - eps).unwrap(), s.joint_state(j, t + eps).unwrap());
                // Position, velocity (and acceleration for both blends) continuous: the jump
                // over 2 eps is bounded by the next derivative times 2 eps.
                prop_assert!((a.q - b.q).abs() < 3.0 * eps * scale, "q jump at {}", t);
                prop_assert!((a.qd - b.qd).abs() < 3.0 * eps * peak_a, "v jump at {}", t);
                let jmax = 2.0 * scale * 6.0 / (4.0 * tau * tau);
                prop_assert!((a.qdd - b.qdd).abs() < 3.0 * eps * jmax, "a jump at {}", t);
                if quintic {
                    let (ja, jb) = (a.jerk.unwrap(), b.jerk.unwrap());
                    let snap = 2.0 * scale * 60.0 / (8.0 * tau * tau * tau);
                    prop_assert!((ja - jb).abs() < 3.0 * eps * snap, "jerk jump at {}", t);
                }
                // qd is the derivative of q; qdd of qd.
                let c = s.joint_state(j, t).unwrap();
                let qd_fd = (b.q - a.q) / (2.0 * eps);
                prop_assert!((c.qd - qd_fd).abs() < 1e-5 * scale, "qd at {}", t);
                let qdd_fd = (b.qd - a.qd) / (2.0 * eps);
                prop_assert!((c.qdd - qdd_fd).abs() < 1e-4 * peak_a, "qdd at {}", t);
            }
        }
    }

    #[test]
    fn positions_stay_within_the_boundary_positions(
        v in prop::collection::vec(-6.0..6.0f64, 6), interp in interp_strategy()
    ) {
        let s = VelocitySchedule::paper_default(&[0.0], &v, interp).unwrap();
        let mut lo = 0.0f64;
        let mut hi = 0.0f64;
        let mut q = 0.0;
        for vk in &v { q += 0.2 * vk; lo = lo.min(q); hi = hi.max(q); }
        let (t0, t1) = s.span();
        for i in 0..=3000 {
            let t = t0 + (t1 - t0) * i as f64 / 3000.0;
            let x = s.joint_state(0, t).unwrap().q;
            prop_assert!(x >= lo - 1e-12 && x <= hi + 1e-12, "q({}) = {} outside [{}, {}]", t, x, lo, hi);
        }
    }

    #[test]
    fn reused_schedules_equal_new_ones_bit_for_bit(
        v0 in prop::collection::vec(-3.0..3.0f64, 12),
        v1 in prop::collection::vec(-3.0..3.0f64, 12),
        interp in interp_strategy(),
        clip in any::<bool>(),
    ) {
        // set_setpoints + enforce_limits_counted on a reused schedule give exactly what a new
        // schedule + enforce_limits give, counts included.
        let arm = puma760();
        let limits = JointLimits::of_arm(&arm, &[2, 4]).unwrap();
        let policy = if clip { LimitPolicy::Clip } else { LimitPolicy::Reject };
        let start = [-1.5, 0.7];
        let mut reused = VelocitySchedule::paper_default(&start, &v0, interp).unwrap();
        reused.set_setpoints(&v1).unwrap();
        let mut fresh = VelocitySchedule::paper_default(&start, &v1, interp).unwrap();
        prop_assert_eq!(&reused, &fresh);
        let counted = reused.enforce_limits_counted(&limits, policy);
        let listed = fresh.enforce_limits(&limits, policy);
        match (counted, listed) {
            (Ok(n), Ok(list)) => prop_assert_eq!(n, list.len()),
            (Err(a), Err(b)) => prop_assert_eq!(a, b),
            (a, b) => prop_assert!(false, "{:?} vs {:?}", a, b),
        }
        prop_assert_eq!(&reused, &fresh);
        let (t0, t1) = fresh.span();
        for i in 0..=50 {
            let t = t0 + (t1 - t0) * i as f64 / 50.0;
            for j in 0..2 {
                prop_assert_eq!(reused.joint_state(j, t).unwrap(), fresh.joint_state(j, t).unwrap());
            }
        }
    }

    #[test]
    fn peak_acceleration_is_the_closed_form(
        v in prop::collection::vec(-6.0..6.0f64, 6), tau in 0.02..0.1f64, quintic in any::<bool>()
    ) {
        let interp = if quintic { Interpolation::Quintic { tau } } else { Interpolation::Cubic { tau } };
        let s = VelocitySchedule::paper_default(&[0.0], &v, interp).unwrap();
        let mut max_dv = 0.0f64;
        for b in 0..=6 {
            max_dv = max_dv.max((s.setpoint(0, b).unwrap() - s.setpoint(0, b - 1).unwrap()).abs());
        }
        let want = peak_blend_slope(interp).unwrap() * max_dv / (2.0 * tau);
        // The peak sits at each blend's centre, the boundary itself.
        let peak = (0..=6).map(|b| s.joint_state(0, b as f64 * 0.2).unwrap().qdd.abs()).fold(0.0, f64::max);
        prop_assert!((peak - want).abs() <= 1e-12 * want.max(1.0), "{} vs {}", peak, want);
        // Nowhere larger.
        let (t0, t1) = s.span();
        for i in 0..2000 {
            let t = t0 + (t1 - t0) * i as f64 / 2000.0;
            prop_assert!(s.joint_state(0, t).unwrap().qdd.abs() <= want * (1.0 + 1e-12));
        }
    }

    #[test]
    fn continuous_effort_equals_quadrature(
        v in prop::collection::vec(-6.0..6.0f64, 12), tau in 0.02..0.1f64, quintic in any::<bool>()
    ) {
        let interp = if quintic { Interpolation::Quintic { tau } } else { Interpolation::Cubic { tau } };
        let s = VelocitySchedule::paper_default(&[0.0, 0.0], &v, interp).unwrap();
        // Composite Simpson over each blend (the integrand is a polynomial there).
        let mut quad = 0.0;
        for j in 0..2 {
            for b in 0..=6 {
                let (a, c) = (b as f64 * 0.2 - tau, b as f64 * 0.2 + tau);
                let m = 2000;
                let h = (c - a) / m as f64;
                let f = |t: f64| { let x = s.joint_state(j, t).unwrap().qdd; x * x };
                let mut acc = f(a) + f(c);
                for i in 1..m { acc += if i % 2 == 1 { 4.0 } else { 2.0 } * f(a + i as f64 * h); }
                quad += acc * h / 3.0;
            }
        }
        let closed = s.continuous_effort().unwrap();
        prop_assert!((quad - closed).abs() < 1e-9 * closed.max(1.0), "{} vs {}", quad, closed);
    }
}

#[test]
fn reference_note_example() {
    // v = [1, -0.5, 2, 2.5, -1, 1.5] rad/s: q_end = 1.1 rad; peak |a| 52.5 (cubic) and 65.625
    // (quintic) rad/s² at tau = 50 ms.
    let v = [1.0, -0.5, 2.0, 2.5, -1.0, 1.5];
    for (interp, peak) in
        [(Interpolation::Cubic { tau: 0.05 }, 52.5), (Interpolation::Quintic { tau: 0.05 }, 65.625)]
    {
        let s = VelocitySchedule::paper_default(&[0.0], &v, interp).unwrap();
        assert!((s.final_position(0).unwrap() - 1.1).abs() < 1e-15);
        let got = (0..=6)
            .map(|b| s.joint_state(0, b as f64 * 0.2).unwrap().qdd.abs())
            .fold(0.0, f64::max);
        assert!((got - peak).abs() < 1e-9, "{got} vs {peak}");
    }
}

#[test]
fn discrete_effort_counts_the_start_and_the_stop() {
    // One joint, v = [1, 1, 1, 1, 1, 1]: transitions 0->1 and 1->0 only: 2 * (1/0.2)^2 = 50.
    let s = VelocitySchedule::paper_default(&[0.0], &[1.0; 6], Interpolation::PiecewiseConstant)
        .unwrap();
    assert!((s.discrete_effort() - 50.0).abs() < 1e-12);
    assert_eq!(s.continuous_effort(), Err(PumaError::InfiniteContinuousEffort));
    // Per transition, continuous = discrete * c * T^2 / (2 tau).
    let c = VelocitySchedule::paper_default(&[0.0], &[1.0; 6], Interpolation::Cubic { tau: 0.05 })
        .unwrap();
    let want = 50.0 * 1.2 * 0.04 / 0.1;
    assert!((c.continuous_effort().unwrap() - want).abs() < 1e-12);
}

#[test]
fn piecewise_constant_positions_are_exact_at_boundaries() {
    let v = [0.5, 1.0, -2.0, 3.0, 0.0, 1.0];
    let s = VelocitySchedule::paper_default(&[0.1], &v, Interpolation::PiecewiseConstant).unwrap();
    let mut q = 0.1;
    let mut sum = 0.0;
    for (k, vk) in v.iter().enumerate() {
        assert_eq!(s.joint_state(0, k as f64 * 0.2).unwrap().q, q, "boundary {k}");
        assert_eq!(s.joint_state(0, k as f64 * 0.2 + 0.1).unwrap().qd, *vk);
        sum += vk;
        q = 0.1 + 0.2 * sum;
    }
}

#[test]
fn limits_reject_naming_joint_step_and_value() {
    let arm = puma560();
    let limits = JointLimits::of_arm(&arm, &[1, 2]).unwrap();
    // Joint 2's limit is 95 deg/s = 1.658 rad/s.
    let mut v = [0.0; 12];
    v[3] = 2.0;
    let mut s = VelocitySchedule::paper_default(&[0.5, -0.5], &v, Interpolation::PiecewiseConstant)
        .unwrap();
    match s.enforce_limits(&limits, LimitPolicy::Reject) {
        Err(PumaError::VelocityLimit { joint: 0, step: 3, value, limit }) => {
            assert_eq!(value, 2.0);
            assert!((limit - 95f64.to_radians()).abs() < 1e-15);
        }
        other => panic!("{other:?}"),
    }
    let clipped = s.enforce_limits(&limits, LimitPolicy::Clip).unwrap();
    assert_eq!(clipped.len(), 1);
    assert_eq!((clipped[0].joint, clipped[0].step, clipped[0].from), (0, 3, 2.0));
    assert!((s.setpoint(0, 3).unwrap() - 95f64.to_radians()).abs() < 1e-15);
    assert!((s.final_position(0).unwrap() - (0.5 + 0.2 * 95f64.to_radians())).abs() < 1e-15);

    // Position: joint 3 (index 1 here) range is [-225, 45] deg; drive it past 45 deg.
    let mut v = [0.0; 12];
    for k in 6..12 {
        v[k] = 1.5;
    }
    let mut s =
        VelocitySchedule::paper_default(&[0.5, 0.0], &v, Interpolation::PiecewiseConstant).unwrap();
    match s.clone().enforce_limits(&limits, LimitPolicy::Reject) {
        Err(PumaError::PositionLimit { joint: 1, step: 2, value, max, .. }) => {
            assert!((value - 0.9).abs() < 1e-12);
            assert!((max - 45f64.to_radians()).abs() < 1e-15);
        }
        other => panic!("{other:?}"),
    }
    let clipped = s.enforce_limits(&limits, LimitPolicy::Clip).unwrap();
    assert!(clipped.iter().all(|c| c.joint == 1 && !c.velocity_limit));
    assert!((s.final_position(1).unwrap() - 45f64.to_radians()).abs() < 1e-12);
}

#[test]
fn bad_input_gives_typed_errors() {
    let ok = [0.0; 6];
    assert!(matches!(
        VelocitySchedule::paper_default(
            &[0.0],
            &[0.0, 1.0, f64::NAN, 0.0, 0.0, 0.0],
            Interpolation::default()
        ),
        Err(PumaError::NonFiniteSetpoint { joint: 0, step: 2, .. })
    ));
    assert!(matches!(
        VelocitySchedule::paper_default(&[0.0], &[f64::INFINITY; 6], Interpolation::default()),
        Err(PumaError::NonFiniteSetpoint { joint: 0, step: 0, .. })
    ));
    assert!(matches!(
        VelocitySchedule::paper_default(&[f64::NAN], &ok, Interpolation::default()),
        Err(PumaError::NonFiniteJoint { joint: 0, .. })
    ));
    assert!(matches!(
        VelocitySchedule::paper_default(&[0.0, 0.0], &ok, Interpolation::default()),
        Err(PumaError::DimensionMismatch { what: "setpoints", expected: 12, got: 6 })
    ));
    for tau in [0.0, -0.1, 0.2, f64::NAN] {
        assert!(matches!(
            VelocitySchedule::paper_default(&[0.0], &ok, Interpolation::Cubic { tau }),
            Err(PumaError::InvalidParameter { name: "tau", .. })
        ));
    }
    assert!(VelocitySchedule::new(&[0.0], &[], 0, 0.2, Interpolation::default()).is_err());
    assert!(VelocitySchedule::new(&[0.0], &ok, 6, 0.0, Interpolation::default()).is_err());
    let arm = puma560();
    assert!(matches!(
        arm.tool_state(&[0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0], &ok, &ok),
        Err(PumaError::NonFiniteJoint { what: "position", joint: 1, .. })
    ));
    assert!(matches!(
        arm.tool_state(&ok, &ok, &[0.0, 0.0, 0.0, 0.0, 0.0, f64::INFINITY]),
        Err(PumaError::NonFiniteJoint { what: "acceleration", joint: 5, .. })
    ));
    assert!(matches!(
        arm.check_positions(&[0.0, 4.0, 0.0, 0.0, 0.0, 0.0]),
        Err(PumaError::PositionLimit { joint: 1, .. })
    ));
    assert!(JointLimits::of_arm(&arm, &[7]).is_err());
    let mut bad = arm.clone();
    bad.links[2].v_max = 0.0;
    assert!(bad.validate().is_err());
    assert!(puma560().validate().is_ok() && puma760().validate().is_ok());
    assert!(PlanarArm { shoulder_height: 1.5, upper_arm: -1.0, forearm: 0.8 }.validate().is_err());
    let s = VelocitySchedule::paper_default(&[0.0], &ok, Interpolation::default()).unwrap();
    let (mut a, mut b, mut c) = ([0.0; 2], [0.0; 1], [0.0; 1]);
    assert!(matches!(
        s.state_into(0.1, &mut a, &mut b, &mut c),
        Err(PumaError::DimensionMismatch { .. })
    ));
    let (mut a, mut b, mut c) = ([0.0; 1], [0.0; 1], [0.0; 1]);
    assert!(matches!(
        s.state_into(f64::NAN, &mut a, &mut b, &mut c),
        Err(PumaError::InvalidParameter { name: "t", .. })
    ));
}

#[test]
fn puma760_reach_is_a2_plus_d4_plus_flange() {
    // Stretched straight up (q2 = 90 deg, q3 = 0 puts the forearm along the upper arm's normal;
    // q2 = 0, q3 = -90 deg stretches the arm along +x).
    let arm = puma760();
    let s = arm
        .tool_state(&[0.0, 0.0, -std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0], &[0.0; 6], &[0.0; 6])
        .unwrap();
    assert!((s.position.x - (0.650 + 0.600 + 0.125)).abs() < 1e-12, "{}", s.position);
    assert!((s.position.y + 0.190).abs() < 1e-12);
}

#[test]
fn set_setpoints_checks_like_new_and_leaves_the_schedule_on_error() {
    let v = [0.5; 12];
    let mut s = VelocitySchedule::paper_default(&[0.0, 0.0], &v, Interpolation::default()).unwrap();
    let before = s.clone();
    assert!(matches!(
        s.set_setpoints(&[0.0; 11]),
        Err(PumaError::DimensionMismatch { what: "setpoints", expected: 12, got: 11 })
    ));
    let mut bad = [0.0; 12];
    bad[8] = f64::NAN;
    match s.set_setpoints(&bad) {
        Err(PumaError::NonFiniteSetpoint { joint: 1, step: 2, value }) => assert!(value.is_nan()),
        other => panic!("{other:?}"),
    }
    assert_eq!(s, before);
}

#[test]
fn joint_indices_outside_the_schedule_are_typed_errors() {
    let s =
        VelocitySchedule::paper_default(&[0.0, 0.0], &[0.5; 12], Interpolation::default()).unwrap();
    for r in [
        s.joint_state(2, 0.1).map(|_| ()),
        s.setpoint(7, 0).map(|_| ()),
        s.final_position(2).map(|_| ()),
    ] {
        assert!(matches!(
            r,
            Err(PumaError::DimensionMismatch { what: "joint index", expected: 2, .. })
        ));
    }
}
