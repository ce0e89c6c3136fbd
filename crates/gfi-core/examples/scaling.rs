//! Wall time of one GFI iteration against table size, on tables filled with random actions
//! (as in the criterion bench) and on tables grown by GFI itself, up to a given size (default
//! 10^5; the trailing `random` skips the GFI-grown tables, which take long to grow beyond
//! 10^5). A quick look at the scaling beside `cargo bench -p gfi-core`:
//!
//! ```text
//! cargo run --release -p gfi-core --example scaling -- [max size] [steps per size] [exact | default | leaves] [random]
//! ```
#![allow(clippy::print_stdout)]

#[path = "../benches/common/mod.rs"]
mod common;

use std::time::Instant;

use common::{Cheap, random_actions, region_1d, region_2d};
use gfi_core::rng::stream;
use gfi_core::{ActionSearch, GfiConfig, Learner, LearnerConfig, Method, Plant, Region};

/// µs per step of `steps` steps on a clone of `l`, after 16 untimed ones (the clone's caches
/// are cold), with room reserved (or its first push would copy the whole entry list).
fn per_iteration<const N: usize, const M: usize>(l: &Learner<N, M>, steps: u64) -> f64 {
    let mut c = l.clone();
    c.reserve(16 + steps as usize).expect("reserve");
    c.run(&mut Cheap::<N, M>, 16).unwrap_or_else(|e| panic!("GFI step failed: {e}"));
    let t = Instant::now();
    c.run(&mut Cheap::<N, M>, steps).unwrap_or_else(|e| panic!("GFI step failed: {e}"));
    t.elapsed().as_secs_f64() * 1e6 / steps as f64
}

fn scaling<const N: usize, const M: usize>(
    region: Region,
    max: usize,
    steps: u64,
    search: ActionSearch,
    grow: bool,
) {
    let mut gfi = GfiConfig::default();
    gfi.screen.action_search = search;
    let cfg = LearnerConfig::new(Method::Gfi(gfi), region, 1);
    let bounds = Cheap::<N, M>.bounds();
    let mut random = Learner::<N, M>::new(cfg.clone(), bounds.clone()).expect("valid config");
    let mut grown = Learner::<N, M>::new(cfg, bounds).expect("valid config");
    let mut rng = stream(99, "bench-fill", 0);
    let seeds = random_actions::<M>(10, &mut rng);
    grown.seed(&mut Cheap::<N, M>, &seeds).expect("seeds execute");
    println!("N = {N}, M = {M}, {search:?}: µs per GFI iteration ({steps} from each size)");
    println!("{:>9} {:>14} {:>14}", "entries", "random fill", "GFI-grown");
    let mut size = 100;
    while size <= max {
        let fill = random_actions::<M>(size.saturating_sub(random.table().len()), &mut rng);
        random.seed(&mut Cheap::<N, M>, &fill).expect("fill executes");
        let grown_cost = if grow {
            let more = size as u64 - grown.iteration();
            grown.run(&mut Cheap::<N, M>, more).expect("GFI grows the table");
            format!("{:>14.1}", per_iteration(&grown, steps))
        } else {
            format!("{:>14}", "-")
        };
        println!("{size:>9} {:>14.1} {grown_cost}", per_iteration(&random, steps));
        size *= 10;
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let max = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let steps = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(500);
    let search = match args.get(3).map(String::as_str) {
        None => ActionSearch::default(),
        Some("exact") => ActionSearch::Exact,
        Some("default") => ActionSearch::default(),
        Some(leaves) => ActionSearch::Budgeted {
            leaves: leaves.parse().expect("leaves: a number, `default` or `exact`"),
        },
    };
    let grow = args.get(4).map(String::as_str) != Some("random");
    scaling::<1, 12>(region_1d(), max, steps, search, grow);
    scaling::<2, 18>(region_2d(), max, steps, search, grow);
}
