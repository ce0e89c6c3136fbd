//! The spatial index behind the table's neighbour queries: Bentley and Saxe's logarithmic
//! method over static, balanced k-d trees.
//!
//! Points arrive one at a time and are never removed. The newest ones sit in a small buffer that
//! is scanned linearly; when it fills, it is merged with the full levels below the first empty
//! one into a new balanced tree (level j holds 0 or `BUFFER · 2^j` points). Every node keeps the
//! tight bounding box of its points and two augmented values: the least `a` and the largest `b`
//! of its points. The table uses `a` = effort (a lower bound for the penalty search) and
//! `b` = the distance to the K-th neighbour (for the reverse-neighbour search of the goodness
//! update); `b` may change after insertion ([`KdForest::set_b`]).
//!
//! Every leaf (of 32 points) also keeps its points' coordinates coded in one byte each on a
//! grid across the leaf's box, with a bound of the coding error (`LeafScreen`): the
//! nearest-point searches compute distances to the coded points first, 32 at a time in
//! parallel lanes, and read only the points those cannot rule out (typically under 1 %), so a
//! leaf scan reads `D` bytes per point instead of `8 D`. The screen is conservative, so the
//! answers are the same bits as without it.
//!
//! Exact queries are depth-first with the nearer child first and prune on exact lower bounds,
//! on a fixed-size stack: they never allocate. The budgeted nearest-neighbour search is a
//! priority search over all trees at once, on a caller-owned heap ([`SearchScratch`]) that is
//! reused without allocating once grown; its descents read each node's split (axis and the two
//! children's extents along it, 32 bytes, kept apart from the boxes) and bound the children's
//! regions by the queued node's box cut by those planes, so a step down loads no boxes. Answers of exact queries do not depend on the tree
//! shape: every query orders its candidates by (key, id), so ties go to the lower id, whatever
//! the insertion history; the budgeted search depends on the insertion history only through the
//! (deterministic) trees. Why not a crate: rstar's R*-tree allocates a heap per nearest-neighbour query and
//! cannot prune on an augmented value; kiddo 5.3 panics once more than a bucket of identical
//! points is inserted (which clipped actions produce) and has neither augmented values nor
//! reverse queries. Building static trees by median splits sidesteps duplicates entirely.

use std::collections::TryReserveError;

/// Largest number of points in a leaf.
const LEAF: usize = 32;
/// Size of the linear buffer; level j holds `BUFFER << j` points.
const BUFFER: usize = 64;
/// Depth limit of the explicit stacks (a balanced tree of 2^32 points is ~30 deep).
const MAX_DEPTH: usize = 64;
/// The leaves and nodes of level j's tree: `BUFFER · 2^j` points halve into leaves of
/// `LEAF`, with one fewer inner nodes than leaves.
const fn level_shape(j: usize) -> (usize, usize) {
    let leaves = (BUFFER << j) / LEAF;
    (leaves, 2 * leaves - 1)
}

/// "No id": the `start` of a search with no known point.
pub const NONE: u32 = u32::MAX;
/// `Loc::level` of a point in the buffer.
const IN_BUFFER: u32 = u32::MAX - 1;

/// Squared Euclidean distance, summed in component order; its square root is the table's
/// distance ([`crate::table::dist`]) to the bit.
#[inline]
pub(crate) fn dist2<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
    let mut s = 0.0;
    for i in 0..D {
        let d = a[i] - b[i];
        s += d * d;
    }
    s
}

/// Squared distance from `q` to the box [lo, hi], rounded down: never larger than [`dist2`]
/// from `q` to any point in the box, also in floating point.
///
/// The gaps are summed in four interleaved partial sums (independent chains of additions, so
/// the processor overlaps them; a single chain of D dependent additions was a quarter of a
/// search's time in 18 dimensions). A different order of summation than [`dist2`]'s may round
/// up where `dist2` rounds down, so the sum is scaled by 1 − 10⁻¹²: each of both sums of D
/// non-negative terms is within a relative D · 2⁻⁵³ of its exact value, and the exact box sum
/// is at most the exact point sum, so the scaled sum stays below `dist2` for any D < 10³.
#[inline]
fn box_dist2<const D: usize>(q: &[f64; D], lo: &[f64; D], hi: &[f64; D]) -> f64 {
    gaps_dist2(&box_gaps(q, lo, hi))
}

/// The gaps from `q` to the box [lo, hi] per component (zero inside).
#[inline]
fn box_gaps<const D: usize>(q: &[f64; D], lo: &[f64; D], hi: &[f64; D]) -> [f64; D] {
    std::array::from_fn(|i| {
        let below = lo[i] - q[i];
        let above = q[i] - hi[i];
        let m = if below > above { below } else { above };
        if m > 0.0 { m } else { 0.0 }
    })
}

/// The scaled sum of squared gaps behind [`box_dist2`]: a lower bound of the squared distance
/// to any point of a region whose gaps from the query, each computed with one rounding, these
/// are (a box, or a box cut by split planes).
#[inline]
fn gaps_dist2<const D: usize>(g: &[f64; D]) -> f64 {
    // Component i goes to sum i mod 4, in blocks of four whose sums stay in registers.
    let mut acc = [0.0f64; 4];
    let whole = D / 4 * 4;
    for b in (0..whole).step_by(4) {
        for j in 0..4 {
            acc[j] += g[b + j] * g[b + j];
        }
    }
    for i in whole..D {
        acc[i - whole] += g[i] * g[i];
    }
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) * (1.0 - 1e-12)
}

#[derive(Debug, Clone, Copy)]
struct Item<const D: usize> {
    p: [f64; D],
    id: u32,
    a: f64,
    b: f64,
}

#[derive(Debug, Clone, Copy)]
struct Node<const D: usize> {
    lo: [f64; D],
    hi: [f64; D],
    min_a: f64,
    max_b: f64,
    /// Items `start..end` of the level.
    start: u32,
    end: u32,
    /// Children; for a leaf `left` is `NONE` and `right` the index of its screen.
    left: u32,
    right: u32,
}

#[derive(Debug, Clone)]
struct Level<const D: usize> {
    items: Vec<Item<D>>,
    nodes: Vec<Node<D>>,
    /// One per node, in node order: what a descent needs of a node, in 32 bytes.
    splits: Vec<Split>,
    /// One per leaf, indexed by the leaf's `right` field.
    screens: Vec<LeafScreen<D>>,
}

impl<const D: usize> Level<D> {
    fn empty() -> Self {
        Self { items: Vec::new(), nodes: Vec::new(), splits: Vec::new(), screens: Vec::new() }
    }
}

/// A node's split, for descents that do not load the children's boxes: the children's points
/// lie at coordinate `axis` ≤ `left_hi` (left) and ≥ `right_lo` (right). For a leaf `left`
/// is [`NONE`] and `right` the index of its screen.
#[derive(Debug, Clone, Copy)]
struct Split {
    axis: u32,
    left: u32,
    right: u32,
    left_hi: f64,
    right_lo: f64,
}

impl Split {
    /// The nearer and the farther child for a query at coordinate `qa` along the split's axis,
    /// each with its gap along that axis, never below the parent's gap `g` (both descents).
    #[inline(always)]
    fn near_far(&self, qa: f64, g: f64) -> ((u32, f64), (u32, f64)) {
        let (gl, gr) = (qa - self.left_hi, self.right_lo - qa);
        let gl = if gl > g { gl } else { g };
        let gr = if gr > g { gr } else { g };
        if gl <= gr {
            ((self.left, gl), (self.right, gr))
        } else {
            ((self.right, gr), (self.left, gl))
        }
    }
}

/// The distance screen of a leaf: its points' coordinates coded on a grid of 256 steps across
/// the leaf's box, so that a scan reads `D` bytes per point instead of the point's `8 D` (the
/// scans of the nearest-action search are bound by memory once the index outgrows the caches).
///
/// Point `p`'s code `c` decodes to `v = lo + c · step` (in `f32` steps); `radius` bounds
/// ‖p − v‖ from above. By the triangle inequality ‖q − p‖ ≥ ‖q − v‖ − radius, so a point whose
/// decoded distance, less the radius and the rounding of the `f32` evaluation, exceeds the best
/// distance so far cannot be nearer and is skipped without reading it ([`scan_leaf`]).
#[derive(Debug, Clone, Copy)]
struct LeafScreen<const D: usize> {
    /// `codes[i][k]`: coordinate i of the leaf's k-th point (dimension-major, so that a scan
    /// runs over the points in parallel lanes).
    codes: [[u8; LEAF]; D],
    step: [f32; D],
    /// The leaf's box's low corner (the grid's origin), its first item and its number of
    /// points: a scan needs nothing of the leaf's node.
    origin: [f64; D],
    start: u32,
    len: u32,
    /// Upper bound of ‖p − v‖ over the leaf's points; +∞ turns the screen off (a leaf with
    /// coordinates too large for `f32` steps).
    radius: f64,
    /// ‖hi − lo‖ of the leaf's box, which bounds the `f32` rounding of the decoded distance.
    width: f64,
}

#[derive(Debug, Clone, Copy)]
struct Loc {
    level: u32,
    pos: u32,
}

/// What a query does at nodes and points. `node_bound` is a lower bound of the query's key over
/// every point below a node (or of a monotone function of it, compared with the same function
/// of the limit, such as the squared distance); nodes whose bound exceeds `limit` are skipped.
trait Visitor<const D: usize> {
    fn node_bound(&self, node: &Node<D>) -> f64;
    fn limit(&self) -> f64;
    fn visit(&mut self, item: &Item<D>);
    /// Visits the points of leaf `nd` of `level`: each of them, unless the visitor can skip
    /// some unread.
    fn visit_leaf(&mut self, level: &Level<D>, nd: &Node<D>) {
        for it in &level.items[nd.start as usize..nd.end as usize] {
            self.visit(it);
        }
    }
}

/// A dynamic point index in R^D with augmented values (see the module documentation).
///
/// ```
/// use gfi_core::index::{KdForest, SearchScratch};
/// let mut f = KdForest::<2>::default();
/// for i in 0..1000u32 {
///     let x = f64::from(i);
///     f.insert(i, [x.sin(), x.cos()], x, 0.0);
/// }
/// // The exact nearest point to the origin's right, searched from scratch.
/// let (id, d) = f.nearest(&[1.0, 0.0], (u32::MAX, f64::INFINITY), None, &mut SearchScratch::default()).unwrap();
/// assert!(d < 0.01 && id < 1000);
/// ```
#[derive(Debug, Clone)]
pub struct KdForest<const D: usize> {
    buffer: Vec<Item<D>>,
    levels: Vec<Level<D>>,
    /// Where each id lives (`NONE` level: not stored).
    loc: Vec<Loc>,
    len: usize,
    scratch: Vec<Item<D>>,
}

impl<const D: usize> Default for KdForest<D> {
    fn default() -> Self {
        Self {
            buffer: Vec::with_capacity(BUFFER),
            levels: Vec::new(),
            loc: Vec::new(),
            len: 0,
            scratch: Vec::new(),
        }
    }
}

impl<const D: usize> KdForest<D> {
    /// Number of stored points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no point is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Reserves room for `additional` more points under ids up to `additional` past the
    /// largest so far: the id table, the buffer, every level (and its nodes) the merges will
    /// fill, and the merge buffer. Inserting them then allocates nothing. Fails, allocating
    /// nothing more, when the memory cannot be had or the count cannot be indexed (ids are
    /// `u32`).
    pub fn try_reserve(&mut self, additional: usize) -> Result<(), TryReserveError> {
        let target = self.len.checked_add(additional).filter(|&t| t <= NONE as usize);
        let Some(target) = target else {
            // Ask the allocator for the impossible, to report its own error type.
            return Vec::<Item<D>>::new().try_reserve(usize::MAX);
        };
        self.loc.try_reserve(additional)?;
        self.buffer.try_reserve(BUFFER.saturating_sub(self.buffer.len()))?;
        let mut top = 0;
        while (BUFFER << (top + 1)) <= target {
            top += 1;
        }
        while self.levels.len() <= top {
            self.levels.try_reserve(1)?;
            self.levels.push(Level::empty());
        }
        for (j, level) in self.levels.iter_mut().enumerate().take(top + 1) {
            let size = BUFFER << j;
            level.items.try_reserve(size.saturating_sub(level.items.len()))?;
            let (leaves, nodes) = level_shape(j);
            level.nodes.try_reserve(nodes.saturating_sub(level.nodes.len()))?;
            level.splits.try_reserve(nodes.saturating_sub(level.splits.len()))?;
            level.screens.try_reserve(leaves.saturating_sub(level.screens.len()))?;
        }
        self.scratch.try_reserve((BUFFER << top).saturating_sub(self.scratch.len()))?;
        Ok(())
    }

    /// Stores point `p` under `id` with augmented values `a` and `b` and returns `true`; returns
    /// `false` and changes nothing when `id` is already stored or is [`NONE`]. Ids index an
    /// internal table, so keep them dense (the table uses entry indices). Coordinates should be
    /// finite: a NaN coordinate makes the point unreachable by distance queries.
    pub fn insert(&mut self, id: u32, p: [f64; D], a: f64, b: f64) -> bool {
        let slot = id as usize;
        if id == NONE || self.loc.get(slot).is_some_and(|l| l.level != NONE) {
            return false;
        }
        if self.loc.len() <= slot {
            self.loc.resize(slot + 1, Loc { level: NONE, pos: 0 });
        }
        self.loc[slot] = Loc { level: IN_BUFFER, pos: self.buffer.len() as u32 };
        self.buffer.push(Item { p, id, a, b });
        self.len += 1;
        if self.buffer.len() < BUFFER {
            return true;
        }
        // Merge the buffer and the full levels below the first empty one into that level.
        let j = self.levels.iter().position(|l| l.items.is_empty()).unwrap_or(self.levels.len());
        if j == self.levels.len() {
            self.levels.push(Level::empty());
        }
        self.scratch.clear();
        self.scratch.append(&mut self.buffer);
        for level in &mut self.levels[..j] {
            self.scratch.append(&mut level.items);
            level.nodes.clear();
            level.splits.clear();
            level.screens.clear();
        }
        // Copied rather than swapped, so that each level keeps a buffer of its own size and
        // a warm forest stops allocating.
        let level = &mut self.levels[j];
        level.items.clear();
        level.items.extend_from_slice(&self.scratch);
        level.nodes.clear();
        level.splits.clear();
        // Sized once, not doubled up while building.
        let (leaves, nodes) = level_shape(j);
        level.nodes.reserve(nodes);
        level.splits.reserve(nodes);
        level.screens.reserve(leaves);
        build(&mut level.items, 0, &mut level.nodes, &mut level.splits);
        code_leaves(level);
        for (pos, it) in level.items.iter().enumerate() {
            self.loc[it.id as usize] = Loc { level: j as u32, pos: pos as u32 };
        }
        true
    }

    /// Changes the `b` value of point `id` (and the maxima above it). No-op for unknown ids.
    pub fn set_b(&mut self, id: u32, b: f64) {
        let Some(&Loc { level, pos }) = self.loc.get(id as usize) else { return };
        if level == NONE {
            return;
        }
        if level == IN_BUFFER {
            self.buffer[pos as usize].b = b;
            return;
        }
        let level = &mut self.levels[level as usize];
        level.items[pos as usize].b = b;
        let mut path = [0u32; MAX_DEPTH];
        let mut depth = 0;
        let mut node = 0u32;
        loop {
            path[depth] = node;
            depth += 1;
            let nd = &level.nodes[node as usize];
            if nd.left == NONE {
                break;
            }
            node = if pos < level.nodes[nd.left as usize].end { nd.left } else { nd.right };
        }
        for &node in path[..depth].iter().rev() {
            let nd = level.nodes[node as usize];
            let max_b = if nd.left == NONE {
                level.items[nd.start as usize..nd.end as usize]
                    .iter()
                    .fold(f64::NEG_INFINITY, |m, it| m.max(it.b))
            } else {
                level.nodes[nd.left as usize].max_b.max(level.nodes[nd.right as usize].max_b)
            };
            level.nodes[node as usize].max_b = max_b;
        }
    }

    fn walk<V: Visitor<D>>(&self, v: &mut V) {
        for it in &self.buffer {
            v.visit(it);
        }
        for level in self.levels.iter().rev() {
            if level.nodes.is_empty() {
                continue;
            }
            let mut stack = [(0u32, 0.0f64); MAX_DEPTH + 2];
            stack[0] = (0, v.node_bound(&level.nodes[0]));
            let mut top = 1;
            while top > 0 {
                top -= 1;
                let (node, bound) = stack[top];
                if bound > v.limit() {
                    continue;
                }
                let nd = &level.nodes[node as usize];
                if nd.left == NONE {
                    v.visit_leaf(level, nd);
                    continue;
                }
                let bl = v.node_bound(&level.nodes[nd.left as usize]);
                let br = v.node_bound(&level.nodes[nd.right as usize]);
                let (near, far) = if bl <= br {
                    ((nd.left, bl), (nd.right, br))
                } else {
                    ((nd.right, br), (nd.left, bl))
                };
                if far.1 <= v.limit() {
                    stack[top] = far;
                    top += 1;
                }
                if near.1 <= v.limit() {
                    stack[top] = near;
                    top += 1;
                }
            }
        }
    }

    /// The point nearest to `q` as (id, distance), the lower id among equally near points.
    /// `start` is a known (id, distance) pair (for example an entry a query point was made
    /// from), or `(NONE, +∞)`: only points no farther than it are searched.
    ///
    /// With `leaves: Some(b)` the search is best-first over all trees at once (the queued node
    /// of least distance bound next, from the heap in `scratch`, descending from it to a leaf
    /// along nearer children and queueing the farther ones; below the queued node the bounds
    /// come from its box cut by the split planes) and stops after scanning `b` leaves: the
    /// answer is then the nearest point seen, never farther than `start`, at a cost of
    /// O(b · leaf size + log² n) whatever the table size. It is the exact answer whenever the
    /// search ends before the budget, in particular whenever the trees hold at most `b` leaves
    /// together (fewer than 64 · (⌊b/2⌋ + 1) points). The buffer is always scanned.
    pub fn nearest(
        &self,
        q: &[f64; D],
        start: (u32, f64),
        leaves: Option<usize>,
        scratch: &mut SearchScratch,
    ) -> Option<(u32, f64)> {
        let best = match leaves {
            None => self.nearest_exact(q, start),
            Some(b) => self.nearest_best_first(q, start, b.max(1), scratch),
        };
        (best.0 != NONE).then_some(best)
    }

    fn nearest_exact(&self, q: &[f64; D], start: (u32, f64)) -> (u32, f64) {
        struct Nearest<'q, const D: usize> {
            q: &'q [f64; D],
            best: (u32, f64),
        }
        impl<const D: usize> Visitor<D> for Nearest<'_, D> {
            // Squared, as in the budgeted search (see there why that prunes no nearer point).
            fn node_bound(&self, n: &Node<D>) -> f64 {
                box_dist2(self.q, &n.lo, &n.hi)
            }
            fn limit(&self) -> f64 {
                self.best.1 * self.best.1
            }
            fn visit(&mut self, it: &Item<D>) {
                consider(self.q, it, &mut self.best);
            }
            fn visit_leaf(&mut self, level: &Level<D>, nd: &Node<D>) {
                scan_leaf(self.q, level, nd.right, &mut self.best);
            }
        }
        let mut v = Nearest { q, best: start };
        self.walk(&mut v);
        v.best
    }

    fn nearest_best_first(
        &self,
        q: &[f64; D],
        start: (u32, f64),
        budget: usize,
        heap: &mut SearchScratch,
    ) -> (u32, f64) {
        let mut best = start;
        for it in &self.buffer {
            consider(q, it, &mut best);
        }
        // Bounds are compared squared, against the best distance squared: a squared bound
        // above fl(best²) proves the distance above `best` as `consider` computes it, since
        // the bound's margin of 10⁻¹² exceeds the rounding of both squares and of the root.
        let mut best2 = best.1 * best.1;
        heap.items.clear();
        for (l, level) in self.levels.iter().enumerate() {
            if let Some(root) = level.nodes.first() {
                let bound2 = box_dist2(q, &root.lo, &root.hi);
                if bound2 <= best2 {
                    heap.push((bound2, l as u32, 0));
                }
            }
        }
        let mut leaves_left = budget;
        while let Some((bound2, l, mut node)) = heap.pop() {
            if bound2 > best2 {
                break; // every node left is farther: the answer is exact
            }
            // Descend to a leaf along the nearer children, queueing the farther ones (the
            // priority search of Arya and Mount, and of FLANN). The popped node's own box gives
            // the gaps; below it, each child's region is that box cut by the child's side of
            // the split, so its gaps differ in the split's axis only, and the descent reads 32
            // bytes per node instead of two children's boxes.
            let level = &self.levels[l as usize];
            let top = &level.nodes[node as usize];
            let mut gaps = box_gaps(q, &top.lo, &top.hi);
            let mut here2 = gaps_dist2(&gaps);
            if here2 > best2 {
                continue; // its points are tighter than the region it was queued with
            }
            loop {
                let sp = level.splits[node as usize];
                if sp.left == NONE {
                    // (Checking the leaf's own box first pruned next to nothing: a leaf reached
                    // this way is rarely farther than the best point in 12–18 dimensions.)
                    scan_leaf(q, level, sp.right, &mut best);
                    best2 = best.1 * best.1;
                    leaves_left -= 1;
                    break;
                }
                let a = sp.axis as usize;
                let g = gaps[a];
                let ((near, gn), (far, gf)) = sp.near_far(q[a], g);
                // A child's squared bound differs from its parent's in one term. The change is
                // scaled like the whole sum in `gaps_dist2`, so the bound keeps its relative
                // margin of 10⁻¹² below the distance (the difference of two squares rounds by
                // at most 2⁻⁵³ of the larger, which is part of the sum).
                let g2 = g * g;
                let bf2 = here2 + (gf * gf - g2) * (1.0 - 1e-12);
                if bf2 <= best2 {
                    heap.push((bf2, l, far));
                }
                if gn > g {
                    here2 += (gn * gn - g2) * (1.0 - 1e-12);
                    if here2 > best2 {
                        break;
                    }
                }
                gaps[a] = gn;
                node = near;
            }
            if leaves_left == 0 {
                break;
            }
        }
        best
    }

    /// [`KdForest::k_nearest`] best-first over all trees at once, stopping after `budget`
    /// leaves (as the budgeted [`KdForest::nearest`]): the `k` nearest points seen, exact
    /// whenever the search ends before the budget (always when the trees hold at most
    /// `budget` leaves together). Leaves are scanned through their screens against the k-th
    /// distance so far.
    pub fn k_nearest_budgeted(
        &self,
        q: &[f64; D],
        k: usize,
        skip: u32,
        budget: usize,
        heap: &mut SearchScratch,
        out: &mut Vec<(f64, u32)>,
    ) {
        out.clear();
        if k == 0 {
            return;
        }
        let take = |out: &mut Vec<(f64, u32)>, it: &Item<D>| {
            if it.id != skip {
                insert_ranked(out, k, (dist2(&it.p, q).sqrt(), it.id));
            }
        };
        for it in &self.buffer {
            take(out, it);
        }
        let limit =
            |out: &Vec<(f64, u32)>| if out.len() == k { out[k - 1].0 } else { f64::INFINITY };
        let mut lim2 = limit(out) * limit(out);
        heap.items.clear();
        for (l, level) in self.levels.iter().enumerate() {
            if let Some(root) = level.nodes.first() {
                let bound2 = box_dist2(q, &root.lo, &root.hi);
                if bound2 <= lim2 {
                    heap.push((bound2, l as u32, 0));
                }
            }
        }
        let mut leaves_left = budget.max(1);
        while let Some((bound2, l, mut node)) = heap.pop() {
            if bound2 > lim2 {
                break;
            }
            let level = &self.levels[l as usize];
            let top = &level.nodes[node as usize];
            let mut gaps = box_gaps(q, &top.lo, &top.hi);
            let mut here2 = gaps_dist2(&gaps);
            if here2 > lim2 {
                continue;
            }
            loop {
                let sp = level.splits[node as usize];
                if sp.left == NONE {
                    let screen = &level.screens[sp.right as usize];
                    let acc = screened(q, screen);
                    let t = threshold(limit(out), screen);
                    let start = screen.start as usize;
                    let items = &level.items[start..start + screen.len as usize];
                    for (it, &a) in items.iter().zip(&acc) {
                        if a <= t {
                            take(out, it);
                        }
                    }
                    lim2 = limit(out) * limit(out);
                    leaves_left -= 1;
                    break;
                }
                let a = sp.axis as usize;
                let g = gaps[a];
                let ((near, gn), (far, gf)) = sp.near_far(q[a], g);
                let g2 = g * g;
                let bf2 = here2 + (gf * gf - g2) * (1.0 - 1e-12);
                if bf2 <= lim2 {
                    heap.push((bf2, l, far));
                }
                if gn > g {
                    here2 += (gn * gn - g2) * (1.0 - 1e-12);
                    if here2 > lim2 {
                        break;
                    }
                }
                gaps[a] = gn;
                node = near;
            }
            if leaves_left == 0 {
                break;
            }
        }
    }

    /// The `k` points nearest to `q` other than `skip`, ordered by (distance, id), into `out`
    /// as (distance, id).
    pub fn k_nearest(&self, q: &[f64; D], k: usize, skip: u32, out: &mut Vec<(f64, u32)>) {
        struct Knn<'q, 'o, const D: usize> {
            q: &'q [f64; D],
            k: usize,
            skip: u32,
            out: &'o mut Vec<(f64, u32)>,
        }
        impl<const D: usize> Visitor<D> for Knn<'_, '_, D> {
            // Squared, as in the budgeted nearest-point search.
            fn node_bound(&self, n: &Node<D>) -> f64 {
                box_dist2(self.q, &n.lo, &n.hi)
            }
            fn limit(&self) -> f64 {
                if self.out.len() == self.k {
                    self.out[self.k - 1].0 * self.out[self.k - 1].0
                } else {
                    f64::INFINITY
                }
            }
            fn visit(&mut self, it: &Item<D>) {
                if it.id == self.skip {
                    return;
                }
                let d = dist2(&it.p, self.q).sqrt();
                insert_ranked(self.out, self.k, (d, it.id));
            }
        }
        out.clear();
        if k == 0 {
            return;
        }
        self.walk(&mut Knn { q, k, skip, out });
    }

    /// The `k` points with the least `wa · a + w · distance(q)` (`wa` > 0), ordered by (that
    /// key, id), into `out` as (key, id, distance).
    pub fn least_a_plus_distance<R: Ranked>(
        &self,
        q: &[f64; D],
        wa: f64,
        w: f64,
        k: usize,
        out: &mut Vec<R>,
    ) {
        struct Least<'q, 'o, R, const D: usize> {
            q: &'q [f64; D],
            wa: f64,
            w: f64,
            k: usize,
            out: &'o mut Vec<R>,
        }
        impl<R: Ranked, const D: usize> Visitor<D> for Least<'_, '_, R, D> {
            fn node_bound(&self, n: &Node<D>) -> f64 {
                // wa > 0 and rounding is monotone, so this stays a lower bound of the keys below.
                self.wa * n.min_a + self.w * box_dist2(self.q, &n.lo, &n.hi).sqrt()
            }
            fn limit(&self) -> f64 {
                if self.out.len() == self.k { self.out[self.k - 1].key() } else { f64::INFINITY }
            }
            fn visit(&mut self, it: &Item<D>) {
                let d = dist2(&it.p, self.q).sqrt();
                insert_ranked(self.out, self.k, R::new(self.wa * it.a + self.w * d, it.id, d));
            }
        }
        out.clear();
        if k == 0 {
            return;
        }
        self.walk(&mut Least { q, wa, w, k, out });
    }

    /// Every point whose distance to `q` is at most its own `b`, into `out` (cleared first;
    /// unordered).
    pub fn within_own_b(&self, q: &[f64; D], out: &mut Vec<u32>) {
        struct Reverse<'q, 'o, const D: usize> {
            q: &'q [f64; D],
            out: &'o mut Vec<u32>,
        }
        impl<const D: usize> Visitor<D> for Reverse<'_, '_, D> {
            fn node_bound(&self, n: &Node<D>) -> f64 {
                if box_dist2(self.q, &n.lo, &n.hi).sqrt() <= n.max_b { 0.0 } else { 1.0 }
            }
            fn limit(&self) -> f64 {
                0.0
            }
            fn visit(&mut self, it: &Item<D>) {
                if dist2(&it.p, self.q).sqrt() <= it.b {
                    self.out.push(it.id);
                }
            }
        }
        out.clear();
        self.walk(&mut Reverse { q, out });
    }
}

/// An element of a ranked answer list: (key, id) orders it; `dist` is the distance part.
pub trait Ranked {
    /// The element for point `id` with `key` at distance `dist`.
    fn new(key: f64, id: u32, dist: f64) -> Self;
    /// Its key.
    fn key(&self) -> f64;
    /// Its point id.
    fn id(&self) -> u32;
}

impl Ranked for (f64, u32, f64) {
    fn new(key: f64, id: u32, dist: f64) -> Self {
        (key, id, dist)
    }
    fn key(&self) -> f64 {
        self.0
    }
    fn id(&self) -> u32 {
        self.1
    }
}

/// A squared-distance cap for partial sums: a partial sum above `capped(limit)` proves that the
/// full distance exceeds `limit`, also after rounding (the margin 1e-12 exceeds the relative
/// rounding of the square, of the sum and of the square root together).
#[inline]
fn capped(limit: f64) -> f64 {
    limit * limit * (1.0 + 1e-12)
}

/// Replaces `best` by `it` when it is nearer to `q`, or as near with a lower id. Gives up on a
/// point once a partial sum (checked every 4 components) proves it farther than `best`.
#[inline]
fn consider<const D: usize>(q: &[f64; D], it: &Item<D>, best: &mut (u32, f64)) {
    let cap = capped(best.1);
    let mut s = 0.0;
    for i in 0..D {
        let d = it.p[i] - q[i];
        s += d * d;
        if i % 4 == 3 && s > cap {
            return;
        }
    }
    let d = s.sqrt();
    if d.total_cmp(&best.1).then(it.id.cmp(&best.0)).is_lt() {
        *best = (it.id, d);
    }
}

/// Unit roundoff of `f32`.
const F32_UNIT: f64 = f32::EPSILON as f64 / 2.0;

/// The screen's threshold for best distance `best` in a leaf: a point whose screened squared
/// distance ([`scan_leaf`]) exceeds it is farther from the query than `best`, also as
/// [`dist2`] computes it, so it cannot replace the best point.
///
/// With d the exact decoded difference (q − lo) − c · step and d̂ its `f32` evaluation, each
/// component of d̂ − d is within u (|w| + c · step + |d̂|) of zero (the conversion of w = q − lo,
/// the product and the difference each round once, u the `f32` unit roundoff), and
/// |w| ≤ |d| + c · step ≤ |d| + (hi − lo), so ‖d̂ − d‖ ≤ 2u (‖d‖ + width) to first order; the
/// sum of the D squares rounds by at most a relative (D + 1) u. So a screened value above
/// T = L² (1 + (D + 4) u), with L = (best · (1 + 10⁻¹²) + radius) (1 + 4u) + 4u · width, gives
/// ‖d‖ > best · (1 + 10⁻¹²) + radius, hence ‖q − p‖ ≥ ‖d‖ − radius > best · (1 + 10⁻¹²): farther
/// than `best` by more than [`dist2`]'s own rounding. The doubled factors cover the second-order
/// terms and the rounding of T itself; T is rounded up into `f32`. A NaN or infinite `best` or
/// radius gives a threshold nothing exceeds.
#[inline]
fn threshold<const D: usize>(best: f64, screen: &LeafScreen<D>) -> f32 {
    let u = F32_UNIT;
    let l = (best * (1.0 + 1e-12) + screen.radius) * (1.0 + 4.0 * u) + 4.0 * u * screen.width;
    let t = l * l * (1.0 + (D as f64 + 4.0) * u);
    (t * (1.0 + 2.0 * u)) as f32
}

/// [`consider`]s the points of leaf number `leaf` of `level` that its screen ([`LeafScreen`])
/// cannot rule out; the others are skipped without reading their coordinates. The answer is
/// the one [`consider`] gives on every point of the leaf, bit for bit.
#[inline]
fn scan_leaf<const D: usize>(q: &[f64; D], level: &Level<D>, leaf: u32, best: &mut (u32, f64)) {
    let screen = &level.screens[leaf as usize];
    let acc = screened(q, screen);
    // The threshold only falls as the scan goes on: one taken before it is valid for all.
    let t = threshold(best.1, screen);
    let start = screen.start as usize;
    let items = &level.items[start..start + screen.len as usize];
    for (it, &a) in items.iter().zip(&acc) {
        if a <= t {
            consider(q, it, best);
        }
    }
}

/// The screened squared distances from `q` to a leaf's points (lanes past the leaf's points
/// are meaningless), computed dimension by dimension over all points at once.
#[inline]
fn screened<const D: usize>(q: &[f64; D], screen: &LeafScreen<D>) -> [f32; LEAF] {
    let mut acc = [0.0f32; LEAF];
    for i in 0..D {
        let w = (q[i] - screen.origin[i]) as f32;
        let step = screen.step[i];
        for (a, &c) in acc.iter_mut().zip(&screen.codes[i]) {
            let d = w - f32::from(c) * step;
            *a += d * d;
        }
    }
    acc
}

/// Codes every leaf's points for its screen ([`LeafScreen`]) after [`build`], and numbers the
/// leaves (in the `right` field of their node and of their split record).
fn code_leaves<const D: usize>(level: &mut Level<D>) {
    level.screens.clear();
    for n in 0..level.nodes.len() {
        if level.nodes[n].left != NONE {
            continue;
        }
        level.nodes[n].right = level.screens.len() as u32;
        level.splits[n].right = level.screens.len() as u32;
        let nd = level.nodes[n];
        let step: [f32; D] = std::array::from_fn(|i| ((nd.hi[i] - nd.lo[i]) / 255.0) as f32);
        // Any codes would do, since the radius is measured on the codes chosen; the nearest
        // grid step makes it least. `as u8` rounds down and saturates (NaN to 0), so adding ½
        // rounds to the nearest step within 0..=255 (a zero step codes everything as 0).
        let scale: [f64; D] = std::array::from_fn(|i| {
            let s = f64::from(step[i]);
            if s > 0.0 { 1.0 / s } else { 0.0 }
        });
        let mut codes = [[0u8; LEAF]; D];
        // The largest ‖p − v‖, and the largest coordinate magnitudes, which bound the f64
        // rounding of computing it: lo + c · step rounds by at most 2⁻⁵³ of its magnitude
        // (c · step is exact: 8 bits times 24).
        let mut radius2 = 0.0f64;
        for (k, it) in level.items[nd.start as usize..nd.end as usize].iter().enumerate() {
            let mut e2 = 0.0;
            for i in 0..D {
                let c = ((it.p[i] - nd.lo[i]) * scale[i] + 0.5) as u8;
                codes[i][k] = c;
                let e = it.p[i] - (nd.lo[i] + f64::from(c) * f64::from(step[i]));
                e2 += e * e;
            }
            radius2 = radius2.max(e2);
        }
        let magnitude: [f64; D] = std::array::from_fn(|i| nd.lo[i].abs().max(nd.hi[i].abs()));
        let magnitude = dist2(&magnitude, &[0.0; D]).sqrt();
        let width = dist2(&nd.lo, &nd.hi).sqrt();
        let mut radius = radius2.sqrt() * (1.0 + 1e-12) + magnitude * f64::EPSILON;
        if !(radius.is_finite() && width.is_finite() && step.iter().all(|s| s.is_finite())) {
            radius = f64::INFINITY;
        }
        level.screens.push(LeafScreen {
            codes,
            step,
            origin: nd.lo,
            start: nd.start,
            len: nd.end - nd.start,
            radius,
            width,
        });
    }
}

/// The reusable heap of the budgeted nearest-neighbour search: a binary min-heap of
/// (bound, tree, node) ordered by the total order of the three, so that the visiting order is
/// deterministic. Keep one per thread of queries; once grown it is reused without allocating.
///
/// Bounds are never negative, so their bit patterns order as the numbers do: an entry is kept
/// as the pair of integers (bits of the bound, tree << 32 | node), compared in one step each.
#[derive(Debug, Clone, Default)]
pub struct SearchScratch {
    items: Vec<(u64, u64)>,
}

impl SearchScratch {
    /// Room for `additional` queued nodes (a budgeted search of b leaves queues at most about
    /// b × tree depth).
    pub fn try_reserve(&mut self, additional: usize) -> Result<(), TryReserveError> {
        self.items.try_reserve(additional)
    }

    fn push(&mut self, (bound, tree, node): (f64, u32, u32)) {
        debug_assert!(bound >= 0.0 && bound.is_sign_positive());
        let x = (bound.to_bits(), (u64::from(tree) << 32) | u64::from(node));
        let mut i = self.items.len();
        self.items.push(x);
        while i > 0 {
            let parent = (i - 1) / 2;
            if self.items[i] >= self.items[parent] {
                break;
            }
            self.items.swap(i, parent);
            i = parent;
        }
    }

    fn pop(&mut self) -> Option<(f64, u32, u32)> {
        let unpack = |(bits, at): (u64, u64)| (f64::from_bits(bits), (at >> 32) as u32, at as u32);
        let last = self.items.pop()?;
        if self.items.is_empty() {
            return Some(unpack(last));
        }
        let top = std::mem::replace(&mut self.items[0], last);
        let len = self.items.len();
        let mut i = 0;
        loop {
            let (l, r) = (2 * i + 1, 2 * i + 2);
            let mut m = i;
            if l < len && self.items[l] < self.items[m] {
                m = l;
            }
            if r < len && self.items[r] < self.items[m] {
                m = r;
            }
            if m == i {
                break;
            }
            self.items.swap(i, m);
            i = m;
        }
        Some(unpack(top))
    }
}

impl Ranked for (f64, u32) {
    fn new(key: f64, id: u32, _dist: f64) -> Self {
        (key, id)
    }
    fn key(&self) -> f64 {
        self.0
    }
    fn id(&self) -> u32 {
        self.1
    }
}

/// Inserts `x` into the list `out`, kept sorted by (key, id) and at most `k` long.
fn insert_ranked<R: Ranked>(out: &mut Vec<R>, k: usize, x: R) {
    let cmp = |s: &R| s.key().total_cmp(&x.key()).then(s.id().cmp(&x.id()));
    if out.len() == k {
        if cmp(&out[k - 1]).is_le() {
            return;
        }
        out.pop();
    }
    let pos = out.partition_point(|s| cmp(s).is_lt());
    out.insert(pos, x);
}

/// Builds the subtree over `items` (which start at position `offset` of the level) and
/// returns its node index.
fn build<const D: usize>(
    items: &mut [Item<D>],
    offset: u32,
    nodes: &mut Vec<Node<D>>,
    splits: &mut Vec<Split>,
) -> u32 {
    let mut lo = [f64::INFINITY; D];
    let mut hi = [f64::NEG_INFINITY; D];
    let mut min_a = f64::INFINITY;
    let mut max_b = f64::NEG_INFINITY;
    for it in items.iter() {
        for k in 0..D {
            lo[k] = lo[k].min(it.p[k]);
            hi[k] = hi[k].max(it.p[k]);
        }
        min_a = min_a.min(it.a);
        max_b = max_b.max(it.b);
    }
    let index = nodes.len() as u32;
    let end = offset + items.len() as u32;
    nodes.push(Node { lo, hi, min_a, max_b, start: offset, end, left: NONE, right: NONE });
    splits.push(Split { axis: 0, left: NONE, right: NONE, left_hi: 0.0, right_lo: 0.0 });
    if items.len() > LEAF {
        let mut axis = 0;
        for k in 1..D {
            if hi[k] - lo[k] > hi[axis] - lo[axis] {
                axis = k;
            }
        }
        let mid = items.len() / 2;
        items.select_nth_unstable_by(mid, |x, y| {
            x.p[axis].total_cmp(&y.p[axis]).then(x.id.cmp(&y.id))
        });
        let (l, r) = items.split_at_mut(mid);
        let left = build(l, offset, nodes, splits);
        let right = build(r, offset + mid as u32, nodes, splits);
        splits[index as usize] = Split {
            axis: axis as u32,
            left,
            right,
            left_hi: nodes[left as usize].hi[axis],
            right_lo: nodes[right as usize].lo[axis],
        };
        let n = &mut nodes[index as usize];
        n.left = left;
        n.right = right;
    }
    index
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn brute_sorted<const D: usize>(
        pts: &[([f64; D], f64, f64)],
        key: impl Fn(&[f64; D], f64, f64) -> f64,
    ) -> Vec<(f64, u32)> {
        let mut v: Vec<(f64, u32)> =
            pts.iter().enumerate().map(|(i, (p, a, b))| (key(p, *a, *b), i as u32)).collect();
        v.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        v
    }

    /// Points on a coarse lattice, so that ties and duplicates are frequent.
    fn points(n: usize) -> impl Strategy<Value = Vec<([f64; 3], f64, f64)>> {
        prop::collection::vec(
            ([0u8..6, 0u8..6, 0u8..6], 0u8..5, 0u8..8).prop_map(|(p, a, b)| {
                (p.map(|c| f64::from(c) * 0.5), f64::from(a), f64::from(b) * 0.4)
            }),
            1..n,
        )
    }

    /// The box bound is a lower bound of the point distance as computed, bit for bit, for
    /// points inside the box, down to the degenerate box of a single point (where the two
    /// orders of summation meet and only the scaling keeps the bound below). Random points at
    /// four scales make the two orders round differently in many cases.
    #[test]
    fn box_bound_stays_below_the_point_distance() {
        let mut rng = crate::rng::stream(5, "box-bound-test", 0);
        let mut coordinate = |scale: f64| crate::rng::uniform(&mut rng, -scale, scale);
        let mut degenerate_equal = 0;
        for trial in 0..20_000 {
            let scale = [1e-3, 1.0, 7.0, 1e5][trial % 4];
            let q: [f64; 18] = std::array::from_fn(|_| coordinate(scale));
            let p: [f64; 18] = std::array::from_fn(|_| coordinate(scale));
            let margin: [f64; 18] = std::array::from_fn(|_| coordinate(scale).abs());
            let exact = dist2(&p, &q);
            // The single-point box.
            let single = box_dist2(&q, &p, &p);
            assert!(single <= exact, "{single} > {exact} for p = {p:?}, q = {q:?}");
            degenerate_equal += usize::from(single.to_bits() == exact.to_bits());
            // A box around p.
            let lo: [f64; 18] = std::array::from_fn(|i| p[i] - margin[i]);
            let hi: [f64; 18] = std::array::from_fn(|i| p[i] + margin[i]);
            assert!(box_dist2(&q, &lo, &hi) <= exact);
        }
        // The scaling is what keeps the bound below: without it, the single-point bound equals
        // the distance in 44 % of these cases and exceeds it in 28 % (counted 2026-12-15); with
        // it, it is never equal (a bound that held only by equal rounding would show here).
        assert_eq!(degenerate_equal, 0);
        // And it costs nothing that matters: the bound is within 1e-11 of the distance.
        let q = [0.3; 18];
        let p: [f64; 18] = std::array::from_fn(|i| i as f64 * 0.1);
        let (b, e) = (box_dist2(&q, &p, &p), dist2(&p, &q));
        assert!(b < e && (e - b) / e < 1e-11, "{b} vs {e}");
    }

    /// The leaf screen never skips a point as near as the best so far, as `dist2` computes
    /// the distance, on point sets that stress its rounding: wide and narrow spreads, large
    /// offsets against narrow spreads (where the f64 coding error is a fair part of the
    /// step), columns of one value (steps of zero), and points of coordinates 0 or 255 only,
    /// which the coding represents exactly (radius ~0, so only the margins for the `f32`
    /// rounding of the screen keep the bound). And it is not vacuous: with the best
    /// distance at the nearest point's, it skips almost all of the others. Exact searches
    /// through it equal brute force.
    #[test]
    fn leaf_screen_skips_only_farther_points() {
        let mut rng = crate::rng::stream(6, "leaf-screen-test", 0);
        let cases = [(0.0, 1.0), (0.0, 1e-6), (1e6, 1e-3), (-3e3, 7.0), (1e12, 1.0), (1e15, 1.0)];
        for case in 0..=cases.len() {
            let n = 64 * 7; // levels of 64, 128 and 256 points
            let (offset, spread) = cases.get(case).copied().unwrap_or((127.5, 127.5));
            let pts: Vec<[f64; 18]> = (0..n)
                .map(|_| {
                    std::array::from_fn(|i| {
                        let x = crate::rng::uniform(&mut rng, -1.0, 1.0);
                        if case == cases.len() {
                            if x < 0.0 { 0.0 } else { 255.0 }
                        } else if i == 5 {
                            offset // one column of a single value
                        } else {
                            offset + spread * x
                        }
                    })
                })
                .collect();
            let mut f = KdForest::<18>::default();
            for (i, p) in pts.iter().enumerate() {
                f.insert(i as u32, *p, 0.0, 0.0);
            }
            let (mut checked, mut skipped, mut others) = (0, 0, 0);
            for _ in 0..40 {
                let q: [f64; 18] = std::array::from_fn(|_| {
                    offset + 1.5 * spread * crate::rng::uniform(&mut rng, -1.0, 1.0)
                });
                let d: Vec<f64> = pts.iter().map(|p| dist2(p, &q).sqrt()).collect();
                let nearest = (0..n).min_by(|&a, &b| d[a].total_cmp(&d[b])).unwrap();
                for level in f.levels.iter().filter(|l| !l.nodes.is_empty()) {
                    for nd in level.nodes.iter().filter(|nd| nd.left == NONE) {
                        let screen = &level.screens[nd.right as usize];
                        let acc = screened(&q, screen);
                        let items = &level.items[nd.start as usize..nd.end as usize];
                        for (it, &a) in items.iter().zip(&acc) {
                            let own = d[it.id as usize];
                            assert!(
                                a <= threshold(own, screen),
                                "case {case}: point {} skipped at its own distance {own}",
                                it.id
                            );
                            checked += 1;
                            if it.id as usize != nearest {
                                others += 1;
                                skipped += usize::from(a > threshold(d[nearest], screen));
                            }
                        }
                    }
                }
                let exact =
                    f.nearest(&q, (NONE, f64::INFINITY), None, &mut SearchScratch::default());
                assert_eq!(exact, Some((nearest as u32, d[nearest])), "case {case}");
            }
            assert_eq!(checked, 40 * n, "case {case}");
            // It rules out nearly every point that is not the nearest, down to offsets of 1e12
            // against a spread of 1; at 1e15 the f64 coordinates themselves are spaced 0.125
            // apart, the coding's error bound grows accordingly, and only correctness counts.
            let skip_rate = skipped as f64 / others as f64;
            if case != 5 {
                assert!(skip_rate > 0.9, "case {case}: skipped {skip_rate} of the others");
            }
        }
    }

    /// With room for every leaf, the budgeted search is exact: its bounds (boxes cut by split
    /// planes, squared, updated one term per step) never exceed the distance of a point below
    /// them, or it would stop early or drop a subtree. Points in 2, 3 and 18 dimensions (in few
    /// dimensions the bounds prune most of the trees, so an overestimate shows), at several
    /// scales and offsets, with a run of duplicates; every query against brute force.
    #[test]
    fn budgeted_search_with_room_for_every_leaf_is_exact() {
        fn check<const D: usize>(seed: u64, n: usize, offset: f64, spread: f64, lattice: bool) {
            let mut rng = crate::rng::stream(seed, "budget-exact-test", D as u64);
            let pts: Vec<[f64; D]> = (0..n)
                .map(|k| {
                    if k % 50 < 5 {
                        return [offset; D]; // duplicates
                    }
                    std::array::from_fn(|_| {
                        let x = crate::rng::uniform(&mut rng, -1.0, 1.0);
                        // On a lattice of 9 values children's extents leave gaps that queries
                        // fall into.
                        offset + spread * if lattice { (x * 4.5).floor() / 4.0 } else { x }
                    })
                })
                .collect();
            let mut f = KdForest::<D>::default();
            for (i, p) in pts.iter().enumerate() {
                f.insert(i as u32, *p, 0.0, 0.0);
            }
            let mut scratch = SearchScratch::default();
            for _ in 0..200 {
                let q: [f64; D] = std::array::from_fn(|_| {
                    offset + 1.2 * spread * crate::rng::uniform(&mut rng, -1.0, 1.0)
                });
                let want = (0..n)
                    .map(|i| (dist2(&pts[i], &q).sqrt(), i as u32))
                    .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
                    .unwrap();
                let got = f.nearest(&q, (NONE, f64::INFINITY), Some(n), &mut scratch);
                assert_eq!(got, Some((want.1, want.0)), "D = {D}, offset {offset}");
            }
        }
        for (offset, spread) in [(0.0, 1.0), (0.0, 1e-6), (1e6, 1e-3), (-3e3, 7.0)] {
            for lattice in [false, true] {
                // Several levels and a part-filled buffer.
                check::<2>(7, 64 * 47 + 17, offset, spread, lattice);
                check::<3>(8, 64 * 47 + 17, offset, spread, lattice);
                check::<18>(9, 64 * 23 + 17, offset, spread, lattice);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// Every query equals brute force (including the tie order), whatever the number of
        /// levels, after changes of `b`.
        #[test]
        fn queries_equal_brute_force(
            mut pts in points(700),
            q in [0.0f64..3.0, 0.0f64..3.0, 0.0f64..3.0],
            k in 1usize..9,
            w in 0.0f64..3.0,
            changes in prop::collection::vec((0usize..700, 0u8..8), 0..40),
        ) {
            let mut f = KdForest::<3>::default();
            for (i, (p, a, b)) in pts.iter().enumerate() {
                f.insert(i as u32, *p, *a, *b);
            }
            for (i, b) in changes {
                let i = i % pts.len();
                pts[i].2 = f64::from(b) * 0.3;
                f.set_b(i as u32, pts[i].2);
            }
            prop_assert_eq!(f.len(), pts.len());
            let by_dist = brute_sorted(&pts, |p, _, _| dist2(p, &q).sqrt());
            let nearest = f.nearest(&q, (NONE, f64::INFINITY), None, &mut SearchScratch::default()).unwrap();
            prop_assert_eq!(nearest, (by_dist[0].1, by_dist[0].0));
            // Started from a known point: the same answer.
            let s = by_dist[by_dist.len() / 2];
            prop_assert_eq!(f.nearest(&q, (s.1, s.0), None, &mut SearchScratch::default()).unwrap(), nearest);
            // Best-first with a budget: exact when the trees hold at most that many leaves,
            // otherwise between the exact answer and the start.
            let levels_leaves = 2 * (pts.len() / 64);
            for budget in [1, 3, 20] {
                let (j, d) = f.nearest(&q, (s.1, s.0), Some(budget), &mut SearchScratch::default()).unwrap();
                prop_assert_eq!(d.to_bits(), dist2(&pts[j as usize].0, &q).sqrt().to_bits());
                prop_assert!(d >= nearest.1 && d <= s.0);
                if levels_leaves <= budget {
                    prop_assert_eq!((j, d), nearest);
                }
            }

            let skip = by_dist[0].1;
            let mut out = Vec::new();
            f.k_nearest(&q, k, skip, &mut out);
            let want: Vec<(f64, u32)> =
                by_dist.iter().copied().filter(|x| x.1 != skip).take(k).collect();
            prop_assert_eq!(&out, &want);
            // Budgeted: exact with room for every leaf; otherwise k real points, each no nearer
            // than the exact i-th.
            let mut sc = SearchScratch::default();
            f.k_nearest_budgeted(&q, k, skip, levels_leaves.max(1), &mut sc, &mut out);
            prop_assert_eq!(&out, &want);
            f.k_nearest_budgeted(&q, k, skip, 1, &mut sc, &mut out);
            prop_assert_eq!(out.len(), want.len());
            for (i, x) in out.iter().enumerate() {
                prop_assert!(x.1 != skip);
                prop_assert_eq!(x.0.to_bits(), dist2(&pts[x.1 as usize].0, &q).sqrt().to_bits());
                prop_assert!(x.0 >= want[i].0);
            }

            let mut least: Vec<(f64, u32, f64)> = Vec::new();
            f.least_a_plus_distance(&q, 1.0, w, k, &mut least);
            let want = brute_sorted(&pts, |p, a, _| a + w * dist2(p, &q).sqrt());
            let got: Vec<(f64, u32)> = least.iter().map(|x| (x.0, x.1)).collect();
            prop_assert_eq!(&got[..], &want[..k.min(want.len())]);
            for x in &least {
                prop_assert_eq!(x.2.to_bits(), dist2(&pts[x.1 as usize].0, &q).sqrt().to_bits());
            }

            let mut rev = Vec::new();
            f.within_own_b(&q, &mut rev);
            rev.sort_unstable();
            let want: Vec<u32> = (0..pts.len() as u32)
                .filter(|&i| dist2(&pts[i as usize].0, &q).sqrt() <= pts[i as usize].2)
                .collect();
            prop_assert_eq!(rev, want);
        }
    }

    #[test]
    fn a_repeated_or_reserved_id_is_refused() {
        let mut f = KdForest::<2>::default();
        assert!(f.insert(3, [1.0, 1.0], 0.0, 0.0));
        assert!(!f.insert(3, [5.0, 5.0], 0.0, 0.0));
        assert!(!f.insert(NONE, [5.0, 5.0], 0.0, 0.0));
        assert_eq!(f.len(), 1);
        assert_eq!(
            f.nearest(&[5.0, 5.0], (NONE, f64::INFINITY), None, &mut SearchScratch::default())
                .map(|x| x.0),
            Some(3)
        );
    }

    #[test]
    fn empty_forest_answers_nothing() {
        let f = KdForest::<2>::default();
        assert_eq!(
            f.nearest(&[0.0, 0.0], (NONE, f64::INFINITY), None, &mut SearchScratch::default()),
            None
        );
        let mut out = Vec::new();
        f.k_nearest(&[0.0, 0.0], 3, NONE, &mut out);
        assert!(out.is_empty());
    }

    /// Many identical points (clipped actions) are fine: no bucket overflows.
    #[test]
    fn thousands_of_identical_points() {
        let mut f = KdForest::<4>::default();
        for i in 0..5000u32 {
            f.insert(i, [6.0, -6.0, 6.0, 6.0], 1.0, 0.0);
        }
        f.insert(5000, [6.0, -6.0, 6.0, 5.0], 0.0, 0.0);
        assert_eq!(
            f.nearest(
                &[6.0, -6.0, 6.0, 6.0],
                (NONE, f64::INFINITY),
                None,
                &mut SearchScratch::default()
            ),
            Some((0, 0.0))
        );
        assert_eq!(
            f.nearest(
                &[6.0, -6.0, 6.0, 4.0],
                (NONE, f64::INFINITY),
                None,
                &mut SearchScratch::default()
            ),
            Some((5000, 1.0))
        );
        let mut out: Vec<(f64, u32, f64)> = Vec::new();
        f.least_a_plus_distance(&[6.0, -6.0, 6.0, 6.0], 1.0, 0.5, 2, &mut out);
        assert_eq!(out, vec![(0.5, 5000, 1.0), (1.0, 0, 0.0)]);
    }
}
