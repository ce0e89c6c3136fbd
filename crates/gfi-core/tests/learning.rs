//! GFI on synthetic redundant plants whose optimum is known in closed form: result = A·a,
//! effort = ‖a‖², so the least effort that reaches g is gᵀ(AAᵀ)⁻¹g (the minimum-norm solution).
//! The effort slope stays below the error weight over every reachable result, so no table can
//! score below that optimum, and GFI must approach it and beat random fill-in at equal trials.

mod common;

use common::Linear;
use gfi_core::{
    GfiConfig, GoalChoice, Learner, LearnerConfig, Method, MooreConfig, Penalty, Plant, Region,
    RfiConfig, query,
};

fn run<const N: usize, const M: usize>(
    plant: &Linear<N, M>,
    method: &Method,
    region: &Region,
    seeds: &[[f64; M]],
    seed: u64,
    tries: u64,
    grid: &[[f64; N]],
) -> f64 {
    let mut p = plant.clone();
    let mut cfg = LearnerConfig::new(method.clone(), region.clone(), seed);
    cfg.stream_index = seed;
    let mut l = Learner::<N, M>::new(cfg, p.bounds()).unwrap();
    l.seed(&mut p, seeds).unwrap();
    l.run(&mut p, tries - seeds.len() as u64).unwrap();
    assert_eq!(l.iteration(), tries);
    // Every stored action respects the bounds.
    let b = p.bounds();
    for e in l.table().entries() {
        for i in 0..M {
            assert!(e.action[i] >= b.lower()[i] && e.action[i] <= b.upper()[i]);
        }
    }
    query::performance(l.table(), grid, &Penalty::default()).unwrap().penalty
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn one_dimensional_task_approaches_the_minimum_norm_optimum() {
    let plant = Linear::<1, 12>::new(100.0, 6.0);
    let region = Region::new(vec![0.0], vec![2500.0]);
    let grid = query::grid(&region, [101]).unwrap();
    let opt = mean(&grid.iter().map(|g| plant.optimal_effort(g)).collect::<Vec<_>>());
    // The closed form: mean of g²/‖c‖² over the grid.
    let c2 = plant.a.norm_squared();
    let closed = mean(&grid.iter().map(|g| g[0] * g[0] / c2).collect::<Vec<_>>());
    assert!((opt - closed).abs() < 1e-9 * closed);
    let seeds: Vec<[f64; 12]> = (1..=3)
        .map(|k| {
            let mut a = [0.0; 12];
            a[0] = 0.5 * k as f64;
            a
        })
        .collect();
    let gfi = Method::Gfi(GfiConfig::paper());
    let rfi = Method::Rfi(RfiConfig { sampling: plant.bounds() });
    let moore = Method::Moore(MooreConfig::default());
    let at = |m: &Method, tries: u64, seeds_n: u64| -> Vec<f64> {
        (0..seeds_n).map(|s| run(&plant, m, &region, &seeds, s, tries, &grid)).collect()
    };
    let (g200, r200, m200) = (at(&gfi, 200, 4), at(&rfi, 200, 4), at(&moore, 200, 4));
    let (g1000, r1000) = (at(&gfi, 1000, 2), at(&rfi, 1000, 2));
    // No table beats the optimum.
    for v in g200.iter().chain(&r200).chain(&m200).chain(&g1000).chain(&r1000) {
        assert!(*v >= opt, "{v} below the optimum {opt}");
    }
    // GFI beats random fill-in and Moore's learner at equal trials, and closes on the optimum.
    assert!(mean(&g200) < mean(&r200), "GFI {g200:?} vs RFI {r200:?}");
    assert!(mean(&g200) < mean(&m200), "GFI {g200:?} vs Moore {m200:?}");
    assert!(mean(&g1000) < mean(&r1000));
    assert!(mean(&g200) < 6.0 * opt, "GFI(200) = {} vs opt {opt}", mean(&g200));
    assert!(mean(&g1000) < 3.0 * opt, "GFI(1000) = {} vs opt {opt}", mean(&g1000));
    assert!(mean(&g1000) < 0.75 * mean(&g200));
}

#[test]
fn two_dimensional_task_beats_random_fill_in() {
    let plant = Linear::<2, 18>::new(100.0, 6.0);
    let region = Region::new(vec![0.0, 0.0], vec![2500.0, 1200.0]);
    let grid = query::grid(&region, [26, 13]).unwrap();
    assert_eq!(grid.len(), 338);
    let opt = mean(&grid.iter().map(|g| plant.optimal_effort(g)).collect::<Vec<_>>());
    // The optimum action reaches the goal exactly (the closed form is consistent).
    let g = [1000.0, 500.0];
    let a = plant.optimal_action(&g);
    let mut p = plant.clone();
    let o = p.execute(&a).unwrap();
    assert!((o.result[0] - g[0]).abs() < 1e-9 && (o.result[1] - g[1]).abs() < 1e-9);
    assert!((o.effort - plant.optimal_effort(&g)).abs() < 1e-9);
    let seeds: Vec<[f64; 18]> = (1..=3)
        .map(|k| {
            let mut a = [0.0; 18];
            a[0] = 0.5 * k as f64;
            a[1] = 0.2 * k as f64 - 0.3;
            a
        })
        .collect();
    let gfi = Method::Gfi(GfiConfig::paper());
    let rfi = Method::Rfi(RfiConfig { sampling: plant.bounds() });
    let g: Vec<f64> = (0..3).map(|s| run(&plant, &gfi, &region, &seeds, s, 300, &grid)).collect();
    let r: Vec<f64> = (0..3).map(|s| run(&plant, &rfi, &region, &seeds, s, 300, &grid)).collect();
    for v in g.iter().chain(&r) {
        assert!(*v >= opt);
    }
    assert!(mean(&g) < 0.85 * mean(&r), "GFI {g:?} vs RFI {r:?}");
    assert!(mean(&g) < 10.0 * opt);
}

#[test]
fn range_expansion_learns_short_goals_first() {
    let plant = Linear::<1, 12>::new(100.0, 6.0);
    let region = Region::new(vec![0.0], vec![2500.0]);
    let mut cfg = LearnerConfig::new(Method::Gfi(GfiConfig::paper()), region.clone(), 3);
    cfg.goal = GoalChoice::RangeExpansion { axis: 0, step_fraction: 0.05 };
    let mut p = plant.clone();
    let mut l = Learner::<1, 12>::new(cfg, p.bounds()).unwrap();
    let mut seed = [0.0; 12];
    seed[0] = 0.3;
    l.seed(&mut p, &[seed]).unwrap();
    let reach0 = l.table().reach(0);
    let mut goals = Vec::new();
    for _ in 0..60 {
        let rep = l.step(&mut p).unwrap();
        let g = rep.goal.unwrap()[0];
        // Goals never exceed the current reach by more than one step (125).
        goals.push(g);
    }
    assert!(goals[0] <= reach0 + 125.0 + 1e-9);
    assert!(l.table().reach(0) > reach0, "the range expanded");
    let mut reach = reach0;
    // Replaying: every goal lies within one step of the reach before it.
    let entries = l.table().entries();
    for (i, g) in goals.iter().enumerate() {
        assert!(
            *g <= (reach + 125.0).min(2500.0) + 1e-9,
            "goal {g} at step {i} beyond reach {reach}"
        );
        let e = &entries[i + 1];
        if e.in_range {
            reach = reach.max(e.result.unwrap()[0]);
        }
    }
}

/// Goal choice is pluggable through `Learner::step_towards`: here a rule of our own (a
/// golden-ratio sweep over the region, a low-discrepancy sequence) drives GFI on the 1-d linear
/// plant. It must still never beat the closed-form optimum, beat random fill-in
/// at equal trials, and be deterministic; bad goals give typed errors.
#[test]
fn a_user_supplied_goal_rule_drives_the_learner() {
    let plant = Linear::<1, 12>::new(100.0, 6.0);
    let region = Region::new(vec![0.0], vec![2500.0]);
    let grid = query::grid(&region, [101]).unwrap();
    let opt = mean(&grid.iter().map(|g| plant.optimal_effort(g)).collect::<Vec<_>>());
    let mut seed = [0.0; 12];
    seed[0] = 1.0;
    let penalty = Penalty::default();
    let drive = |stream: u64| {
        let mut p = plant.clone();
        let mut cfg = LearnerConfig::new(Method::Gfi(GfiConfig::paper()), region.clone(), 7);
        cfg.stream_index = stream;
        let mut l = Learner::<1, 12>::new(cfg, p.bounds()).unwrap();
        l.seed(&mut p, &[seed]).unwrap();
        let golden = 0.5 * (5f64.sqrt() - 1.0);
        for k in 1..400 {
            let goal = [2500.0 * (k as f64 * golden).fract()];
            let report = l.step_towards(&mut p, goal).unwrap();
            assert_eq!(report.goal, Some(goal));
        }
        l
    };
    let (a, b) = (drive(0), drive(0));
    assert_eq!(a.to_bytes().unwrap(), b.to_bytes().unwrap(), "same seed, same goals, same bits");
    let custom: Vec<f64> = [a, drive(1)]
        .iter()
        .map(|l| query::performance(l.table(), &grid, &penalty).unwrap().penalty)
        .collect();
    let rfi = Method::Rfi(RfiConfig { sampling: plant.bounds() });
    let random: Vec<f64> =
        (0..2).map(|s| run(&plant, &rfi, &region, &[seed], s, 400, &grid)).collect();
    for v in &custom {
        assert!(*v >= opt, "{v} below the optimum {opt}");
    }
    assert!(mean(&custom) < mean(&random), "custom rule {custom:?} vs RFI {random:?}");

    // Typed errors: a NaN goal, random fill-in (which has no goal), an empty table.
    let mut p = plant.clone();
    let cfg = LearnerConfig::new(Method::Gfi(GfiConfig::paper()), region.clone(), 1);
    let mut l = Learner::<1, 12>::new(cfg, p.bounds()).unwrap();
    assert!(matches!(l.step_towards(&mut p, [10.0]), Err(gfi_core::GfiError::EmptyTable)));
    l.seed(&mut p, &[seed]).unwrap();
    assert!(matches!(
        l.step_towards(&mut p, [f64::NAN]),
        Err(gfi_core::GfiError::NonFinite { what: "goal", index: 0, .. })
    ));
    let cfg = LearnerConfig::new(rfi, region.clone(), 1);
    let mut r = Learner::<1, 12>::new(cfg, p.bounds()).unwrap();
    r.seed(&mut p, &[seed]).unwrap();
    assert!(matches!(
        r.step_towards(&mut p, [10.0]),
        Err(gfi_core::GfiError::InvalidConfig { name: "method", .. })
    ));
}
