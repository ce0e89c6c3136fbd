//! The table of entries (p_act, p_res, p_eff, p_good) with its spatial indices: result space
//! (goodness, best entry for a goal) and scaled action space (the nearest stored action, for the
//! probability-of-success screen). Goodness is maintained incrementally.

use serde::{Deserialize, Serialize};

use crate::index::{KdForest, SearchScratch};

/// How the nearest stored action is searched (for the probability-of-success screen and the
/// sensitivity estimates).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ActionSearch {
    /// The exact nearest entry (the lower index among equally near ones). In 12–18 dimensions
    /// its cost grows with the table faster than logarithmically.
    Exact,
    /// A best-first search over all of the index's trees at once that stops after `leaves`
    /// leaves of 32 entries: its cost no longer grows with the table (beyond the O(log² n)
    /// descent). The entry found is never farther than the candidate's parent entry, and it is
    /// the exact answer whenever the search ends before the budget — always on tables of fewer
    /// than 64 · (⌊leaves/2⌋ + 1) entries (1088 at the default, so every Table 2 run is exact).
    Budgeted {
        /// Leaves to visit (≥ 1; default 32).
        leaves: usize,
    },
}

impl Default for ActionSearch {
    fn default() -> Self {
        ActionSearch::Budgeted { leaves: 32 }
    }
}

impl ActionSearch {
    fn leaves(self) -> Option<usize> {
        match self {
            ActionSearch::Exact => None,
            ActionSearch::Budgeted { leaves } => Some(leaves),
        }
    }
}

/// How an entry's action was produced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Origin {
    /// A seed given by a teacher or model.
    Seed,
    /// A random modification of the best entry for the goal.
    LocalModification,
    /// An interpolation or extrapolation of n + 1 good entries.
    Combination,
    /// A uniform draw over the action bounds (Moore's candidates).
    Uniform,
    /// A random fill-in draw (RFI).
    Random,
    /// A step of the local-linear model around the best entry (ours; see
    /// [`crate::local_linear`]).
    LocalLinear,
}

/// One executed trial.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry<const N: usize, const M: usize> {
    /// The action, p_act.
    pub action: [f64; M],
    /// The task result, p_res; `None` when the plant failed.
    pub result: Option<[f64; N]>,
    /// The control effort, p_eff (+∞ for a failure).
    pub effort: f64,
    /// Goodness, p_good ∈ [0, 1]: the fraction of the K nearest entries in result space whose
    /// effort is worse (strictly larger). 0 for a failure.
    pub goodness: f64,
    /// Whether the result lies inside the desired region.
    pub in_range: bool,
    /// How the action was produced.
    pub origin: Origin,
}

/// The table and its derived indices.
#[derive(Debug, Clone)]
pub struct Table<const N: usize, const M: usize> {
    entries: Vec<Entry<N, M>>,
    k: usize,
    action_scale: [f64; M],
    /// Results, with a = effort and b = distance to the K-th neighbour: a new result changes
    /// the goodness of exactly the entries within their own b of it.
    result_index: KdForest<N>,
    /// Scaled actions.
    action_index: KdForest<M>,
    goodness: bool,
    index_actions: bool,
    /// Distance from each entry to its K-th nearest other entry in result space (∞ when fewer
    /// than K others exist, or for failures).
    kdist: Vec<f64>,
    successes: usize,
    min_effort: f64,
    /// Largest value of each result component among in-range entries (−∞ if none).
    reach: [f64; N],
    /// Largest value of each result component among all successful entries (−∞ if none).
    extent: [f64; N],
    /// Scratch lists, reused so that updates do not allocate once warm.
    scratch_affected: Vec<u32>,
    scratch_neighbours: Vec<(f64, u32)>,
}

impl<const N: usize, const M: usize> Table<N, M> {
    /// An empty table with goodness over `k` neighbours; actions are compared after dividing
    /// component i by `action_scale[i]`. `goodness` and `action_index` switch off the upkeep a
    /// learner does not use (random fill-in needs neither; Moore's learner needs no goodness).
    pub(crate) fn new(
        k: usize,
        action_scale: [f64; M],
        goodness: bool,
        action_index: bool,
    ) -> Self {
        Self {
            entries: Vec::new(),
            k,
            action_scale,
            result_index: KdForest::default(),
            action_index: KdForest::default(),
            goodness,
            index_actions: action_index,
            kdist: Vec::new(),
            successes: 0,
            min_effort: f64::INFINITY,
            reach: [f64::NEG_INFINITY; N],
            extent: [f64::NEG_INFINITY; N],
            scratch_affected: Vec::new(),
            scratch_neighbours: Vec::new(),
        }
    }

    /// All entries in execution order.
    pub fn entries(&self) -> &[Entry<N, M>] {
        &self.entries
    }

    /// Number of entries (failures included).
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the table has no entry.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Number of entries with a result.
    pub fn successes(&self) -> usize {
        self.successes
    }

    /// The smallest effort of any successful entry (+∞ if none).
    pub fn min_effort(&self) -> f64 {
        self.min_effort
    }

    /// The largest value of result component `axis` among in-range entries (−∞ if none).
    pub fn reach(&self, axis: usize) -> f64 {
        self.reach[axis]
    }

    /// The largest value of result component `axis` among all successful entries, in the
    /// desired region or not (−∞ if none): how far the plant has been seen to go.
    pub fn extent(&self, axis: usize) -> f64 {
        self.extent[axis]
    }

    /// The goodness neighbourhood size K.
    pub fn k(&self) -> usize {
        self.k
    }

    /// The per-component action scale (the bounds' half-widths).
    pub(crate) fn action_scale(&self) -> [f64; M] {
        self.action_scale
    }

    /// The `k` successful entries nearest to `a` in scaled action space other than entry
    /// `skip`, as (scaled distance, entry), ordered by (distance, entry), into `out`, searched
    /// as `search` says (the budgeted search returns k near entries, exact on small tables).
    /// Empty when actions are not indexed (random fill-in).
    pub(crate) fn nearest_actions(
        &self,
        a: &[f64; M],
        k: usize,
        skip: u32,
        search: ActionSearch,
        scratch: &mut SearchScratch,
        out: &mut Vec<(f64, u32)>,
    ) {
        if !self.index_actions {
            out.clear();
            return;
        }
        let q = self.scaled(a);
        match search.leaves() {
            None => self.action_index.k_nearest(&q, k, skip, out),
            Some(b) => self.action_index.k_nearest_budgeted(&q, k, skip, b, scratch, out),
        }
    }

    pub(crate) fn scaled(&self, a: &[f64; M]) -> [f64; M] {
        std::array::from_fn(|i| a[i] / self.action_scale[i])
    }

    /// The nearest successful entry to `a` in scaled action space and the scaled distance; the
    /// lower index among equally near entries.
    pub(crate) fn nearest_action(
        &self,
        a: &[f64; M],
        search: ActionSearch,
        scratch: &mut SearchScratch,
    ) -> Option<(usize, f64)> {
        self.action_index
            .nearest(&self.scaled(a), (u32::MAX, f64::INFINITY), search.leaves(), scratch)
            .map(|(j, d)| (j as usize, d))
    }

    /// [`Table::nearest_action`] when a stored entry `hint` near `a` is known (the entry a
    /// candidate was made from): the search starts from it, which prunes from the first node.
    /// Falls back to the plain search when `hint` has no result.
    pub(crate) fn nearest_action_near(
        &self,
        a: &[f64; M],
        hint: usize,
        search: ActionSearch,
        scratch: &mut SearchScratch,
    ) -> Option<(usize, f64)> {
        let q = self.scaled(a);
        let Some(h) = self.entries.get(hint).filter(|e| e.result.is_some()) else {
            return self.nearest_action(a, search, scratch);
        };
        let r = dist(&self.scaled(&h.action), &q);
        self.action_index
            .nearest(&q, (hint as u32, r), search.leaves(), scratch)
            .map(|(j, d)| (j as usize, d))
    }

    /// Reserves room for `additional` more entries.
    pub(crate) fn try_reserve(
        &mut self,
        additional: usize,
    ) -> Result<(), std::collections::TryReserveError> {
        self.entries.try_reserve(additional)?;
        self.kdist.try_reserve(additional)?;
        self.result_index.try_reserve(additional)?;
        if self.index_actions {
            self.action_index.try_reserve(additional)?;
        }
        Ok(())
    }

    /// Adds an entry, updates the indices and the goodness of every entry whose K-neighbourhood
    /// changed. Returns the index of the new entry.
    pub(crate) fn push(&mut self, entry: Entry<N, M>) -> usize {
        let idx = self.entries.len();
        let result = entry.result;
        let effort = entry.effort;
        let scaled = self.scaled(&entry.action);
        self.entries.push(entry);
        self.kdist.push(f64::INFINITY);
        let Some(r) = result else {
            self.entries[idx].goodness = 0.0;
            return idx;
        };
        self.successes += 1;
        self.min_effort = self.min_effort.min(effort);
        for k in 0..N {
            self.extent[k] = self.extent[k].max(r[k]);
        }
        if self.entries[idx].in_range {
            for k in 0..N {
                self.reach[k] = self.reach[k].max(r[k]);
            }
        }
        if self.index_actions {
            self.action_index.insert(idx as u32, scaled, 0.0, 0.0);
        }
        if !self.goodness {
            self.result_index.insert(idx as u32, r, effort, 0.0);
            return idx;
        }
        // The entries whose K-neighbourhood the new result enters are those with
        // d(e, new) ≤ kdist(e). Ties are broken by index, and the new entry has the largest, so
        // d = kdist changes nothing, but refreshing is harmless.
        let mut affected = std::mem::take(&mut self.scratch_affected);
        self.result_index.within_own_b(&r, &mut affected);
        self.result_index.insert(idx as u32, r, effort, f64::INFINITY);
        if self.successes <= self.k.saturating_add(1) {
            // Every entry's neighbourhood includes everything: recompute all.
            affected.clear();
            affected.extend(
                (0..self.entries.len())
                    .filter(|&i| self.entries[i].result.is_some())
                    .map(|i| i as u32),
            );
        }
        for &j in &affected {
            if j as usize != idx {
                self.refresh(j as usize);
            }
        }
        self.scratch_affected = affected;
        self.refresh(idx);
        idx
    }

    /// Recomputes goodness and kdist of entry `i` from its K nearest neighbours, ordered by
    /// (distance, index) so that ties are broken the same way however the table was built.
    fn refresh(&mut self, i: usize) {
        let Some(r) = self.entries[i].result else { return };
        let k = self.k;
        let mut nbrs = std::mem::take(&mut self.scratch_neighbours);
        self.result_index.k_nearest(&r, k, i as u32, &mut nbrs);
        let effort = self.entries[i].effort;
        let worse = nbrs.iter().filter(|(_, j)| self.entries[*j as usize].effort > effort).count();
        let goodness = if nbrs.is_empty() { 0.0 } else { worse as f64 / nbrs.len() as f64 };
        let new_kdist = if nbrs.len() >= k { nbrs[k - 1].0 } else { f64::INFINITY };
        self.scratch_neighbours = nbrs;
        self.entries[i].goodness = goodness;
        if self.kdist[i].to_bits() != new_kdist.to_bits() {
            self.result_index.set_b(i as u32, new_kdist);
        }
        self.kdist[i] = new_kdist;
    }

    /// Goodness of every entry recomputed from scratch (for tests of the incremental update).
    pub fn goodness_from_scratch(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.entries.len()];
        for (i, e) in self.entries.iter().enumerate() {
            let Some(r) = e.result else { continue };
            let mut all: Vec<(f64, usize)> = self
                .entries
                .iter()
                .enumerate()
                .filter(|(j, f)| *j != i && f.result.is_some())
                .map(|(j, f)| (dist(&r, &f.result.unwrap_or(r)), j))
                .collect();
            all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let take = all.len().min(self.k);
            let worse =
                all[..take].iter().filter(|(_, j)| self.entries[*j].effort > e.effort).count();
            out[i] = if take == 0 { 0.0 } else { worse as f64 / take as f64 };
        }
        out
    }

    /// The successful entry nearest to `goal` in result space and its distance (the lower
    /// index among equally near entries).
    pub(crate) fn nearest_result(&self, goal: &[f64; N]) -> Option<(usize, f64)> {
        self.result_index
            .nearest(goal, (u32::MAX, f64::INFINITY), None, &mut SearchScratch::default())
            .map(|(j, d)| (j as usize, d))
    }

    /// The `size` successful entries with the least `effort_weight` · effort + `weight` ·
    /// ‖result − goal‖, as (that penalty, index, distance), ordered by (penalty, index), into
    /// `out`.
    pub(crate) fn least_penalty<R: crate::index::Ranked>(
        &self,
        goal: &[f64; N],
        effort_weight: f64,
        weight: f64,
        size: usize,
        out: &mut Vec<R>,
    ) {
        self.result_index.least_a_plus_distance(goal, effort_weight, weight, size, out);
    }
}

/// Euclidean distance.
#[inline]
pub(crate) fn dist<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
    crate::index::dist2(a, b).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{stream, uniform};

    /// The ball-limited nearest-action search returns the brute-force nearest entry.
    #[test]
    fn nearest_action_near_equals_brute_force() {
        let mut rng = stream(3, "table-test", 0);
        let mut t = Table::<1, 6>::new(5, [2.0; 6], true, true);
        for i in 0..400 {
            let mut action: [f64; 6] = std::array::from_fn(|_| uniform(&mut rng, -4.0, 4.0));
            if i % 7 == 0 {
                action[0] = 4.0; // repeated coordinates, as clipping produces
            }
            let result = if i % 11 == 0 { None } else { Some([action.iter().sum::<f64>()]) };
            t.push(Entry {
                action,
                result,
                effort: 1.0,
                goodness: 0.0,
                in_range: true,
                origin: Origin::Random,
            });
        }
        for _ in 0..300 {
            let a: [f64; 6] = std::array::from_fn(|_| uniform(&mut rng, -4.0, 4.0));
            let hint = (uniform(&mut rng, 0.0, 400.0) as usize).min(399);
            let q = t.scaled(&a);
            let brute = t
                .entries()
                .iter()
                .enumerate()
                .filter(|(_, e)| e.result.is_some())
                .map(|(j, e)| (dist(&t.scaled(&e.action), &q), j))
                .min_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)))
                .map(|(d, j)| (j, d));
            let (j, d) = t
                .nearest_action_near(&a, hint, ActionSearch::Exact, &mut SearchScratch::default())
                .unwrap();
            let (bj, bd) = brute.unwrap();
            assert_eq!(d.to_bits(), bd.to_bits());
            assert_eq!(j, bj);
            assert_eq!(
                t.nearest_action(&a, ActionSearch::Exact, &mut SearchScratch::default()),
                Some((bj, bd))
            );
        }
    }
}

#[cfg(test)]
mod budget_tests {
    use super::*;
    use crate::rng::{standard_normal, stream, uniform};

    /// A table of scaled actions uniform in [0, 0.5]^12 (the bench's random fill, where the
    /// nearest-neighbour distance at 20 000 entries is about the local-modification step).
    fn random_fill(n: usize) -> Table<1, 12> {
        let mut rng = stream(8, "budget-test", 0);
        let mut t = Table::<1, 12>::new(5, [1.0; 12], false, true);
        for _ in 0..n {
            let action: [f64; 12] = std::array::from_fn(|_| uniform(&mut rng, 0.0, 0.5));
            t.push(Entry {
                action,
                result: Some([action.iter().sum::<f64>()]),
                effort: 1.0,
                goodness: 0.0,
                in_range: true,
                origin: Origin::Random,
            });
        }
        t
    }

    /// Queries like the screen's: a random entry moved by the local-modification spread, with
    /// that entry as the hint.
    fn queries(t: &Table<1, 12>, count: usize) -> Vec<([f64; 12], usize)> {
        let mut rng = stream(8, "budget-test", 1);
        (0..count)
            .map(|_| {
                let hint = (uniform(&mut rng, 0.0, t.len() as f64) as usize).min(t.len() - 1);
                let base = t.entries()[hint].action;
                (std::array::from_fn(|i| base[i] + 0.05 * standard_normal(&mut rng)), hint)
            })
            .collect()
    }

    /// Below 64 · (⌊leaves/2⌋ + 1) entries the budget covers every leaf: the budgeted search
    /// is the exact one.
    #[test]
    fn budgeted_search_is_exact_on_small_tables() {
        let t = random_fill(1087);
        let search = ActionSearch::default();
        let mut sc = SearchScratch::default();
        for (q, hint) in queries(&t, 300) {
            assert_eq!(
                t.nearest_action_near(&q, hint, search, &mut sc),
                t.nearest_action_near(&q, hint, ActionSearch::Exact, &mut sc)
            );
            assert_eq!(
                t.nearest_action(&q, search, &mut sc),
                t.nearest_action(&q, ActionSearch::Exact, &mut sc)
            );
        }
    }

    /// On a larger table the budgeted answer is never nearer than the exact one nor farther
    /// than the hint, and it is the exact one for most queries: measured 2026-12-15 at 20 000
    /// entries and the default 32 leaves, 99.75 % of local-modification queries and 93.5 % of
    /// queries from a far hint (mean distance ratio 1.0046); 16 leaves: 98.75 % and 78.5 %, 64
    /// leaves: 100 % and 98.5 %. (Descending on children's boxes instead of split planes:
    /// 99.75 % and 93.25 %, ratio 1.0052; a first version, depth-first with 32 leaves in each
    /// tree, had 99.5 % and 77 % at a higher cost.)
    #[test]
    fn budgeted_search_bounds_and_recall() {
        let t = random_fill(20_000);
        let search = ActionSearch::default();
        let mut sc = SearchScratch::default();
        let local = queries(&t, 400);
        let mut rng = stream(8, "budget-test", 2);
        let far: Vec<([f64; 12], usize)> = (0..400)
            .map(|i| (std::array::from_fn(|_| uniform(&mut rng, 0.0, 0.5)), (i * 37) % t.len()))
            .collect();
        let mut measured = Vec::new();
        for qs in [&local, &far] {
            let (mut same, mut ratio) = (0, 0.0);
            for (q, hint) in qs.iter() {
                let (bj, bd) = t.nearest_action_near(q, *hint, search, &mut sc).unwrap();
                let (ej, ed) =
                    t.nearest_action_near(q, *hint, ActionSearch::Exact, &mut sc).unwrap();
                let hd = dist(&t.scaled(&t.entries()[*hint].action), &t.scaled(q));
                assert!(bd >= ed && bd <= hd, "budgeted {bd}, exact {ed}, hint {hd}");
                let bq = dist(&t.scaled(&t.entries()[bj].action), &t.scaled(q));
                assert_eq!(bq.to_bits(), bd.to_bits());
                same += usize::from(bj == ej);
                ratio += bd / ed;
            }
            measured.push((same as f64 / qs.len() as f64, ratio / qs.len() as f64));
        }
        assert!(measured[0].0 >= 0.99 && measured[0].1 <= 1.001, "{measured:?}");
        assert!(measured[1].0 >= 0.9 && measured[1].1 <= 1.01, "{measured:?}");
    }
}
