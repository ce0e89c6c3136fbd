//! A benchmark family with a known optimum: synthetic redundant plants whose least-effort
//! action for every goal, and so whose optimal performance over a goal grid, is known in
//! closed form. They measure how far a learner is from the best it could do, at any action
//! dimension, without an optimiser whose own error would blur the measurement.
//!
//! Every member is `family-m<M>-n<N>-<variant>` with M ∈ {4, 12, 32, 64}, N ∈ {1, 2} and four
//! variants. A member maps an action a ∈ [−1, 1]^M to
//!
//! - a linear functional z = C a ∈ R^N (C of full rank, normalised so that C Q⁻¹ Cᵀ = I);
//! - a result r = H(z), a smooth diffeomorphism with a closed-form inverse: r₁ = R₁ sinh(κ z₁)
//!   / sinh(κ ẑ₁) and, in 2-d, a shear w₂ = z₂ + β z₁² with r₂ = R₂ sinh(κ w₂) / sinh(κ ẑ₂)
//!   (κ = 1.5, β = 0.3, R = (1000, 500), ẑ = (1, 0.6): the region [0, R] is H([0, ẑ]));
//! - an effort ε aᵀ Q a (ε = 200), Q symmetric positive definite: Q = U diag(d) U with U = I −
//!   2 v vᵀ a Householder reflection and d geometric from 1 to the condition number.
//!
//! The variants:
//!
//! - `round`: condition number 4. The least-effort action for goal r is a* = Q⁻¹ Cᵀ z with z =
//!   H⁻¹(r) (the general Q⁻¹Cᵀ(CQ⁻¹Cᵀ)⁻¹z, since CQ⁻¹Cᵀ = I), of effort ε‖z‖².
//! - `valley`: condition number 1000, a narrow valley: the same closed form (and the same
//!   optimum, by the normalisation), but moving along the goal's solution set costs up to 1000
//!   times more in some directions than in others.
//! - `basins`: effort ε min(aᵀQa, e₂ + (a − m₂)ᵀ Q (a − m₂)), two cheap basins centred apart:
//!   m₂ = Q⁻¹Cᵀ z₂ + n₂ with n₂ in the null space of C (‖n₂‖∞ = 0.4) and e₂ = 0.25. The
//!   optimum is the better of the two closed forms, ε‖z‖² at Q⁻¹Cᵀz or ε(e₂ + ‖z − z₂‖²) at
//!   n₂ + Q⁻¹Cᵀz; the teacher seeds lie in the first basin, the far goals' optimum in the second.
//! - `costly`: Q diagonal and each result dimension driven by its own half of the coordinates,
//!   one of them cheap and effective (70 % of the unconstrained effort budget), which the box
//!   cuts at half of the region's extent; goals beyond need the costly coordinates. The optimum
//!   is the box-constrained least-effort action, a_i = clamp(μ c_i / d_i, −1, 1) with μ found
//!   exactly on the piecewise-linear map μ ↦ Σ c_i a_i (sorted breakpoints).
//!
//! In every member the least-effort action of every goal of the region lies inside the box
//! (by the normalisation: ‖a*‖₂ ≤ ‖z‖ / √λ_min(Q) with λ_min = 1; checked by the tests), and
//! E*(g) ≤ E*(r) + ‖g − r‖ for every goal g of the region and every result r the box reaches
//! (the least effort E* grows more slowly than the error weight, 1 per result unit: its
//! gradient stays below 0.9 over the region, and in the round, valley and basins variants
//! everywhere), so the least effort of an exact hit is also the least penalty `effort + 1 ·
//! error` of any action: the optimal performance over a grid (the paper's mean penalty, as
//! Table 2's "Opt") is the grid's mean of E*. The tests check it against an
//! independent minimisation (projected gradients on an augmented Lagrangian from many starts)
//! and against random actions.

use serde::{Deserialize, Serialize};

use gfi_core::{ActionBounds, Outcome, Plant, PlantFailure, Region, query};

use crate::error::ExperimentError;

/// The action dimensions of the family.
pub const ACTION_DIMS: [usize; 4] = [4, 12, 32, 64];

/// The task dimensions of the family.
pub const TASK_DIMS: [usize; 2] = [1, 2];

/// The effort scale ε (effort = ε aᵀQa).
pub const EFFORT_SCALE: f64 = 200.0;

/// The upper corner of the goal region (its lower corner is 0); N = 1 uses the first value.
pub const REGION_UPPER: [f64; 2] = [1000.0, 500.0];

/// The linear functional (z, or w₂ in 2-d) at the region's upper corner.
pub const Z_AT_UPPER: [f64; 2] = [1.0, 0.6];

/// The result map's steepness κ.
pub const MAP_KAPPA: f64 = 1.5;

/// The 2-d result map's shear β (w₂ = z₂ + β z₁²).
pub const MAP_SHEAR: f64 = 0.3;

/// The evaluation grid: 101 goals in 1-d, 21 × 11 in 2-d.
pub const GRID_COUNTS: [usize; 2] = [21, 11];

/// Goals of the 1-d evaluation grid.
pub const GRID_COUNT_1D: usize = 101;

/// The variants of the family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Variant {
    /// A well-conditioned quadratic effort (condition number 4).
    Round,
    /// An ill-conditioned quadratic effort (condition number 1000): narrow valleys.
    Valley,
    /// The minimum of two quadratics centred apart: two separated cheap basins.
    Basins,
    /// A cheap direction cut by the box: the far goals are reachable only by costly actions.
    Costly,
}

impl Variant {
    /// Every variant, in the family's order.
    pub const ALL: [Variant; 4] =
        [Variant::Round, Variant::Valley, Variant::Basins, Variant::Costly];

    /// The name in a member's name.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Round => "round",
            Variant::Valley => "valley",
            Variant::Basins => "basins",
            Variant::Costly => "costly",
        }
    }

    /// The condition number of Q's spectrum (the costly variant's Q is built otherwise).
    fn condition(self) -> f64 {
        match self {
            Variant::Valley => 1000.0,
            _ => 4.0,
        }
    }
}

/// One member of the family: its dimensions and variant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Member {
    /// Action dimension M.
    pub m: usize,
    /// Task dimension N.
    pub n: usize,
    /// The variant.
    pub variant: Variant,
}

impl Member {
    /// Every member, in the family's order (M, then N, then the variant).
    pub fn all() -> Vec<Member> {
        let mut out = Vec::new();
        for m in ACTION_DIMS {
            for n in TASK_DIMS {
                for variant in Variant::ALL {
                    out.push(Member { m, n, variant });
                }
            }
        }
        out
    }

    /// `family-m<M>-n<N>-<variant>`.
    pub fn name(&self) -> String {
        format!("family-m{}-n{}-{}", self.m, self.n, self.variant.name())
    }

    /// The member of that name, if it is one.
    pub fn parse(name: &str) -> Option<Member> {
        Member::all().into_iter().find(|m| m.name() == name)
    }

    /// Its position in [`Member::all`].
    pub fn index(&self) -> usize {
        Member::all().iter().position(|m| m == self).unwrap_or(usize::MAX)
    }
}

/// The second basin of the `basins` variant.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Basin<const N: usize, const M: usize> {
    /// Its centre m₂ (an action).
    centre: [f64; M],
    /// Its offset n₂ from the first basin's optimum (in the null space of C).
    shift: [f64; M],
    /// C m₂.
    z: [f64; N],
    /// Its base effort e₂ (relative to ε).
    offset: f64,
}

/// A member of the family as a plant: `Plant<N, M>` with the closed-form optimum.
#[derive(Debug, Clone, PartialEq)]
pub struct FamilyPlant<const N: usize, const M: usize> {
    variant: Variant,
    /// Q's eigenvalues (in U's basis; the diagonal itself for the costly variant).
    d: [f64; M],
    /// The Householder vector of U (unit), or none (U = I).
    v: Option<[f64; M]>,
    /// C, row by row.
    c: [[f64; M]; N],
    /// The second basin.
    basin: Option<Basin<N, M>>,
    /// The costly variant's coordinate groups: the coordinates of row k are `groups[k]`.
    groups: [(usize, usize); N],
    /// The action box, [−1, 1]^M.
    bounds: ActionBounds,
}

fn bad(name: &'static str, value: f64, reason: impl Into<String>) -> ExperimentError {
    ExperimentError::InvalidConfig { name, value, reason: reason.into() }
}

fn dot<const M: usize>(a: &[f64; M], b: &[f64; M]) -> f64 {
    let mut s = 0.0;
    for i in 0..M {
        s += a[i] * b[i];
    }
    s
}

/// Solves the N × N system `s x = b` (N ≤ 2; Cramer's rule), `None` when singular.
fn solve_small<const N: usize>(s: &[[f64; N]; N], b: &[f64; N]) -> Option<[f64; N]> {
    let mut x = [0.0; N];
    match N {
        1 => {
            if s[0][0] == 0.0 {
                return None;
            }
            x[0] = b[0] / s[0][0];
        }
        2 => {
            let det = s[0][0] * s[1][1] - s[0][1] * s[1][0];
            if det.abs() < 1e-300 {
                return None;
            }
            x[0] = (b[0] * s[1][1] - s[0][1] * b[1]) / det;
            x[1] = (s[0][0] * b[1] - b[0] * s[1][0]) / det;
        }
        _ => return None,
    }
    Some(x)
}

impl<const N: usize, const M: usize> FamilyPlant<N, M> {
    /// The member of `variant` at these dimensions: `InvalidConfig` unless N is 1 or 2 and M
    /// is at least 2N (any such M works; the family's are [`ACTION_DIMS`]).
    pub fn new(variant: Variant) -> Result<Self, ExperimentError> {
        if !(N == 1 || N == 2) {
            return Err(bad("family task dimension", N as f64, "must be 1 or 2"));
        }
        if M < 2 * N {
            return Err(bad(
                "family action dimension",
                M as f64,
                format!("must be at least 2N = {} (a redundant plant)", 2 * N),
            ));
        }
        let mut p = FamilyPlant {
            variant,
            d: [1.0; M],
            v: None,
            c: [[0.0; M]; N],
            basin: None,
            groups: [(0, M); N],
            bounds: ActionBounds::uniform(M, -1.0, 1.0)?,
        };
        if variant == Variant::Costly {
            p.build_costly();
        } else {
            p.build_rotated()?;
        }
        if variant == Variant::Basins {
            p.build_basin()?;
        }
        Ok(p)
    }

    /// Q = U diag(d) U with a geometric spectrum from 1 to the condition number, and C = L⁻¹C₀
    /// with L Lᵀ = C₀ Q⁻¹ C₀ᵀ, so that C Q⁻¹ Cᵀ = I.
    fn build_rotated(&mut self) -> Result<(), ExperimentError> {
        let kappa = self.variant.condition();
        for i in 0..M {
            self.d[i] = kappa.powf(i as f64 / (M - 1) as f64);
        }
        let mut v: [f64; M] = std::array::from_fn(|i| (2.1 * i as f64 + 0.4).cos() + 0.3);
        let norm = dot(&v, &v).sqrt();
        for x in &mut v {
            *x /= norm;
        }
        self.v = Some(v);
        let mut c0 = [[0.0; M]; N];
        for i in 0..M {
            let x = i as f64;
            c0[0][i] = 1.0 + 0.5 * (1.7 * x + 0.2).cos();
            if N == 2 {
                c0[1][i] = (0.9 * x + 0.3).sin() + 0.2;
            }
        }
        // S₀ = C₀ Q⁻¹ C₀ᵀ and its Cholesky factor (N ≤ 2, written out).
        let qi: Vec<[f64; M]> = c0.iter().map(|r| self.q_inv(r)).collect();
        let mut s = [[0.0; N]; N];
        for j in 0..N {
            for k in 0..N {
                s[j][k] = dot(&c0[j], &qi[k]);
            }
        }
        let l00 = s[0][0].sqrt();
        if !(l00.is_finite() && l00 > 0.0) {
            return Err(bad("family C", s[0][0], "C₀ Q⁻¹ C₀ᵀ is not positive definite"));
        }
        for i in 0..M {
            self.c[0][i] = c0[0][i] / l00;
        }
        if N == 2 {
            let l10 = s[1][0] / l00;
            let l11sq = s[1][1] - l10 * l10;
            if !(l11sq.is_finite() && l11sq > 1e-12 * s[1][1]) {
                return Err(bad("family C", l11sq, "the rows of C₀ are not independent"));
            }
            let l11 = l11sq.sqrt();
            for i in 0..M {
                self.c[1][i] = (c0[1][i] - l10 * self.c[0][i]) / l11;
            }
        }
        Ok(())
    }

    /// The costly variant: Q diagonal, row k driven by its own block of coordinates, the
    /// block's first coordinate cheap (c²/d = 0.7 of the row's unit budget Σ c²/d = 1) and cut
    /// by the box at half the region's z, the others costly (0.3 of the budget, each within
    /// 0.85 of the box at the region's upper end).
    fn build_costly(&mut self) {
        let block = M / N;
        for k in 0..N {
            let start = k * block;
            let end = if k + 1 == N { M } else { start + block };
            self.groups[k] = (start, end);
            let top = Z_AT_UPPER[k];
            let saturate = 0.5 * top;
            // Cheap: c/d = 1/saturate (a = 1 at z = saturate), c²/d = 0.7.
            self.c[k][start] = 0.7 * saturate;
            self.d[start] = 0.7 * saturate * saturate;
            // Costly: K equal coordinates with K c²/d = 0.3 and a = μ c/d = 0.85 at the top,
            // where μ = (top − c_cheap) / 0.3.
            let kk = (end - start - 1) as f64;
            let mu_top = (top - self.c[k][start]) / 0.3;
            let rho = 0.85 / mu_top;
            for i in start + 1..end {
                self.c[k][i] = 0.3 / (kk * rho);
                self.d[i] = 0.3 / (kk * rho * rho);
            }
        }
    }

    /// The second basin: centre m₂ = Q⁻¹Cᵀz₂ + n₂, n₂ in the null space of C with ‖n₂‖∞ = 0.4.
    fn build_basin(&mut self) -> Result<(), ExperimentError> {
        let pattern: [f64; M] = std::array::from_fn(|i| {
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            sign * (1.0 + 0.3 * (i as f64).sin())
        });
        let mut shift = self.null_projection(&pattern)?;
        let peak = shift.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        if peak.is_nan() || peak <= 0.0 {
            return Err(bad("family basin", peak, "the basin's shift vanished"));
        }
        for x in &mut shift {
            *x *= 0.4 / peak;
        }
        let mut z = [0.0; N];
        z[0] = 0.85 * Z_AT_UPPER[0];
        if N == 2 {
            z[1] = 0.5 * Z_AT_UPPER[1];
        }
        let base = self.q_inv_ct(&z);
        let centre = std::array::from_fn(|i| base[i] + shift[i]);
        self.basin = Some(Basin { centre, shift, z, offset: 0.25 });
        Ok(())
    }

    /// The Euclidean projection of `p` onto the null space of C.
    fn null_projection(&self, p: &[f64; M]) -> Result<[f64; M], ExperimentError> {
        let mut s = [[0.0; N]; N];
        let mut b = [0.0; N];
        for j in 0..N {
            for k in 0..N {
                s[j][k] = dot(&self.c[j], &self.c[k]);
            }
            b[j] = dot(&self.c[j], p);
        }
        let y = solve_small(&s, &b).ok_or_else(|| bad("family C", 0.0, "C Cᵀ is singular"))?;
        let mut out = *p;
        for k in 0..N {
            for i in 0..M {
                out[i] -= self.c[k][i] * y[k];
            }
        }
        Ok(out)
    }

    /// U x (U = I − 2vvᵀ, or I).
    fn u(&self, x: &[f64; M]) -> [f64; M] {
        match &self.v {
            None => *x,
            Some(v) => {
                let t = 2.0 * dot(v, x);
                std::array::from_fn(|i| x[i] - t * v[i])
            }
        }
    }

    /// Q x.
    fn q(&self, x: &[f64; M]) -> [f64; M] {
        let y = self.u(x);
        self.u(&std::array::from_fn(|i| self.d[i] * y[i]))
    }

    /// Q⁻¹ x.
    fn q_inv(&self, x: &[f64; M]) -> [f64; M] {
        let y = self.u(x);
        self.u(&std::array::from_fn(|i| y[i] / self.d[i]))
    }

    /// Q⁻¹ Cᵀ z.
    fn q_inv_ct(&self, z: &[f64; N]) -> [f64; M] {
        let mut ct = [0.0; M];
        for k in 0..N {
            for i in 0..M {
                ct[i] += self.c[k][i] * z[k];
            }
        }
        self.q_inv(&ct)
    }

    /// The variant.
    pub fn variant(&self) -> Variant {
        self.variant
    }

    /// The member.
    pub fn member(&self) -> Member {
        Member { m: M, n: N, variant: self.variant }
    }

    /// The member's name.
    pub fn name(&self) -> String {
        self.member().name()
    }

    /// The rows of C (z = C a).
    pub fn combination(&self) -> [[f64; M]; N] {
        self.c
    }

    /// The goal region, [0, 1000] (1-d) or [0, 1000] × [0, 500] (2-d).
    pub fn region() -> Region {
        Region::new(vec![0.0; N], REGION_UPPER[..N].to_vec())
    }

    /// The evaluation grid (101 goals in 1-d, 21 × 11 in 2-d).
    pub fn grid() -> Result<Vec<[f64; N]>, ExperimentError> {
        let counts: [usize; N] =
            std::array::from_fn(|k| if N == 1 { GRID_COUNT_1D } else { GRID_COUNTS[k] });
        Ok(query::grid(&Self::region(), counts)?)
    }

    /// z = C a.
    pub fn functional(&self, a: &[f64; M]) -> [f64; N] {
        std::array::from_fn(|k| dot(&self.c[k], a))
    }

    /// The result map H: r = H(z).
    pub fn result_of(z: &[f64; N]) -> [f64; N] {
        let h = |k: usize, w: f64| {
            REGION_UPPER[k] * (MAP_KAPPA * w).sinh() / (MAP_KAPPA * Z_AT_UPPER[k]).sinh()
        };
        let mut r = [0.0; N];
        r[0] = h(0, z[0]);
        if N == 2 {
            r[1] = h(1, z[1] + MAP_SHEAR * z[0] * z[0]);
        }
        r
    }

    /// Its inverse: z = H⁻¹(r).
    pub fn functional_for(r: &[f64; N]) -> [f64; N] {
        let hi = |k: usize, r: f64| {
            (r * (MAP_KAPPA * Z_AT_UPPER[k]).sinh() / REGION_UPPER[k]).asinh() / MAP_KAPPA
        };
        let mut z = [0.0; N];
        z[0] = hi(0, r[0]);
        if N == 2 {
            z[1] = hi(1, r[1]) - MAP_SHEAR * z[0] * z[0];
        }
        z
    }

    /// The Jacobian ∂z/∂r of [`Self::functional_for`] at r (row k: ∂z_k/∂r).
    pub fn functional_jacobian(r: &[f64; N]) -> [[f64; N]; N] {
        // d/dr asinh(s r / R)/κ = (s/R) / (κ √(1 + (s r / R)²)).
        let dhi = |k: usize, r: f64| {
            let s = (MAP_KAPPA * Z_AT_UPPER[k]).sinh() / REGION_UPPER[k];
            s / (MAP_KAPPA * (1.0 + (s * r) * (s * r)).sqrt())
        };
        let z = Self::functional_for(r);
        let mut j = [[0.0; N]; N];
        j[0][0] = dhi(0, r[0]);
        if N == 2 {
            j[1][1] = dhi(1, r[1]);
            j[1][0] = -2.0 * MAP_SHEAR * z[0] * j[0][0];
        }
        j
    }

    /// The result of action `a`.
    pub fn result(&self, a: &[f64; M]) -> [f64; N] {
        Self::result_of(&self.functional(a))
    }

    /// The effort of action `a`.
    pub fn effort(&self, a: &[f64; M]) -> f64 {
        self.effort_and_gradient(a).0
    }

    /// The effort of `a` and its gradient (of the active quadratic where two meet).
    fn effort_and_gradient(&self, a: &[f64; M]) -> (f64, [f64; M]) {
        let qa = self.q(a);
        let e1 = EFFORT_SCALE * dot(a, &qa);
        let g1 = std::array::from_fn(|i| 2.0 * EFFORT_SCALE * qa[i]);
        match &self.basin {
            None => (e1, g1),
            Some(b) => {
                let x: [f64; M] = std::array::from_fn(|i| a[i] - b.centre[i]);
                let qx = self.q(&x);
                let e2 = EFFORT_SCALE * (b.offset + dot(&x, &qx));
                if e2 < e1 {
                    (e2, std::array::from_fn(|i| 2.0 * EFFORT_SCALE * qx[i]))
                } else {
                    (e1, g1)
                }
            }
        }
    }

    /// The action box, [−1, 1]^M.
    pub fn action_bounds() -> Result<ActionBounds, ExperimentError> {
        Ok(ActionBounds::uniform(M, -1.0, 1.0)?)
    }

    /// The least-effort action reaching the linear functional `z` exactly (closed form; the
    /// costly variant's box-constrained one). `InvalidConfig` when `z` is beyond the box's
    /// reach or the closed form's action leaves the box (no goal of the region does either).
    pub fn optimal_action_for(&self, z: &[f64; N]) -> Result<[f64; M], ExperimentError> {
        if let Some(i) = z.iter().position(|x| !x.is_finite()) {
            return Err(bad("goal", z[i], "the goal's functional is not finite"));
        }
        let a = if self.variant == Variant::Costly {
            let mut a = [0.0; M];
            for k in 0..N {
                self.water_fill(k, z[k], &mut a)?;
            }
            a
        } else {
            let a1 = self.q_inv_ct(z);
            match &self.basin {
                Some(b) => {
                    let e1 = dot(z, z);
                    let dz: [f64; N] = std::array::from_fn(|k| z[k] - b.z[k]);
                    let e2 = b.offset + dot(&dz, &dz);
                    if e2 < e1 { std::array::from_fn(|i| a1[i] + b.shift[i]) } else { a1 }
                }
                None => a1,
            }
        };
        if let Some(i) = a.iter().position(|x| x.is_nan() || x.abs() > 1.0) {
            return Err(bad(
                "goal",
                z[0],
                format!(
                    "the least-effort action leaves the box at component {i} ({}): the closed \
                     form does not apply",
                    a[i]
                ),
            ));
        }
        Ok(a)
    }

    /// The least effort to reach z exactly (closed form).
    pub fn optimal_effort_for(&self, z: &[f64; N]) -> Result<f64, ExperimentError> {
        if self.variant == Variant::Costly {
            return Ok(self.effort(&self.optimal_action_for(z)?));
        }
        // Check the box through the action, then use the closed form of the effort.
        self.optimal_action_for(z)?;
        let e1 = dot(z, z);
        Ok(EFFORT_SCALE
            * match &self.basin {
                Some(b) => {
                    let dz: [f64; N] = std::array::from_fn(|k| z[k] - b.z[k]);
                    e1.min(b.offset + dot(&dz, &dz))
                }
                None => e1,
            })
    }

    /// The least-effort action for goal `r` (an exact hit).
    pub fn optimal_action(&self, r: &[f64; N]) -> Result<[f64; M], ExperimentError> {
        self.optimal_action_for(&Self::functional_for(r))
    }

    /// The least effort for goal `r`: its optimal penalty (error 0).
    pub fn optimal_effort(&self, r: &[f64; N]) -> Result<f64, ExperimentError> {
        self.optimal_effort_for(&Self::functional_for(r))
    }

    /// The gradient of the least effort E*(r) with respect to the goal (the costly variant's by
    /// its multiplier: dE*/dz_k = 2ε μ_k).
    pub fn optimal_effort_gradient(&self, r: &[f64; N]) -> Result<[f64; N], ExperimentError> {
        let z = Self::functional_for(r);
        let dz = match self.variant {
            Variant::Costly => {
                let a = self.optimal_action_for(&z)?;
                let mut g = [0.0; N];
                for k in 0..N {
                    // μ from any free coordinate (|a| < 1): a_i = μ c_i / d_i.
                    let (s, e) = self.groups[k];
                    let free = (s..e).find(|&i| a[i].abs() < 1.0);
                    g[k] = match free {
                        Some(i) => 2.0 * EFFORT_SCALE * a[i] * self.d[i] / self.c[k][i],
                        None => f64::INFINITY,
                    };
                }
                g
            }
            _ => {
                let centre = match &self.basin {
                    Some(b) => {
                        let dz: [f64; N] = std::array::from_fn(|k| z[k] - b.z[k]);
                        if b.offset + dot(&dz, &dz) < dot(&z, &z) { b.z } else { [0.0; N] }
                    }
                    None => [0.0; N],
                };
                std::array::from_fn(|k| 2.0 * EFFORT_SCALE * (z[k] - centre[k]))
            }
        };
        let j = Self::functional_jacobian(r);
        Ok(std::array::from_fn(|col| (0..N).map(|k| dz[k] * j[k][col]).sum()))
    }

    /// The costly variant's row k: a_i = clamp(μ c_i/d_i, −1, 1) over the row's coordinates
    /// with Σ c_i a_i = z, μ exact on the sorted breakpoints of the piecewise-linear sum.
    fn water_fill(&self, k: usize, z: f64, a: &mut [f64; M]) -> Result<(), ExperimentError> {
        let (s, e) = self.groups[k];
        let row = &self.c[k];
        let reach: f64 = (s..e).map(|i| row[i].abs()).sum();
        let target = z.abs();
        if target > reach {
            return Err(bad(
                "goal",
                z,
                format!("beyond the box's reach {reach} of this result dimension"),
            ));
        }
        // Breakpoints μ_i = d_i / c_i (where coordinate i reaches the box), ascending.
        let mut order: Vec<usize> = (s..e).collect();
        order.sort_by(|&i, &j| {
            (self.d[i] / row[i]).total_cmp(&(self.d[j] / row[j])).then(i.cmp(&j))
        });
        let (mut saturated, mut slope) =
            (0.0, (s..e).map(|i| row[i] * row[i] / self.d[i]).sum::<f64>());
        let mut mu = f64::INFINITY;
        for &i in &order {
            let at = saturated + self.d[i] / row[i] * slope;
            if target <= at {
                mu = (target - saturated) / slope;
                break;
            }
            saturated += row[i];
            slope -= row[i] * row[i] / self.d[i];
        }
        let sign = if z < 0.0 { -1.0 } else { 1.0 };
        for i in s..e {
            let free = if mu.is_finite() { mu * row[i] / self.d[i] } else { 1.0 };
            a[i] = sign * free.min(1.0);
        }
        Ok(())
    }

    /// The optimal performance over `grid`: the mean least effort (every goal hit exactly).
    pub fn opt(&self, grid: &[[f64; N]]) -> Result<f64, ExperimentError> {
        if grid.is_empty() {
            return Err(bad("grid size", 0.0, "must be >= 1"));
        }
        let mut sum = 0.0;
        for g in grid {
            sum += self.optimal_effort(g)?;
        }
        Ok(sum / grid.len() as f64)
    }

    /// The fractions of the region where the teacher seeds land (as Table 2's: 1-d at 40, 75
    /// and 90 % of the range; 2-d at (36, 40), (74, 20) and (81, 80) %).
    pub fn seed_fractions() -> Vec<[f64; N]> {
        let one = [[0.4, 0.0], [0.75, 0.0], [0.9, 0.0]];
        let two = [[0.36, 0.4], [0.74, 0.2], [0.81, 0.8]];
        let src = if N == 1 { one } else { two };
        src.iter().map(|f| std::array::from_fn(|k| f[k])).collect()
    }

    /// Three teacher seeds: for each goal of [`Self::seed_fractions`], the least-effort action
    /// of the first basin plus a detour in the null space of C (so it hits the goal exactly)
    /// that costs as much again plus 5 % of ε, halved until the seed stays in the box.
    pub fn teacher_seeds(&self) -> Result<Vec<[f64; M]>, ExperimentError> {
        let mut out = Vec::new();
        for (j, f) in Self::seed_fractions().iter().enumerate() {
            let goal: [f64; N] = std::array::from_fn(|k| f[k] * REGION_UPPER[k]);
            let z = Self::functional_for(&goal);
            let base = if self.variant == Variant::Costly {
                self.optimal_action_for(&z)?
            } else {
                self.q_inv_ct(&z)
            };
            let pattern: [f64; M] =
                std::array::from_fn(|i| (1.3 * (i + 1) as f64 * (j + 1) as f64 + 0.7).sin());
            // The costly variant's detour moves effort from the cheap coordinate, which the box
            // may hold, to the costly ones of its row (so it points into the box there); the
            // others' is a fixed pattern projected on the null space of C.
            let n = if self.variant == Variant::Costly {
                let mut n = [0.0; M];
                for k in 0..N {
                    let (s, e) = self.groups[k];
                    let sign = if z[k] < 0.0 { -1.0 } else { 1.0 };
                    n[s] = -sign;
                    for i in s + 1..e {
                        n[i] = sign * self.c[k][s] / ((e - s - 1) as f64 * self.c[k][i]);
                    }
                }
                n
            } else {
                self.null_projection(&pattern)?
            };
            let cost = EFFORT_SCALE * dot(&n, &self.q(&n));
            let excess = EFFORT_SCALE * dot(&base, &self.q(&base)) + 0.05 * EFFORT_SCALE;
            let mut t = if cost > 0.0 { (excess / cost).sqrt() } else { 0.0 };
            let mut seed = base;
            for _ in 0..64 {
                seed = std::array::from_fn(|i| base[i] + t * n[i]);
                if seed.iter().all(|x| x.abs() <= 1.0) {
                    break;
                }
                t *= 0.5;
            }
            if !seed.iter().all(|x| x.abs() <= 1.0) {
                return Err(bad("family seeds", j as f64, "no teacher seed inside the box"));
            }
            out.push(seed);
        }
        Ok(out)
    }
}

impl<const N: usize, const M: usize> Plant<N, M> for FamilyPlant<N, M> {
    fn bounds(&self) -> ActionBounds {
        self.bounds.clone()
    }

    fn execute(&mut self, a: &[f64; M]) -> Result<Outcome<N>, PlantFailure> {
        if a.iter().any(|x| !x.is_finite()) {
            return Err(PlantFailure { reason: "a non-finite action".into() });
        }
        let result = self.result(a);
        let effort = self.effort(a);
        if result.iter().any(|x| !x.is_finite()) || !effort.is_finite() {
            return Err(PlantFailure { reason: "the action is far beyond the box".into() });
        }
        Ok(Outcome { result, effort })
    }

    fn predicted_effort(&self, a: &[f64; M]) -> Option<f64> {
        let e = self.effort(a);
        e.is_finite().then_some(e)
    }

    fn effort_gradient(&self, a: &[f64; M]) -> Option<[f64; M]> {
        let (_, g) = self.effort_and_gradient(a);
        g.iter().all(|x| x.is_finite()).then_some(g)
    }
}
