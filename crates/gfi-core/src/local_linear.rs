//! The local-linear candidate source (ours, not the paper's): a first-order model of the plant
//! around the best entry for the goal, a minimum-norm step onto the goal, and a descent of the
//! predicted effort inside the null space of the model, within a trust radius.
//!
//! Around the anchor a₀ (the lowest-penalty entry for the goal, result r₀), take its k nearest
//! successful entries in scaled action space (u = a / half-width), with differences
//! X_i = u_i − u₀ and Y_i = r_i − r₀. With k < M the least-squares fit of Y ≈ X Jᵀ is
//! under-determined, so it is ridge-regularised:
//!
//! Jᵀ = (XᵀX + ρ I)⁻¹ XᵀY,   ρ = `ridge` · mean‖X_i‖²
//!
//! (ρ scales with the neighbourhood, so the fit does not depend on the action units). The
//! minimum-norm step to the goal is δ₀ = Jᵀ(JJᵀ)⁻¹(g − r₀); moving along P = I − Jᵀ(JJᵀ)⁻¹J
//! leaves the predicted result where it is, so the effort is lowered there: projected
//! conjugate-gradient steps (Polak–Ribière, each with a one-dimensional quadratic fit, exact on
//! a quadratic effort) inside the ball ‖δ‖ ≤ R around the anchor. One candidate per trust radius
//! R; if δ₀ itself is longer than R the candidate is δ₀ cut to R (no room left for the effort).
//!
//! The effort model, in order of preference: the plant's analytic gradient
//! ([`crate::Plant::effort_gradient`]) with its predicted effort; central finite differences of
//! the predicted effort; and without either, the effort's own linear fit on the same
//! neighbours (e ≈ e₀ + cᵀX), whose projected gradient is followed to the edge of the ball
//! (a linear model has no interior minimum).
//!
//! Every quantity is in the plant's units or in scaled action units, and every operation
//! commutes with scaling results or efforts by powers of two, so the candidates do not depend
//! on the units of the plant.

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use crate::error::GfiError;

/// Configuration of the local-linear source.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalLinearConfig {
    /// Neighbours of the anchor the model is fitted on (default 24).
    pub neighbours: usize,
    /// Ridge weight as a fraction of the neighbours' mean squared scaled distance (default
    /// 0.01).
    pub ridge: f64,
    /// Trust radii as fractions of the bound width (one candidate each; default 0.03, 0.075,
    /// 0.15, 0.3).
    pub trust_radii: TrustRadii,
    /// Conjugate-gradient iterations of the effort descent per radius (default 3).
    pub effort_iterations: usize,
}

impl Default for LocalLinearConfig {
    fn default() -> Self {
        Self {
            neighbours: 24,
            ridge: 0.01,
            trust_radii: TrustRadii::new(&[0.03, 0.075, 0.15, 0.3]).unwrap_or_default(),
            effort_iterations: 3,
        }
    }
}

/// Up to [`TrustRadii::MAX`] trust radii, stored inline so that a configuration copies without
/// touching the heap (the learner copies its method every iteration). Serialised as a list.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(try_from = "Vec<f64>", into = "Vec<f64>")]
pub struct TrustRadii {
    values: [f64; TrustRadii::MAX],
    len: usize,
}

impl TrustRadii {
    /// The most radii a configuration holds.
    pub const MAX: usize = 8;

    /// The radii `r` (each finite and > 0, at most [`TrustRadii::MAX`]).
    pub fn new(r: &[f64]) -> Result<Self, GfiError> {
        if r.len() > Self::MAX {
            return Err(GfiError::TooLarge {
                what: "trust radii",
                requested: r.len() as u128,
                limit: Self::MAX as u128,
            });
        }
        if let Some(&v) = r.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
            return Err(GfiError::InvalidConfig {
                name: "local-linear trust radius",
                value: v,
                reason: "must be finite and > 0",
            });
        }
        let mut values = [0.0; Self::MAX];
        values[..r.len()].copy_from_slice(r);
        Ok(Self { values, len: r.len() })
    }

    /// The radii.
    pub fn as_slice(&self) -> &[f64] {
        &self.values[..self.len.min(Self::MAX)]
    }
}

impl TryFrom<Vec<f64>> for TrustRadii {
    type Error = GfiError;
    fn try_from(v: Vec<f64>) -> Result<Self, GfiError> {
        TrustRadii::new(&v)
    }
}

impl From<TrustRadii> for Vec<f64> {
    fn from(t: TrustRadii) -> Self {
        t.as_slice().to_vec()
    }
}

/// A fitted local model around an anchor: its result r₀, J (N×M, per scaled action unit) and
/// the effort's linear coefficients c (M).
pub(crate) struct LocalModel<const N: usize, const M: usize> {
    pub(crate) r0: SVector<f64, N>,
    pub(crate) j: SMatrix<f64, N, M>,
    pub(crate) c: SVector<f64, M>,
}

/// Fits the model from anchor (u0, r0, e0) and neighbours (u_i, r_i, e_i), all in scaled
/// action units. `None` when the neighbourhood is empty or degenerate.
pub(crate) fn fit<const N: usize, const M: usize>(
    u0: &[f64; M],
    r0: &[f64; N],
    e0: f64,
    neighbours: &[([f64; M], [f64; N], f64)],
    ridge: f64,
) -> Option<LocalModel<N, M>> {
    if neighbours.is_empty() {
        return None;
    }
    let mut xtx = SMatrix::<f64, M, M>::zeros();
    let mut xty = SMatrix::<f64, M, N>::zeros();
    let mut xtz = SVector::<f64, M>::zeros();
    let mut sq = 0.0;
    for (u, r, e) in neighbours {
        let x = SVector::<f64, M>::from_fn(|i, _| u[i] - u0[i]);
        let y = SVector::<f64, N>::from_fn(|k, _| r[k] - r0[k]);
        let z = e - e0;
        for a in 0..M {
            for b in 0..M {
                xtx[(a, b)] += x[a] * x[b];
            }
            for k in 0..N {
                xty[(a, k)] += x[a] * y[k];
            }
            xtz[a] += x[a] * z;
        }
        sq += x.norm_squared();
    }
    let mean_sq = sq / neighbours.len() as f64;
    if !(mean_sq > 0.0 && mean_sq.is_finite()) {
        return None;
    }
    let rho = ridge * mean_sq;
    for a in 0..M {
        xtx[(a, a)] += rho;
    }
    let chol = xtx.cholesky()?;
    let jt = chol.solve(&xty);
    let c = chol.solve(&xtz);
    if jt.iter().chain(c.iter()).any(|v| !v.is_finite()) {
        return None;
    }
    Some(LocalModel { r0: SVector::<f64, N>::from_column_slice(r0), j: jt.transpose(), c })
}

impl<const N: usize, const M: usize> LocalModel<N, M> {
    /// (JJᵀ)⁻¹ applied to `v`, or `None` when JJᵀ is singular.
    fn solve_jjt(&self, v: &SVector<f64, N>) -> Option<SVector<f64, N>> {
        let jjt = self.j * self.j.transpose();
        let x = jjt.cholesky()?.solve(v);
        x.iter().all(|x| x.is_finite()).then_some(x)
    }

    /// The minimum-norm step onto `goal` (scaled action units).
    pub(crate) fn goal_step(&self, goal: &[f64; N]) -> Option<SVector<f64, M>> {
        let d = SVector::<f64, N>::from_fn(|k, _| goal[k] - self.r0[k]);
        Some(self.j.transpose() * self.solve_jjt(&d)?)
    }

    /// P v: `v` less its component that moves the predicted result.
    pub(crate) fn project(&self, v: &SVector<f64, M>) -> Option<SVector<f64, M>> {
        let jv = self.j * v;
        Some(v - self.j.transpose() * self.solve_jjt(&jv)?)
    }
}

/// The largest t ≥ 0 with ‖x + t d‖ ≤ r (for ‖x‖ ≤ r and d ≠ 0).
fn to_ball_edge<const M: usize>(x: &SVector<f64, M>, d: &SVector<f64, M>, r: f64) -> f64 {
    let a = d.norm_squared();
    let b = x.dot(d);
    let c = x.norm_squared() - r * r;
    if a <= 0.0 {
        return 0.0;
    }
    let disc = (b * b - a * c).max(0.0);
    ((-b + disc.sqrt()) / a).max(0.0)
}

/// The effort model a descent uses.
pub(crate) trait EffortModel<const M: usize> {
    /// Effort and its gradient with respect to the scaled action step δ (δ from the anchor),
    /// or `None` where unknown.
    fn value_and_gradient(&mut self, delta: &SVector<f64, M>) -> Option<(f64, SVector<f64, M>)>;
    /// Effort at δ, or `None`.
    fn value(&mut self, delta: &SVector<f64, M>) -> Option<f64>;
}

/// Lowers the model's effort from δ₀ inside the null space within ‖δ‖ ≤ `radius` (projected
/// Polak–Ribière conjugate gradients with a quadratic line fit). Returns the final δ.
pub(crate) fn descend<const N: usize, const M: usize>(
    model: &LocalModel<N, M>,
    delta0: SVector<f64, M>,
    radius: f64,
    iterations: usize,
    effort: &mut dyn EffortModel<M>,
) -> SVector<f64, M> {
    let mut x = delta0;
    let Some((mut e, g)) = effort.value_and_gradient(&x) else { return x };
    let Some(mut p) = model.project(&(-g)) else { return x };
    let mut dir = p;
    for _ in 0..iterations {
        let norm = dir.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            break;
        }
        let unit = dir / norm;
        let t_max = to_ball_edge(&x, &unit, radius);
        if t_max <= 0.0 {
            break;
        }
        let Some((_, g)) = effort.value_and_gradient(&x) else { break };
        let slope = g.dot(&unit);
        if slope >= 0.0 {
            // Not a descent direction (the conjugate term turned it): restart on the gradient.
            if dir == p {
                break;
            }
            dir = p;
            continue;
        }
        let Some(e_max) = effort.value(&(x + unit * t_max)) else { break };
        // Quadratic through e(0) = e, e'(0) = slope, e(t_max) = e_max.
        let curvature = (e_max - e - slope * t_max) / (t_max * t_max);
        let t = if curvature > 0.0 { (-slope / (2.0 * curvature)).min(t_max) } else { t_max };
        let (t, e_new) = if t < t_max {
            match effort.value(&(x + unit * t)) {
                Some(v) if v <= e_max => (t, v),
                _ => (t_max, e_max),
            }
        } else {
            (t_max, e_max)
        };
        // Stop unless strictly lower (a NaN effort stops too).
        if e_new.partial_cmp(&e) != Some(std::cmp::Ordering::Less) {
            break;
        }
        x += unit * t;
        e = e_new;
        let Some((_, g_new)) = effort.value_and_gradient(&x) else { break };
        let Some(p_new) = model.project(&(-g_new)) else { break };
        let denom = p.norm_squared();
        let beta = if denom > 0.0 { (p_new.dot(&(p_new - p)) / denom).max(0.0) } else { 0.0 };
        dir = p_new + dir * beta;
        p = p_new;
    }
    x
}

/// The linear effort fit e ≈ e₀ + cᵀδ (for plants that predict no effort).
pub(crate) struct LinearEffort<M2> {
    pub(crate) e0: f64,
    pub(crate) c: M2,
}

impl<const M: usize> EffortModel<M> for LinearEffort<SVector<f64, M>> {
    fn value_and_gradient(&mut self, delta: &SVector<f64, M>) -> Option<(f64, SVector<f64, M>)> {
        Some((self.e0 + self.c.dot(delta), self.c))
    }
    fn value(&mut self, delta: &SVector<f64, M>) -> Option<f64> {
        Some(self.e0 + self.c.dot(delta))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Quadratic<const M: usize> {
        centre: SVector<f64, M>,
    }
    impl<const M: usize> EffortModel<M> for Quadratic<M> {
        fn value_and_gradient(&mut self, d: &SVector<f64, M>) -> Option<(f64, SVector<f64, M>)> {
            let r = d - self.centre;
            Some((r.norm_squared(), r * 2.0))
        }
        fn value(&mut self, d: &SVector<f64, M>) -> Option<f64> {
            Some((d - self.centre).norm_squared())
        }
    }

    /// On an exactly linear plant the fit recovers J (up to the ridge), the goal step lands on
    /// the goal, and the descent of a quadratic effort inside the null space reaches the
    /// constrained minimum (closed form: the projection of the centre onto the goal's affine
    /// set), if the ball allows it.
    #[test]
    fn linear_plant_fit_goal_step_and_null_space_descent() {
        const M: usize = 4;
        let j_true = SMatrix::<f64, 1, M>::new(1.0, 2.0, -1.0, 0.5);
        let u0 = [0.1, -0.2, 0.3, 0.0];
        let r = |u: &[f64; M]| (j_true * SVector::<f64, M>::from_column_slice(u))[0];
        let mut nbrs = Vec::new();
        for i in 0..12 {
            let u: [f64; M] =
                std::array::from_fn(|k| u0[k] + 0.01 * (((i * 7 + k * 3) % 11) as f64 - 5.0));
            nbrs.push((u, [r(&u)], 0.0));
        }
        let m = fit::<1, M>(&u0, &[r(&u0)], 0.0, &nbrs, 1e-9).unwrap();
        for k in 0..M {
            assert!((m.j[(0, k)] - j_true[(0, k)]).abs() < 1e-6, "{k}: {}", m.j[(0, k)]);
        }
        let goal = [r(&u0) + 0.4];
        let d0 = m.goal_step(&goal).unwrap();
        assert!(((m.j * d0)[0] - 0.4).abs() < 1e-12);
        // Minimise ‖δ − c‖² subject to Jδ = 0.4: δ* = c + Jᵀ(JJᵀ)⁻¹(0.4 − Jc).
        let centre = SVector::<f64, M>::new(-0.3, 0.2, 0.4, 0.1);
        let jc = (m.j * centre)[0];
        let jjt = (m.j * m.j.transpose())[0];
        let best = centre + m.j.transpose() * ((0.4 - jc) / jjt);
        let got = descend(&m, d0, 10.0, 8, &mut Quadratic { centre });
        assert!((got - best).norm() < 1e-9, "{got:?} vs {best:?}");
        assert!(((m.j * got)[0] - 0.4).abs() < 1e-9, "left the goal's affine set");
        // In a small ball the descent stops at the edge.
        let small = descend(&m, d0, d0.norm() * 1.01, 8, &mut Quadratic { centre });
        assert!(small.norm() <= d0.norm() * 1.01 + 1e-12);
        assert!((small - best).norm() < (d0 - best).norm());
    }
}
