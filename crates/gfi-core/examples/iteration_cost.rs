//! The cost of GFI iterations on one table size, in the setting of the criterion bench
//! (`benches/iteration.rs`): a table filled with `size` random actions, `warm` untimed steps
//! (default 16), then `steps` timed ones; prints µs per timed step. Under callgrind, the
//! function `timed_steps` delimits the timed part, so instruction counts per iteration, which
//! are the same on every run and unaffected by other load, come from
//!
//! ```text
//! cargo build --release -p gfi-core --example iteration_cost
//! valgrind --tool=callgrind --collect-atstart=no --toggle-collect='*timed_steps*' \
//!     target/release/examples/iteration_cost <1 | 2 | 3 | 4> <size> <steps> [warm]
//! ```
//!
//! (total instructions divided by `steps`; `1` is the 1-d task with 12-d actions, `2` the 2-d
//! task with 18-d actions, as in the bench; `3` and `4` swap the action dimensions, 1-d with
//! 18-d actions and 2-d with 12-d, to tell the two dimensions' effects apart).
#![allow(clippy::print_stdout)]

#[path = "../benches/common/mod.rs"]
mod common;

use std::time::Instant;

use common::{Cheap, random_actions, region_1d, region_2d};
use gfi_core::rng::stream;
use gfi_core::{GfiConfig, Learner, LearnerConfig, Method, Plant, Region};

#[inline(never)]
fn timed_steps<const N: usize, const M: usize>(l: &mut Learner<N, M>, steps: u64) {
    l.run(&mut Cheap::<N, M>, steps).unwrap_or_else(|e| panic!("GFI step failed: {e}"));
}

fn cost<const N: usize, const M: usize>(region: Region, size: usize, steps: u64, warm: u64) {
    let cfg = LearnerConfig::new(Method::Gfi(GfiConfig::default()), region, 1);
    let mut l = Learner::<N, M>::new(cfg, Cheap::<N, M>.bounds()).expect("valid config");
    // The bench's fill: the same stream, so the same table.
    let mut rng = stream(99, "bench-fill", 0);
    l.seed(&mut Cheap::<N, M>, &random_actions::<M>(size, &mut rng)).expect("fill executes");
    l.reserve((warm + steps) as usize).expect("reserve");
    l.run(&mut Cheap::<N, M>, warm).unwrap_or_else(|e| panic!("GFI step failed: {e}"));
    let start = Instant::now();
    timed_steps(&mut l, steps);
    let per_step = start.elapsed().as_secs_f64() * 1e6 / steps as f64;
    println!("N = {N}, M = {M}, {size} entries: {per_step:.1} µs per iteration ({steps} steps)");
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: iteration_cost <1 | 2 | 3 | 4> <size> <steps> [warm]";
    let arg = |i: usize| args.get(i).and_then(|s| s.parse::<u64>().ok());
    let (Some(task), Some(size), Some(steps)) = (arg(1), arg(2), arg(3)) else {
        println!("{usage}");
        return;
    };
    let warm = arg(4).unwrap_or(16);
    match task {
        1 => cost::<1, 12>(region_1d(), size as usize, steps, warm),
        2 => cost::<2, 18>(region_2d(), size as usize, steps, warm),
        3 => cost::<1, 18>(region_1d(), size as usize, steps, warm),
        4 => cost::<2, 12>(region_2d(), size as usize, steps, warm),
        _ => println!("{usage}"),
    }
}
