//! The rigid throwers' "Opt. value" on the evaluation grids (101 goals per 1-d range, 26 × 13 in
//! 2-d), with the minimum-effort curve and a random-search verification of every per-goal
//! optimum.
//!
//! `cargo run --release -p thrower-rigid --example opt_value -- [samples per 1-d goal]`
//! `[samples per 2-d goal]` (defaults 10 000 and a tenth of the first; the acceptance run used
//! 1 000 000 for both).
#![allow(clippy::print_stdout)]

use std::time::Instant;

use thrower_rigid::optimum::{OptimumConfig, optimum_curve, random_search};
use thrower_rigid::{RigidConfig, Thrower1d, Thrower2d};

fn main() {
    let samples: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let cfg = OptimumConfig::default();
    let t1 = Thrower1d::new(RigidConfig::default()).expect("default model is valid");
    for range in [2500.0, 5000.0, 10000.0] {
        let goals: Vec<[f64; 1]> = (0..=100).map(|i| [range * i as f64 / 100.0]).collect();
        let now = Instant::now();
        let sols = optimum_curve(&t1, &goals, &[], &cfg).expect("finite goals");
        let found: Vec<_> = sols.iter().flatten().collect();
        let mean = found.iter().map(|s| s.effort).sum::<f64>() / found.len() as f64;
        let worst_kkt = found.iter().map(|s| s.kkt_residual).fold(0.0, f64::max);
        let max_v = found.iter().flat_map(|s| s.action).fold(0.0f64, |m, v| m.max(v.abs()));
        let t_opt = now.elapsed();
        let now = Instant::now();
        // Both cores: goals split in two halves.
        let (a, b) = found.split_at(found.len() / 2);
        let check = |part: &[&thrower_rigid::optimum::OptimalThrow<1, 12>]| -> (usize, f64) {
            let mut beaten = 0;
            let mut margin = f64::INFINITY;
            for s in part {
                let rs = random_search(&t1, &s.goal, samples, 17, 1e-3);
                margin = margin.min(rs - s.effort);
                if rs < s.effort - 1e-6 {
                    beaten += 1;
                }
            }
            (beaten, margin)
        };
        let ((b1, m1), (b2, m2)) = std::thread::scope(|sc| {
            let h = sc.spawn(|| check(a));
            let r2 = check(b);
            (h.join().expect("worker thread"), r2)
        });
        let (beaten, margin) = (b1 + b2, m1.min(m2));
        println!(
            "1d {range:>6} mm: Opt = {mean:.2} over {}/101 goals (worst KKT {worst_kkt:.1e}, max |v| {max_v:.2} rad/s, {t_opt:?}); \
             random search {samples}/goal: beaten {beaten}, smallest margin {margin:.2} ({:?})",
            found.len(),
            now.elapsed()
        );
    }
    let curve: Vec<[f64; 1]> = (0..=20).map(|i| [500.0 * i as f64]).collect();
    let sols = optimum_curve(&t1, &curve, &[], &cfg).expect("finite goals");
    let pts: Vec<String> = sols
        .iter()
        .flatten()
        .map(|s| format!("{:.1} m: {:.1}", s.goal[0] / 1000.0, s.effort))
        .collect();
    println!("minimum-effort curve: {}", pts.join(", "));
    let t2 = Thrower2d::new(RigidConfig::default()).expect("default model is valid");
    let goals: Vec<[f64; 2]> = (0..26)
        .flat_map(|i| (0..13).map(move |j| [2500.0 * i as f64 / 25.0, 1200.0 * j as f64 / 12.0]))
        .collect();
    let now = Instant::now();
    let sols = optimum_curve(&t2, &goals, &[], &cfg).expect("finite goals");
    let found: Vec<_> = sols.iter().flatten().collect();
    let mean = found.iter().map(|s| s.effort).sum::<f64>() / found.len() as f64;
    let t_opt = now.elapsed();
    let now = Instant::now();
    let per_goal =
        std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or((samples / 10).max(1));
    let (a, b) = found.split_at(found.len() / 2);
    let count = |part: &[&thrower_rigid::optimum::OptimalThrow<2, 18>]| {
        part.iter()
            .filter(|s| random_search(&t2, &s.goal, per_goal, 17, 1e-3) < s.effort - 1e-6)
            .count()
    };
    let beaten = std::thread::scope(|sc| {
        let h = sc.spawn(|| count(a));
        let r = count(b);
        h.join().expect("worker thread") + r
    });
    println!(
        "2d: Opt = {mean:.2} over {}/338 goals ({t_opt:?}); random search {per_goal}/goal: beaten {beaten} ({:?})",
        found.len(),
        now.elapsed()
    );
}
