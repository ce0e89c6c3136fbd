//! Whole throws: the report's consistency, determinism, recording, the recapture rules, the
//! §9 event rules (cup face, arming gap, misses, the event cap, multiple release and
//! recapture), limits, typed errors for bad input and bad physics, and the gfi-core plant.
#![allow(clippy::float_cmp)] // determinism is checked bit for bit on purpose.

use gfi_core::Plant;
use puma_rccl::{LimitPolicy, PumaError};
use thrower_flex::{
    ACTION_DIM, BaseMotion, CupFace, Dissipation, EventKind, FixedBase, FlexConfig, FlexError,
    FlexThrower, RecaptureRule, StickParams, ThrowReport, Variant,
};

fn thrower(config: FlexConfig) -> FlexThrower<3> {
    FlexThrower::<3>::new(config).unwrap()
}

fn limits() -> [f64; 2] {
    FlexConfig::default().velocity_limits
}

/// v_k = frac·v_max·(k + 1)/6 on both joints: the smooth forward ramps.
fn ramp(frac: f64) -> [f64; ACTION_DIM] {
    let v = limits();
    std::array::from_fn(|i| frac * v[i / 6] * ((i % 6) + 1) as f64 / 6.0)
}

/// A forward–backward–forward whip.
fn whip() -> [f64; ACTION_DIM] {
    let v = limits();
    let shape = [0.9, 0.9, -0.6, -0.6, 1.0, 1.0];
    std::array::from_fn(|i| shape[i % 6] * v[i / 6])
}

fn random_commands(n: usize, lo: f64, seed: u64) -> Vec<[f64; ACTION_DIM]> {
    let v = limits();
    let mut rng = gfi_core::rng::stream(seed, "thrower-flex tests", 0);
    (0..n)
        .map(|_| std::array::from_fn(|i| gfi_core::rng::uniform(&mut rng, lo * v[i / 6], v[i / 6])))
        .collect()
}

/// Checks everything a report promises about itself.
fn check_report(t: &FlexThrower<3>, a: &[f64; ACTION_DIM], r: &ThrowReport) {
    let c = t.config();
    assert_eq!(r.releases, r.recaptures + 1, "every recapture is followed by a release");
    let log = r.events.as_slice();
    let n_events = (r.releases + r.recaptures + r.misses) as usize;
    assert_eq!(log.len(), n_events.min(thrower_flex::EVENT_LOG));
    assert_eq!(log.first().map(|e| e.kind), Some(EventKind::Release));
    for w in log.windows(2) {
        assert!(w[1].t >= w[0].t, "time order");
    }
    // Releases and recaptures alternate (misses happen in flight, between them).
    let rr: Vec<EventKind> = log.iter().map(|e| e.kind).filter(|k| *k != EventKind::Miss).collect();
    for (i, k) in rr.iter().enumerate() {
        assert_eq!(*k, if i % 2 == 0 { EventKind::Release } else { EventKind::Recapture });
    }
    let (t0, _) = t.base().span();
    assert!(r.first_release_time >= t0 && r.first_release_time <= r.final_release_time);
    assert!(r.final_release_time <= r.landing_time);
    assert!(r.first_release_time <= t0 + c.horizon);
    if let Some(tr) = r.last_recapture_time {
        assert!(tr <= r.final_release_time);
    }
    // The landing is the closed-form flight from the final release.
    let [px, py] = r.release_position;
    let [vx, vy] = r.release_velocity;
    let tau = r.landing_time - r.final_release_time;
    assert!((py + vy * tau - 0.5 * c.gravity * tau * tau).abs() < 1e-9, "lands on the floor");
    assert!((r.landing_mm - 1000.0 * (px + vx * tau)).abs() < 1e-6);
    let d3 = 1000.0 * t.base().lateral_offset();
    assert!((r.landing_radial_mm - r.landing_mm.hypot(d3)).abs() < 1e-9);
    // The effort is puma-rccl's discrete effort of the executed schedule.
    let (s, clipped) = t.schedule(a).unwrap();
    assert_eq!(r.effort, s.discrete_effort());
    assert_eq!(r.clipped_setpoints as usize, clipped);
    assert!(r.max_tip_deflection > 0.0 && r.max_tip_deflection < 2.0 * c.stick.length);
    assert!(r.stats.rhs_evals > 0 && r.stats.accepted > 0 && r.stats.phases >= 1);
    assert_eq!(r.sag, t.sag().stats);
    assert!(r.landing_mm.is_finite() && r.effort.is_finite());
}

#[test]
fn the_default_start_pose() {
    let t = thrower(FlexConfig::default());
    // Stick 45° up and back (the 90° mount), sagging back; the forward face holds the ball.
    let phi = t.base().state(-1.0).phi;
    assert!((phi - 135f64.to_radians()).abs() < 1e-12);
    let sag = t.sag();
    assert_eq!(sag.theta[0], phi, "variant P: segment 1 is the clamp's");
    assert!(sag.theta[1] > phi && sag.theta[2] > sag.theta[1], "sags back");
    assert!(sag.stats.iterations >= 2 && sag.stats.load_steps >= 1);
    let m = t.config().ball_mass;
    let want = -m * t.config().gravity * sag.theta[2].cos();
    assert!((t.start_normal_force() - want).abs() < 1e-10);
    // The limits in force: 0.5× the notes' 100 and 130 °/s, the [−20°, +80°] window.
    let l = t.limits();
    assert!((l.v_max[0] - 50f64.to_radians()).abs() < 1e-15);
    assert!((l.v_max[1] - 65f64.to_radians()).abs() < 1e-15);
    assert!((l.q_min[0] - (-110f64).to_radians()).abs() < 1e-12);
    assert!((l.q_max[0] - (-10f64).to_radians()).abs() < 1e-12);
    assert!((l.q_min[1] - 25f64.to_radians()).abs() < 1e-12);
    assert!(
        (l.q_max[1] - 100f64.to_radians()).abs() < 1e-12,
        "joint 5's own range caps the window"
    );
}

#[test]
fn throws_report_consistently_and_deterministically() {
    let mut t = thrower(FlexConfig::default());
    let mut cmds = vec![ramp(1.0), ramp(0.75), whip()];
    cmds.extend(random_commands(40, -0.25, 11));
    let mut ok = 0;
    for a in &cmds {
        match t.throw(a) {
            Ok(r) => {
                check_report(&t, a, &r);
                // Bit for bit the same again, and from a fresh thrower.
                assert_eq!(t.throw(a).unwrap(), r);
                assert_eq!(thrower(FlexConfig::default()).throw(a).unwrap(), r);
                ok += 1;
            }
            Err(
                FlexError::JointLimit { .. }
                | FlexError::HorizonTooShort { .. }
                | FlexError::NeverReleased { .. },
            ) => {}
            Err(e) => panic!("{e}"),
        }
    }
    assert!(ok >= 30, "{ok} of {} threw", cmds.len());
}

#[test]
fn recording_the_shape_changes_nothing() {
    let mut plain = thrower(FlexConfig::default());
    let mut rec = thrower(FlexConfig { record_shape: true, ..FlexConfig::default() });
    for a in [ramp(1.0), whip()] {
        let r0 = plain.throw(&a).unwrap();
        let r1 = rec.throw(&a).unwrap();
        assert!(r0.shape.is_empty());
        let ThrowReport { shape, .. } = r1.clone();
        assert_eq!(ThrowReport { shape: vec![], ..r1 }, r0, "dense output never changes the steps");
        let (t0, _) = rec.base().span();
        assert!(shape.len() >= 50);
        for (k, f) in shape.iter().enumerate() {
            assert!((f.t - (t0 + 0.02 * k as f64)).abs() < 1e-12, "every 20 ms");
            assert_eq!(f.nodes.len(), 4);
            if f.t < r0.first_release_time {
                assert!(f.attached);
                assert_eq!(f.ball, f.nodes[3]);
            }
            let l = f
                .nodes
                .windows(2)
                .map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt());
            for seg in l {
                assert!((seg - 0.3).abs() < 1e-12, "inextensible segments of L/N");
            }
        }
        // The first frame is the sag.
        let h = 0.3;
        let mut p = shape[0].nodes[0];
        for (j, th) in rec.sag().theta.iter().enumerate() {
            p = [p[0] + h * th.cos(), p[1] + h * th.sin()];
            assert!((p[0] - shape[0].nodes[j + 1][0]).abs() < 1e-12);
        }
    }
}

/// Random forward-biased commands that release more than once.
fn multi_release_commands(t: &mut FlexThrower<3>, want: usize) -> Vec<[f64; ACTION_DIM]> {
    let mut out = vec![];
    for a in random_commands(400, -1.0, 5) {
        if let Ok(r) = t.throw(&a)
            && r.releases >= 2
        {
            out.push(a);
            if out.len() == want {
                break;
            }
        }
    }
    out
}

#[test]
fn multiple_release_and_recapture_and_the_two_recapture_rules() {
    let mut t = thrower(FlexConfig { limit_policy: LimitPolicy::Clip, ..FlexConfig::default() });
    let cmds = multi_release_commands(&mut t, 6);
    assert_eq!(cmds.len(), 6, "random throws release more than once");
    let mut plastic = thrower(FlexConfig {
        limit_policy: LimitPolicy::Clip,
        cup: thrower_flex::CupParams { recapture: RecaptureRule::Plastic, ..Default::default() },
        ..FlexConfig::default()
    });
    let mut differ = 0;
    for a in &cmds {
        let r = t.throw(a).unwrap();
        check_report(&t, a, &r);
        assert!(r.recaptures >= 1 && r.last_recapture_time.is_some());
        // Up to the first recapture the rules cannot differ.
        let p = plastic.throw(a);
        if let Ok(p) = p {
            check_report(&plastic, a, &p);
            assert_eq!(p.first_release_time, r.first_release_time);
            if p.landing_mm != r.landing_mm {
                differ += 1;
            }
        }
    }
    assert!(differ >= 3, "the plastic impact moves the stick: {differ} of 6 differ");
}

#[test]
fn the_event_cap_and_its_flag() {
    let mut t = thrower(FlexConfig { limit_policy: LimitPolicy::Clip, ..FlexConfig::default() });
    let cmds = multi_release_commands(&mut t, 4);
    for cap in [1, 2, 3] {
        let mut capped = thrower(FlexConfig {
            limit_policy: LimitPolicy::Clip,
            cup: thrower_flex::CupParams { event_cap: cap, ..Default::default() },
            ..FlexConfig::default()
        });
        for a in &cmds {
            let free = t.throw(a).unwrap();
            let r = capped.throw(a).unwrap();
            assert!(
                r.releases + r.recaptures <= cap.max(1),
                "cap {cap}: {} events",
                r.releases + r.recaptures
            );
            // Up to the cap it is the same throw.
            assert_eq!(r.first_release_time, free.first_release_time);
            if cap < 3 {
                assert_eq!((r.releases, r.recaptures), (1, 0));
                assert!(r.event_cap_hit, "cap {cap}");
            }
            assert!(!free.event_cap_hit);
        }
    }
}

#[test]
fn the_arming_gap_gates_recapture() {
    // With a gap larger than any separation the ball reaches above the cup plane (and larger
    // than any overtaking of the ball by the cup), recapture never happens.
    let mut t = thrower(FlexConfig { limit_policy: LimitPolicy::Clip, ..FlexConfig::default() });
    let cmds = multi_release_commands(&mut t, 5);
    let mut wide = thrower(FlexConfig {
        limit_policy: LimitPolicy::Clip,
        cup: thrower_flex::CupParams { arming_gap: 10.0, ..Default::default() },
        ..FlexConfig::default()
    });
    for a in &cmds {
        let r = wide.throw(a).unwrap();
        assert_eq!(r.recaptures, 0);
        assert_eq!(r.first_release_time, t.throw(a).unwrap().first_release_time);
    }
    // A tiny gap: no false recapture at the release instant (the loop the notes warn of): the
    // same events as with 1 µm.
    let mut tiny = thrower(FlexConfig {
        limit_policy: LimitPolicy::Clip,
        cup: thrower_flex::CupParams { arming_gap: 1e-12, ..Default::default() },
        ..FlexConfig::default()
    });
    for a in &cmds {
        let r = tiny.throw(a).unwrap();
        assert!(!r.event_cap_hit);
        assert_eq!(r.releases, t.throw(a).unwrap().releases);
    }
}

#[test]
fn a_pass_outside_the_rim_is_a_miss() {
    // A slow ramp barely turns the stick: the ball leaves after the motion, drops past the cup
    // outside its rim, and lands near the robot (a longer horizon lets it land).
    let mut t = thrower(FlexConfig { horizon: 4.0, ..FlexConfig::default() });
    let a = ramp(0.25);
    let r = t.throw(&a).unwrap();
    check_report(&t, &a, &r);
    assert!(r.misses >= 1);
    assert_eq!(r.recaptures, 0);
    assert!(r.events.as_slice().iter().any(|e| e.kind == EventKind::Miss));
    // A huge rim catches it instead.
    let mut big = thrower(FlexConfig {
        horizon: 4.0,
        cup: thrower_flex::CupParams { radius: 2.0, ..Default::default() },
        ..FlexConfig::default()
    });
    let r2 = big.throw(&a);
    match r2 {
        Ok(r2) => assert!(r2.recaptures >= 1),
        Err(FlexError::NeverReleased { releases, .. }) => assert!(releases >= 1),
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn the_cup_face_is_checked_at_the_start() {
    let cfg = FlexConfig {
        cup: thrower_flex::CupParams { face: CupFace::Upper, ..Default::default() },
        ..FlexConfig::default()
    };
    match FlexThrower::<3>::new(cfg) {
        Err(FlexError::CupCannotHold { face: CupFace::Upper, normal_force }) => {
            assert!(normal_force < 0.0)
        }
        other => panic!("{:?}", other.map(|_| ())),
    }
}

#[test]
fn limits_reject_or_clip() {
    let v = limits();
    let mut t = thrower(FlexConfig::default());
    // A setpoint above joint 5's velocity limit.
    let mut a = ramp(0.5);
    a[9] = 1.2 * v[1];
    match t.throw(&a) {
        Err(FlexError::JointLimit {
            puma_joint: 5,
            source: PumaError::VelocityLimit { step: 3, value, .. },
        }) => {
            assert_eq!(value, 1.2 * v[1])
        }
        other => panic!("{other:?}"),
    }
    assert!(t.predicted_effort(&a).is_none());
    assert!(t.execute(&a).unwrap_err().reason.contains("PUMA joint 5"));
    // Travel beyond the window: joint 3 backwards by more than 20°.
    let mut b = [0.0; ACTION_DIM];
    b[..3].copy_from_slice(&[-v[0], -v[0], -v[0]]);
    match t.throw(&b) {
        Err(FlexError::JointLimit { puma_joint: 3, source: PumaError::PositionLimit { .. } }) => {}
        other => panic!("{other:?}"),
    }
    // The clip policy executes both, changed, and says so.
    let mut c = thrower(FlexConfig { limit_policy: LimitPolicy::Clip, ..FlexConfig::default() });
    for x in [a, b] {
        match c.throw(&x) {
            Ok(r) => {
                assert!(r.clipped_setpoints >= 1);
                check_report(&c, &x, &r);
            }
            Err(FlexError::HorizonTooShort { .. } | FlexError::NeverReleased { .. }) => {}
            Err(e) => panic!("{e}"),
        }
        let (s, n) = c.schedule(&x).unwrap();
        assert!(n >= 1);
        assert_eq!(c.predicted_effort(&x), Some(s.discrete_effort()));
    }
    // Without the window only the arm's ranges bound the travel.
    let mut free = thrower(FlexConfig { travel_window: None, ..FlexConfig::default() });
    assert!(!matches!(free.throw(&b), Err(FlexError::JointLimit { .. })));
}

#[test]
fn bad_input_is_a_typed_error() {
    let mut t = thrower(FlexConfig::default());
    let mut a = ramp(0.5);
    a[4] = f64::NAN;
    assert!(matches!(t.throw(&a), Err(FlexError::NonFinite { what: "action", index: 4, .. })));
    assert!(t.predicted_effort(&a).is_none());
    a[4] = f64::INFINITY;
    assert!(matches!(t.throw(&a), Err(FlexError::NonFinite { index: 4, .. })));

    let d = FlexConfig::default();
    let s = d.stick;
    let param = |c: FlexConfig, name: &str| match FlexThrower::<3>::new(c) {
        Err(FlexError::InvalidParameter { name: n, .. }) if n == name => {}
        other => panic!("{name}: {:?}", other.map(|_| ())),
    };
    param(FlexConfig { stick: StickParams { length: 0.0, ..s }, ..d.clone() }, "stick length");
    param(FlexConfig { stick: StickParams { length: -0.9, ..s }, ..d.clone() }, "stick length");
    param(FlexConfig { stick: StickParams { ei: f64::NAN, ..s }, ..d.clone() }, "EI");
    param(FlexConfig { stick: StickParams { ei: 0.0, ..s }, ..d.clone() }, "EI");
    param(FlexConfig { stick: StickParams { mu: -1.0, ..s }, ..d.clone() }, "mu");
    param(FlexConfig { stick: StickParams { mu: f64::INFINITY, ..s }, ..d.clone() }, "mu");
    param(
        FlexConfig {
            stick: StickParams { dissipation: Dissipation::FirstModeRatio { zeta: 1.0 }, ..s },
            ..d.clone()
        },
        "damping ratio",
    );
    param(
        FlexConfig {
            stick: StickParams { dissipation: Dissipation::PerSegment { c1: -1.0 }, ..s },
            ..d.clone()
        },
        "dissipation c1",
    );
    param(
        FlexConfig {
            stick: StickParams { dissipation: Dissipation::Retardation { tau_d: f64::NAN }, ..s },
            ..d.clone()
        },
        "retardation time",
    );
    param(FlexConfig { ball_mass: 0.0, ..d.clone() }, "ball mass");
    param(FlexConfig { gravity: -9.81, ..d.clone() }, "gravity");
    param(FlexConfig { tolerance: 0.0, ..d.clone() }, "tolerance");
    param(FlexConfig { tolerance: f64::NAN, ..d.clone() }, "tolerance");
    param(FlexConfig { tolerance: 1.5, ..d.clone() }, "tolerance");
    param(FlexConfig { event_tolerance: -1e-9, ..d.clone() }, "event tolerance");
    param(FlexConfig { horizon: 0.0, ..d.clone() }, "horizon");
    param(FlexConfig { output_interval: f64::INFINITY, ..d.clone() }, "output interval");
    param(FlexConfig { step_time: 0.0, ..d.clone() }, "step time");
    param(
        FlexConfig { interpolation: puma_rccl::Interpolation::Quintic { tau: 0.15 }, ..d.clone() },
        "tau",
    );
    param(FlexConfig { velocity_limits: [0.0, 1.0], ..d.clone() }, "velocity limit (joint 3)");
    param(FlexConfig { velocity_limits: [1.0, f64::NAN], ..d.clone() }, "velocity limit (joint 5)");
    param(FlexConfig { travel_window: Some([0.1, 1.0]), ..d.clone() }, "travel window");
    param(FlexConfig { travel_window: Some([f64::NAN, 1.0]), ..d.clone() }, "travel window (low)");
    param(
        FlexConfig { cup: thrower_flex::CupParams { radius: 0.0, ..d.cup }, ..d.clone() },
        "cup radius",
    );
    param(
        FlexConfig { cup: thrower_flex::CupParams { arming_gap: -1e-6, ..d.cup }, ..d.clone() },
        "arming gap",
    );
    param(
        FlexConfig { cup: thrower_flex::CupParams { event_cap: 0, ..d.cup }, ..d.clone() },
        "event cap",
    );
    param(FlexConfig { max_steps: 0, ..d.clone() }, "max steps");
    param(FlexConfig { arm: thrower_flex::PumaSetup { q3: f64::NAN, ..d.arm }, ..d.clone() }, "q3");
    // N = 0, P at N = 1, and a config for another N than the type's.
    for (segments, variant) in [(0, Variant::P), (0, Variant::C), (1, Variant::P), (4, Variant::P)]
    {
        match FlexThrower::<3>::new(FlexConfig {
            stick: StickParams { segments, variant, ..s },
            ..d.clone()
        }) {
            Err(FlexError::InvalidSegments { segments: got, .. }) => assert_eq!(got, segments),
            other => panic!("N = {segments}: {:?}", other.map(|_| ())),
        }
    }
    assert!(
        FlexThrower::<1>::new(FlexConfig {
            stick: StickParams { segments: 1, variant: Variant::C, ..s },
            ..d.clone()
        })
        .is_ok()
    );
    // A start posture outside the arm's range.
    match FlexThrower::<3>::new(FlexConfig {
        arm: thrower_flex::PumaSetup { q5: 2.0, ..d.arm },
        ..d.clone()
    }) {
        Err(FlexError::JointLimit { puma_joint: 5, source: PumaError::PositionLimit { .. } }) => {}
        other => panic!("{:?}", other.map(|_| ())),
    }
}

#[test]
fn bad_physics_is_a_typed_error() {
    let d = FlexConfig::default();
    // A limp stick standing straight up (a 45° mount at the default pose) buckles under its own
    // weight: no stable sag.
    let limp = FlexConfig {
        stick: StickParams { ei: 0.02, variant: Variant::C2k, ..d.stick },
        arm: thrower_flex::PumaSetup { mount_angle: 45f64.to_radians(), ..d.arm },
        ..d.clone()
    };
    match FlexThrower::<3>::new(limp) {
        Err(FlexError::NoStableSag { .. }) => {}
        other => panic!("{:?}", other.map(|_| ())),
    }
    // A stiff stick (EI × 10⁵): the stiffness test stops the explicit integrator.
    let mut stiff =
        thrower(FlexConfig { stick: StickParams { ei: 0.864e5, ..d.stick }, ..d.clone() });
    match stiff.throw(&ramp(1.0)) {
        Err(FlexError::Integration { source: gfi_ode::OdeError::Stiff { .. }, .. }) => {}
        other => panic!("{other:?}"),
    }
    // Too few steps allowed.
    let mut short = thrower(FlexConfig { max_steps: 20, ..d.clone() });
    match short.throw(&ramp(1.0)) {
        Err(FlexError::Integration {
            phase: thrower_flex::Phase::Attached,
            source: gfi_ode::OdeError::TooManySteps { .. },
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
    // Horizons too short: the ball still in the cup, or still in flight near the stick.
    let mut t = thrower(FlexConfig { horizon: 0.3, ..d.clone() });
    assert!(matches!(t.throw(&ramp(1.0)), Err(FlexError::NeverReleased { releases: 0, .. })));
    let mut full = thrower(d.clone());
    let r = full.throw(&ramp(1.0)).unwrap();
    let (t0, _) = full.base().span();
    let mut t = thrower(FlexConfig { horizon: r.final_release_time + 0.05 - t0, ..d.clone() });
    match t.throw(&ramp(1.0)) {
        Err(FlexError::HorizonTooShort { landing_time, .. }) => {
            assert!((landing_time - r.landing_time).abs() < 1e-9)
        }
        other => panic!("{other:?}"),
    }
}

/// A clamp whose acceleration blows up at t = 0.3 s (a diverging drive).
struct Exploding(thrower_flex::BaseState);

impl BaseMotion for Exploding {
    fn state(&self, t: f64) -> thrower_flex::BaseState {
        let mut s = self.0;
        let d = 0.3 - t;
        s.a = [50.0 / (d * d), 0.0];
        s
    }
}

#[test]
fn a_diverging_integration_is_a_typed_error() {
    let t = thrower(FlexConfig::default());
    let base = Exploding(t.base().state(-1.0));
    match t.simulate_on(&base, t.initial_state(), 0.0, 1.0) {
        Err(FlexError::Integration { source, .. }) => assert!(matches!(
            source,
            gfi_ode::OdeError::StepSizeTooSmall { .. }
                | gfi_ode::OdeError::NonFiniteErrorNorm { .. }
                | gfi_ode::OdeError::TooManySteps { .. }
                | gfi_ode::OdeError::Stiff { .. }
        )),
        // Or the ball is flung off first and the stick then fails in flight: still typed.
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_clamp_at_rest_keeps_the_ball() {
    let t = thrower(FlexConfig::default());
    let rest = FixedBase(t.base().state(-1.0));
    match t.simulate_on(&rest, t.initial_state(), 0.0, 2.0) {
        Err(FlexError::NeverReleased { releases: 0, .. }) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_plant() {
    let mut t = thrower(FlexConfig::default());
    let b = t.bounds();
    let v = limits();
    assert_eq!(b.dim(), ACTION_DIM);
    for i in 0..ACTION_DIM {
        assert_eq!(b.upper()[i], v[i / 6]);
        assert_eq!(b.lower()[i], -v[i / 6]);
    }
    let a = whip();
    let r = t.throw(&a).unwrap();
    let o = t.execute(&a).unwrap();
    assert_eq!(o.result, [r.landing_mm]);
    assert_eq!(o.effort, r.effort);
    assert_eq!(t.predicted_effort(&a), Some(r.effort));
    // The same definition as the rigid throwers: Σ over joints and transitions (from rest, to
    // rest) of ((v_k − v_{k−1})/T)².
    let mut e = 0.0;
    for j in 0..2 {
        for k in 0..=6 {
            let at = |k: usize| if k < 6 { a[j * 6 + k] } else { 0.0 };
            let prev = if k == 0 { 0.0 } else { at(k - 1) };
            e += ((at(k) - prev) / 0.2).powi(2);
        }
    }
    assert!((o.effort - e).abs() < 1e-9 * e);
    // The effort's gradient in closed form equals central differences of the predicted effort
    // (a quadratic: exact up to rounding), inside the limits.
    let a: [f64; ACTION_DIM] = std::array::from_fn(|i| 0.9 * a[i]);
    let g = t.effort_gradient(&a).unwrap();
    for i in 0..ACTION_DIM {
        let h = 1e-4;
        let (mut p, mut m) = (a, a);
        p[i] += h;
        m[i] -= h;
        let fd = (t.predicted_effort(&p).unwrap() - t.predicted_effort(&m).unwrap()) / (2.0 * h);
        assert!((g[i] - fd).abs() <= 1e-6 * (1.0 + fd.abs()), "component {i}: {} vs {fd}", g[i]);
    }
    let mut over = a;
    over[0] = 2.0 * v[0];
    assert!(t.effort_gradient(&over).is_none(), "refused under the reject policy");
    let clip = thrower(FlexConfig { limit_policy: LimitPolicy::Clip, ..FlexConfig::default() });
    assert!(clip.effort_gradient(&over).is_none(), "clipped: not the quadratic");
    assert!(clip.effort_gradient(&a).is_some());
    // Failures carry the reason.
    let mut short = thrower(FlexConfig { horizon: 0.3, ..FlexConfig::default() });
    let f = short.execute(&a).unwrap_err();
    assert!(f.reason.contains("still in the cup"), "{}", f.reason);
}
