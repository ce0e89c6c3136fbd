//! The screen's effort target: the one-sided probability against closed-form values of the
//! normal distribution, and the variants' defining equivalences, bit for bit — a goal beyond
//! the table's reach drops the effort dimension (`Incumbent` and `UnattainableWithinReach`
//! decide as with no effort dimension at all), a goal within reach keeps it
//! (`UnattainableWithinReach` decides as `Unattainable`); and each comparison is checked not to
//! be vacuous.

mod common;

use common::Linear;
use gfi_core::screen::log_p_below;
use gfi_core::{EffortTarget, GfiConfig, Learner, LearnerConfig, Method, Plant, Region};

#[test]
fn the_one_sided_probability_is_the_normal_cdf() {
    // Φ(z) to 16 digits (mpmath's ncdf at 30 digits).
    for (z, phi) in [
        (0.0, 0.5),
        (1.0, 0.841_344_746_068_542_9),
        (-1.0, 0.158_655_253_931_457_05),
        (1.959_963_984_540_054, 0.975),
        (-3.0, 0.001_349_898_031_630_094_6),
    ] {
        let got = log_p_below(z, 0.0, 1.0);
        assert!((got - f64::ln(phi)).abs() < 1e-14, "z = {z}: {got} vs {}", f64::ln(phi));
    }
    // Deep in the lower tail, no underflow: ln Φ(−10) = ln 7.619853024160527e-24.
    assert!((log_p_below(-10.0, 0.0, 1.0) - (-53.231_285_150_512_47)).abs() < 1e-9);
    assert!((log_p_below(-40.0, 0.0, 1.0) - (-804.608_442_013_754)).abs() < 1e-6);
    // Location and scale; the upper tail tends to ln 1 = 0.
    assert_eq!(log_p_below(7.0, 5.0, 2.0).to_bits(), log_p_below(1.0, 0.0, 1.0).to_bits());
    assert!(log_p_below(40.0, 0.0, 1.0) <= 0.0 && log_p_below(40.0, 0.0, 1.0) > -1e-300);
    assert!(log_p_below(f64::NAN, 0.0, 1.0) == f64::NEG_INFINITY);
}

fn learn(gfi: GfiConfig, region: (f64, f64)) -> Learner<1, 6> {
    let mut plant = Linear::<1, 6>::new(1.0, 1.0);
    let cfg = LearnerConfig::new(Method::Gfi(gfi), Region::new(vec![region.0], vec![region.1]), 23);
    let mut l = Learner::<1, 6>::new(cfg, plant.bounds()).unwrap();
    let seeds: Vec<[f64; 6]> =
        (1..=3).map(|s| std::array::from_fn(|c| 0.05 * s as f64 * (c + 1) as f64)).collect();
    l.seed(&mut plant, &seeds).unwrap();
    l.run(&mut plant, 150).unwrap();
    l
}

fn with(target: EffortTarget, effort_dimension: bool, tol: Option<f64>) -> GfiConfig {
    let mut g = GfiConfig::default();
    g.screen.effort_target = target;
    g.screen.effort_dimension = effort_dimension;
    if let Some(t) = tol {
        g.screen.tol = t;
    }
    g
}

fn actions(l: &Learner<1, 6>) -> Vec<[u64; 6]> {
    l.table().entries().iter().map(|e| e.action.map(f64::to_bits)).collect()
}

#[test]
fn beyond_reach_the_effort_dimension_drops_out() {
    // |result| ≤ 0.2 + 0.4 + … + 1.2 = 4.2 on this plant (bounds ±1): goals in [4.5, 6] are
    // never within reach, but near enough that effort can still tip the screen's choice.
    let far = (4.5, 6.0);
    let none = actions(&learn(with(EffortTarget::Unattainable, false, None), far));
    for target in [EffortTarget::Incumbent, EffortTarget::UnattainableWithinReach] {
        assert_eq!(actions(&learn(with(target, true, None), far)), none, "{target:?}");
    }
    // Not vacuous: the unattainable target screens effort there and decides otherwise.
    assert_ne!(actions(&learn(with(EffortTarget::Unattainable, true, None), far)), none);
}

#[test]
fn within_reach_the_effort_dimension_stays() {
    // A tolerance wider than the whole result range: every goal is within reach of every entry.
    let near = (0.0, 3.0);
    let wide = Some(1e6);
    let unattainable = actions(&learn(with(EffortTarget::Unattainable, true, wide), near));
    let within = actions(&learn(with(EffortTarget::UnattainableWithinReach, true, wide), near));
    assert_eq!(within, unattainable);
    // The incumbent target asks for less than the best effort there: another screen, other
    // decisions; and both differ from no effort dimension at all.
    let incumbent = actions(&learn(with(EffortTarget::Incumbent, true, wide), near));
    let none = actions(&learn(with(EffortTarget::Unattainable, false, wide), near));
    assert_ne!(incumbent, unattainable);
    assert_ne!(incumbent, none);
}

#[test]
fn the_open_range_configuration_is_ours_with_the_incumbent_target() {
    let (o, d) = (GfiConfig::open_range(), GfiConfig::default());
    assert_eq!(o.screen.effort_target, EffortTarget::Incumbent);
    assert_eq!(d.screen.effort_target, EffortTarget::Unattainable);
    let mut back = o.clone();
    back.screen.effort_target = EffortTarget::Unattainable;
    assert_eq!(back, d);
}
