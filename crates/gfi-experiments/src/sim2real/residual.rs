//! A model of the model's error (ours, issue 25): a Gaussian process on the command, fitted to
//! real − predicted landing (cm) on every real throw, so that every simulated throw carries a
//! predicted real landing and its uncertainty.
//!
//! The process: a constant mean (the residuals' mean) plus a squared-exponential kernel
//! k(a, b) = σ_f² exp(−‖a − b‖² / (2ℓ²)) on the command scaled by the bounds' half-widths,
//! and white noise σ_n². The hyperparameters (ℓ, σ_f, σ_n) maximise the log marginal
//! likelihood over a fixed grid (ℓ from 0.05 to 3.2 half-widths, σ_f from 0.25 to 4 times the
//! residuals' spread, σ_n from 0.3 cm to the spread), which is deterministic and cannot
//! diverge. The exact solve is a Cholesky factorisation by faer (a few hundred throws at most).
//! Predictive mean μ(a) = m + k(a)ᵀ α, α = (K + σ_n² I)⁻¹ (y − m), and variance
//! σ²(a) = σ_f² − k(a)ᵀ (K + σ_n² I)⁻¹ k(a) (+ σ_n² for a new measured throw, not added here:
//! the uncertainty reported is the landing's, the camera's own noise aside).

use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{Mat, Side};
use serde::{Deserialize, Serialize};

use gfi_core::ActionBounds;
use thrower_flex::ACTION_DIM;

/// Why no residual model was fitted (the previous one, or none, stays).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum ResidualFallback {
    /// Fewer points than the fit needs.
    TooFewPoints {
        /// Points given.
        have: usize,
        /// Points needed.
        need: usize,
    },
    /// A point or residual is not finite.
    NotFinite {
        /// The first such point's index.
        index: usize,
    },
    /// No hyperparameters of the grid gave a positive definite system.
    NotPositiveDefinite,
}

impl std::fmt::Display for ResidualFallback {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ResidualFallback::TooFewPoints { have, need } => {
                write!(f, "{have} points, the residual model needs {need}")
            }
            ResidualFallback::NotFinite { index } => write!(f, "point {index} is not finite"),
            ResidualFallback::NotPositiveDefinite => {
                write!(f, "no hyperparameters gave a positive definite kernel matrix")
            }
        }
    }
}

/// The fewest points a residual model is fitted to.
pub const MIN_POINTS: usize = 8;

/// Hyperparameters and fit statistics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Hyper {
    /// Length scale ℓ (bounds' half-widths).
    pub length: f64,
    /// Signal standard deviation σ_f (cm).
    pub signal_cm: f64,
    /// Noise standard deviation σ_n (cm).
    pub noise_cm: f64,
    /// The constant mean m (cm).
    pub mean_cm: f64,
    /// The log marginal likelihood at these hyperparameters.
    pub log_likelihood: f64,
}

/// A fitted residual model.
#[derive(Debug, Clone)]
pub struct ResidualModel {
    hyper: Hyper,
    centre: [f64; ACTION_DIM],
    half: [f64; ACTION_DIM],
    points: Vec<[f64; ACTION_DIM]>,
    alpha: Vec<f64>,
    /// (K + σ_n² I)⁻¹, row-major n × n.
    inverse: Vec<f64>,
}

fn scaled(
    centre: &[f64; ACTION_DIM],
    half: &[f64; ACTION_DIM],
    a: &[f64; ACTION_DIM],
) -> [f64; ACTION_DIM] {
    std::array::from_fn(|i| (a[i] - centre[i]) / half[i])
}

fn sq_dist(a: &[f64; ACTION_DIM], b: &[f64; ACTION_DIM]) -> f64 {
    let mut s = 0.0;
    for i in 0..ACTION_DIM {
        let d = a[i] - b[i];
        s += d * d;
    }
    s
}

impl ResidualModel {
    /// Fits the model to `points`: (command, real − predicted landing in cm), the
    /// hyperparameters by the grid of the module docs.
    pub fn fit(
        points: &[([f64; ACTION_DIM], f64)],
        bounds: &ActionBounds,
    ) -> Result<Self, ResidualFallback> {
        Self::fit_on_grid(points, bounds, None)
    }

    /// The model at fixed hyperparameters (length ℓ in half-widths, σ_f and σ_n in cm), the
    /// mean being the points' mean; any number of points from 1.
    pub fn with_hyper(
        points: &[([f64; ACTION_DIM], f64)],
        bounds: &ActionBounds,
        length: f64,
        signal_cm: f64,
        noise_cm: f64,
    ) -> Result<Self, ResidualFallback> {
        Self::fit_on_grid(points, bounds, Some((length, signal_cm, noise_cm)))
    }

    fn fit_on_grid(
        points: &[([f64; ACTION_DIM], f64)],
        bounds: &ActionBounds,
        fixed: Option<(f64, f64, f64)>,
    ) -> Result<Self, ResidualFallback> {
        let need = if fixed.is_some() { 1 } else { MIN_POINTS };
        if points.len() < need {
            return Err(ResidualFallback::TooFewPoints { have: points.len(), need });
        }
        if let Some(index) =
            points.iter().position(|(a, r)| !(r.is_finite() && a.iter().all(|x| x.is_finite())))
        {
            return Err(ResidualFallback::NotFinite { index });
        }
        let centre: [f64; ACTION_DIM] =
            std::array::from_fn(|i| 0.5 * (bounds.upper()[i] + bounds.lower()[i]));
        let half: [f64; ACTION_DIM] =
            std::array::from_fn(|i| (0.5 * (bounds.upper()[i] - bounds.lower()[i])).max(1e-12));
        let xs: Vec<[f64; ACTION_DIM]> =
            points.iter().map(|(a, _)| scaled(&centre, &half, a)).collect();
        let n = xs.len();
        let mean = points.iter().map(|p| p.1).sum::<f64>() / n as f64;
        let y: Vec<f64> = points.iter().map(|p| p.1 - mean).collect();
        let spread = (y.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt().max(0.3);
        let d2: Vec<f64> = (0..n * n).map(|k| sq_dist(&xs[k / n], &xs[k % n])).collect();
        let mut best: Option<(Hyper, Vec<f64>, Vec<f64>)> = None;
        let grid: Vec<(f64, f64, f64)> = match fixed {
            Some(h) => vec![h],
            None => {
                let mut g = Vec::new();
                for &length in &[0.05, 0.1, 0.2, 0.4, 0.8, 1.6, 3.2] {
                    for &sf in &[0.25, 0.5, 1.0, 2.0, 4.0] {
                        for &sn in &[0.3f64, 1.0, 3.0, 10.0, 30.0] {
                            g.push((length, sf * spread, sn.min(spread)));
                        }
                    }
                }
                g
            }
        };
        for (length, signal, noise) in grid {
            let usable = [length, signal, noise].iter().all(|x| x.is_finite() && *x > 0.0);
            if !usable {
                continue;
            }
            let Some((ll, alpha, inverse)) = Self::solve(&d2, &y, n, length, signal, noise) else {
                continue;
            };
            if best.as_ref().is_none_or(|b| ll > b.0.log_likelihood) {
                let hyper = Hyper {
                    length,
                    signal_cm: signal,
                    noise_cm: noise,
                    mean_cm: mean,
                    log_likelihood: ll,
                };
                best = Some((hyper, alpha, inverse));
            }
        }
        let (hyper, alpha, inverse) = best.ok_or(ResidualFallback::NotPositiveDefinite)?;
        Ok(Self { hyper, centre, half, points: xs, alpha, inverse })
    }

    /// (log marginal likelihood, α, (K + σ_n² I)⁻¹) at the hyperparameters, or `None` when
    /// the system is not positive definite.
    fn solve(
        d2: &[f64],
        y: &[f64],
        n: usize,
        length: f64,
        signal: f64,
        noise: f64,
    ) -> Option<(f64, Vec<f64>, Vec<f64>)> {
        let (s2, l2, n2) = (signal * signal, 2.0 * length * length, noise * noise);
        let k = Mat::<f64>::from_fn(n, n, |i, j| {
            s2 * (-d2[i * n + j] / l2).exp() + if i == j { n2 } else { 0.0 }
        });
        let llt = k.llt(Side::Lower).ok()?;
        let rhs = Mat::<f64>::from_fn(n, 1, |i, _| y[i]);
        let a = llt.solve(&rhs);
        let l = llt.L();
        let mut log_det = 0.0;
        for i in 0..n {
            log_det += 2.0 * l[(i, i)].ln();
        }
        let fit: f64 = (0..n).map(|i| y[i] * a[(i, 0)]).sum();
        let ll = -0.5 * fit - 0.5 * log_det - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
        if !ll.is_finite() {
            return None;
        }
        let inv = llt.inverse();
        let inverse = (0..n * n).map(|k| inv[(k / n, k % n)]).collect();
        Some((ll, (0..n).map(|i| a[(i, 0)]).collect(), inverse))
    }

    /// The hyperparameters.
    pub fn hyper(&self) -> Hyper {
        self.hyper
    }

    /// Points fitted.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether no point was fitted (never, for a fitted model).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    fn kernel_vector(&self, a: &[f64; ACTION_DIM]) -> Vec<f64> {
        let x = scaled(&self.centre, &self.half, a);
        let (s2, l2) =
            (self.hyper.signal_cm * self.hyper.signal_cm, 2.0 * self.hyper.length.powi(2));
        self.points.iter().map(|p| s2 * (-sq_dist(&x, p) / l2).exp()).collect()
    }

    /// The leave-one-out error of point `i` (cm): its residual minus the mean predicted for it
    /// by the process fitted to the other points at the same hyperparameters, in closed form
    /// α_i / [(K + σ_n² I)⁻¹]_ii (Rasmussen & Williams, eq. 5.12).
    pub fn loo_residual(&self, i: usize) -> Option<f64> {
        let n = self.points.len();
        let d = *self.inverse.get(i * n + i)?;
        (d > 0.0).then(|| self.alpha[i] / d)
    }

    /// The predicted residual (cm) at command `a`: real − model, its mean.
    pub fn mean(&self, a: &[f64; ACTION_DIM]) -> f64 {
        let k = self.kernel_vector(a);
        self.hyper.mean_cm + k.iter().zip(&self.alpha).map(|(k, a)| k * a).sum::<f64>()
    }

    /// The predicted residual's (mean, standard deviation) (cm) at command `a`.
    pub fn predict(&self, a: &[f64; ACTION_DIM]) -> (f64, f64) {
        let k = self.kernel_vector(a);
        let n = k.len();
        let mean = self.hyper.mean_cm + k.iter().zip(&self.alpha).map(|(k, a)| k * a).sum::<f64>();
        let mut quad = 0.0;
        for i in 0..n {
            let row = &self.inverse[i * n..(i + 1) * n];
            let mut s = 0.0;
            for j in 0..n {
                s += row[j] * k[j];
            }
            quad += k[i] * s;
        }
        let var = (self.hyper.signal_cm * self.hyper.signal_cm - quad).max(0.0);
        (mean, var.sqrt())
    }
}
