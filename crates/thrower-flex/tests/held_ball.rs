//! The held-ball mode of the paper's §4.2 study (release and recapture suppressed, the ball
//! released by hand at chosen times): against the natural throw at its own release time
//! (the same integration up to the release, so the same landing), against closed-form
//! ballistics and a clamp at rest, and for its typed errors.

// Times given are returned as given, bit for bit.
#![allow(clippy::float_cmp)]

use thrower_flex::{
    ACTION_DIM, Dissipation, FlexConfig, FlexError, FlexThrower, StickParams, ballistic_landing,
};

/// Both joints v_k = frac·v_max·(k + 1)/6.
fn ramp(v: [f64; 2], frac: f64) -> [f64; ACTION_DIM] {
    std::array::from_fn(|i| frac * v[i / 6] * ((i % 6) + 1) as f64 / 6.0)
}

#[test]
fn a_release_at_the_natural_release_time_lands_where_the_natural_throw_lands() {
    let mut t = FlexThrower::<3>::new(FlexConfig::default()).unwrap();
    let v = t.config().velocity_limits;
    let horizon_end = -0.05 + t.config().horizon;
    let mut checked = 0;
    for frac in [0.5, 0.6, 0.75] {
        let a = ramp(v, frac);
        let r = t.throw(&a).unwrap();
        if r.releases != 1 {
            continue;
        }
        checked += 1;
        // The same steps as the natural throw's attached phase (same start, same end of the
        // integration interval), read at the release time on the same dense output.
        let frames = t.held_ball_at(&a, &[r.final_release_time, horizon_end]).unwrap();
        let f = frames[0];
        assert_eq!(f.t, r.final_release_time);
        for k in 0..2 {
            assert!((f.cup[k] - r.release_position[k]).abs() < 1e-9, "{f:?} vs {r:?}");
            assert!((f.velocity[k] - r.release_velocity[k]).abs() < 1e-9, "{f:?} vs {r:?}");
        }
        assert!((f.landing_mm - r.landing_mm).abs() < 1e-6, "{} vs {}", f.landing_mm, r.landing_mm);
        assert!((f.landing_time - r.landing_time).abs() < 1e-9);
        // The release is where the cup stops pushing.
        assert!(f.normal_force.abs() < 1e-6, "F·n = {} N at the release", f.normal_force);
    }
    assert!(checked >= 2, "only {checked} single-release ramps");
}

#[test]
fn ballistic_landings_obey_the_closed_form() {
    let g = 9.81;
    for (p, v) in [([0.3, 2.5], [4.0, 1.5]), ([-0.2, 1.0], [2.0, -3.0]), ([0.0, 3.2], [0.0, 0.0])] {
        let (land, t) = ballistic_landing(p, v, 0.25, g);
        let tof = t - 0.25;
        assert!(tof > 0.0);
        assert!(land[1].abs() < 1e-12, "{land:?}");
        // Horizontal motion is uniform; the vertical speed at the floor follows from energy.
        assert!((land[0] - (p[0] + v[0] * tof)).abs() < 1e-12);
        let vy = v[1] - g * tof;
        assert!((vy * vy - (v[1] * v[1] + 2.0 * g * p[1])).abs() < 1e-9, "energy");
        assert!(vy < 0.0);
    }
    // On the floor already: lands at once, where it is.
    let (land, t) = ballistic_landing([1.5, 0.0], [3.0, 2.0], 0.7, g);
    assert_eq!((land[0], t), (1.5, 0.7));
}

#[test]
fn a_ball_held_in_a_cup_at_rest_drops_straight_down() {
    // A tight tolerance: at the default 1e-6 the integrator's own error moves F·n by 1e-5.
    let mut t =
        FlexThrower::<3>::new(FlexConfig { tolerance: 1e-10, ..FlexConfig::default() }).unwrap();
    let frames = t.held_ball(&[0.0; ACTION_DIM]).unwrap();
    // The 20 ms grid over the horizon, from the start of the motion (t = −τ).
    let expect = (t.config().horizon / t.config().output_interval).floor() as usize + 1;
    assert_eq!(frames.len(), expect);
    assert!((frames[0].t + 0.05).abs() < 1e-15);
    let fn0 = t.start_normal_force();
    for f in &frames {
        let speed = f.velocity[0].hypot(f.velocity[1]);
        assert!(speed < 1e-9, "the stick moves at rest: {speed} m/s at {}", f.t);
        assert!((f.normal_force - fn0).abs() < 1e-8 * fn0, "{} vs {fn0}", f.normal_force);
        // Dropped from rest: it falls straight down, in √(2h/g).
        assert!((f.landing_mm - 1000.0 * f.cup[0]).abs() < 1e-6);
        let fall = (2.0 * f.cup[1] / t.config().gravity).sqrt();
        assert!((f.landing_time - f.t - fall).abs() < 1e-9);
    }
}

#[test]
fn held_ball_runs_without_damping_and_over_the_whole_motion() {
    let config = FlexConfig {
        stick: StickParams { dissipation: Dissipation::None, ..StickParams::default() },
        ..FlexConfig::default()
    };
    let mut t = FlexThrower::<3>::new(config).unwrap();
    let v = t.config().velocity_limits;
    let frames = t.held_ball(&ramp(v, 0.75)).unwrap();
    assert!(frames.windows(2).all(|w| w[1].t > w[0].t));
    // While the joints speed up the cup pushes; a release somewhere throws forward.
    let best = frames.iter().map(|f| f.landing_mm).fold(f64::MIN, f64::max);
    assert!(best > 1000.0, "longest held-ball release {best} mm");
    assert!(frames.iter().all(|f| f.landing_mm.is_finite() && f.landing_time >= f.t));
}

#[test]
fn bad_held_ball_requests_are_typed_errors() {
    let mut t = FlexThrower::<3>::new(FlexConfig::default()).unwrap();
    let v = t.config().velocity_limits;
    let a = ramp(v, 0.5);
    for times in [vec![0.5, 0.4], vec![f64::NAN], vec![-1.0], vec![100.0]] {
        assert!(
            matches!(t.held_ball_at(&a, &times), Err(FlexError::InvalidParameter { .. })),
            "{times:?}"
        );
    }
    let mut bad = a;
    bad[3] = f64::INFINITY;
    assert!(matches!(t.held_ball(&bad), Err(FlexError::NonFinite { .. })));
    let mut fast = a;
    fast[0] = 2.0 * v[0];
    assert!(matches!(t.held_ball(&fast), Err(FlexError::JointLimit { .. })));
    // Nothing asked for, nothing computed.
    assert!(t.held_ball_at(&a, &[]).unwrap().is_empty());
}
