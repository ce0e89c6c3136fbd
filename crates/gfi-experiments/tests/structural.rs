//! Our sim-to-real recipe's parts against numbers established outside them: the structural
//! calibration recovers the structure that made the throws; its identifiability report says
//! what the throws cannot see; the residual model's Gaussian process against the closed form
//! of two points and its leave-one-out identity against refits; the informative throws spread
//! over distance; the fallbacks and the settings that cannot work are typed.

use gfi_core::ActionBounds;
use gfi_experiments::sim2real::residual::{ResidualFallback, ResidualModel};
use gfi_experiments::sim2real::structural::{
    Fallback, FitConfig, ModelKind, PARAMETERS, Parameter, StructuralModel, Structure,
    calibrate_structure, informative_throws,
};
use gfi_experiments::sim2real::{Recipe, SimToRealConfig};

fn ramp(f: f64, g: f64) -> [f64; 12] {
    let v = [50f64.to_radians(), 65f64.to_radians()];
    std::array::from_fn(|i| {
        let k = (i % 6 + 1) as f64 / 6.0;
        if i < 6 { f * v[0] * k } else { g * v[1] * k }
    })
}

fn slot(p: Parameter) -> usize {
    PARAMETERS.iter().position(|q| *q == p).unwrap()
}

#[test]
fn the_structural_fit_recovers_the_structure_that_made_the_throws() {
    let model = StructuralModel::new(ModelKind::Crude, 3.0);
    // The crude model has no clamp joint: five parameters; the converged one seven.
    assert_eq!(model.active().len(), 5);
    assert_eq!(StructuralModel::new(ModelKind::Converged, 3.0).active().len(), 7);
    let mut truth = Structure::NOMINAL;
    truth.z[slot(Parameter::Stiffness)] = 1.0; // EI × e^0.3 = 1.35
    truth.z[slot(Parameter::Time)] = 0.5; // × e^0.05 = 1.051
    let mut world = model.thrower(&truth).unwrap();
    // Ramps and whips (a joint slowing down over its last steps): shapes that load the stick
    // differently, so that stiffness, damping and time are told apart.
    let whip = |f: f64, g: f64, back: f64| -> [f64; 12] {
        let mut a = ramp(f, g);
        a[5] *= back;
        a[11] *= back;
        a
    };
    let commands: Vec<[f64; 12]> = vec![
        ramp(0.45, 0.5),
        ramp(0.55, 0.45),
        ramp(0.6, 0.7),
        ramp(0.5, 0.75),
        ramp(0.7, 0.65),
        ramp(0.62, 0.4),
        whip(0.6, 0.6, 0.3),
        whip(0.7, 0.5, -0.2),
        whip(0.5, 0.7, 0.5),
        whip(0.65, 0.65, 0.0),
        ramp(0.58, 0.62),
        whip(0.55, 0.55, 0.6),
    ];
    let throws: Vec<([f64; 12], f64)> =
        commands.iter().filter_map(|a| world.landing(a).map(|d| (*a, d))).collect();
    assert!(throws.len() >= 11, "{} throws landed", throws.len());
    let (fit_set, held) = throws.split_at(10);
    let cfg = FitConfig { prior_cm: 0.1, patience: 30 };
    let fit = calibrate_structure(&model, &Structure::NOMINAL, fit_set, held, &cfg).unwrap();
    assert_eq!(fit.fallback, None, "{fit:?}");
    assert!(fit.error_before_cm > 3.0, "the nominal model is off: {} cm", fit.error_before_cm);
    assert!(fit.error_after_cm < 0.3, "after: {} cm ({:?})", fit.error_after_cm, fit.structure);
    assert!(fit.held_out_after_cm < 0.5, "held out after: {} cm", fit.held_out_after_cm);
    // (A ±10 % ball mass is nearly invisible to these throws, whose landings it moves by less
    // than the prior's weight: the report calls it unseen, and it is not asserted here.)
    let value = |p| fit.parameters.iter().find(|x| x.parameter == p).unwrap();
    for (p, want) in [(Parameter::Stiffness, 0.3f64.exp()), (Parameter::Time, 0.05f64.exp())] {
        let got = value(p).value;
        assert!((got - want).abs() < 0.03 * want, "{}: {got} against {want}", p.name());
        assert!(value(p).seen, "{} is seen by these throws", p.name());
    }
    // The report: singular values largest first, one per active parameter, the slices' RMS
    // at least the fit's own.
    assert_eq!(fit.singular_values.len(), 5);
    assert!(fit.singular_values.windows(2).all(|w| w[0] >= w[1]));
    for p in &fit.parameters {
        assert!((0.0..=1.0).contains(&p.variance_ratio));
        assert_eq!(p.seen, p.variance_ratio < 0.5);
        assert!(p.slice_cm.iter().all(|s| s.is_finite()), "{p:?}");
    }
}

#[test]
fn a_direction_the_throws_cannot_see_stays_with_the_prior() {
    // The nominal cup is 0.2 mm deep: a log-step of its depth moves no landing, so the throws
    // cannot see it; the fit must leave it at its prior (z = 0) and report it unseen.
    let model = StructuralModel::new(ModelKind::Crude, 3.0);
    let mut truth = Structure::NOMINAL;
    truth.z[slot(Parameter::Stiffness)] = -0.5;
    let mut world = model.thrower(&truth).unwrap();
    let throws: Vec<([f64; 12], f64)> =
        [(0.5, 0.6), (0.55, 0.5), (0.6, 0.7), (0.65, 0.55), (0.7, 0.65)]
            .iter()
            .map(|&(f, g)| ramp(f, g))
            .filter_map(|a| world.landing(&a).map(|d| (a, d)))
            .collect();
    let fit = calibrate_structure(&model, &Structure::NOMINAL, &throws, &[], &FitConfig::default())
        .unwrap();
    assert_eq!(fit.fallback, None, "{fit:?}");
    let depth = fit.parameters.iter().find(|x| x.parameter == Parameter::CupDepth).unwrap();
    assert!(!depth.seen && depth.variance_ratio > 0.9, "{depth:?}");
    assert!(fit.structure.z[slot(Parameter::CupDepth)].abs() < 0.1, "{:?}", fit.structure);
}

#[test]
fn too_few_throws_fall_back_to_the_previous_structure() {
    let model = StructuralModel::new(ModelKind::Crude, 3.0);
    let mut previous = Structure::NOMINAL;
    previous.z[0] = 0.7;
    let one = [(ramp(0.5, 0.5), 2000.0)];
    let fit = calibrate_structure(&model, &previous, &one, &[], &FitConfig::default()).unwrap();
    assert_eq!(fit.fallback, Some(Fallback::TooFewThrows { have: 1, need: 3 }));
    assert_eq!(fit.structure, previous);
    let bad = FitConfig { prior_cm: 0.0, ..FitConfig::default() };
    assert!(calibrate_structure(&model, &previous, &one, &[], &bad).is_err());
}

fn bounds() -> ActionBounds {
    ActionBounds::new(vec![-1.0; 12], vec![1.0; 12]).unwrap()
}

fn point(x: f64, y: f64) -> [f64; 12] {
    let mut a = [0.0; 12];
    a[0] = x;
    a[1] = y;
    a
}

#[test]
fn the_gaussian_process_of_two_points_is_its_closed_form() {
    // Points at a and b with residuals +3 and −1 (mean 1): K + σ_n²I = [[s+n, s e], [s e,
    // s+n]] with s = σ_f², n = σ_n², e = exp(−‖a − b‖²/2ℓ²). At a query q with kernel vector
    // k, the mean is 1 + kᵀ (K + nI)⁻¹ (2, −2) and the variance s − kᵀ (K + nI)⁻¹ k.
    let (a, b, q) = (point(0.2, 0.0), point(-0.3, 0.1), point(0.0, 0.4));
    let (l, sf, sn) = (0.5, 2.0, 0.7);
    let m = ResidualModel::with_hyper(&[(a, 3.0), (b, -1.0)], &bounds(), l, sf, sn).unwrap();
    let (s, n) = (sf * sf, sn * sn);
    let d2 = |x: &[f64; 12], y: &[f64; 12]| -> f64 {
        x.iter().zip(y).map(|(u, v)| (u - v).powi(2)).sum()
    };
    let kern = |x: &[f64; 12], y: &[f64; 12]| s * (-d2(x, y) / (2.0 * l * l)).exp();
    let (k11, k12) = (s + n, kern(&a, &b));
    let det = k11 * k11 - k12 * k12;
    let inv = [[k11 / det, -k12 / det], [-k12 / det, k11 / det]];
    let k = [kern(&q, &a), kern(&q, &b)];
    let y = [2.0, -2.0];
    let w = [inv[0][0] * y[0] + inv[0][1] * y[1], inv[1][0] * y[0] + inv[1][1] * y[1]];
    let mean = 1.0 + k[0] * w[0] + k[1] * w[1];
    let quad =
        k[0] * (inv[0][0] * k[0] + inv[0][1] * k[1]) + k[1] * (inv[1][0] * k[0] + inv[1][1] * k[1]);
    let (got_mean, got_sd) = m.predict(&q);
    assert!((got_mean - mean).abs() < 1e-12, "{got_mean} against {mean}");
    assert!((got_sd - (s - quad).sqrt()).abs() < 1e-12, "{got_sd} against {}", (s - quad).sqrt());
    assert!((m.mean(&q) - mean).abs() < 1e-12);
    // The log marginal likelihood: −½ yᵀ(K + nI)⁻¹y − ½ ln det − ln 2π.
    let ll =
        -0.5 * (y[0] * w[0] + y[1] * w[1]) - 0.5 * det.ln() - (2.0 * std::f64::consts::PI).ln();
    assert!(
        (m.hyper().log_likelihood - ll).abs() < 1e-12,
        "{} against {ll}",
        m.hyper().log_likelihood
    );
}

#[test]
fn leave_one_out_is_the_refit_without_the_point() {
    let pts: Vec<([f64; 12], f64)> = (0..10)
        .map(|i| {
            let x = -0.9 + 0.2 * i as f64;
            (point(x, 0.3 * x * x), 10.0 * (2.0 * x).sin() + 0.5 * i as f64)
        })
        .collect();
    let (l, sf, sn) = (0.4, 8.0, 0.5);
    let m = ResidualModel::with_hyper(&pts, &bounds(), l, sf, sn).unwrap();
    // With the constant mean m of all points held, the identity is
    // (y_i − m) − k_{−i}ᵀ (K_{−i} + σ_n² I)⁻¹ (y_{−i} − m) = α_i / [(K + σ_n² I)⁻¹]_ii.
    let m_all = pts.iter().map(|p| p.1).sum::<f64>() / pts.len() as f64;
    for i in [0, 4, 9] {
        let others: Vec<([f64; 12], f64)> = pts
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, (a, r))| (*a, r - m_all))
            .collect();
        let want = (pts[i].1 - m_all) - kernel_only(&others, &pts[i].0, l, sf, sn);
        let got = m.loo_residual(i).unwrap();
        assert!((got - want).abs() < 1e-9, "point {i}: {got} against {want}");
    }
}

/// kᵀ (K + σ_n² I)⁻¹ y at `q` for the points `pts` with no mean subtracted, solved by Gaussian
/// elimination here (independently of the code under test).
fn kernel_only(pts: &[([f64; 12], f64)], q: &[f64; 12], l: f64, sf: f64, sn: f64) -> f64 {
    let n = pts.len();
    let kern = |x: &[f64; 12], y: &[f64; 12]| {
        let d2: f64 = x.iter().zip(y).map(|(u, v)| (u - v).powi(2)).sum();
        sf * sf * (-d2 / (2.0 * l * l)).exp()
    };
    let mut a: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let mut row: Vec<f64> = (0..n)
                .map(|j| kern(&pts[i].0, &pts[j].0) + if i == j { sn * sn } else { 0.0 })
                .collect();
            row.push(pts[i].1);
            row
        })
        .collect();
    for c in 0..n {
        let p = (c..n).max_by(|x, y| a[*x][c].abs().total_cmp(&a[*y][c].abs())).unwrap();
        a.swap(c, p);
        for r in 0..n {
            if r != c {
                let f = a[r][c] / a[c][c];
                for k in c..=n {
                    a[r][k] -= f * a[c][k];
                }
            }
        }
    }
    (0..n).map(|i| kern(q, &pts[i].0) * a[i][n] / a[i][i]).sum()
}

#[test]
fn the_residual_model_learns_a_smooth_error_and_knows_where_it_does_not() {
    let f = |x: f64, y: f64| 15.0 * (1.5 * x).sin() + 5.0 * y;
    let pts: Vec<([f64; 12], f64)> = (0..40)
        .map(|i| {
            let (x, y) = (-0.8 + 0.04 * i as f64, 0.3 * ((i * 7 % 11) as f64 / 11.0 - 0.5));
            (point(x, y), f(x, y))
        })
        .collect();
    let m = ResidualModel::fit(&pts, &bounds()).unwrap();
    let (mu, sd) = m.predict(&point(0.1, 0.05));
    assert!((mu - f(0.1, 0.05)).abs() < 1.0, "{mu} against {}", f(0.1, 0.05));
    assert!(sd < 1.5, "{sd}");
    // Far from every point the uncertainty is the prior's.
    let mut far = [0.9; 12];
    far[0] = -0.9;
    let (_, sd_far) = m.predict(&far);
    assert!(sd_far > 0.9 * m.hyper().signal_cm, "{sd_far} against {}", m.hyper().signal_cm);
}

#[test]
fn a_residual_model_without_enough_good_points_is_a_typed_fallback() {
    let few: Vec<([f64; 12], f64)> = (0..3).map(|i| (point(0.1 * i as f64, 0.0), 1.0)).collect();
    assert_eq!(
        ResidualModel::fit(&few, &bounds()).unwrap_err(),
        ResidualFallback::TooFewPoints { have: 3, need: 8 }
    );
    let mut nan: Vec<([f64; 12], f64)> =
        (0..10).map(|i| (point(0.1 * i as f64, 0.0), i as f64)).collect();
    nan[6].1 = f64::NAN;
    assert_eq!(
        ResidualModel::fit(&nan, &bounds()).unwrap_err(),
        ResidualFallback::NotFinite { index: 6 }
    );
}

#[test]
fn informative_throws_spread_over_distance_and_action() {
    // Twenty throws on a line in action space, landing in order: the first pick is the median
    // distance, the next two are the two ends, and no throw is picked twice.
    let throws: Vec<([f64; 12], f64)> =
        (0..20).map(|i| (point(-0.95 + 0.1 * i as f64, 0.0), 1500.0 + 50.0 * i as f64)).collect();
    let picks = informative_throws(&throws, &bounds(), 5);
    assert_eq!(picks.len(), 5);
    assert_eq!(picks[0], 10);
    let mut ends = [picks[1], picks[2]];
    ends.sort();
    assert_eq!(ends, [0, 19]);
    let mut sorted = picks.clone();
    sorted.sort();
    sorted.dedup();
    assert_eq!(sorted.len(), 5);
    assert_eq!(informative_throws(&throws, &bounds(), 50).len(), 20);
    assert!(informative_throws(&[], &bounds(), 5).is_empty());
}

#[test]
fn settings_that_cannot_work_are_typed_errors_naming_the_setting() {
    let check = |f: &dyn Fn(&mut SimToRealConfig), name: &str| {
        let mut c = SimToRealConfig::quick();
        f(&mut c);
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
    };
    check(&|c| c.ours.explore_share = 1.0, "ours.explore_share");
    check(&|c| c.ours.explore_share = f64::NAN, "ours.explore_share");
    check(&|c| c.ours.trust_cm = 0.0, "ours.trust_cm");
    check(&|c| c.ours.range_step_mm = 0.0, "ours.range_step_mm");
    check(&|c| c.ours.calibration_throws = 2, "ours.calibration_throws");
    check(&|c| c.ours.fit.prior_cm = 0.0, "ours.fit.prior_cm");
    check(&|c| c.ours.fit.patience = 0, "ours.fit.patience");
    check(&|c| c.recipes.clear(), "recipes");
    check(&|c| c.recipes = vec![Recipe::Ours, Recipe::Ours], "recipes");
    assert!(SimToRealConfig::full().validate().is_ok());
    // A typo in a nested setting is refused, not ignored.
    let mut v = serde_json::to_value(SimToRealConfig::quick()).unwrap();
    v["ours"]["trust_cn"] = serde_json::json!(3.0);
    assert!(serde_json::from_value::<SimToRealConfig>(v).is_err());
}
