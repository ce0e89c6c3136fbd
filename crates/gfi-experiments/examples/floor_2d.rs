//! How low can a 200-entry table score on Table 2's 2-d row under best-entry lookup? Two
//! oracles that no learner can beat with 200 tries: (a) every try lands exactly on a goal drawn
//! uniformly over the region, at the optimal effort for that goal; (b) every try lands exactly
//! on the grid goal whose current best-entry penalty is largest, at its optimal effort (a greedy
//! cover of the worst goals). Both are scored like Table 2 (mean over the 26 × 13 grid of the
//! least effort + 1·error over the entries), as multiples of Opt. Run with
//! `cargo run --release -p gfi-experiments --example floor_2d -- [runs]` (default 20).
#![allow(clippy::print_stdout)]

use gfi_core::rng::{stream, uniform};
use gfi_core::{Region, query};
use thrower_rigid::optimum::{OptimumConfig, optimum_curve};
use thrower_rigid::{RigidConfig, Thrower2d};

fn score(entries: &[([f64; 2], f64)], grid: &[[f64; 2]]) -> f64 {
    let per_goal = |g: &[f64; 2]| {
        entries
            .iter()
            .map(|(r, e)| e + ((r[0] - g[0]).powi(2) + (r[1] - g[1]).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min)
    };
    grid.iter().map(per_goal).sum::<f64>() / grid.len() as f64
}

fn main() {
    let runs: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(20);
    let t = Thrower2d::new(RigidConfig::default()).expect("default thrower");
    let region = Region::new(vec![0.0, 0.0], vec![2500.0, 1200.0]);
    let grid = query::grid(&region, [26, 13]).expect("grid");
    let cfg = OptimumConfig::default();
    let opt_grid: Vec<f64> = optimum_curve(&t, &grid, &[], &cfg)
        .expect("optimum")
        .into_iter()
        .map(|s| s.expect("every grid goal is reachable").effort)
        .collect();
    let opt = opt_grid.iter().sum::<f64>() / opt_grid.len() as f64;
    // (b) greedy: the worst grid goal gets the next entry.
    let mut greedy: Vec<([f64; 2], f64)> = Vec::new();
    for _ in 0..200 {
        let worst = (0..grid.len())
            .max_by(|&i, &j| {
                let p = |k: usize| {
                    let g = &grid[k];
                    greedy
                        .iter()
                        .map(|(r, e)| e + ((r[0] - g[0]).powi(2) + (r[1] - g[1]).powi(2)).sqrt())
                        .fold(f64::INFINITY, f64::min)
                };
                p(i).total_cmp(&p(j))
            })
            .expect("non-empty grid");
        greedy.push((grid[worst], opt_grid[worst]));
    }
    let greedy_score = score(&greedy, &grid) / opt;
    // (a) random goals, each at its own optimum.
    let mut random_scores = Vec::new();
    for run in 0..runs {
        let mut rng = stream(1994, "floor-2d", run as u64);
        let mut goals: Vec<[f64; 2]> = (0..200)
            .map(|_| [uniform(&mut rng, 0.0, 2500.0), uniform(&mut rng, 0.0, 1200.0)])
            .collect();
        // Sorted so that each solve warm-starts from a near neighbour.
        goals.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
        let sols = optimum_curve(&t, &goals, &[], &cfg).expect("optimum");
        let entries: Vec<([f64; 2], f64)> = goals
            .iter()
            .zip(&sols)
            .filter_map(|(g, s)| s.as_ref().map(|s| (*g, s.effort)))
            .collect();
        random_scores.push(score(&entries, &grid) / opt);
    }
    let mean = random_scores.iter().sum::<f64>() / random_scores.len() as f64;
    println!(
        "Opt {opt:.2}; oracle (a), 200 exact optimal tries at random goals: {mean:.3} × Opt (mean of {runs}); oracle (b), greedy on the worst grid goals: {greedy_score:.3} × Opt"
    );
}
