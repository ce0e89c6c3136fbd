//! The least-spread bracketing rule and the inside goals that check the lookup
//! ([`BracketRule::LeastSpread`], [`InsideGoals::VerifyLookup`]), against closed forms on a
//! plant with two unlike ways to reach the same result.

// Actions and goals are compared bit for bit: a check executes the lookup's action itself.
#![allow(clippy::float_cmp)]

use gfi_core::query::{self, BracketRule};
use gfi_core::{
    ActionBounds, GfiConfig, GfiError, GoalChoice, InsideGoals, Learner, LearnerConfig, Method,
    Origin, Outcome, Penalty, Plant, PlantFailure, Region, ScreenConfig,
};

/// result = 100 (a0 + a1) + `bend` · 100 a0 a1, effort = a0² + 4 a1², on [−2, 2]²: a0 and a1
/// are two unlike motions (a1 costs four times the effort), and with `bend` > 0 a blend of the
/// two lands beyond its linear prediction by 100 · bend · λ(1−λ) a0 a1.
#[derive(Clone)]
struct TwoWays {
    bend: f64,
}

impl Plant<1, 2> for TwoWays {
    fn bounds(&self) -> ActionBounds {
        ActionBounds::uniform(2, -2.0, 2.0).unwrap()
    }
    fn execute(&mut self, a: &[f64; 2]) -> Result<Outcome<1>, PlantFailure> {
        let r = 100.0 * (a[0] + a[1]) + self.bend * 100.0 * a[0] * a[1];
        Ok(Outcome { result: [r], effort: a[0] * a[0] + 4.0 * a[1] * a[1] })
    }
    fn predicted_effort(&self, a: &[f64; 2]) -> Option<f64> {
        Some(a[0] * a[0] + 4.0 * a[1] * a[1])
    }
}

fn rfi_table(plant: &mut TwoWays, seeds: &[[f64; 2]]) -> Learner<1, 2> {
    let bounds = plant.bounds();
    let cfg = LearnerConfig::new(
        Method::Rfi(gfi_core::RfiConfig::from_bounds(&bounds)),
        Region::new(vec![0.0], vec![400.0]),
        1,
    );
    let mut l = Learner::new(cfg, bounds).unwrap();
    l.seed(plant, seeds).unwrap();
    l
}

/// Goal 101 between A = (1, 0) at 100 and, above it, B = (0, 1.02) at 102 (the other motion,
/// 4.16 effort) and C = (1.2, 0) at 120. The least-penalty partner is B, λ = 1/2; the
/// least-spread one is C, λ = 1/20, whose blend (1.01, 0) is exact on the bent plant while the
/// blend with B misses by 100 · bend · ¼ · 1 · 1.02.
#[test]
fn least_spread_blends_the_like_motion() {
    let mut plant = TwoWays { bend: 1.0 };
    let l = rfi_table(&mut plant, &[[1.0, 0.0], [0.0, 1.02], [1.2, 0.0]]);
    let (pen, bounds) = (Penalty::default(), plant.bounds());
    let by = |rule| query::bracketed_action_by(l.table(), &[101.0], &pen, 32, &bounds, rule);
    let least_penalty = by(BracketRule::LeastPenalty).unwrap();
    let least_spread = by(BracketRule::LeastSpread).unwrap();
    assert_eq!(
        least_penalty,
        query::bracketed_action(l.table(), &[101.0], &pen, 32, &bounds).unwrap()
    );
    assert!(least_penalty.bracketed && least_spread.bracketed);
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    // Actions in half-widths (2): u_A = (0.5, 0), u_B = (0, 0.51), u_C = (0.6, 0).
    let (pa, pb) = (least_penalty.action, least_spread.action);
    assert!(close(pa[0], 0.5) && close(pa[1], 0.51), "{pa:?}");
    assert!(close(pb[0], 1.01) && close(pb[1], 0.0), "{pb:?}");
    assert!(close(least_penalty.spread, 0.25 * (0.25 + 0.51 * 0.51)));
    assert!(close(least_spread.spread, 0.05 * 0.95 * 0.01));
    let land = |a: &[f64; 2]| plant.clone().execute(a).unwrap().result[0];
    assert!(close(land(&pb), 101.0));
    assert!(close(land(&pa), 101.0 + 100.0 * 0.5 * 0.51), "{}", land(&pa));
    // Beyond every result there is nothing to bracket, whatever the rule.
    let beyond = query::bracketed_action_by(
        l.table(),
        &[150.0],
        &pen,
        32,
        &bounds,
        BracketRule::LeastSpread,
    )
    .unwrap();
    assert!(!beyond.bracketed && beyond.spread == 0.0);
}

fn checking_to(draws: usize, accuracy: Option<f64>, seed: u64) -> Learner<1, 2> {
    let gfi = GfiConfig {
        screen: ScreenConfig::default(),
        inside_goals: InsideGoals::VerifyLookup { draws, accuracy },
        ..GfiConfig::open_range()
    };
    let mut cfg = LearnerConfig::new(Method::Gfi(gfi), Region::new(vec![50.0], vec![400.0]), seed);
    // Every goal inside the explored range.
    cfg.goal = GoalChoice::OpenFrontier {
        axis: 0,
        step_fraction: 0.05,
        min_step: 5.0,
        frontier_share: 0.0,
    };
    Learner::new(cfg, TwoWays { bend: 1.0 }.bounds()).unwrap()
}

/// Each check is the least-spread bracket's action for its goal, executed unscreened; one that
/// lands farther than the screen's tolerance (10) from its goal makes that goal the next one,
/// searched for as usual; one that lands within it is followed by another check.
#[test]
fn a_lookup_check_is_the_bracket_and_a_miss_is_the_next_goal() {
    let (hits, misses) = checks_against(None, 10.0);
    assert!(hits > 0 && misses > 0, "{hits} hits, {misses} misses");
}

/// With an accuracy, a check misses when it lands farther than that from its goal, whatever
/// the screen's tolerance: a stricter accuracy finds more holes from the same seeds.
#[test]
fn a_lookup_check_misses_by_its_accuracy() {
    let (hits, misses) = checks_against(Some(2.0), 2.0);
    assert!(hits > 0 && misses > 0, "{hits} hits, {misses} misses");
    let (_, screened) = checks_against(None, 10.0);
    let (_, loose) = checks_against(Some(1e6), 1e6);
    assert_eq!(loose, 0);
    assert!(misses > screened, "{misses} misses at 2, {screened} at the screen's 10");
}

#[test]
fn a_lookup_check_accuracy_must_be_positive_and_finite() {
    for a in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let inside_goals = InsideGoals::VerifyLookup { draws: 4, accuracy: Some(a) };
        let gfi = GfiConfig { inside_goals, ..GfiConfig::default() };
        let cfg = LearnerConfig::new(Method::Gfi(gfi), Region::new(vec![0.0], vec![1.0]), 0);
        let err = Learner::<1, 2>::new(cfg, TwoWays { bend: 0.0 }.bounds()).unwrap_err();
        match err {
            GfiError::InvalidConfig { name: "lookup check accuracy", value, .. } => {
                assert!(value == a || (a.is_nan() && value.is_nan()), "{value} for {a}");
            }
            other => panic!("{other:?} for {a}"),
        }
    }
}

/// Runs checking learners (`accuracy`) on the bent plant, asserting that every check is the
/// least-spread bracket's action and that a check landing farther than `threshold` from its
/// goal is followed by a search for that goal; the checks that hit and that missed.
fn checks_against(accuracy: Option<f64>, threshold: f64) -> (usize, usize) {
    let mut plant = TwoWays { bend: 1.0 };
    let (mut hits, mut misses) = (0, 0);
    for seed in 0..4 {
        let mut l = checking_to(4, accuracy, seed);
        l.seed(&mut plant, &[[0.5, 0.0], [0.0, 0.6], [1.0, 0.2], [0.3, 0.9], [1.5, 0.0]]).unwrap();
        let mut missed: Option<f64> = None;
        for _ in 0..40 {
            let p = l.propose(&plant).unwrap();
            let goal = p.goal.unwrap()[0];
            if let Some(g) = missed.take() {
                assert_eq!(goal, g, "the hole is the next goal");
                assert!(p.candidates > 1 && p.log_p.is_some(), "the hole is searched for");
            } else {
                assert_eq!((p.origin, p.candidates, p.log_p), (Origin::Combination, 1, None));
                let b = query::bracketed_action_by(
                    l.table(),
                    &[goal],
                    &Penalty::default(),
                    32,
                    &plant.bounds(),
                    BracketRule::LeastSpread,
                )
                .unwrap();
                assert_eq!(p.action, b.action);
            }
            let o = plant.execute(&p.action);
            let landed = o.as_ref().unwrap().result[0];
            if p.candidates == 1 {
                if (landed - goal).abs() > threshold {
                    misses += 1;
                    missed = Some(goal);
                } else {
                    hits += 1;
                }
            }
            l.record(p.id, o).unwrap();
        }
    }
    (hits, misses)
}

/// A learner saved with a hole, or with a check pending, goes on as the one never saved, with
/// the screen's tolerance or its own accuracy.
#[test]
fn holes_and_pending_checks_survive_a_save() {
    for accuracy in [None, Some(2.0)] {
        survives_a_save(accuracy);
    }
}

fn survives_a_save(accuracy: Option<f64>) {
    let mut plant = TwoWays { bend: 1.0 };
    let mut a = checking_to(4, accuracy, 3);
    a.seed(&mut plant, &[[0.5, 0.0], [0.0, 0.6], [1.0, 0.2], [0.3, 0.9], [1.5, 0.0]]).unwrap();
    let mut saved_with = (0, 0);
    for _ in 0..30 {
        let p = a.propose(&plant).unwrap();
        let mut b = Learner::<1, 2>::from_bytes(&a.to_bytes().unwrap()).unwrap();
        assert_eq!(b.pending(), Some(p));
        let o = plant.execute(&p.action);
        a.record(p.id, o.clone()).unwrap();
        b.record(p.id, o).unwrap();
        let mut c = Learner::<1, 2>::from_bytes(&a.to_bytes().unwrap()).unwrap();
        let (pa, pb, pc) =
            (a.propose(&plant).unwrap(), b.propose(&plant).unwrap(), c.propose(&plant).unwrap());
        assert_eq!((pa, pa), (pb, pc));
        saved_with.0 += usize::from(p.candidates == 1);
        saved_with.1 += usize::from(pa.candidates > 1);
        let o = plant.execute(&pa.action);
        a.record(pa.id, o).unwrap();
    }
    assert!(saved_with.0 > 0 && saved_with.1 > 0, "{saved_with:?}");
}

#[test]
fn no_draws_is_a_config_error() {
    let gfi = GfiConfig {
        inside_goals: InsideGoals::VerifyLookup { draws: 0, accuracy: None },
        ..GfiConfig::default()
    };
    let cfg = LearnerConfig::new(Method::Gfi(gfi), Region::new(vec![0.0], vec![1.0]), 0);
    let err = Learner::<1, 2>::new(cfg, TwoWays { bend: 0.0 }.bounds()).unwrap_err();
    assert!(matches!(err, GfiError::InvalidConfig { name: "inside goal draws", .. }), "{err:?}");
}
