//! The learner's whole state as bytes: magic, format version, length, postcard payload and a
//! CRC-32 checksum. The table's indices and goodness are derived state: they are rebuilt on
//! load by replaying the entries in order, which gives the same values bit for bit.
//!
//! Layout (little endian): `b"GFILRNR\0"` (8 bytes), version u32, payload length u64, payload,
//! CRC-32 (IEEE) u32 of everything before it.
//!
//! Decoding checks the accidents (magic, version, length, checksum) and then the sense of what
//! was decoded, since a file can pass its checksum and still hold what no learner can have
//! written (a crafted file, or a bug elsewhere): the configuration and the bounds are validated
//! as [`Learner::new`] validates them, the iteration counter must equal the number of entries,
//! every entry's action must be finite and inside the bounds, a success must have a finite
//! result and a finite non-negative effort, a failure no result and an infinite effort, the
//! in-range flag must agree with the region, the sensitivity history must hold finite
//! non-negative values, no more per list than there are entries, the pending proposals' ids
//! must be increasing and no larger than executions plus pending allow, and the metadata must
//! be within [`limits::MAX_METADATA_BYTES`]. Each refusal is a typed error that names the entry
//! and the value.
//!
//! The checks run once, in one place ([`check_snapshot`]), on dimensions read from the state:
//! [`Learner::from_bytes`] first requires them to be its `N` and `M`, then builds the learner
//! from what passed; [`StateView::from_bytes`] reads a state of any shape through the same
//! checks, so that a tool can evaluate, inspect and export every state a learner can write.
//!
//! gfi-core touches no file; `gfi-experiments` writes these bytes to disk atomically.

use serde::{Deserialize, Serialize};

use crate::error::GfiError;
use crate::goal::Region;
use crate::learner::{Learner, LearnerConfig, Pending, check_setup};
use crate::limits;
use crate::plant::{ActionBounds, BoundsRecord};
use crate::query::{self, Penalty, Performance, Scored};
use crate::rng::RngState;
use crate::screen::RunningMedian;
use crate::table::{Entry, Origin};

/// Magic bytes at the start of a saved learner.
pub const MAGIC: [u8; 8] = *b"GFILRNR\0";
/// The format version this build writes and reads. 2: the screen configuration gained
/// `action_search`; 3: the penalty's effort weight, the screen's units, GFI's local-linear
/// source and goal candidates, the frontier goal choice and the `LocalLinear` origin; 4: the
/// pending proposal (ask/tell), the open-frontier goal choice and the screen's effort target;
/// 5: GFI's inside-goal choice, the lookup check of a pending trial and the learner's hole.
/// 6: the lookup check's accuracy. 7: the learner's metadata ([`Learner::set_metadata`]), an
/// optional text after the hole, at the payload's end. 8: a list of pending proposals instead
/// of at most one ([`Learner::propose_batch`]), each with its source entry and predicted
/// effort.
/// Version 7 is still read (its pending proposal, if any, becomes a list of one, without a
/// source or a prediction); older files are refused with `UnsupportedVersion`.
pub const FORMAT_VERSION: u32 = 8;
/// The oldest format version this build reads ([`FORMAT_VERSION`] is the newest).
pub const OLDEST_FORMAT_VERSION: u32 = 7;
const HEADER: usize = 8 + 4 + 8;

/// One stored entry as a saved state holds it, with the dimensions of the state: what
/// [`StateView::entries`] lists (an entry of a `Learner<N, M>`'s table with its goodness left
/// out, which is derived). In a view that decoded, `action` has the state's action dimension,
/// is finite and lies inside its bounds; a success has a finite `result` of the task dimension
/// and a finite effort ≥ 0; a failure no result and an effort of +∞; `in_range` agrees with
/// the region.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EntryView {
    /// The action, p_act.
    pub action: Vec<f64>,
    /// The task result, p_res; `None` when the plant failed.
    pub result: Option<Vec<f64>>,
    /// The control effort, p_eff (+∞ for a failure).
    pub effort: f64,
    /// Whether the result lies inside the desired region.
    pub in_range: bool,
    /// How the action was produced.
    pub origin: Origin,
}

#[derive(Serialize, Deserialize)]
struct PendingRecord {
    id: u64,
    action: Vec<f64>,
    origin: Origin,
    goal: Option<Vec<f64>>,
    log_p: Option<f64>,
    candidates: u64,
    nearest: Option<Option<(u64, f64)>>,
    checks_lookup: bool,
    source: Option<u64>,
    predicted_effort: Option<f64>,
}

#[derive(Serialize, Deserialize)]
struct Snapshot {
    task_dim: u32,
    action_dim: u32,
    config: LearnerConfig,
    bounds: BoundsRecord,
    iteration: u64,
    rng: RngState,
    sensitivity: Vec<RunningMedian>,
    entries: Vec<EntryView>,
    pending: Vec<PendingRecord>,
    hole: Option<Vec<f64>>,
    metadata: Option<String>,
}

/// A pending proposal as format version 7 holds it (no source, no prediction).
#[derive(Serialize, Deserialize)]
struct PendingRecordV7 {
    id: u64,
    action: Vec<f64>,
    origin: Origin,
    goal: Option<Vec<f64>>,
    log_p: Option<f64>,
    candidates: u64,
    nearest: Option<Option<(u64, f64)>>,
    checks_lookup: bool,
}

/// The snapshot of format version 7: at most one pending proposal.
#[derive(Serialize, Deserialize)]
struct SnapshotV7 {
    task_dim: u32,
    action_dim: u32,
    config: LearnerConfig,
    bounds: BoundsRecord,
    iteration: u64,
    rng: RngState,
    sensitivity: Vec<RunningMedian>,
    entries: Vec<EntryView>,
    pending: Option<PendingRecordV7>,
    hole: Option<Vec<f64>>,
    metadata: Option<String>,
}

impl SnapshotV7 {
    /// The current snapshot of a version-7 one. Version 7 wrote a pending proposal only as
    /// the next execution, so its id must be `iteration + 1` (`IterationMismatch` otherwise),
    /// as version 7's reader required.
    fn upgrade(self) -> Result<Snapshot, GfiError> {
        if let Some(p) = &self.pending
            && p.id != self.iteration.saturating_add(1)
        {
            return Err(GfiError::IterationMismatch { iteration: p.id, entries: self.iteration });
        }
        Ok(Snapshot {
            task_dim: self.task_dim,
            action_dim: self.action_dim,
            config: self.config,
            bounds: self.bounds,
            iteration: self.iteration,
            rng: self.rng,
            sensitivity: self.sensitivity,
            entries: self.entries,
            pending: self
                .pending
                .into_iter()
                .map(|p| PendingRecord {
                    id: p.id,
                    action: p.action,
                    origin: p.origin,
                    goal: p.goal,
                    log_p: p.log_p,
                    candidates: p.candidates,
                    nearest: p.nearest,
                    checks_lookup: p.checks_lookup,
                    source: None,
                    predicted_effort: None,
                })
                .collect(),
            hole: self.hole,
            metadata: self.metadata,
        })
    }
}

/// A decoded snapshot that passed every sense check ([`check_snapshot`]), with its bounds
/// validated: what a learner or a view is built from.
struct Checked {
    task_dim: usize,
    action_dim: usize,
    config: LearnerConfig,
    bounds: ActionBounds,
    iteration: u64,
    rng: RngState,
    sensitivity: Vec<RunningMedian>,
    entries: Vec<EntryView>,
    pending: Vec<PendingRecord>,
    hole: Option<Vec<f64>>,
    metadata: Option<String>,
}

impl<const N: usize, const M: usize> Learner<N, M> {
    /// The whole state as bytes (see the module docs for the layout).
    pub fn to_bytes(&self) -> Result<Vec<u8>, GfiError> {
        let snap = Snapshot {
            task_dim: N as u32,
            action_dim: M as u32,
            config: self.config.clone(),
            bounds: self.bounds.clone().into(),
            iteration: self.iteration,
            rng: RngState::capture(&self.rng),
            sensitivity: self.sensitivity.clone(),
            entries: self
                .table
                .entries()
                .iter()
                .map(|e| EntryView {
                    action: e.action.to_vec(),
                    result: e.result.map(|r| r.to_vec()),
                    effort: e.effort,
                    in_range: e.in_range,
                    origin: e.origin,
                })
                .collect(),
            pending: self
                .pending
                .iter()
                .map(|p| PendingRecord {
                    id: p.id,
                    action: p.action.to_vec(),
                    origin: p.origin,
                    goal: p.goal.map(|g| g.to_vec()),
                    log_p: p.log_p,
                    candidates: p.candidates as u64,
                    nearest: p.nearest.map(|n| n.map(|(j, d)| (j as u64, d))),
                    checks_lookup: p.checks_lookup,
                    source: p.source.map(|j| j as u64),
                    predicted_effort: p.predicted_effort,
                })
                .collect(),
            hole: self.hole.map(|g| g.to_vec()),
            metadata: self.metadata.clone(),
        };
        let payload =
            postcard::to_allocvec(&snap).map_err(|e| GfiError::Decode { reason: e.to_string() })?;
        let mut out = Vec::with_capacity(HEADER + payload.len() + 4);
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&payload);
        let crc = crc32fast::hash(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        Ok(out)
    }

    /// Rebuilds a learner from [`Learner::to_bytes`] output. Truncated, corrupted,
    /// future-version or senseless input (see the module docs) gives a typed error and nothing
    /// is loaded; so does a state of another shape (`DimensionMismatch`: read it with
    /// [`StateView::from_bytes`], or pick the shape with [`peek_header`]).
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, GfiError> {
        let snap = decode(bytes)?;
        if snap.task_dim as usize != N {
            return Err(GfiError::DimensionMismatch {
                what: "task dimension",
                expected: N,
                got: snap.task_dim as usize,
            });
        }
        if snap.action_dim as usize != M {
            return Err(GfiError::DimensionMismatch {
                what: "action dimension",
                expected: M,
                got: snap.action_dim as usize,
            });
        }
        let s = check_snapshot(snap)?;
        // Everything below was checked for these dimensions; the conversions cannot fail, and
        // would be typed errors if they did.
        let wrong = |what: &str| GfiError::Decode { reason: format!("{what} of the wrong length") };
        let mut learner = Learner::new(s.config, s.bounds)?;
        let count = s.entries.len();
        learner.table.try_reserve(count).map_err(|_| GfiError::TooLarge {
            what: "memory for the entries",
            requested: count as u128,
            limit: limits::MAX_ENTRIES as u128,
        })?;
        for rec in s.entries {
            let action: [f64; M] = rec.action.try_into().map_err(|_| wrong("action"))?;
            let result = match rec.result {
                Some(r) => Some(<[f64; N]>::try_from(r).map_err(|_| wrong("result"))?),
                None => None,
            };
            if result.is_some() {
                learner.effort_median.push(rec.effort);
            }
            learner.table.push(Entry {
                action,
                result,
                effort: rec.effort,
                goodness: 0.0,
                in_range: rec.in_range,
                origin: rec.origin,
            });
        }
        learner.iteration = s.iteration;
        learner.pending.reserve_exact(s.pending.len());
        for p in s.pending {
            learner.pending.push(Pending {
                id: p.id,
                action: p.action.try_into().map_err(|_| wrong("pending action"))?,
                origin: p.origin,
                goal: match p.goal {
                    Some(g) => Some(g.try_into().map_err(|_| wrong("pending goal"))?),
                    None => None,
                },
                log_p: p.log_p,
                candidates: p.candidates as usize,
                nearest: p.nearest.map(|n| n.map(|(j, d)| (j as usize, d))),
                checks_lookup: p.checks_lookup,
                source: p.source.map(|j| j as usize),
                predicted_effort: p.predicted_effort,
            });
        }
        if let Some(h) = s.hole {
            learner.hole = Some(h.try_into().map_err(|_| wrong("hole"))?);
        }
        learner.rng = s.rng.restore();
        learner.sensitivity = s.sensitivity;
        for m in &mut learner.sensitivity {
            m.rebuild();
        }
        learner.metadata = s.metadata;
        Ok(learner)
    }
}

/// A saved state read without its dimensions as types: any state a `Learner<N, M>` can write,
/// whatever its task dimension N and action dimension M, with the same checks as
/// [`Learner::from_bytes`] (the same errors, but for the shape, which is read rather than
/// required). It holds what a tool needs to evaluate, inspect and export a state — the
/// configuration, the bounds, the entries, the pending proposals' ids, the metadata — and can be
/// built only by decoding, so everything in it passed the checks. The generator, the
/// sensitivity history and the derived indices are not kept: a view cannot learn; its
/// best-entry queries scan the entries (O(entries) per goal) and answer as the learner's
/// indices do, to the bit.
#[derive(Debug, Clone, PartialEq)]
pub struct StateView {
    task_dim: usize,
    action_dim: usize,
    config: LearnerConfig,
    bounds: ActionBounds,
    iteration: u64,
    entries: Vec<EntryView>,
    pending: Vec<u64>,
    metadata: Option<String>,
}

impl StateView {
    /// Decodes and checks a state of any shape written by [`Learner::to_bytes`]: truncated,
    /// corrupted, other-version or senseless input gives the typed error
    /// [`Learner::from_bytes`] gives. Nothing is allocated beyond the decoded payload.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, GfiError> {
        let s = check_snapshot(decode(bytes)?)?;
        Ok(Self {
            task_dim: s.task_dim,
            action_dim: s.action_dim,
            config: s.config,
            bounds: s.bounds,
            iteration: s.iteration,
            entries: s.entries,
            pending: s.pending.iter().map(|p| p.id).collect(),
            metadata: s.metadata,
        })
    }

    /// The task dimension N of the learner that wrote the state.
    pub fn task_dim(&self) -> usize {
        self.task_dim
    }

    /// The action dimension M of the learner that wrote the state.
    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// The learner's configuration (valid for this shape, as [`Learner::new`] requires).
    pub fn config(&self) -> &LearnerConfig {
        &self.config
    }

    /// The action bounds (lower and upper corners of `action_dim` components).
    pub fn bounds(&self) -> &ActionBounds {
        &self.bounds
    }

    /// Iterations (executions) the learner had done: the number of entries.
    pub fn iteration(&self) -> u64 {
        self.iteration
    }

    /// Every stored entry in execution order (failures included).
    pub fn entries(&self) -> &[EntryView] {
        &self.entries
    }

    /// Number of entries with a result.
    pub fn successes(&self) -> usize {
        self.entries.iter().filter(|e| e.result.is_some()).count()
    }

    /// The id of the oldest proposal waiting for its outcome ([`Learner::pending`]), if any.
    pub fn pending_id(&self) -> Option<u64> {
        self.pending.first().copied()
    }

    /// The ids of every proposal waiting for its outcome, oldest first
    /// ([`Learner::pending_proposals`]).
    pub fn pending_ids(&self) -> &[u64] {
        &self.pending
    }

    /// The learner's metadata ([`Learner::set_metadata`]), if any.
    pub fn metadata(&self) -> Option<&str> {
        self.metadata.as_deref()
    }

    /// The evaluation grid over the state's region with `counts[k]` goals along task
    /// dimension k: [`query::grid`] for this state's task dimension ([`query::grid_of`]).
    /// `DimensionMismatch` unless there is one count per task dimension; the grid's own errors
    /// otherwise.
    pub fn grid(&self, counts: &[usize]) -> Result<Vec<Vec<f64>>, GfiError> {
        if counts.len() != self.task_dim {
            return Err(GfiError::DimensionMismatch {
                what: "grid counts",
                expected: self.task_dim,
                got: counts.len(),
            });
        }
        query::grid_of(&self.config.region, counts)
    }

    /// The entry with the lowest penalty for `goal`: what [`query::best_entry`] answers on the
    /// learner's table, to the bit. `DimensionMismatch` for a goal of another length than the
    /// task dimension, `NonFinite` for a NaN or infinite component, `EmptyTable` without a
    /// successful entry, `InvalidConfig` for a penalty no learner accepts
    /// ([`Penalty::validate`]).
    pub fn best_entry(&self, goal: &[f64], penalty: &Penalty) -> Result<Scored, GfiError> {
        let mut found = None;
        // A grid of one goal: the same checks, in the same order, as a performance.
        self.best_over(std::slice::from_ref(&goal), penalty, |s| found = Some(s))?;
        found.ok_or(GfiError::EmptyTable)
    }

    /// The best-entry performance over `goals` (mean penalty, error and effort of each goal's
    /// lowest-penalty entry): what [`query::performance`] computes on the learner's table for
    /// the same goals, to the bit (the same loop over the goals, with the index's search
    /// replaced by a scan that gives its answers). Errors: an empty goal list
    /// (`InvalidConfig`), a goal of another length than the task dimension
    /// (`DimensionMismatch`), a NaN or infinite goal component (`NonFinite`), no successful
    /// entry (`EmptyTable`), a penalty no learner accepts (`InvalidConfig`,
    /// [`Penalty::validate`]).
    pub fn performance<G: AsRef<[f64]>>(
        &self,
        goals: &[G],
        penalty: &Penalty,
    ) -> Result<Performance, GfiError> {
        self.best_over(goals, penalty, |_| ())
    }

    /// [`StateView::performance`], handing each goal's best entry to `seen` as well.
    fn best_over<G: AsRef<[f64]>>(
        &self,
        goals: &[G],
        penalty: &Penalty,
        mut seen: impl FnMut(Scored),
    ) -> Result<Performance, GfiError> {
        penalty.validate()?;
        let scan = |goal: &[f64]| {
            let entries = self.entries.iter().map(|e| (e.effort, e.result.as_deref()));
            query::least_penalty_scan(entries, goal, penalty)
        };
        query::mean_best(goals, self.task_dim, |g| {
            let s = scan(g.as_ref())?;
            seen(s);
            self.entries.get(s.index).map(|e| (s, e.effort))
        })
    }
}

/// What a saved state's header says, read (after its checks) without building the learner.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateHeader {
    /// Format version.
    pub version: u32,
    /// Task dimension N of the saved learner.
    pub task_dim: usize,
    /// Action dimension M of the saved learner.
    pub action_dim: usize,
}

/// Checks magic, version, length and checksum of a saved state and reads its dimensions, so
/// that a caller holding learners of several shapes can pick the right `Learner<N, M>` once
/// (instead of trying one and misreading its refusal). The rest is checked by
/// [`Learner::from_bytes`] (or [`StateView::from_bytes`], which reads any shape).
pub fn peek_header(bytes: &[u8]) -> Result<StateHeader, GfiError> {
    let (version, payload) = checked_payload(bytes)?;
    // The snapshot starts with the two dimensions, so decoding them alone reads its prefix.
    let ((task_dim, action_dim), _) = postcard::take_from_bytes::<(u32, u32)>(payload)
        .map_err(|e| GfiError::Decode { reason: e.to_string() })?;
    Ok(StateHeader { version, task_dim: task_dim as usize, action_dim: action_dim as usize })
}

/// `TooLarge` (with the length in bytes) for metadata beyond [`limits::MAX_METADATA_BYTES`]:
/// the one rule of [`Learner::set_metadata`] and of decoding.
pub(crate) fn check_metadata(metadata: Option<&str>) -> Result<(), GfiError> {
    let len = metadata.map_or(0, str::len);
    limits::at_most("metadata bytes", len, limits::MAX_METADATA_BYTES)
}

/// The snapshot of a state whose magic, version, length and checksum are right (a version-7
/// state upgraded, [`SnapshotV7::upgrade`]).
fn decode(bytes: &[u8]) -> Result<Snapshot, GfiError> {
    let decode_error = |e: postcard::Error| GfiError::Decode { reason: e.to_string() };
    match checked_payload(bytes)? {
        (FORMAT_VERSION, payload) => postcard::from_bytes(payload).map_err(decode_error),
        (_, payload) => {
            postcard::from_bytes::<SnapshotV7>(payload).map_err(decode_error)?.upgrade()
        }
    }
}

/// The format version and the payload of a state whose magic, version (from
/// [`OLDEST_FORMAT_VERSION`] to [`FORMAT_VERSION`]), length and checksum are right.
fn checked_payload(bytes: &[u8]) -> Result<(u32, &[u8]), GfiError> {
    if bytes.len() < 8 || bytes[..8] != MAGIC {
        return Err(GfiError::BadMagic);
    }
    if bytes.len() < HEADER {
        return Err(GfiError::Truncated { expected: HEADER as u64 + 4, got: bytes.len() as u64 });
    }
    let version = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if !(OLDEST_FORMAT_VERSION..=FORMAT_VERSION).contains(&version) {
        return Err(GfiError::UnsupportedVersion { found: version, supported: FORMAT_VERSION });
    }
    let mut len8 = [0u8; 8];
    len8.copy_from_slice(&bytes[12..20]);
    let len = u64::from_le_bytes(len8);
    let expected = (HEADER as u64).saturating_add(len).saturating_add(4);
    if (bytes.len() as u64) < expected {
        return Err(GfiError::Truncated { expected, got: bytes.len() as u64 });
    }
    if (bytes.len() as u64) > expected {
        return Err(GfiError::Decode {
            reason: format!("{} trailing bytes", bytes.len() as u64 - expected),
        });
    }
    let body_end = HEADER + len as usize;
    let stored = u32::from_le_bytes([
        bytes[body_end],
        bytes[body_end + 1],
        bytes[body_end + 2],
        bytes[body_end + 3],
    ]);
    let computed = crc32fast::hash(&bytes[..body_end]);
    if stored != computed {
        return Err(GfiError::ChecksumMismatch { stored, computed });
    }
    Ok((version, &bytes[HEADER..body_end]))
}

/// Every sense check of a decoded snapshot (see the module docs), on the dimensions it states,
/// in a fixed order (so the first fault found is the one reported): the sensitivity lists'
/// count, the bounds, the configuration ([`check_setup`], what [`Learner::new`] checks), the
/// entry count and the iteration counter, the sensitivity values, each entry in order, the
/// pending proposal, the hole, the metadata.
fn check_snapshot(snap: Snapshot) -> Result<Checked, GfiError> {
    let (n, m) = (snap.task_dim as usize, snap.action_dim as usize);
    if snap.sensitivity.len() != n.saturating_add(1) {
        return Err(GfiError::Decode { reason: "sensitivity list has the wrong length".into() });
    }
    let bounds = ActionBounds::new(snap.bounds.lower, snap.bounds.upper)?;
    check_setup(&snap.config, &bounds, n, m)?;
    let count = snap.entries.len();
    limits::at_most("entries in the state", count, limits::MAX_ENTRIES)?;
    if snap.iteration != count as u64 {
        return Err(GfiError::IterationMismatch {
            iteration: snap.iteration,
            entries: count as u64,
        });
    }
    for (list, median) in snap.sensitivity.iter().enumerate() {
        check_sensitivity(list, median.values(), count)?;
    }
    for (i, e) in snap.entries.iter().enumerate() {
        check_entry(i, e, n, m, &bounds, &snap.config.region)?;
    }
    check_pending_list(&snap.pending, snap.iteration)?;
    for p in &snap.pending {
        check_pending(p, n, m, &bounds, &snap.entries)?;
    }
    if let Some(h) = &snap.hole {
        let bad = |reason: &str| GfiError::Decode { reason: format!("hole: {reason}") };
        if h.len() != n {
            return Err(bad("wrong dimension"));
        }
        if h.iter().any(|v| !v.is_finite()) {
            return Err(bad("not finite"));
        }
    }
    check_metadata(snap.metadata.as_deref())?;
    Ok(Checked {
        task_dim: n,
        action_dim: m,
        config: snap.config,
        bounds,
        iteration: snap.iteration,
        rng: snap.rng,
        sensitivity: snap.sensitivity,
        entries: snap.entries,
        pending: snap.pending,
        hole: snap.hole,
        metadata: snap.metadata,
    })
}

/// The sense checks of sensitivity list `list` in a state of `entries` entries: finite values
/// ≥ 0, no more than one per entry.
fn check_sensitivity(list: usize, values: &[f64], entries: usize) -> Result<(), GfiError> {
    if let Some(&last) = values.last().filter(|_| values.len() > entries) {
        return Err(GfiError::InvalidSensitivity {
            list,
            index: values.len() - 1,
            value: last,
            reason: "more values than entries",
        });
    }
    if let Some((index, &value)) =
        values.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v >= 0.0))
    {
        return Err(GfiError::InvalidSensitivity {
            list,
            index,
            value,
            reason: "must be finite and >= 0",
        });
    }
    Ok(())
}

/// The sense checks of the ids of the pending proposals of a state with `iteration`
/// executions: at most [`limits::MAX_PENDING`] (`TooLarge`), strictly increasing from 1 or
/// more (`Decode`), the last at most `iteration + count` (`IterationMismatch`: every proposal
/// adds one to executions plus pending, every record keeps the sum, so no issued id is
/// larger; with one pending, ids were issued in turn and it is `iteration + 1` or less).
fn check_pending_list(pending: &[PendingRecord], iteration: u64) -> Result<(), GfiError> {
    limits::at_most("pending proposals in the state", pending.len(), limits::MAX_PENDING)?;
    let bad = |reason: &str| GfiError::Decode { reason: format!("pending proposals: {reason}") };
    if pending.first().is_some_and(|p| p.id == 0) {
        return Err(bad("an id of 0"));
    }
    if pending.windows(2).any(|w| w[0].id >= w[1].id) {
        return Err(bad("ids not strictly increasing"));
    }
    if let Some(last) = pending.last()
        && last.id > iteration.saturating_add(pending.len() as u64)
    {
        return Err(GfiError::IterationMismatch { iteration: last.id, entries: iteration });
    }
    Ok(())
}

/// The sense checks of a decoded pending proposal: a finite action of `m` components inside
/// the bounds, a finite goal of `n`, a log probability ≤ 0, a count within its limit, a lookup
/// check only with a goal, a known nearest entry and a known source entry with a result (the
/// nearest at a finite distance ≥ 0), a finite predicted effort.
fn check_pending(
    p: &PendingRecord,
    n: usize,
    m: usize,
    bounds: &ActionBounds,
    entries: &[EntryView],
) -> Result<(), GfiError> {
    let bad =
        |reason: &str| GfiError::Decode { reason: format!("pending proposal {}: {reason}", p.id) };
    let known = |j: u64| {
        usize::try_from(j).ok().and_then(|j| entries.get(j)).is_some_and(|e| e.result.is_some())
    };
    if p.action.len() != m {
        return Err(bad("action of the wrong length"));
    }
    if p.action.iter().any(|v| !v.is_finite()) || !bounds.contains(&p.action) {
        return Err(bad("action not finite or outside the bounds"));
    }
    if let Some(g) = &p.goal {
        if g.len() != n {
            return Err(bad("goal of the wrong length"));
        }
        if g.iter().any(|v| !v.is_finite()) {
            return Err(bad("goal not finite"));
        }
    }
    if p.log_p.is_some_and(|l| l.is_nan() || l > 0.0) {
        return Err(bad("log probability NaN or above 0"));
    }
    if p.candidates > limits::MAX_CANDIDATES as u64 {
        return Err(bad("candidate count beyond its limit"));
    }
    if p.checks_lookup && p.goal.is_none() {
        return Err(bad("a lookup check without a goal"));
    }
    if let Some(Some((j, d))) = p.nearest
        && !(known(j) && d.is_finite() && d >= 0.0)
    {
        return Err(bad("nearest entry unknown, failed, or at a bad distance"));
    }
    if p.source.is_some_and(|j| !known(j)) {
        return Err(bad("source entry unknown or failed"));
    }
    if p.predicted_effort.is_some_and(|e| !e.is_finite()) {
        return Err(bad("predicted effort not finite"));
    }
    Ok(())
}

/// The sense checks of decoded entry `i` of a state with task dimension `n` and action
/// dimension `m` (see the module docs): the lengths (`Decode`), then the values
/// (`InvalidEntry`).
fn check_entry(
    i: usize,
    e: &EntryView,
    n: usize,
    m: usize,
    bounds: &ActionBounds,
    region: &Region,
) -> Result<(), GfiError> {
    if e.action.len() != m {
        return Err(GfiError::Decode { reason: format!("entry {i}: action of the wrong length") });
    }
    if e.result.as_ref().is_some_and(|r| r.len() != n) {
        return Err(GfiError::Decode { reason: format!("entry {i}: result of the wrong length") });
    }
    let bad = |field, value, reason| GfiError::InvalidEntry { entry: i, field, value, reason };
    if let Some(&v) = e.action.iter().find(|v| !v.is_finite()) {
        return Err(bad("action", v, "must be finite"));
    }
    let outside = e
        .action
        .iter()
        .zip(bounds.lower().iter().zip(bounds.upper()))
        .find(|&(a, (lo, hi))| a < lo || a > hi);
    if let Some((&a, _)) = outside {
        return Err(bad("action", a, "lies outside the action bounds"));
    }
    match &e.result {
        Some(r) => {
            if let Some(&v) = r.iter().find(|v| !v.is_finite()) {
                return Err(bad("result", v, "must be finite"));
            }
            if !(e.effort.is_finite() && e.effort >= 0.0) {
                return Err(bad("effort", e.effort, "of a success must be finite and >= 0"));
            }
        }
        None => {
            if e.effort != f64::INFINITY {
                return Err(bad("effort", e.effort, "of a failure must be +inf"));
            }
        }
    }
    let in_range = e.result.as_ref().is_some_and(|r| region.contains(r));
    if e.in_range != in_range {
        return Err(bad("in_range", f64::from(u8::from(e.in_range)), "disagrees with the region"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    //! Files that pass the checksum but hold what no learner writes: each is refused with a
    //! typed error naming the value. The snapshots are crafted through the private format, as
    //! an attacker or a buggy writer would produce them, and framed with a valid checksum.
    use super::*;
    use crate::learner::{GfiConfig, Method};
    use crate::plant::{Outcome, Plant, PlantFailure};
    use crate::{GoalChoice, Region};

    struct Sum;
    impl Plant<1, 3> for Sum {
        fn bounds(&self) -> ActionBounds {
            ActionBounds::uniform(3, -1.0, 1.0).unwrap()
        }
        fn execute(&mut self, a: &[f64; 3]) -> Result<Outcome<1>, PlantFailure> {
            if a[0] > 0.9 {
                return Err(PlantFailure { reason: "too far".into() });
            }
            Ok(Outcome { result: [a.iter().sum()], effort: a.iter().map(|v| v * v).sum() })
        }
    }

    fn valid() -> Learner<1, 3> {
        let cfg = LearnerConfig::new(
            Method::Gfi(GfiConfig::default()),
            Region::new(vec![-2.0], vec![2.0]),
            5,
        );
        let mut l = Learner::new(cfg, Sum.bounds()).unwrap();
        l.seed(&mut Sum, &[[0.1, 0.0, 0.0], [0.95, 0.2, 0.0], [-0.3, 0.1, 0.2]]).unwrap();
        l.run(&mut Sum, 30).unwrap();
        l
    }

    fn snapshot(bytes: &[u8]) -> Snapshot {
        postcard::from_bytes(checked_payload(bytes).unwrap().1).unwrap()
    }

    fn frame(snap: &Snapshot) -> Vec<u8> {
        frame_as(snap, FORMAT_VERSION)
    }

    /// `snap` framed as a state of format `version`.
    fn frame_as<S: Serialize>(snap: &S, version: u32) -> Vec<u8> {
        let payload = postcard::to_allocvec(snap).unwrap();
        let mut out = Vec::new();
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&version.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&payload);
        let crc = crc32fast::hash(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }

    /// The typed decoder's refusal of a crafted state, which the view shares.
    fn refused(edit: impl FnOnce(&mut Snapshot)) -> GfiError {
        let mut s = snapshot(&valid().to_bytes().unwrap());
        edit(&mut s);
        refused_alike(&frame(&s))
    }

    /// Both decoders refuse `bytes`, with the same error.
    fn refused_alike(bytes: &[u8]) -> GfiError {
        let e = Learner::<1, 3>::from_bytes(bytes).expect_err("a crafted state was loaded");
        let v = StateView::from_bytes(bytes).expect_err("a crafted state was viewed");
        // As text: an error may carry a NaN, which equals nothing.
        assert_eq!(format!("{v:?}"), format!("{e:?}"), "the view checks as the learner does");
        e
    }

    fn first_success(s: &Snapshot) -> usize {
        s.entries.iter().position(|e| e.result.is_some()).unwrap()
    }

    #[test]
    fn the_framing_helper_reproduces_a_valid_file() {
        let bytes = valid().to_bytes().unwrap();
        assert_eq!(frame(&snapshot(&bytes)), bytes);
        assert!(Learner::<1, 3>::from_bytes(&bytes).is_ok());
        assert!(StateView::from_bytes(&bytes).is_ok());
        // The fixture has a failed entry, so both branches of the entry check run.
        assert!(snapshot(&bytes).entries.iter().any(|e| e.result.is_none()));
        let h = peek_header(&bytes).unwrap();
        assert_eq!((h.task_dim, h.action_dim, h.version), (1, 3, FORMAT_VERSION));
    }

    #[test]
    fn non_finite_or_negative_efforts_are_refused() {
        for bad in [f64::NAN, -1.0, f64::NEG_INFINITY, f64::INFINITY] {
            let e = refused(|s| {
                let i = first_success(s);
                s.entries[i].effort = bad;
            });
            assert!(
                matches!(e, GfiError::InvalidEntry { field: "effort", value, .. } if value.to_bits() == bad.to_bits()),
                "{bad}: {e:?}"
            );
        }
        // A failure must carry +inf.
        let e = refused(|s| {
            let i = s.entries.iter().position(|e| e.result.is_none()).unwrap();
            s.entries[i].effort = 3.0;
        });
        assert!(matches!(e, GfiError::InvalidEntry { field: "effort", value: 3.0, .. }), "{e:?}");
    }

    #[test]
    fn non_finite_or_out_of_bounds_actions_and_results_are_refused() {
        let e = refused(|s| s.entries[4].action[1] = f64::NAN);
        assert!(matches!(e, GfiError::InvalidEntry { entry: 4, field: "action", .. }), "{e:?}");
        let e = refused(|s| s.entries[2].action[2] = 1.5);
        assert!(
            matches!(e, GfiError::InvalidEntry { entry: 2, field: "action", value: 1.5, .. }),
            "{e:?}"
        );
        let e = refused(|s| {
            let i = first_success(s);
            s.entries[i].result = Some(vec![f64::INFINITY]);
        });
        assert!(matches!(e, GfiError::InvalidEntry { field: "result", .. }), "{e:?}");
        let e = refused(|s| {
            let i = first_success(s);
            s.entries[i].in_range = !s.entries[i].in_range;
        });
        assert!(matches!(e, GfiError::InvalidEntry { field: "in_range", .. }), "{e:?}");
        let e = refused(|s| s.entries[0].action.push(0.0));
        assert!(matches!(e, GfiError::Decode { .. }), "{e:?}");
    }

    #[test]
    fn an_iteration_count_that_disagrees_with_the_entries_is_refused() {
        let e = refused(|s| s.iteration += 1);
        assert_eq!(e, GfiError::IterationMismatch { iteration: 34, entries: 33 });
        let e = refused(|s| s.iteration = u64::MAX);
        assert!(matches!(e, GfiError::IterationMismatch { .. }), "{e:?}");
    }

    #[test]
    fn absurd_configurations_are_refused() {
        let e = refused(|s| {
            if let Method::Gfi(g) = &mut s.config.method {
                g.local_candidates = 100_000_000_000;
            }
        });
        assert!(matches!(e, GfiError::TooLarge { what: "candidates per iteration", .. }), "{e:?}");
        let e = refused(|s| {
            if let Method::Gfi(g) = &mut s.config.method {
                g.local_candidates = usize::MAX;
                g.combination_candidates = 2;
            }
        });
        assert!(matches!(e, GfiError::TooLarge { .. }), "{e:?}");
        let e = refused(|s| s.config.goodness_k = usize::MAX);
        assert!(matches!(e, GfiError::TooLarge { what: "goodness_k", .. }), "{e:?}");
        let e = refused(|s| s.config.penalty.error_weight = f64::NAN);
        assert!(matches!(e, GfiError::InvalidConfig { name: "error_weight", .. }), "{e:?}");
        let e = refused(|s| {
            s.config.goal = GoalChoice::RangeExpansion { axis: 7, step_fraction: 0.1 };
        });
        assert!(matches!(e, GfiError::DimensionMismatch { .. }), "{e:?}");
        let e = refused(|s| s.config.region = Region::new(vec![f64::NAN], vec![1.0]));
        assert!(matches!(e, GfiError::NonFinite { .. }), "{e:?}");
    }

    #[test]
    fn a_pending_proposal_is_checked_on_decoding() {
        let mut l = valid();
        let p = l.propose(&Sum).unwrap();
        let bytes = l.to_bytes().unwrap();
        assert_eq!(Learner::<1, 3>::from_bytes(&bytes).unwrap().pending(), Some(p));
        let refused_pending = |edit: &dyn Fn(&mut PendingRecord)| {
            let mut s = snapshot(&bytes);
            edit(s.pending.first_mut().unwrap());
            refused_alike(&frame(&s))
        };
        assert!(matches!(refused_pending(&|p| p.id += 1), GfiError::IterationMismatch { .. }));
        for e in [
            refused_pending(&|p| p.action[0] = 7.0),
            refused_pending(&|p| p.action[1] = f64::NAN),
            refused_pending(&|p| p.action.push(0.0)),
            refused_pending(&|p| p.goal = Some(vec![f64::INFINITY])),
            refused_pending(&|p| p.log_p = Some(f64::NAN)),
            refused_pending(&|p| p.nearest = Some(Some((9999, 0.1)))),
            refused_pending(&|p| p.candidates = u64::MAX),
        ] {
            assert!(matches!(e, GfiError::Decode { .. }), "{e:?}");
        }
    }

    /// [`valid`] with three proposals pending, the second of four recorded before the others.
    fn with_batch() -> Learner<1, 3> {
        let mut l = valid();
        let b = l.propose_batch(&Sum, 4).unwrap();
        l.record(b[1].id, Sum.execute(&b[1].action)).unwrap();
        l
    }

    #[test]
    fn a_list_of_pending_proposals_is_checked_on_decoding() {
        let l = with_batch();
        let bytes = l.to_bytes().unwrap();
        let back = Learner::<1, 3>::from_bytes(&bytes).unwrap();
        assert_eq!(back.pending_proposals(), l.pending_proposals());
        assert_eq!(back.pending_proposals().iter().map(|p| p.id).collect::<Vec<_>>(), [34, 36, 37]);
        let iteration = snapshot(&bytes).iteration;
        assert_eq!(iteration, 34);
        let refused_list = |edit: &dyn Fn(&mut Vec<PendingRecord>)| {
            let mut s = snapshot(&bytes);
            edit(&mut s.pending);
            refused_alike(&frame(&s))
        };
        let decode = |e: GfiError| matches!(e, GfiError::Decode { .. });
        assert!(decode(refused_list(&|p| p.swap(0, 1))), "ids out of order");
        assert!(decode(refused_list(&|p| p[1].id = p[0].id)), "an id twice");
        assert!(decode(refused_list(&|p| p[0].id = 0)), "id 0");
        // The last id at most executions plus pending (34 + 3 = 37, as here).
        assert_eq!(
            refused_list(&|p| p[2].id = 38),
            GfiError::IterationMismatch { iteration: 38, entries: 34 }
        );
        let failed = snapshot(&bytes).entries.iter().position(|e| e.result.is_none()).unwrap();
        for e in [
            refused_list(&|p| p[1].source = Some(9999)),
            refused_list(&|p| p[1].source = Some(failed as u64)),
            refused_list(&|p| p[2].predicted_effort = Some(f64::NAN)),
            refused_list(&|p| p[2].predicted_effort = Some(f64::INFINITY)),
            refused_list(&|p| p[0].action[2] = -3.0),
        ] {
            assert!(decode(e.clone()), "{e:?}");
        }
        let e = refused_list(&|p| {
            let one = || PendingRecord {
                id: 0,
                action: vec![0.0; 3],
                origin: Origin::Random,
                goal: None,
                log_p: None,
                candidates: 0,
                nearest: None,
                checks_lookup: false,
                source: None,
                predicted_effort: None,
            };
            p.clear();
            p.extend((1..=limits::MAX_PENDING as u64 + 1).map(|id| PendingRecord { id, ..one() }));
        });
        assert!(
            matches!(e, GfiError::TooLarge { what: "pending proposals in the state", .. }),
            "{e:?}"
        );
        // Well-formed edits load: a smaller id, which answers out of order leave behind.
        let mut s = snapshot(&bytes);
        s.pending[0].id = 3;
        assert!(Learner::<1, 3>::from_bytes(&frame(&s)).is_ok());
    }

    /// `bytes` as version 7 wrote them: the pending proposal, if any, without a source or a
    /// prediction, edited by `edit`.
    fn as_version_7(bytes: &[u8], edit: &dyn Fn(&mut SnapshotV7)) -> Vec<u8> {
        let s = snapshot(bytes);
        assert!(s.pending.len() <= 1, "version 7 held at most one pending proposal");
        let mut old = SnapshotV7 {
            task_dim: s.task_dim,
            action_dim: s.action_dim,
            config: s.config,
            bounds: s.bounds,
            iteration: s.iteration,
            rng: s.rng,
            sensitivity: s.sensitivity,
            entries: s.entries,
            pending: s.pending.into_iter().next().map(|p| PendingRecordV7 {
                id: p.id,
                action: p.action,
                origin: p.origin,
                goal: p.goal,
                log_p: p.log_p,
                candidates: p.candidates,
                nearest: p.nearest,
                checks_lookup: p.checks_lookup,
            }),
            hole: s.hole,
            metadata: s.metadata,
        };
        edit(&mut old);
        frame_as(&old, 7)
    }

    #[test]
    fn version_7_states_are_read_with_version_7s_rule_for_the_pending_id() {
        let mut l = valid();
        // Without a pending proposal the two versions' payloads are the same bytes.
        let plain = l.to_bytes().unwrap();
        let old = as_version_7(&plain, &|_| ());
        assert_eq!(old[20..old.len() - 4], plain[20..plain.len() - 4]);
        assert_eq!(peek_header(&old).unwrap().version, 7);
        assert_eq!(Learner::<1, 3>::from_bytes(&old).unwrap().to_bytes().unwrap(), plain);
        // With one: the proposal without its source.
        let p = l.propose(&Sum).unwrap();
        let bytes = l.to_bytes().unwrap();
        let old = as_version_7(&bytes, &|_| ());
        let loaded = Learner::<1, 3>::from_bytes(&old).unwrap();
        assert_eq!(loaded.pending(), Some(crate::Proposal { source: None, ..p }));
        assert_eq!(StateView::from_bytes(&old).unwrap().pending_ids(), [p.id]);
        // Version 7 wrote a pending proposal only as the next execution; another id is
        // refused, as version 7 refused it (version 8 takes a smaller one).
        let e = refused_alike(&as_version_7(&bytes, &|s| s.pending.as_mut().unwrap().id -= 1));
        assert_eq!(e, GfiError::IterationMismatch { iteration: p.id - 1, entries: p.id - 1 });
        let e = refused_alike(&as_version_7(&bytes, &|s| s.pending.as_mut().unwrap().id += 1));
        assert_eq!(e, GfiError::IterationMismatch { iteration: p.id + 1, entries: p.id - 1 });
        // The other checks are version 8's.
        let e = refused_alike(&as_version_7(&bytes, &|s| {
            s.pending.as_mut().unwrap().action[0] = f64::NAN;
        }));
        assert!(matches!(e, GfiError::Decode { .. }), "{e:?}");
        // Versions before 7 are refused unread.
        let mut v6 = old.clone();
        v6[8..12].copy_from_slice(&6u32.to_le_bytes());
        assert_eq!(
            Learner::<1, 3>::from_bytes(&v6).unwrap_err(),
            GfiError::UnsupportedVersion { found: 6, supported: FORMAT_VERSION }
        );
    }

    #[test]
    fn bounds_and_sensitivities_are_checked_on_decoding() {
        let e = refused(|s| s.bounds.lower[0] = 5.0);
        assert_eq!(e, GfiError::InvalidBounds { index: 0, lower: 5.0, upper: 1.0 });
        let e = refused(|s| s.bounds.upper[2] = f64::NAN);
        assert!(matches!(e, GfiError::NonFinite { what: "upper action bound", index: 2, .. }));
        let e = refused(|s| s.bounds.upper.pop().map(|_| ()).unwrap_or(()));
        assert!(matches!(e, GfiError::DimensionMismatch { .. }), "{e:?}");

        let e = refused(|s| s.sensitivity[0].push_raw(f64::NAN));
        assert!(matches!(e, GfiError::InvalidSensitivity { list: 0, .. }), "{e:?}");
        let e = refused(|s| {
            for _ in 0..40 {
                s.sensitivity[1].push_raw(1.0);
            }
        });
        assert!(
            matches!(
                e,
                GfiError::InvalidSensitivity { list: 1, reason: "more values than entries", .. }
            ),
            "{e:?}"
        );
        let e = refused(|s| {
            s.sensitivity.pop();
        });
        assert!(matches!(e, GfiError::Decode { .. }), "{e:?}");
    }
}
