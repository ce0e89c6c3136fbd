//! Operation mode: the answer for a goal (best entry, or interpolation of good entries), and
//! the performance measure (mean penalty over an evaluation grid, with its error and effort
//! parts).

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use crate::error::GfiError;
use crate::goal::Region;
use crate::table::Table;

/// The penalty of an entry for a goal: effort + `error_weight` · ‖result − goal‖ (paper: "the
/// accuracy of the throw and the control effort"; the weight, 1 per result unit, is ours).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Penalty {
    /// Weight of the Euclidean result error.
    pub error_weight: f64,
}

impl Default for Penalty {
    fn default() -> Self {
        Self { error_weight: 1.0 }
    }
}

impl Penalty {
    /// effort + w · error.
    #[inline]
    pub fn of(&self, effort: f64, error: f64) -> f64 {
        effort + self.error_weight * error
    }
}

/// One scored entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scored {
    /// Entry index.
    pub index: usize,
    /// Its penalty for the goal.
    pub penalty: f64,
    /// Its result error for the goal.
    pub error: f64,
}

impl crate::index::Ranked for Scored {
    fn new(key: f64, id: u32, dist: f64) -> Self {
        Scored { index: id as usize, penalty: key, error: dist }
    }
    fn key(&self) -> f64 {
        self.penalty
    }
    fn id(&self) -> u32 {
        self.index as u32
    }
}

/// The `size` entries with the lowest penalty for `goal`, best first (equal penalties: lower
/// index first), into `out` (cleared first). A branch-and-bound search over the result index
/// whose nodes know their least effort, so the cost depends on how many entries come close to
/// the answer, not on the table size.
pub fn best_entries<const N: usize, const M: usize>(
    table: &Table<N, M>,
    goal: &[f64; N],
    penalty: &Penalty,
    size: usize,
    out: &mut Vec<Scored>,
) {
    table.least_penalty(goal, penalty.error_weight, size, out);
}

/// The entry with the lowest penalty for `goal` ("the table entry whose penalty function is
/// lowest for the desired goal", the paper's step 4).
pub fn best_entry<const N: usize, const M: usize>(
    table: &Table<N, M>,
    goal: &[f64; N],
    penalty: &Penalty,
) -> Result<Scored, GfiError> {
    check_goal(goal)?;
    let mut out = Vec::with_capacity(1);
    best_entries(table, goal, penalty, 1, &mut out);
    out.first().copied().ok_or(GfiError::EmptyTable)
}

fn check_goal<const N: usize>(goal: &[f64; N]) -> Result<(), GfiError> {
    match goal.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(GfiError::NonFinite { what: "goal", index, value: goal[index] }),
        None => Ok(()),
    }
}

/// Affine weights λ (Σλ = 1) with Σλ_i r_i = goal for N + 1 results, or `None` when the set is
/// degenerate (|det| of the N×N difference matrix below `degenerate_tol`^N) or when some
/// |λ_i| exceeds `max_lambda`.
pub fn affine_weights<const N: usize>(
    results: &[[f64; N]],
    goal: &[f64; N],
    degenerate_tol: f64,
    max_lambda: f64,
    lambda: &mut [f64],
) -> Option<()> {
    if results.len() != N + 1 || lambda.len() != N + 1 {
        return None;
    }
    let r0 = results[0];
    let a = SMatrix::<f64, N, N>::from_fn(|row, col| results[col + 1][row] - r0[row]);
    let b = SVector::<f64, N>::from_fn(|row, _| goal[row] - r0[row]);
    let (mu, det) = gfi_ode::newton::solve_linear(&a, &b).ok()?;
    if det.abs() < degenerate_tol.powi(N as i32) {
        return None;
    }
    let mut sum = 0.0;
    for i in 0..N {
        lambda[i + 1] = mu[i];
        sum += mu[i];
    }
    lambda[0] = 1.0 - sum;
    if lambda.iter().any(|l| !l.is_finite() || l.abs() > max_lambda) {
        return None;
    }
    Some(())
}

/// Table lookup with interpolation: the affine combination of N + 1 low-penalty entries whose
/// predicted result is the goal, clipped to `lower`/`upper`. Tries sets from the `pool` best
/// entries in order ((0, 1, …, N), then replacing the last member with the next entries) and
/// returns the first non-degenerate one, or `None`.
pub fn interpolated_action<const N: usize, const M: usize>(
    table: &Table<N, M>,
    goal: &[f64; N],
    penalty: &Penalty,
    pool: usize,
    bounds: &crate::plant::ActionBounds,
) -> Result<Option<[f64; M]>, GfiError> {
    check_goal(goal)?;
    bounds.check_dim(M, "action bounds")?;
    if table.successes() == 0 {
        return Err(GfiError::EmptyTable);
    }
    crate::limits::at_most("interpolation pool", pool, crate::limits::MAX_COMBINATION_POOL)?;
    let mut best = Vec::new();
    best_entries(table, goal, penalty, pool.max(N + 1), &mut best);
    if best.len() < N + 1 {
        return Ok(None);
    }
    let entries = table.entries();
    let mut lambda = vec![0.0; N + 1];
    for last in N..best.len() {
        let members: Vec<usize> = (0..N).map(|i| best[i].index).chain([best[last].index]).collect();
        let results: Vec<[f64; N]> = members.iter().filter_map(|&i| entries[i].result).collect();
        if affine_weights(&results, goal, 1e-9, 10.0, &mut lambda).is_some() {
            let mut a = [0.0; M];
            for (l, &i) in lambda.iter().zip(&members) {
                for c in 0..M {
                    a[c] += l * entries[i].action[c];
                }
            }
            bounds.clip_checked(&mut a);
            return Ok(Some(a));
        }
    }
    Ok(None)
}

/// The paper's performance measure: mean penalty of the best entry over a grid of goals, with
/// its two parts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Performance {
    /// Mean penalty (the paper's "performance").
    pub penalty: f64,
    /// Mean error part (result units).
    pub error: f64,
    /// Mean effort part.
    pub effort: f64,
}

/// Performance of `table` over `grid` (table lookup without interpolation).
pub fn performance<const N: usize, const M: usize>(
    table: &Table<N, M>,
    grid: &[[f64; N]],
    penalty: &Penalty,
) -> Result<Performance, GfiError> {
    if grid.is_empty() {
        return Err(GfiError::InvalidConfig {
            name: "grid size",
            value: 0.0,
            reason: "must be >= 1",
        });
    }
    let mut out = Vec::with_capacity(1);
    let (mut p, mut e, mut f) = (0.0, 0.0, 0.0);
    let entries = table.entries();
    for g in grid {
        check_goal(g)?;
        best_entries(table, g, penalty, 1, &mut out);
        let s = out.first().ok_or(GfiError::EmptyTable)?;
        p += s.penalty;
        e += s.error;
        f += entries[s.index].effort;
    }
    let n = grid.len() as f64;
    Ok(Performance { penalty: p / n, error: e / n, effort: f / n })
}

/// An evenly spaced grid over `region` with `counts[k]` points along dimension k (ends
/// included; a count of 1 takes the lower end). Ordered with the last dimension fastest. At
/// most [`crate::limits::MAX_GRID_POINTS`] goals: a larger grid, or one whose memory cannot
/// be had, is `TooLarge` (never an allocation abort).
pub fn grid<const N: usize>(
    region: &Region,
    counts: [usize; N],
) -> Result<Vec<[f64; N]>, GfiError> {
    region.validate(N)?;
    if let Some(k) = counts.iter().position(|&c| c == 0) {
        return Err(GfiError::InvalidConfig {
            name: "grid count",
            value: k as f64,
            reason: "must be >= 1",
        });
    }
    let total = counts.iter().try_fold(1usize, |acc, &c| acc.checked_mul(c));
    let limit = crate::limits::MAX_GRID_POINTS;
    let Some(total) = total.filter(|&t| t <= limit) else {
        let requested = counts.iter().fold(1u128, |acc, &c| acc.saturating_mul(c as u128));
        return Err(GfiError::TooLarge { what: "grid size", requested, limit: limit as u128 });
    };
    let mut out = Vec::new();
    out.try_reserve_exact(total).map_err(|_| GfiError::TooLarge {
        what: "memory for the grid",
        requested: total as u128,
        limit: limit as u128,
    })?;
    for flat in 0..total {
        let mut rem = flat;
        let mut g = [0.0; N];
        for k in (0..N).rev() {
            let i = rem % counts[k];
            rem /= counts[k];
            let (lo, hi) = (region.lower[k], region.upper[k]);
            g[k] = if counts[k] == 1 {
                lo
            } else {
                lo + (hi - lo) * i as f64 / (counts[k] - 1) as f64
            };
        }
        out.push(g);
    }
    Ok(out)
}
