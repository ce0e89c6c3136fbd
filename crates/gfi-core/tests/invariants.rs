//! Invariants of the table, the query and the learners, by proptest and by closed forms:
//! goodness in [0, 1] and equal to a from-scratch recomputation, interpolation weights summing to
//! 1 and reproducing the goal, bounds respected, typed errors for empty tables and bad plants,
//! and bit-identical runs from the same seed.
#![allow(clippy::float_cmp)] // bit-identical runs are the point of some tests here.

mod common;

use common::Linear;
use gfi_core::screen::{RunningMedian, log_interval_probability, log_p_within};
use gfi_core::{
    ActionBounds, CombinationWeighting, GfiConfig, GfiError, Learner, LearnerConfig, Method,
    MooreConfig, Outcome, Penalty, Plant, PlantFailure, Region, RfiConfig, query,
};
use proptest::prelude::*;

/// A nonlinear plant with failures: result = (Σ a_i)³/100 + a_0, effort = Σ a_i²; fails when
/// a_0 + a_1 > 5.
#[derive(Clone)]
struct Cubic;
impl Plant<1, 4> for Cubic {
    fn bounds(&self) -> ActionBounds {
        ActionBounds::uniform(4, -3.0, 3.0).unwrap()
    }
    fn execute(&mut self, a: &[f64; 4]) -> Result<Outcome<1>, PlantFailure> {
        if a[0] + a[1] > 5.0 {
            return Err(PlantFailure { reason: "too fast".into() });
        }
        let s: f64 = a.iter().sum();
        Ok(Outcome { result: [s * s * s / 100.0 + a[0]], effort: a.iter().map(|v| v * v).sum() })
    }
}

fn learner(method: Method, seed: u64) -> Learner<1, 4> {
    Learner::new(
        LearnerConfig::new(method, Region::new(vec![-1.0], vec![3.0]), seed),
        Cubic.bounds(),
    )
    .unwrap()
}

const SEEDS: [[f64; 4]; 3] = [[0.5, 0.0, 0.0, 0.0], [1.0, 0.5, 0.0, 0.0], [1.5, 1.0, 0.5, 0.0]];

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn goodness_is_in_unit_interval_and_matches_recomputation(
        seed in 0u64..1000, k in 1usize..8, iters in 5u64..120, rank_too in any::<bool>()
    ) {
        // Goodness is kept only by the weightings that read it.
        let mut g = GfiConfig::paper();
        g.weighting = if rank_too {
            CombinationWeighting::RankAndGoodness
        } else {
            CombinationWeighting::Goodness
        };
        let mut cfg = LearnerConfig::new(Method::Gfi(g), Region::new(vec![-1.0], vec![3.0]), seed);
        cfg.goodness_k = k;
        let mut l = Learner::<1, 4>::new(cfg, Cubic.bounds()).unwrap();
        l.seed(&mut Cubic, &SEEDS).unwrap();
        l.run(&mut Cubic, iters).unwrap();
        let scratch = l.table().goodness_from_scratch();
        for (e, s) in l.table().entries().iter().zip(&scratch) {
            prop_assert!((0.0..=1.0).contains(&e.goodness));
            prop_assert_eq!(e.goodness, *s, "incremental goodness differs from recomputation");
        }
    }

    #[test]
    fn goodness_incremental_update_is_exact_in_2d(seed in 0u64..1000, k in 1usize..7) {
        let plant = Linear::<2, 6>::new(1.0, 3.0);
        let g = GfiConfig { weighting: CombinationWeighting::Goodness, ..GfiConfig::paper() };
        let mut cfg = LearnerConfig::new(
            Method::Gfi(g),
            Region::new(vec![0.0, 0.0], vec![5.0, 5.0]),
            seed,
        );
        cfg.goodness_k = k;
        let mut p = plant.clone();
        let mut l = Learner::<2, 6>::new(cfg, p.bounds()).unwrap();
        // A random fill (with repeated actions, hence tied results), then GFI steps.
        let mut rng = gfi_core::rng::stream(seed, "fill", 0);
        let mut fill: Vec<[f64; 6]> = (0..250)
            .map(|_| std::array::from_fn(|_| gfi_core::rng::uniform(&mut rng, -3.0, 3.0)))
            .collect();
        fill.extend_from_within(0..20);
        l.seed(&mut p, &fill).unwrap();
        l.run(&mut p, 30).unwrap();
        let scratch = l.table().goodness_from_scratch();
        for (e, s) in l.table().entries().iter().zip(&scratch) {
            prop_assert!((0.0..=1.0).contains(&e.goodness));
            prop_assert_eq!(e.goodness, *s);
        }
    }

    #[test]
    fn affine_weights_sum_to_one_and_hit_the_goal(
        r in prop::array::uniform3(prop::array::uniform2(-100.0..100.0f64)),
        g in prop::array::uniform2(-100.0..100.0f64),
    ) {
        let mut lambda = [0.0; 3];
        if query::affine_weights(&r, &g, 1e-3, 1e6, &mut lambda).is_some() {
            let sum: f64 = lambda.iter().sum();
            prop_assert!((sum - 1.0).abs() < 1e-9);
            for k in 0..2 {
                let hit: f64 = (0..3).map(|i| lambda[i] * r[i][k]).sum();
                prop_assert!((hit - g[k]).abs() < 1e-6 * (1.0 + g[k].abs()), "component {}", k);
            }
        } else {
            // Rejected sets are (nearly) collinear or need huge weights.
            let det = (r[1][0] - r[0][0]) * (r[2][1] - r[0][1]) - (r[2][0] - r[0][0]) * (r[1][1] - r[0][1]);
            prop_assert!(det.abs() < 1e-5 || det.abs() < 1.0);
        }
    }

    #[test]
    fn every_executed_action_respects_the_bounds(seed in 0u64..1000, moore in any::<bool>()) {
        let method = if moore { Method::Moore(MooreConfig::default()) } else { Method::Gfi(GfiConfig::paper()) };
        let mut l = learner(method, seed);
        l.seed(&mut Cubic, &SEEDS).unwrap();
        l.run(&mut Cubic, 60).unwrap();
        for e in l.table().entries() {
            prop_assert!(e.action.iter().all(|v| (-3.0..=3.0).contains(v)));
        }
    }

    #[test]
    fn interval_probability_matches_direct_evaluation(a in -8.0..8.0f64, w in 0.01..6.0f64) {
        let b = a + w;
        // Upper-tail form where both ends are positive (no cancellation), with an independent erfc.
        let q = |x: f64| 0.5 * libm_erfc(x / std::f64::consts::SQRT_2);
        let direct = if a > 0.0 { (q(a) - q(b)).ln() } else if b < 0.0 { (q(-b) - q(-a)).ln() } else { (1.0 - q(b) - q(-a)).ln() };
        let ours = log_interval_probability(a, b);
        prop_assert!((ours - direct).abs() < 1e-9 * direct.abs().max(1.0), "{} vs {}", ours, direct);
    }
}

/// erfc by its continued fraction-free series for the moderate range used above (|x| < 6):
/// erfc(x) = 1 − erf(x), erf by the Maclaurin series (converges for all x; 120 terms suffice).
fn libm_erfc(x: f64) -> f64 {
    if x < 0.0 {
        return 2.0 - libm_erfc(-x);
    }
    if x > 3.0 {
        // Continued fraction (Lentz) for the tail.
        let mut f = x;
        let mut c = x;
        let mut d = 0.0;
        for n in 1..200 {
            let an = n as f64 / 2.0;
            d = x + an * d;
            d = 1.0 / d;
            c = x + an / c;
            let delta = c * d;
            f *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        return (-x * x).exp() / (f * std::f64::consts::PI.sqrt());
    }
    let mut term = x;
    let mut sum = x;
    for n in 1..200 {
        term *= -x * x / n as f64;
        sum += term / (2 * n + 1) as f64;
    }
    1.0 - 2.0 / std::f64::consts::PI.sqrt() * sum
}

#[test]
fn far_tail_probability_matches_the_asymptotic_closed_form() {
    // P(40 < Z < 41): log Q(40) dominates; log Q(x) = −x²/2 − ln(x√(2π)) + ln(1 − 1/x² + 3/x⁴ − 15/x⁶).
    let lq = |x: f64| {
        let x2 = x * x;
        -0.5 * x2 - (x * (2.0 * std::f64::consts::PI).sqrt()).ln()
            + (1.0 - 1.0 / x2 + 3.0 / (x2 * x2) - 15.0 / (x2 * x2 * x2)).ln()
    };
    let want = lq(40.0) + (-(lq(41.0) - lq(40.0)).exp()).ln_1p();
    let got = log_interval_probability(40.0, 41.0);
    assert!((got - want).abs() < 1e-6, "{got} vs {want}");
    assert!(got.is_finite() && got < -800.0);
    // Symmetric lower tail.
    assert!((log_interval_probability(-41.0, -40.0) - got).abs() < 1e-12);
    // A wide interval around the mean is nearly certain.
    assert!(log_p_within(0.0, 50.0, 0.0, 1.0).abs() < 1e-15);
    assert_eq!(log_interval_probability(1.0, 1.0), f64::NEG_INFINITY);
}

#[test]
fn running_median_is_the_median() {
    let mut m = RunningMedian::default();
    assert_eq!(m.median(), None);
    let values = [5.0, 1.0, 9.0, 3.0, 7.0, 2.0, 8.0];
    let mut sorted = Vec::new();
    for v in values {
        m.push(v);
        sorted.push(v);
        sorted.sort_by(f64::total_cmp);
        assert_eq!(m.median(), Some(sorted[(sorted.len() - 1) / 2]));
    }
    m.push(f64::NAN);
    assert_eq!(m.len(), 7);
}

#[test]
fn same_seed_same_bits_different_seed_different_run() {
    let run = |seed| {
        let mut l = learner(Method::Gfi(GfiConfig::paper()), seed);
        l.seed(&mut Cubic, &SEEDS).unwrap();
        l.run(&mut Cubic, 80).unwrap();
        l.to_bytes().unwrap()
    };
    assert_eq!(run(11), run(11));
    assert_ne!(run(11), run(12));
}

#[test]
fn failures_are_stored_and_flagged() {
    let mut l = learner(Method::Rfi(RfiConfig { sampling: Cubic.bounds() }), 5);
    l.run(&mut Cubic, 400).unwrap();
    let failures = l.table().entries().iter().filter(|e| e.result.is_none()).count();
    // P(a0 + a1 > 5) for a0, a1 ~ U(-3, 3): (1/36)/2 = 1/72 → about 5.6 of 400.
    assert!(failures > 0, "no failure stored");
    assert_eq!(l.table().successes() + failures, 400);
    for e in l.table().entries().iter().filter(|e| e.result.is_none()) {
        assert!(e.effort.is_infinite() && !e.in_range && e.goodness == 0.0);
    }
    let out = l.table().entries().iter().filter(|e| e.result.is_some() && !e.in_range).count();
    assert!(out > 0, "out-of-range results are stored and flagged");
}

#[test]
fn empty_tables_and_bad_input_give_typed_errors() {
    let mut l = learner(Method::Gfi(GfiConfig::paper()), 1);
    assert_eq!(l.step(&mut Cubic).unwrap_err(), GfiError::EmptyTable);
    assert_eq!(
        query::best_entry(l.table(), &[1.0], &Penalty::default()).unwrap_err(),
        GfiError::EmptyTable
    );
    assert_eq!(
        query::performance(l.table(), &[[1.0]], &Penalty::default()).unwrap_err(),
        GfiError::EmptyTable
    );
    assert!(matches!(
        query::interpolated_action(l.table(), &[1.0], &Penalty::default(), 8, &Cubic.bounds()),
        Err(GfiError::EmptyTable)
    ));
    assert!(matches!(
        l.seed(&mut Cubic, &[[f64::NAN, 0.0, 0.0, 0.0]]),
        Err(GfiError::NonFinite { what: "action", index: 0, .. })
    ));
    assert!(matches!(
        l.seed(&mut Cubic, &[[0.0, 9.0, 0.0, 0.0]]),
        Err(GfiError::ActionOutOfBounds { index: 1, .. })
    ));
    l.seed(&mut Cubic, &SEEDS).unwrap();
    assert!(matches!(
        query::best_entry(l.table(), &[f64::INFINITY], &Penalty::default()),
        Err(GfiError::NonFinite { what: "goal", .. })
    ));
    assert!(Region::new(vec![0.0], vec![1.0]).check_goal(&[2.0]).is_err());

    // A plant that returns NaN: rejected, not stored.
    struct NanPlant;
    impl Plant<1, 4> for NanPlant {
        fn bounds(&self) -> ActionBounds {
            ActionBounds::uniform(4, -3.0, 3.0).unwrap()
        }
        fn execute(&mut self, _a: &[f64; 4]) -> Result<Outcome<1>, PlantFailure> {
            Ok(Outcome { result: [f64::NAN], effort: 1.0 })
        }
    }
    let before = l.table().len();
    assert!(matches!(
        l.step(&mut NanPlant),
        Err(GfiError::NonFiniteOutcome { what: "result", .. })
    ));
    assert_eq!(l.table().len(), before);

    // Bad configurations.
    let bad = |m: Method| {
        Learner::<1, 4>::new(
            LearnerConfig::new(m, Region::new(vec![0.0], vec![1.0]), 0),
            Cubic.bounds(),
        )
    };
    assert!(
        bad(Method::Gfi(GfiConfig { local_sigma_fraction: 0.0, ..GfiConfig::paper() })).is_err()
    );
    assert!(
        bad(Method::Gfi(GfiConfig {
            local_candidates: 0,
            combination_candidates: 0,
            ..GfiConfig::paper()
        }))
        .is_err()
    );
    assert!(
        bad(Method::Rfi(RfiConfig { sampling: ActionBounds::uniform(3, 0.0, 1.0).unwrap() }))
            .is_err()
    );
    let mut cfg = LearnerConfig::new(
        Method::Gfi(GfiConfig::paper()),
        Region::new(vec![0.0, 0.0], vec![1.0, 1.0]),
        0,
    );
    assert!(matches!(
        Learner::<1, 4>::new(cfg.clone(), Cubic.bounds()),
        Err(GfiError::DimensionMismatch { .. })
    ));
    cfg.region = Region::new(vec![2.0], vec![1.0]);
    assert!(Learner::<1, 4>::new(cfg, Cubic.bounds()).is_err());
    assert!(matches!(
        ActionBounds::new(vec![0.0; 4], vec![f64::NAN; 4]),
        Err(GfiError::NonFinite { what: "upper action bound", index: 0, .. })
    ));
    assert!(query::grid(&Region::new(vec![0.0], vec![1.0]), [0]).is_err());
}

#[test]
fn interpolated_lookup_reaches_goals_on_a_linear_plant() {
    // On a linear plant an affine combination of entries lands exactly where it predicts.
    let plant = Linear::<1, 6>::new(1.0, 5.0);
    let mut p = plant.clone();
    let cfg = LearnerConfig::new(
        Method::Rfi(RfiConfig { sampling: p.bounds() }),
        Region::new(vec![0.0], vec![10.0]),
        9,
    );
    let mut l = Learner::<1, 6>::new(cfg, p.bounds()).unwrap();
    l.run(&mut p, 200).unwrap();
    let a = query::interpolated_action(l.table(), &[4.0], &Penalty::default(), 8, &p.bounds())
        .unwrap()
        .unwrap();
    let o = p.execute(&a).unwrap();
    assert!((o.result[0] - 4.0).abs() < 1e-9, "{}", o.result[0]);
}
