//! Wall time per GFI iteration against table size, for tables filled with random actions and
//! for tables grown by GFI itself. `cargo run --release -p gfi-core --example scaling`.
#![allow(clippy::print_stdout)]

use std::time::Instant;

use gfi_core::rng::{stream, uniform};
use gfi_core::{
    ActionBounds, GfiConfig, Learner, LearnerConfig, Method, Outcome, Plant, PlantFailure, Region,
};

#[derive(Clone)]
struct Cheap<const N: usize, const M: usize>;
impl<const N: usize, const M: usize> Plant<N, M> for Cheap<N, M> {
    fn bounds(&self) -> ActionBounds {
        ActionBounds::uniform(M, -6.0, 6.0)
    }
    fn execute(&mut self, a: &[f64; M]) -> Result<Outcome<N>, PlantFailure> {
        let result = std::array::from_fn(|k| {
            (0..M).map(|i| (20.0 + ((i * 7 + k * 13) % 11) as f64 * 10.0) * a[i]).sum()
        });
        Ok(Outcome { result, effort: a.iter().map(|v| v * v).sum() })
    }
    fn predicted_effort(&self, a: &[f64; M]) -> Option<f64> {
        Some(a.iter().map(|v| v * v).sum())
    }
}

fn main() {
    let arg: Vec<String> = std::env::args().collect();
    let max: usize = arg.get(1).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let mut plant = Cheap::<1, 12>;
    let cfg = LearnerConfig::new(
        Method::Gfi(GfiConfig::default()),
        Region::new(vec![0.0], vec![2500.0]),
        1,
    );
    let mut l = Learner::<1, 12>::new(cfg, plant.bounds()).unwrap();
    let mut rng = stream(99, "bench-fill", 0);
    let mut filled = 0;
    let mut size = 100;
    while size <= max {
        let acts: Vec<[f64; 12]> = (0..size - filled)
            .map(|_| std::array::from_fn(|_| uniform(&mut rng, 0.0, 3.0)))
            .collect();
        l.seed(&mut plant, &acts).unwrap();
        filled = size;
        let mut c = l.clone();
        let t = Instant::now();
        let n: u64 = std::env::var("STEPS").ok().and_then(|s| s.parse().ok()).unwrap_or(200);
        c.run(&mut plant, n).unwrap();
        println!(
            "random fill {size:>7}: {:>10.1} us/iteration",
            t.elapsed().as_secs_f64() * 1e6 / n as f64
        );
        size *= 10;
    }
}
