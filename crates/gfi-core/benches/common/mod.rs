//! The cheap plant shared by the iteration bench and the scaling example.

use gfi_core::{ActionBounds, Outcome, Plant, PlantFailure};

/// result_k = Σ_i c_ki a_i (c from 20 to 120), effort = Σ a_i²: a few dozen flops.
#[derive(Clone)]
pub(crate) struct Cheap<const N: usize, const M: usize>;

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
