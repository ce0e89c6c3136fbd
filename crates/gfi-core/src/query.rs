//! Operation mode: the answer for a goal (best entry, or interpolation of good entries), and
//! the performance measure (mean penalty over an evaluation grid, with its error and effort
//! parts).

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use crate::error::GfiError;
use crate::goal::Region;
use crate::table::Table;

/// The penalty of an entry for a goal: `effort_weight` · effort + `error_weight` · ‖result −
/// goal‖ (paper: "the accuracy of the throw and the control effort"; the weights, 1 and 1 per
/// result unit, are ours). Both weights carry units, so a plant wired in other units keeps the
/// same learner by adjusting them: with results scaled by r and efforts by e, weights
/// (effort_weight, error_weight · e / r) give the same decisions (tested exactly for powers of
/// two).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Penalty {
    /// Weight of the Euclidean result error.
    pub error_weight: f64,
    /// Weight of the effort (> 0).
    pub effort_weight: f64,
}

impl Default for Penalty {
    fn default() -> Self {
        Self { error_weight: 1.0, effort_weight: 1.0 }
    }
}

impl Penalty {
    /// `effort_weight` · effort + `error_weight` · error.
    #[inline]
    pub fn of(&self, effort: f64, error: f64) -> f64 {
        self.effort_weight * effort + self.error_weight * error
    }

    /// `InvalidConfig` unless `error_weight` is finite and ≥ 0 and `effort_weight` is finite
    /// and positive (what the best-entry search's bounds assume; checked by
    /// [`LearnerConfig::validate`] and [`crate::StateView::performance`]).
    ///
    /// [`LearnerConfig::validate`]: crate::LearnerConfig::validate
    pub fn validate(&self) -> Result<(), GfiError> {
        let w = self.error_weight;
        if !(w.is_finite() && w >= 0.0) {
            return Err(GfiError::InvalidConfig {
                name: "error_weight",
                value: w,
                reason: "must be finite and >= 0",
            });
        }
        let w = self.effort_weight;
        if !(w.is_finite() && w > 0.0) {
            return Err(GfiError::InvalidConfig {
                name: "effort_weight",
                value: w,
                reason: "must be finite and > 0",
            });
        }
        Ok(())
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
    table.least_penalty(goal, penalty.effort_weight, penalty.error_weight, size, out);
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

/// `NonFinite` for a NaN or infinite goal component.
fn check_goal(goal: &[f64]) -> Result<(), GfiError> {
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
    let mut out = Vec::with_capacity(1);
    let entries = table.entries();
    mean_best(grid, N, |g| {
        best_entries(table, g, penalty, 1, &mut out);
        out.first().map(|s| (*s, entries[s.index].effort))
    })
}

/// The loop behind every best-entry performance ([`performance`] on a table,
/// [`crate::StateView::performance`] on a state of any shape): each goal of `grid` is checked
/// (`dim` components, all finite), `best` gives its lowest-penalty entry with that entry's
/// effort (`None`: no successful entry, `EmptyTable`), and the penalties, errors and efforts
/// are summed in grid order and divided by the grid's size.
pub(crate) fn mean_best<G: AsRef<[f64]>>(
    grid: &[G],
    dim: usize,
    mut best: impl FnMut(&G) -> Option<(Scored, f64)>,
) -> Result<Performance, GfiError> {
    if grid.is_empty() {
        return Err(GfiError::InvalidConfig {
            name: "grid size",
            value: 0.0,
            reason: "must be >= 1",
        });
    }
    let (mut p, mut e, mut f) = (0.0, 0.0, 0.0);
    for g in grid {
        let goal = g.as_ref();
        if goal.len() != dim {
            return Err(GfiError::DimensionMismatch {
                what: "goal",
                expected: dim,
                got: goal.len(),
            });
        }
        check_goal(goal)?;
        let (s, effort) = best(g).ok_or(GfiError::EmptyTable)?;
        p += s.penalty;
        e += s.error;
        f += effort;
    }
    let n = grid.len() as f64;
    Ok(Performance { penalty: p / n, error: e / n, effort: f / n })
}

/// The successful entry of least penalty for `goal` among `entries` (effort and result of
/// each, in entry order; `None` results are failures), by a scan: the answer
/// [`best_entries`] gives with `size` 1, to the bit, for goals and results of any length. The
/// penalty is [`Penalty::of`] the effort and the Euclidean distance summed in component order
/// (the index's key, formed in the same operations), and ties go to the lower index (the
/// index's order). A result whose length is not the goal's is skipped. O(entries).
pub(crate) fn least_penalty_scan<'e>(
    entries: impl IntoIterator<Item = (f64, Option<&'e [f64]>)>,
    goal: &[f64],
    penalty: &Penalty,
) -> Option<Scored> {
    let mut best: Option<Scored> = None;
    for (index, (effort, result)) in entries.into_iter().enumerate() {
        let Some(r) = result.filter(|r| r.len() == goal.len()) else { continue };
        let mut d2 = 0.0;
        for (x, q) in r.iter().zip(goal) {
            let d = x - q;
            d2 += d * d;
        }
        let error = d2.sqrt();
        let key = penalty.of(effort, error);
        // Entries come in index order, so only a strictly smaller key replaces the best.
        if best.is_none_or(|b| key.total_cmp(&b.penalty).is_lt()) {
            best = Some(Scored { index, penalty: key, error });
        }
    }
    best
}

/// An evenly spaced grid over `region` with `counts[k]` points along dimension k (ends
/// included; a count of 1 takes the lower end). Ordered with the last dimension fastest. At
/// most [`crate::limits::MAX_GRID_POINTS`] goals: a larger grid, or one whose memory cannot
/// be had, is `TooLarge` (never an allocation abort).
pub fn grid<const N: usize>(
    region: &Region,
    counts: [usize; N],
) -> Result<Vec<[f64; N]>, GfiError> {
    let total = grid_size(region, &counts)?;
    let mut out = Vec::new();
    out.try_reserve_exact(total).map_err(|_| grid_memory(total))?;
    for flat in 0..total {
        let mut g = [0.0; N];
        grid_point(region, &counts, flat, &mut g);
        out.push(g);
    }
    Ok(out)
}

/// [`grid`] for a task dimension known only at run time (`counts.len()`, which the region
/// must have): the same goals in the same order, each a `Vec`.
pub fn grid_of(region: &Region, counts: &[usize]) -> Result<Vec<Vec<f64>>, GfiError> {
    let total = grid_size(region, counts)?;
    let mut out = Vec::new();
    out.try_reserve_exact(total).map_err(|_| grid_memory(total))?;
    for flat in 0..total {
        let mut g = Vec::new();
        g.try_reserve_exact(counts.len()).map_err(|_| grid_memory(total))?;
        g.resize(counts.len(), 0.0);
        grid_point(region, counts, flat, &mut g);
        out.push(g);
    }
    Ok(out)
}

/// `TooLarge` for a grid of `total` goals whose memory cannot be had.
fn grid_memory(total: usize) -> GfiError {
    GfiError::TooLarge {
        what: "memory for the grid",
        requested: total as u128,
        limit: crate::limits::MAX_GRID_POINTS as u128,
    }
}

/// The number of goals of a grid with `counts` over `region`, checked: the region valid in
/// `counts.len()` dimensions, every count ≥ 1, the product within
/// [`crate::limits::MAX_GRID_POINTS`].
fn grid_size(region: &Region, counts: &[usize]) -> Result<usize, GfiError> {
    region.validate(counts.len())?;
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
    Ok(total)
}

/// Goal number `flat` of the grid (last dimension fastest) into `g`, for counts and a region
/// checked by [`grid_size`] and `g` of their length.
fn grid_point(region: &Region, counts: &[usize], flat: usize, g: &mut [f64]) {
    let mut rem = flat;
    for (k, (x, &c)) in g.iter_mut().zip(counts).enumerate().rev() {
        let i = rem % c;
        rem /= c;
        let (lo, hi) = (region.lower[k], region.upper[k]);
        *x = if c == 1 { lo } else { lo + (hi - lo) * i as f64 / (c - 1) as f64 };
    }
}

/// An operation-mode answer by bracketing: the convex combination of the best entry for the
/// goal with entries on the other side of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bracket<const M: usize> {
    /// The action to execute.
    pub action: [f64; M],
    /// Whether a bracket was found (`false`: the best entry's action alone).
    pub bracketed: bool,
    /// The bracket's spread Σ λ_i ‖u_i − ū‖² (see [`BracketRule::LeastSpread`]), whichever rule
    /// chose it; 0 without a bracket.
    pub spread: f64,
}

/// How the bracketing lookup picks, among the brackets of the goal that contain the best entry,
/// the one it blends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum BracketRule {
    /// The partner (1-d), or pair of partners (2-d), of least penalty (sum).
    #[default]
    LeastPenalty,
    /// The bracket whose actions spread least about their blend, Σ λ_i ‖u_i − ū‖² with u the
    /// actions in units of the bounds' half-widths and ū = Σ λ_i u_i. On a plant with bounded
    /// curvature the blend's result misses the linear prediction by at most a constant times
    /// this spread (for a quadratic result map exactly half its Hessian applied to it), so the
    /// rule blends like motions and avoids two unlike motions that land close together (ours).
    LeastSpread,
}

/// Operation-mode lookup by bracketing (ours), with the least-penalty rule: see
/// [`bracketed_action_by`].
pub fn bracketed_action<const N: usize, const M: usize>(
    table: &Table<N, M>,
    goal: &[f64; N],
    penalty: &Penalty,
    pool: usize,
    bounds: &crate::plant::ActionBounds,
) -> Result<Bracket<M>, GfiError> {
    bracketed_action_by(table, goal, penalty, pool, bounds, BracketRule::LeastPenalty)
}

/// Σ λ_i ‖u_i − ū‖² over `members`, u the scaled actions ([`BracketRule::LeastSpread`]).
fn spread<const N: usize, const M: usize>(
    table: &Table<N, M>,
    members: &[usize],
    lambda: &[f64],
) -> f64 {
    // A bracket has at most 3 members (2-d); each is scaled once.
    let entries = table.entries();
    let mut scaled = [[0.0; M]; 3];
    let mut mean = [0.0; M];
    for ((l, &i), u) in lambda.iter().zip(members).zip(&mut scaled) {
        *u = table.scaled(&entries[i].action);
        for c in 0..M {
            mean[c] += l * u[c];
        }
    }
    let mut s = 0.0;
    for (l, u) in lambda.iter().zip(&scaled) {
        let mut d2 = 0.0;
        for c in 0..M {
            let d = u[c] - mean[c];
            d2 += d * d;
        }
        s += l * d2;
    }
    s
}

/// Operation-mode lookup by bracketing (ours). In 1-d: the best entry for the goal combined
/// convexly with an entry whose result lies on the other side of the goal (weights from the two
/// results, so that the combination's linear prediction is the goal). In 2-d: the best entry and
/// a pair of others whose results form a triangle containing the goal (barycentric weights).
/// The partners come from the `pool` lowest-penalty entries, chosen by `rule`. Without a
/// bracket among the pool (the goal outside the table's reach, say), or for N > 2, the best
/// entry's action. Unlike [`interpolated_action`] it never extrapolates.
pub fn bracketed_action_by<const N: usize, const M: usize>(
    table: &Table<N, M>,
    goal: &[f64; N],
    penalty: &Penalty,
    pool: usize,
    bounds: &crate::plant::ActionBounds,
    rule: BracketRule,
) -> Result<Bracket<M>, GfiError> {
    bracket_into(table, goal, penalty, pool, bounds, rule, &mut Vec::new())
}

/// [`bracketed_action_by`] with the pool's buffer supplied (nothing allocated once it has grown).
pub(crate) fn bracket_into<const N: usize, const M: usize>(
    table: &Table<N, M>,
    goal: &[f64; N],
    penalty: &Penalty,
    pool: usize,
    bounds: &crate::plant::ActionBounds,
    rule: BracketRule,
    best: &mut Vec<Scored>,
) -> Result<Bracket<M>, GfiError> {
    check_goal(goal)?;
    bounds.check_dim(M, "action bounds")?;
    crate::limits::at_most("bracketing pool", pool, crate::limits::MAX_COMBINATION_POOL)?;
    best_entries(table, goal, penalty, pool.max(1), best);
    let best = &best[..];
    let entries = table.entries();
    let first = best.first().ok_or(GfiError::EmptyTable)?;
    let e1 = &entries[first.index];
    let alone = Bracket { action: e1.action, bracketed: false, spread: 0.0 };
    let Some(r1) = e1.result else { return Ok(alone) };
    let combine = |members: &[usize], lambda: &[f64]| {
        let mut a = [0.0; M];
        for (l, &i) in lambda.iter().zip(members) {
            for c in 0..M {
                a[c] += l * entries[i].action[c];
            }
        }
        bounds.clip_checked(&mut a);
        Bracket { action: a, bracketed: true, spread: spread(table, members, lambda) }
    };
    match N {
        1 => {
            let d1 = r1[0] - goal[0];
            if d1 == 0.0 {
                return Ok(alone);
            }
            let mut found: Option<(f64, usize, f64)> = None;
            for s in &best[1..] {
                let Some(r) = entries[s.index].result else { continue };
                let d = r[0] - goal[0];
                if d != 0.0 && (d < 0.0) != (d1 < 0.0) {
                    let l = d1 / (d1 - d);
                    match rule {
                        BracketRule::LeastPenalty => {
                            found = Some((0.0, s.index, l));
                            break;
                        }
                        BracketRule::LeastSpread => {
                            let key = spread(table, &[first.index, s.index], &[1.0 - l, l]);
                            if found.is_none_or(|f| key < f.0) {
                                found = Some((key, s.index, l));
                            }
                        }
                    }
                }
            }
            Ok(match found {
                Some((_, j, l)) => combine(&[first.index, j], &[1.0 - l, l]),
                None => alone,
            })
        }
        2 => {
            let mut found: Option<(f64, [usize; 3], [f64; 3])> = None;
            let mut lambda = [0.0; 3];
            for (j, sj) in best.iter().enumerate().skip(1) {
                let Some(rj) = entries[sj.index].result else { continue };
                for sk in &best[j + 1..] {
                    let Some(rk) = entries[sk.index].result else { continue };
                    let sum = sj.penalty + sk.penalty;
                    if rule == BracketRule::LeastPenalty
                        && found.as_ref().is_some_and(|f| f.0 <= sum)
                    {
                        continue;
                    }
                    let results = [r1, rj, rk];
                    if affine_weights(&results, goal, 0.0, 1.0, &mut lambda).is_some()
                        && lambda.iter().all(|&l| l >= 0.0)
                    {
                        let members = [first.index, sj.index, sk.index];
                        let key = match rule {
                            BracketRule::LeastPenalty => sum,
                            BracketRule::LeastSpread => spread(table, &members, &lambda),
                        };
                        if found.as_ref().is_none_or(|f| key < f.0) {
                            found = Some((key, members, [lambda[0], lambda[1], lambda[2]]));
                        }
                    }
                }
            }
            Ok(match found {
                Some((_, members, l)) => combine(&members, &l),
                None => alone,
            })
        }
        _ => Ok(alone),
    }
}

/// Performance when the operation-mode answers are executed on the plant: each goal's
/// bracketed action ([`bracketed_action`]) is run and scored by its actual effort and landing
/// error. A failed execution scores as the best entry (it is counted in `failures`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ExecutedPerformance {
    /// The performance (mean penalty, error and effort over the grid).
    pub performance: Performance,
    /// Goals answered by a bracket (the rest by the best entry alone).
    pub bracketed: usize,
    /// Executions that failed.
    pub failures: usize,
}

/// [`ExecutedPerformance`] of `table` over `grid` with bracketing lookup from `pool` entries
/// ([`BracketRule::LeastPenalty`]).
pub fn bracketed_performance<const N: usize, const M: usize, P: crate::plant::Plant<N, M>>(
    table: &Table<N, M>,
    grid: &[[f64; N]],
    penalty: &Penalty,
    pool: usize,
    plant: &mut P,
) -> Result<ExecutedPerformance, GfiError> {
    bracketed_performance_by(table, grid, penalty, pool, BracketRule::LeastPenalty, plant)
}

/// [`ExecutedPerformance`] of `table` over `grid` with bracketing lookup from `pool` entries
/// by `rule`.
pub fn bracketed_performance_by<const N: usize, const M: usize, P: crate::plant::Plant<N, M>>(
    table: &Table<N, M>,
    grid: &[[f64; N]],
    penalty: &Penalty,
    pool: usize,
    rule: BracketRule,
    plant: &mut P,
) -> Result<ExecutedPerformance, GfiError> {
    if grid.is_empty() {
        return Err(GfiError::InvalidConfig {
            name: "grid size",
            value: 0.0,
            reason: "must be >= 1",
        });
    }
    let bounds = plant.bounds();
    let (mut p, mut e, mut f) = (0.0, 0.0, 0.0);
    let (mut bracketed, mut failures) = (0, 0);
    let mut one = Vec::with_capacity(1);
    let mut best = Vec::new();
    for g in grid {
        let b = bracket_into(table, g, penalty, pool, &bounds, rule, &mut best)?;
        let outcome = if b.bracketed { plant.execute(&b.action).ok() } else { None };
        let scored =
            outcome.filter(|o| o.effort.is_finite() && o.result.iter().all(|v| v.is_finite()));
        match scored {
            Some(o) => {
                bracketed += 1;
                let err = crate::table::dist(&o.result, g);
                p += penalty.of(o.effort, err);
                e += err;
                f += o.effort;
            }
            None => {
                failures += usize::from(b.bracketed);
                best_entries(table, g, penalty, 1, &mut one);
                let s = one.first().ok_or(GfiError::EmptyTable)?;
                p += s.penalty;
                e += s.error;
                f += table.entries()[s.index].effort;
            }
        }
    }
    let n = grid.len() as f64;
    Ok(ExecutedPerformance {
        performance: Performance { penalty: p / n, error: e / n, effort: f / n },
        bracketed,
        failures,
    })
}
