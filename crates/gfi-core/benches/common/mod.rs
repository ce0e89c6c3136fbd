//! The cheap plant and the random fill shared by the iteration bench and the examples that
//! time iterations (`scaling`, `iteration_cost`).

use gfi_core::rng::{GfiRng, uniform};
use gfi_core::{ActionBounds, Outcome, Plant, PlantFailure, Region};

/// The desired region of the timed 1-d task (landing distances).
pub(crate) fn region_1d() -> Region {
    Region::new(vec![0.0], vec![2500.0])
}

/// The desired region of the timed 2-d task.
pub(crate) fn region_2d() -> Region {
    Region::new(vec![0.0, 0.0], vec![2500.0, 1200.0])
}

/// result_k = Σ_i c_ki a_i (c from 20 to 120), effort = Σ a_i²: a few dozen flops.
#[derive(Clone)]
pub(crate) struct Cheap<const N: usize, const M: usize>;

impl<const N: usize, const M: usize> Plant<N, M> for Cheap<N, M> {
    fn bounds(&self) -> ActionBounds {
        ActionBounds::uniform(M, -6.0, 6.0).unwrap()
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

/// `count` actions uniform in [0, 3]^M, drawn in order from `rng`: the tables' random fill.
pub(crate) fn random_actions<const M: usize>(count: usize, rng: &mut GfiRng) -> Vec<[f64; M]> {
    (0..count).map(|_| std::array::from_fn(|_| uniform(rng, 0.0, 3.0))).collect()
}
