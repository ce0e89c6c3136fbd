//! The "Opt. value" estimator: KKT conditions at every solution, no lower effort found by random
//! search (global, and local perturbations projected back onto the goal), and agreement with
//! the reference spec's independent feasibility runs (its §2.6 minimum-effort curve and coarse
//! grid averages, ±10 %).

use thrower_rigid::optimum::{OptimumConfig, optimal_throw, optimum_curve, random_search};
use thrower_rigid::{RigidConfig, Thrower1d, Thrower2d};

fn t1() -> Thrower1d {
    Thrower1d::new(RigidConfig::default()).unwrap()
}

#[test]
fn minimum_effort_curve_matches_the_spec() {
    // Spec §2.6 (SLSQP, multistart, same model): 0 m: 5, 1 m: 17, 2 m: 62, 2.5 m: 120, 3 m: 193,
    // 5 m: 413, 10 m: 979.
    let cfg = OptimumConfig::default();
    let goals: Vec<[f64; 1]> =
        [0.0, 1.0, 2.0, 2.5, 3.0, 5.0, 10.0].iter().map(|m| [1000.0 * m]).collect();
    let want = [5.0, 17.0, 62.0, 120.0, 193.0, 413.0, 979.0];
    let sols = optimum_curve(&t1(), &goals, &[], &cfg).unwrap();
    for (s, w) in sols.iter().zip(want) {
        let s = s.as_ref().expect("every goal has an optimum");
        assert!(
            (s.effort - w).abs() <= 0.05 * w + 0.5,
            "goal {} mm: {} vs {w}",
            s.goal[0],
            s.effort
        );
        assert!(s.constraint_residual <= cfg.constraint_tol_mm);
        assert!(s.kkt_residual <= cfg.kkt_tol);
    }
}

#[test]
fn coarse_grid_opt_values_match_the_spec() {
    // Spec §2.6, proposed model: 40.7 / 164.0 / 426.4 on 0.5 m grids, and 55.5 in 2-d on
    // {0, 0.5, …, 2.5} × {0, 0.3, …, 1.2} m (coarse values, ±10 %).
    let cfg = OptimumConfig::default();
    for (range, want) in [(2500.0, 40.7), (5000.0, 164.0), (10000.0, 426.4)] {
        let n = (range / 500.0) as usize;
        let goals: Vec<[f64; 1]> = (0..=n).map(|i| [500.0 * i as f64]).collect();
        let sols = optimum_curve(&t1(), &goals, &[], &cfg).unwrap();
        let mean = sols.iter().map(|s| s.as_ref().unwrap().effort).sum::<f64>() / sols.len() as f64;
        assert!((mean - want).abs() <= 0.1 * want, "range {range}: {mean} vs {want}");
    }
    let t2 = Thrower2d::new(RigidConfig::default()).unwrap();
    let goals: Vec<[f64; 2]> =
        (0..6).flat_map(|i| (0..5).map(move |j| [500.0 * i as f64, 300.0 * j as f64])).collect();
    let sols = optimum_curve(&t2, &goals, &[], &cfg).unwrap();
    let mean = sols.iter().map(|s| s.as_ref().unwrap().effort).sum::<f64>() / sols.len() as f64;
    assert!((mean - 55.5).abs() <= 5.55, "2-d coarse: {mean} vs 55.5");
    for s in sols.iter().flatten() {
        assert!(s.kkt_residual <= cfg.kkt_tol && s.constraint_residual <= cfg.constraint_tol_mm);
    }
}

#[test]
fn no_sampled_feasible_action_beats_the_optimum() {
    let t = t1();
    let cfg = OptimumConfig::default();
    for g in [300.0, 1500.0, 4000.0, 8000.0] {
        let opt = optimal_throw(&t, &[g], &[], &cfg, 0).unwrap();
        // Global: random actions projected onto the goal.
        let global = random_search(&t, &[g], 2000, 11, 1e-3);
        assert!(
            global >= opt.effort - 1e-6,
            "goal {g}: random search {global} below {}",
            opt.effort
        );
        // Local: perturbations of the optimum, projected back onto the goal.
        let mut rng = gfi_core::rng::stream(5, "local", g as u64);
        for _ in 0..300 {
            let mut a = opt.action;
            for x in &mut a {
                *x += 0.05 * gfi_core::rng::standard_normal(&mut rng);
            }
            // Project with Gauss–Newton only (no optimisation) and compare.
            let projected = project(&t, a, g);
            if let Some(e) = projected {
                assert!(
                    e >= opt.effort - 1e-6,
                    "goal {g}: a projected perturbation has effort {e} < {}",
                    opt.effort
                );
            }
        }
    }
}

fn project(t: &Thrower1d, mut a: [f64; 12], g: f64) -> Option<f64> {
    for _ in 0..30 {
        let gr = t.throw_with_gradient(&a).ok()?;
        let c = gr.throw.landing_mm[0] - g;
        if c.abs() < 1e-6 {
            return Some(gr.throw.effort);
        }
        let j = gr.landing[0];
        let jj: f64 = j.iter().map(|x| x * x).sum();
        for i in 0..12 {
            a[i] = (a[i] - j[i] * c / jj).clamp(-6.0, 6.0);
        }
    }
    None
}

#[test]
fn short_optimal_throws_are_overarm_and_long_ones_underarm() {
    // From the 135° start, negative shoulder velocities swing the arm forward and over.
    let t = t1();
    let cfg = OptimumConfig::default();
    let short = optimal_throw(&t, &[1500.0], &[], &cfg, 0).unwrap();
    let long = optimal_throw(&t, &[8000.0], &[], &cfg, 0).unwrap();
    let net = |a: &[f64; 12]| a[..6].iter().sum::<f64>();
    assert!(net(&short.action) < 0.0, "short throw net shoulder motion {}", net(&short.action));
    assert!(net(&long.action) > 0.0, "long throw net shoulder motion {}", net(&long.action));
}

#[test]
fn bad_goals_give_errors_or_none() {
    let t = t1();
    let cfg = OptimumConfig { random_starts: 3, max_iter: 60, ..OptimumConfig::default() };
    assert!(optimal_throw(&t, &[f64::NAN], &[], &cfg, 0).is_err());
    // 100 m is out of reach at 6 rad/s.
    assert!(matches!(
        optimal_throw(&t, &[100_000.0], &[], &cfg, 0),
        Err(thrower_rigid::ThrowError::Unreachable { starts: 3, .. })
    ));
    let curve = optimum_curve(&t, &[[1000.0], [100_000.0]], &[], &cfg).unwrap();
    assert!(curve[0].is_some() && curve[1].is_none());
}
