//! Quick timing of table fills and iterations (development aid).
#![allow(clippy::print_stdout)]
use gfi_core::rng::{stream, uniform};
use gfi_core::*;
use std::time::Instant;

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
    for size in [100usize, 1000, 10_000, 30_000] {
        let mut plant = Cheap::<1, 12>;
        let cfg = LearnerConfig::new(
            Method::Gfi(GfiConfig::default()),
            Region::new(vec![0.0], vec![2500.0]),
            1,
        );
        let mut l = Learner::<1, 12>::new(cfg, plant.bounds()).unwrap();
        let mut rng = stream(99, "bench-fill", 0);
        let seeds: Vec<[f64; 12]> =
            (0..size).map(|_| std::array::from_fn(|_| uniform(&mut rng, 0.0, 3.0))).collect();
        let t = Instant::now();
        l.seed(&mut plant, &seeds).unwrap();
        let fill = t.elapsed();
        let t = Instant::now();
        l.run(&mut plant, 200).unwrap();
        println!(
            "size {size}: fill {:?} ({:?}/entry), step {:?}",
            fill,
            fill / size as u32,
            t.elapsed() / 200
        );
    }
    // A table grown by GFI itself.
    let mut plant = Cheap::<1, 12>;
    let cfg = LearnerConfig::new(
        Method::Gfi(GfiConfig::default()),
        Region::new(vec![0.0], vec![2500.0]),
        1,
    );
    let mut l = Learner::<1, 12>::new(cfg, plant.bounds()).unwrap();
    l.seed(&mut plant, &[[0.1; 12], [0.2; 12], [0.3; 12]]).unwrap();
    let mut done = 3u64;
    for target in [100u64, 1000, 10_000, 30_000] {
        let t = Instant::now();
        l.run(&mut plant, target - done).unwrap();
        let per = t.elapsed() / (target - done) as u32;
        done = target;
        let t = Instant::now();
        l.run(&mut plant, 200).unwrap();
        done += 200;
        println!(
            "GFI-grown {target}: average {per:?} per step while growing, {:?} per step at this size",
            t.elapsed() / 200
        );
    }
}
