//! State vectors the integrator can work on.
//!
//! The integrator is written once, over slices; a [`State`] says how to see a vector as a slice.
//! Fixed-size states (`[f64; N]`, nalgebra's `SVector`) live on the stack, so a solver built on
//! them never touches the heap. Runtime-sized states (`Vec<f64>`, `DVector`) allocate only when
//! the solver's workspace is built.

use nalgebra::{DVector, SVector};

/// A vector of `f64` the integrator can read and write as a slice.
///
/// `Clone` is used only when a solver or observer builds its workspace, never inside a step.
pub trait State: Clone {
    /// The components, read-only.
    fn as_slice(&self) -> &[f64];
    /// The components, writable.
    fn as_mut_slice(&mut self) -> &mut [f64];
    /// Number of components.
    fn dim(&self) -> usize {
        self.as_slice().len()
    }
    /// Copies `other` into `self`. Runtime-sized states of different lengths (a caller's
    /// mistake the solver cannot rule out for observer buffers) copy their common prefix
    /// rather than panic.
    fn copy_from_state(&mut self, other: &Self) {
        let (dst, src) = (self.as_mut_slice(), other.as_slice());
        let n = dst.len().min(src.len());
        dst[..n].copy_from_slice(&src[..n]);
    }
}

impl<const N: usize> State for [f64; N] {
    fn as_slice(&self) -> &[f64] {
        self
    }
    fn as_mut_slice(&mut self) -> &mut [f64] {
        self
    }
}

impl State for Vec<f64> {
    fn as_slice(&self) -> &[f64] {
        self
    }
    fn as_mut_slice(&mut self) -> &mut [f64] {
        self
    }
}

impl<const N: usize> State for SVector<f64, N> {
    fn as_slice(&self) -> &[f64] {
        nalgebra::Matrix::as_slice(self)
    }
    fn as_mut_slice(&mut self) -> &mut [f64] {
        nalgebra::Matrix::as_mut_slice(self)
    }
}

impl State for DVector<f64> {
    fn as_slice(&self) -> &[f64] {
        nalgebra::Matrix::as_slice(self)
    }
    fn as_mut_slice(&mut self) -> &mut [f64] {
        nalgebra::Matrix::as_mut_slice(self)
    }
}

/// Index and value of the first non-finite component, if any.
pub(crate) fn first_non_finite(v: &[f64]) -> Option<(usize, f64)> {
    v.iter().position(|x| !x.is_finite()).map(|i| (i, v[i]))
}
