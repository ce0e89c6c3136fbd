//! State vectors the integrator can work on.
//!
//! The integrator is written once, over slices; a [`State`] says how to see a vector as a slice.
//! Fixed-size states (`[f64; N]`, nalgebra's `SVector`) live on the stack, so a solver built on
//! them never touches the heap. Runtime-sized states (`Vec<f64>`, `DVector`) allocate only when
//! the solver's workspace is built.

use nalgebra::{DMatrix, DVector, SMatrix, SVector};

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

/// Storage that can be seen as one slice: the n×n matrices (column-major) and pivot vectors of
/// the implicit integrator's workspace.
pub trait Buffer<T>: Clone + std::fmt::Debug {
    /// The elements, read-only.
    fn buf(&self) -> &[T];
    /// The elements, writable.
    fn buf_mut(&mut self) -> &mut [T];
}

impl<T: Clone + std::fmt::Debug, const N: usize> Buffer<T> for [T; N] {
    fn buf(&self) -> &[T] {
        self
    }
    fn buf_mut(&mut self) -> &mut [T] {
        self
    }
}

impl<const N: usize> Buffer<f64> for [[f64; N]; N] {
    fn buf(&self) -> &[f64] {
        self.as_flattened()
    }
    fn buf_mut(&mut self) -> &mut [f64] {
        self.as_flattened_mut()
    }
}

impl<T: Clone + std::fmt::Debug> Buffer<T> for Vec<T> {
    fn buf(&self) -> &[T] {
        self
    }
    fn buf_mut(&mut self) -> &mut [T] {
        self
    }
}

impl<const N: usize> Buffer<f64> for SMatrix<f64, N, N> {
    fn buf(&self) -> &[f64] {
        nalgebra::Matrix::as_slice(self)
    }
    fn buf_mut(&mut self) -> &mut [f64] {
        nalgebra::Matrix::as_mut_slice(self)
    }
}

impl Buffer<f64> for DMatrix<f64> {
    fn buf(&self) -> &[f64] {
        nalgebra::Matrix::as_slice(self)
    }
    fn buf_mut(&mut self) -> &mut [f64] {
        nalgebra::Matrix::as_mut_slice(self)
    }
}

/// A [`State`] that also names the storage of its n×n matrices (Jacobian and iteration
/// matrices, column-major) and pivot vectors, for the implicit integrator [`crate::Radau5`].
///
/// Fixed-size states keep them on the stack (`[[f64; N]; N]`, `SMatrix<f64, N, N>`: 8·N² bytes
/// each, four of them per solver), runtime-sized states on the heap, allocated when the solver
/// is built.
pub trait MatrixState: State {
    /// n×n matrix storage, column-major: entry (i, j) at `j * n + i`.
    type Matrix: Buffer<f64>;
    /// Pivot indices of an LU factorisation.
    type Pivots: Buffer<usize>;
    /// A zero matrix of the state's dimension.
    fn zero_matrix(&self) -> Self::Matrix;
    /// A zero pivot vector of the state's dimension.
    fn zero_pivots(&self) -> Self::Pivots;
}

impl<const N: usize> MatrixState for [f64; N] {
    type Matrix = [[f64; N]; N];
    type Pivots = [usize; N];
    fn zero_matrix(&self) -> Self::Matrix {
        [[0.0; N]; N]
    }
    fn zero_pivots(&self) -> Self::Pivots {
        [0; N]
    }
}

impl<const N: usize> MatrixState for SVector<f64, N> {
    type Matrix = SMatrix<f64, N, N>;
    type Pivots = [usize; N];
    fn zero_matrix(&self) -> Self::Matrix {
        SMatrix::zeros()
    }
    fn zero_pivots(&self) -> Self::Pivots {
        [0; N]
    }
}

impl MatrixState for Vec<f64> {
    type Matrix = Vec<f64>;
    type Pivots = Vec<usize>;
    fn zero_matrix(&self) -> Self::Matrix {
        vec![0.0; self.len() * self.len()]
    }
    fn zero_pivots(&self) -> Self::Pivots {
        vec![0; self.len()]
    }
}

impl MatrixState for DVector<f64> {
    type Matrix = DMatrix<f64>;
    type Pivots = Vec<usize>;
    fn zero_matrix(&self) -> Self::Matrix {
        DMatrix::zeros(self.len(), self.len())
    }
    fn zero_pivots(&self) -> Self::Pivots {
        vec![0; self.len()]
    }
}

/// Index and value of the first non-finite component, if any.
pub(crate) fn first_non_finite(v: &[f64]) -> Option<(usize, f64)> {
    v.iter().position(|x| !x.is_finite()).map(|i| (i, v[i]))
}
