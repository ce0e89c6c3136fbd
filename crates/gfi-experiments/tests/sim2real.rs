//! The calibration recovers known scales: throws "measured" on the crude model itself with
//! gravity, ball mass and time scaled are fitted back to those scales, with errors near zero
//! after the fit and the uncertainty and conditioning reported.

use gfi_experiments::sim2real::{CrudeModel, Scales, SimToRealConfig, calibrate};

fn ramp(f: f64, g: f64) -> [f64; 12] {
    let v = [50f64.to_radians(), 65f64.to_radians()];
    std::array::from_fn(|i| {
        let k = (i % 6 + 1) as f64 / 6.0;
        if i < 6 { f * v[0] * k } else { g * v[1] * k }
    })
}

#[test]
fn calibration_recovers_the_scales_that_made_the_throws() {
    let model = CrudeModel::new(SimToRealConfig::full().crude());
    let truth = Scales { gravity: 0.8, ball_mass: 0.9, time: 1.05, damping: 1.0 };
    let mut world = model.thrower(&truth).unwrap();
    let commands: Vec<[f64; 12]> =
        [(0.5, 0.5), (0.55, 0.6), (0.6, 0.5), (0.65, 0.7), (0.7, 0.6), (0.5, 0.7)]
            .map(|(f, g)| ramp(f, g))
            .to_vec();
    let throws: Vec<([f64; 12], f64)> =
        commands.iter().filter_map(|a| world.landing(a).map(|d| (*a, d))).collect();
    assert!(throws.len() >= 5, "{} throws landed", throws.len());
    let (fit, held) = throws.split_at(5);
    let c = calibrate(&model, fit, held, false, 0.0).unwrap();
    assert!(c.error_before_cm > 5.0, "the uncalibrated model is off: {} cm", c.error_before_cm);
    // The throws were made with the default tolerance and are fitted at 1e-10: their landings
    // differ by the integration error only (well under a millimetre).
    assert!(c.error_after_cm < 0.05, "after: {} cm ({:?})", c.error_after_cm, c.scales);
    assert!(c.held_out_after_cm < 0.05, "held out after: {} cm", c.held_out_after_cm);
    for (got, want) in [(c.scales.gravity, 0.8), (c.scales.ball_mass, 0.9), (c.scales.time, 1.05)] {
        assert!((got - want).abs() < 1e-3 * want, "{:?}", c.scales);
    }
    assert!(c.condition.is_finite() && c.condition >= 1.0);
    assert!(c.std_errors.gravity.is_finite() && c.std_errors.gravity < 1e-2);
}

#[test]
fn a_weak_prior_pulls_toward_the_model_as_it_is_only_as_far_as_the_data_allow() {
    let model = CrudeModel::new(SimToRealConfig::full().crude());
    let truth = Scales { gravity: 0.8, ball_mass: 0.9, time: 1.05, damping: 1.0 };
    let mut world = model.thrower(&truth).unwrap();
    let throws: Vec<([f64; 12], f64)> =
        [(0.5, 0.5), (0.55, 0.6), (0.6, 0.5), (0.65, 0.7), (0.7, 0.6)]
            .map(|(f, g)| ramp(f, g))
            .iter()
            .filter_map(|a| world.landing(a).map(|d| (*a, d)))
            .collect();
    let plain = calibrate(&model, &throws, &[], false, 0.0).unwrap();
    let prior = 5.0;
    let pulled = calibrate(&model, &throws, &[], false, prior).unwrap();
    // The prior's cost at the truth bounds the whole objective at the minimum (the data's
    // residuals vanish at the truth): Σ r² + p² Σ (ln s)² there.
    let ln = |s: Scales| [s.gravity.ln(), s.ball_mass.ln(), s.time.ln()];
    let prior_cost = |s: Scales| ln(s).iter().map(|x| (prior * x).powi(2)).sum::<f64>();
    let rss = pulled.error_after_cm.powi(2); // a lower bound: mean |r| squared ≤ Σ r² / m ≤ Σ r²
    assert!(rss + prior_cost(pulled.scales) <= prior_cost(truth) * (1.0 + 1e-6) + 1e-9);
    // Pulled toward 1: the fitted scales' distance from the model as it is shrinks.
    let dist = |s: Scales| ln(s).iter().map(|x| x * x).sum::<f64>();
    assert!(dist(pulled.scales) < dist(plain.scales), "{:?} vs {:?}", pulled.scales, plain.scales);
    // And the data still speak: the fitted model is far better than the uncalibrated one.
    assert!(pulled.error_after_cm < 0.25 * pulled.error_before_cm, "{pulled:?}");
    let err = calibrate(&model, &throws, &[], false, f64::NAN).unwrap_err();
    assert!(err.to_string().contains("prior_cm"), "{err}");
}

#[test]
fn the_damping_is_fitted_too_when_asked() {
    let model = CrudeModel::new(SimToRealConfig::full().crude());
    let truth = Scales { gravity: 0.9, ball_mass: 1.1, time: 1.05, damping: 1.6 };
    let mut world = model.thrower(&truth).unwrap();
    let throws: Vec<([f64; 12], f64)> = [
        (0.5, 0.5),
        (0.55, 0.6),
        (0.6, 0.5),
        (0.65, 0.7),
        (0.7, 0.6),
        (0.5, 0.7),
        (0.75, 0.75),
        (0.6, 0.8),
    ]
    .map(|(f, g)| ramp(f, g))
    .iter()
    .filter_map(|a| world.landing(a).map(|d| (*a, d)))
    .collect();
    assert!(throws.len() >= 6, "{} throws landed", throws.len());
    let c = calibrate(&model, &throws, &[], true, 0.0).unwrap();
    assert!(c.error_after_cm < 0.05, "after: {} cm ({:?})", c.error_after_cm, c.scales);
    for (got, want) in [
        (c.scales.gravity, truth.gravity),
        (c.scales.ball_mass, truth.ball_mass),
        (c.scales.time, truth.time),
        (c.scales.damping, truth.damping),
    ] {
        assert!((got - want).abs() < 1e-2 * want, "{:?}", c.scales);
    }
    assert!(c.std_errors.damping.is_finite() && c.std_errors.damping > 0.0);
}
