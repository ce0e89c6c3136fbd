//! Linearised small oscillations and buckling: generalized symmetric eigenproblems
//! K v = λ M v (K symmetric, M symmetric positive definite), solved with faer.
//!
//! Method: M = L Lᵀ (faer's Cholesky), C = L⁻¹ K L⁻ᵀ (two triangular solves), C = U Λ Uᵀ
//! (faer's self-adjoint eigensolver), v = L⁻ᵀ u. The eigenvectors come out M-orthonormal.
//!
//! - Small oscillations about an equilibrium Θ* (notes §3a): K = the Hessian of the potential
//!   (k·K plus the gravity term −diag(W_j sin θ_j) when gravity is included), M = A(Θ*);
//!   ω² = λ. In nondimensional form (L = EI = μ = 1) this is the notes' N·K v = Ω²(A/N³) v.
//! - Buckling of a vertical column (notes §3c): the springs against the geometric stiffness of a
//!   dead tip load (h·I) or of the self weight (diag(h²(N − j + ½))): λ_min is the critical load.

use faer::{Mat, Side};

use crate::error::FlexError;
use crate::model::{ChainSpec, check_segments, free_block};
use crate::params::{Dissipation, MassModel, StickParams, Variant};

/// Eigenvalues (ascending) and M-orthonormal eigenvectors (columns) of K v = λ M v.
#[derive(Debug, Clone)]
pub struct GeneralizedEigen {
    /// λ, ascending.
    pub values: Vec<f64>,
    /// Eigenvectors as columns, vᵀ M v = 1.
    pub vectors: Mat<f64>,
}

/// Solves K v = λ M v for symmetric K and symmetric positive definite M with faer.
pub fn generalized_symmetric(k: &Mat<f64>, m: &Mat<f64>) -> Result<GeneralizedEigen, FlexError> {
    let n = m.nrows();
    if k.nrows() != n || k.ncols() != n || m.ncols() != n {
        return Err(FlexError::DimensionMismatch {
            what: "stiffness matrix",
            expected: n,
            got: k.nrows(),
        });
    }
    if n == 0 {
        return Ok(GeneralizedEigen { values: vec![], vectors: Mat::zeros(0, 0) });
    }
    let llt = m
        .llt(Side::Lower)
        .map_err(|_| FlexError::LinearAlgebra { reason: "mass matrix is not positive definite" })?;
    let l = llt.L();
    // X = L⁻¹ K, then C = L⁻¹ Xᵀ = L⁻¹ K L⁻ᵀ (K symmetric).
    let mut x = k.clone();
    l.solve_lower_triangular_in_place(x.as_mut());
    let mut c = x.transpose().to_owned();
    l.solve_lower_triangular_in_place(c.as_mut());
    let sym = Mat::from_fn(n, n, |i, j| 0.5 * (c[(i, j)] + c[(j, i)]));
    let evd = sym.self_adjoint_eigen(Side::Lower).map_err(|_| FlexError::LinearAlgebra {
        reason: "self-adjoint eigensolver did not converge",
    })?;
    let values: Vec<f64> = (0..n).map(|i| evd.S()[i]).collect();
    let mut vectors = evd.U().to_owned();
    l.transpose().solve_upper_triangular_in_place(vectors.as_mut());
    if values.iter().any(|v| !v.is_finite()) {
        return Err(FlexError::LinearAlgebra { reason: "non-finite eigenvalue" });
    }
    Ok(GeneralizedEigen { values, vectors })
}

/// Small oscillations of a chain about an equilibrium.
#[derive(Debug, Clone)]
pub struct Modes {
    /// Angular frequencies ω (rad/s), ascending; NaN-free (an unstable direction, λ < 0, is an
    /// error).
    pub omega: Vec<f64>,
    /// Mode shapes over the free angles (columns, M-orthonormal).
    pub shapes: Mat<f64>,
}

/// The small oscillations of `spec` about the equilibrium `theta` (all N angles; for variant P
/// the first is the clamp's and is held), with or without the ball, with or without the gravity
/// stiffness. `theta` must be an equilibrium for the result to mean anything (the straight
/// stick without gravity always is).
pub fn modes(
    spec: &ChainSpec,
    theta: &[f64],
    with_ball: bool,
    include_gravity: bool,
) -> Result<Modes, FlexError> {
    let n = spec.n();
    if theta.len() != n {
        return Err(FlexError::DimensionMismatch { what: "theta", expected: n, got: theta.len() });
    }
    let first = spec.first();
    let m = free_block(&spec.mass_matrix(theta, with_ball), first);
    let k = if include_gravity {
        free_block(&spec.potential_hessian(theta, with_ball), first)
    } else {
        free_block(&spec.spring_matrix(), first)
    };
    let eig = generalized_symmetric(&k, &m)?;
    if let Some(&bad) = eig.values.iter().find(|v| **v < 0.0) {
        return Err(FlexError::NoStableSag {
            reason: format!("the equilibrium is unstable (eigenvalue {bad:e})"),
            load_fraction: 1.0,
            iterations: 0,
        });
    }
    Ok(Modes { omega: eig.values.iter().map(|v| v.sqrt()).collect(), shapes: eig.vectors })
}

/// A nondimensional chain: L = EI = μ = 1, no gravity, no damping, tip mass M = R (so
/// R = M/(μL)).
fn unit_spec(
    segments: usize,
    variant: Variant,
    mass_model: MassModel,
    tip_ratio: f64,
) -> Result<ChainSpec, FlexError> {
    check_segments(segments, variant)?;
    let stick = StickParams {
        length: 1.0,
        ei: 1.0,
        mu: 1.0,
        segments,
        variant,
        mass_model,
        dissipation: Dissipation::None,
        clamp: crate::params::Clamp::Rigid,
        rest_curvature: 0.0,
    };
    ChainSpec::new(stick, tip_ratio, 0.0)
}

/// The nondimensional frequencies Ωₙ = ωₙ √(μL⁴/EI) of the straight chain without gravity, with
/// a tip point mass of R = M/(μL) (notes §3a), ascending.
pub fn nondimensional_frequencies(
    segments: usize,
    variant: Variant,
    mass_model: MassModel,
    tip_ratio: f64,
) -> Result<Vec<f64>, FlexError> {
    let spec = unit_spec(segments, variant, mass_model, tip_ratio)?;
    Ok(modes(&spec, &vec![0.0; segments], true, false)?.omega)
}

/// The dead tip load at which a vertical column buckles, P_cr L²/EI (notes §3c): the smallest λ
/// of k·K v = λ h v over the free angles.
pub fn buckling_tip_load(segments: usize, variant: Variant) -> Result<f64, FlexError> {
    let spec = unit_spec(segments, variant, MassModel::Rods, 0.0)?;
    let first = spec.first();
    let k = free_block(&spec.spring_matrix(), first);
    let n = k.nrows();
    let h = spec.h();
    let g = Mat::from_fn(n, n, |i, j| if i == j { h } else { 0.0 });
    Ok(generalized_symmetric(&k, &g)?.values[0])
}

/// The self weight at which a vertical column buckles, w_cr L³/EI (Greenhill's 7.837 in the
/// limit): the smallest λ of k·K v = λ diag(h²(N − j + ½)) v over the free angles.
pub fn buckling_self_weight(segments: usize, variant: Variant) -> Result<f64, FlexError> {
    let spec = unit_spec(segments, variant, MassModel::Rods, 0.0)?;
    let first = spec.first();
    let k = free_block(&spec.spring_matrix(), first);
    let n = k.nrows();
    let h = spec.h();
    let nn = segments as f64;
    let g = Mat::from_fn(
        n,
        n,
        |i, j| {
            if i == j { h * h * (nn - (i + first) as f64 - 0.5) } else { 0.0 }
        },
    );
    Ok(generalized_symmetric(&k, &g)?.values[0])
}
