//! The segmented elastica of the reference notes §2, for any number of segments: coefficients,
//! mass and stiffness matrices, loads. Runtime-sized (heap) — used for the statics, the
//! linearised small oscillations and the studies; the hot path is the fixed-size
//! [`crate::Chain`] built from it.
//!
//! Geometry (notes §2.1): plane (x, y), x forward, y up, gravity (0, −g); absolute segment
//! angles θ₁..θ_N counter-clockwise from +x; segment length h = L/N; nodes
//! rᵢ = r₀ + h Σ_{k≤i} e(θ_k), e(θ) = (cos θ, sin θ), e⊥(θ) = (−sin θ, cos θ). Indices in the
//! code are 0-based (segment j of the notes is index j − 1).

use faer::Mat;

use crate::error::FlexError;
use crate::linear;
use crate::params::{Dissipation, MassModel, StickParams, Variant, non_negative};

/// A stick with its ball and gravity, and the resolved dissipation coefficient: everything the
/// equations of motion need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainSpec {
    /// The stick.
    pub stick: StickParams,
    /// Ball (and cup) mass M (kg) while attached, ≥ 0.
    pub ball_mass: f64,
    /// Gravity g (m/s²), ≥ 0, acting along −y.
    pub gravity: f64,
    /// The Rayleigh coefficient c (N·m·s/rad) resolved from [`StickParams::dissipation`].
    pub c: f64,
}

impl ChainSpec {
    /// Checks the parameters and resolves the dissipation coefficient (a first-mode damping
    /// ratio needs the small-oscillation eigenproblem, solved with faer).
    pub fn new(stick: StickParams, ball_mass: f64, gravity: f64) -> Result<Self, FlexError> {
        stick.validate()?;
        non_negative("ball mass", ball_mass)?;
        non_negative("gravity", gravity)?;
        let mut spec = Self { stick, ball_mass, gravity, c: 0.0 };
        spec.c = match stick.dissipation {
            Dissipation::None => 0.0,
            Dissipation::PerSegment { c1 } => stick.segments as f64 * c1,
            Dissipation::Retardation { tau_d } => stick.k() * tau_d,
            Dissipation::FirstModeRatio { zeta } => {
                let straight = vec![0.0; stick.segments];
                let modes = linear::modes(&spec, &straight, true, false)?;
                let w1 = modes.omega[0];
                stick.k() * 2.0 * zeta / w1
            }
        };
        Ok(spec)
    }

    /// Number of segments N.
    pub fn n(&self) -> usize {
        self.stick.segments
    }

    /// Index of the first free segment (1 for P, else 0).
    pub fn first(&self) -> usize {
        self.stick.variant.first_free()
    }

    /// Segment length h (m).
    pub fn h(&self) -> f64 {
        self.stick.h()
    }

    /// Spring constant k = N·EI/L (N·m/rad).
    pub fn k(&self) -> f64 {
        self.stick.k()
    }

    /// The retardation time τ_d = c/k (s) of the resolved dissipation.
    pub fn retardation_time(&self) -> f64 {
        self.c / self.k()
    }

    /// The mass-beyond-joint coefficient a_jk (kg), 0-based, with or without the ball:
    /// μh(N − m + ½) + M off the diagonal (m = max(j, k), 1-based), μh(N − j + ⅓) + M (rods) or
    /// μh(N − j + ½) + M (lumped) on it.
    pub fn a(&self, j: usize, k: usize, with_ball: bool) -> f64 {
        let n = self.n() as f64;
        let mh = self.stick.mu * self.h();
        let ball = if with_ball { self.ball_mass } else { 0.0 };
        let m = j.max(k) as f64 + 1.0;
        if j == k {
            let frac = match self.stick.mass_model {
                MassModel::Rods => 1.0 / 3.0,
                MassModel::Lumped => 0.5,
            };
            mh * (n - m + frac) + ball
        } else {
            mh * (n - m + 0.5) + ball
        }
    }

    /// The first moment beyond joint j, s_j = μh(N − j + ½) + M (kg), 0-based.
    pub fn s(&self, j: usize, with_ball: bool) -> f64 {
        let n = self.n() as f64;
        let ball = if with_ball { self.ball_mass } else { 0.0 };
        self.stick.mu * self.h() * (n - (j as f64 + 1.0) + 0.5) + ball
    }

    /// The spring factor κᵢ of the spring between segment i − 1 and i (0-based i; i = 0 is the
    /// clamp spring): κ₀ = the clamp's factor ([`StickParams::clamp_spring_factor`]), 1
    /// otherwise.
    pub fn kappa(&self, i: usize) -> f64 {
        if i == 0 { self.stick.clamp_spring_factor() } else { 1.0 }
    }

    /// The mass matrix A_jk(Θ) = h² a_jk cos(θ_j − θ_k) (kg·m²) of all N angles.
    pub fn mass_matrix(&self, theta: &[f64], with_ball: bool) -> Mat<f64> {
        let n = self.n();
        let h2 = self.h() * self.h();
        Mat::from_fn(n, n, |j, k| h2 * self.a(j, k, with_ball) * (theta[j] - theta[k]).cos())
    }

    /// The spring stiffness k·K (N·m/rad): K tridiagonal [2 −1; −1 2 −1; …; −1 1] with
    /// K₁₁ = 1 + κ₁.
    pub fn spring_matrix(&self) -> Mat<f64> {
        let n = self.n();
        let k = self.k();
        Mat::from_fn(n, n, |i, j| {
            let v = if i == j {
                let own = self.kappa(i);
                let next = if i + 1 < n { 1.0 } else { 0.0 };
                own + next
            } else if i.abs_diff(j) == 1 {
                -1.0
            } else {
                0.0
            };
            k * v
        })
    }

    /// The generalized gravity load W_j = h·g·s_j (N·m) on angle j: ∂V_g/∂θ_j = W_j cos θ_j.
    pub fn gravity_load(&self, j: usize, with_ball: bool) -> f64 {
        self.h() * self.gravity * self.s(j, with_ball)
    }

    /// The stiffness of the potential (springs and gravity) at Θ: k·K − diag(W_j sin θ_j).
    pub fn potential_hessian(&self, theta: &[f64], with_ball: bool) -> Mat<f64> {
        let mut m = self.spring_matrix();
        for j in 0..self.n() {
            m[(j, j)] -= self.gravity_load(j, with_ball) * theta[j].sin();
        }
        m
    }

    /// Tip position relative to the clamp, h Σ e(θ_k) (m).
    pub fn tip(&self, theta: &[f64]) -> [f64; 2] {
        let h = self.h();
        theta.iter().fold([0.0, 0.0], |[x, y], t| [x + h * t.cos(), y + h * t.sin()])
    }
}

/// The free block [first, N) of an N×N matrix.
pub(crate) fn free_block(m: &Mat<f64>, first: usize) -> Mat<f64> {
    let n = m.nrows() - first;
    Mat::from_fn(n, n, |i, j| m[(i + first, j + first)])
}

/// Checks a segment count against the variant.
pub(crate) fn check_segments(segments: usize, variant: Variant) -> Result<(), FlexError> {
    if segments == 0 {
        return Err(FlexError::InvalidSegments {
            segments,
            reason: "the stick needs at least one segment",
        });
    }
    if segments < variant.min_segments() {
        return Err(FlexError::InvalidSegments {
            segments,
            reason: "variant P needs N >= 2 (segment 1 is imposed)",
        });
    }
    Ok(())
}
