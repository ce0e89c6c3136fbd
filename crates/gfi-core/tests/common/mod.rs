//! Synthetic redundant plants whose optimum is known in closed form.
#![allow(dead_code, unreachable_pub)]

use gfi_core::{ActionBounds, Outcome, Plant, PlantFailure};
use nalgebra::{SMatrix, SVector};

/// result = A·a (A is N×M), effort = ‖a‖². The minimum-effort action for goal g is the
/// minimum-norm solution a* = Aᵀ(AAᵀ)⁻¹g with effort gᵀ(AAᵀ)⁻¹g.
#[derive(Clone)]
pub struct Linear<const N: usize, const M: usize> {
    pub a: SMatrix<f64, N, M>,
    pub bound: f64,
}

impl<const N: usize, const M: usize> Linear<N, M> {
    /// A fixed, well-conditioned map with entries in scale·[0.2, 1.2] (deterministic).
    pub fn new(scale: f64, bound: f64) -> Self {
        let a = SMatrix::<f64, N, M>::from_fn(|r, c| {
            scale * (0.2 + ((r * 7 + c * 13) % 11) as f64 / 10.0)
        });
        Self { a, bound }
    }

    /// The minimum effort to reach `g` exactly (closed form).
    pub fn optimal_effort(&self, g: &[f64; N]) -> f64 {
        let aat = self.a * self.a.transpose();
        let g = SVector::<f64, N>::from_column_slice(g);
        let inv = aat.try_inverse().expect("AAᵀ is invertible for this map");
        (g.transpose() * inv * g)[(0, 0)]
    }

    pub fn optimal_action(&self, g: &[f64; N]) -> [f64; M] {
        let aat = self.a * self.a.transpose();
        let g = SVector::<f64, N>::from_column_slice(g);
        let x = self.a.transpose() * aat.try_inverse().unwrap() * g;
        std::array::from_fn(|i| x[i])
    }
}

impl<const N: usize, const M: usize> Plant<N, M> for Linear<N, M> {
    fn bounds(&self) -> ActionBounds {
        ActionBounds::uniform(M, -self.bound, self.bound).unwrap()
    }
    fn execute(&mut self, a: &[f64; M]) -> Result<Outcome<N>, PlantFailure> {
        let x = SVector::<f64, M>::from_column_slice(a);
        let r = self.a * x;
        Ok(Outcome { result: std::array::from_fn(|i| r[i]), effort: x.norm_squared() })
    }
    fn predicted_effort(&self, a: &[f64; M]) -> Option<f64> {
        Some(a.iter().map(|v| v * v).sum())
    }
}
