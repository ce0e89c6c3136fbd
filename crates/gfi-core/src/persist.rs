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
//! in-range flag must agree with the region, and the sensitivity history must hold finite
//! non-negative values, no more per list than there are entries. Each refusal is a typed error
//! that names the entry and the value.
//!
//! gfi-core touches no file; `gfi-experiments` writes these bytes to disk atomically.

use serde::{Deserialize, Serialize};

use crate::error::GfiError;
use crate::learner::{Learner, LearnerConfig};
use crate::limits;
use crate::plant::{ActionBounds, BoundsRecord};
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
/// 6: the lookup check's accuracy.
/// Older files are refused with `UnsupportedVersion`.
pub const FORMAT_VERSION: u32 = 6;
const HEADER: usize = 8 + 4 + 8;

#[derive(Serialize, Deserialize)]
struct EntryRecord {
    action: Vec<f64>,
    result: Option<Vec<f64>>,
    effort: f64,
    in_range: bool,
    origin: Origin,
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
    entries: Vec<EntryRecord>,
    pending: Option<PendingRecord>,
    hole: Option<Vec<f64>>,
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
                .map(|e| EntryRecord {
                    action: e.action.to_vec(),
                    result: e.result.map(|r| r.to_vec()),
                    effort: e.effort,
                    in_range: e.in_range,
                    origin: e.origin,
                })
                .collect(),
            pending: self.pending.as_ref().map(|p| PendingRecord {
                id: p.id,
                action: p.action.to_vec(),
                origin: p.origin,
                goal: p.goal.map(|g| g.to_vec()),
                log_p: p.log_p,
                candidates: p.candidates as u64,
                nearest: p.nearest.map(|n| n.map(|(j, d)| (j as u64, d))),
                checks_lookup: p.checks_lookup,
            }),
            hole: self.hole.map(|g| g.to_vec()),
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
    /// is loaded.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, GfiError> {
        let payload = checked_payload(bytes)?;
        let snap: Snapshot = postcard::from_bytes(payload)
            .map_err(|e| GfiError::Decode { reason: e.to_string() })?;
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
        if snap.sensitivity.len() != N + 1 {
            return Err(GfiError::Decode {
                reason: "sensitivity list has the wrong length".into(),
            });
        }
        let bounds = ActionBounds::new(snap.bounds.lower, snap.bounds.upper)?;
        let mut learner = Learner::new(snap.config, bounds)?;
        let count = snap.entries.len();
        limits::at_most("entries in the state", count, limits::MAX_ENTRIES)?;
        if snap.iteration != count as u64 {
            return Err(GfiError::IterationMismatch {
                iteration: snap.iteration,
                entries: count as u64,
            });
        }
        for (list, m) in snap.sensitivity.iter().enumerate() {
            if m.len() > count {
                return Err(GfiError::InvalidSensitivity {
                    list,
                    index: m.len() - 1,
                    value: m.values()[m.len() - 1],
                    reason: "more values than entries",
                });
            }
            if let Some((index, &value)) =
                m.values().iter().enumerate().find(|(_, v)| !(v.is_finite() && **v >= 0.0))
            {
                return Err(GfiError::InvalidSensitivity {
                    list,
                    index,
                    value,
                    reason: "must be finite and >= 0",
                });
            }
        }
        learner.table.try_reserve(count).map_err(|_| GfiError::TooLarge {
            what: "memory for the entries",
            requested: count as u128,
            limit: limits::MAX_ENTRIES as u128,
        })?;
        for (i, rec) in snap.entries.into_iter().enumerate() {
            let action: [f64; M] = rec.action.try_into().map_err(|_| GfiError::Decode {
                reason: format!("entry {i}: action of the wrong length"),
            })?;
            let result = match rec.result {
                Some(r) => Some(<[f64; N]>::try_from(r).map_err(|_| GfiError::Decode {
                    reason: format!("entry {i}: result of the wrong length"),
                })?),
                None => None,
            };
            let entry = Entry {
                action,
                result,
                effort: rec.effort,
                goodness: 0.0,
                in_range: rec.in_range,
                origin: rec.origin,
            };
            check_entry(i, &entry, &learner)?;
            if entry.result.is_some() {
                learner.effort_median.push(entry.effort);
            }
            learner.table.push(entry);
        }
        learner.iteration = snap.iteration;
        if let Some(p) = snap.pending {
            learner.pending = Some(check_pending(p, &learner)?);
        }
        if let Some(h) = snap.hole {
            let bad = |reason: &str| GfiError::Decode { reason: format!("hole: {reason}") };
            if h.len() != N {
                return Err(bad("wrong dimension"));
            }
            if h.iter().any(|v| !v.is_finite()) {
                return Err(bad("not finite"));
            }
            learner.hole = Some(std::array::from_fn(|k| h[k]));
        }
        learner.rng = snap.rng.restore();
        learner.sensitivity = snap.sensitivity;
        for m in &mut learner.sensitivity {
            m.rebuild();
        }
        Ok(learner)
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
/// [`Learner::from_bytes`].
pub fn peek_header(bytes: &[u8]) -> Result<StateHeader, GfiError> {
    let payload = checked_payload(bytes)?;
    // The snapshot starts with the two dimensions, so decoding them alone reads its prefix.
    let ((task_dim, action_dim), _) = postcard::take_from_bytes::<(u32, u32)>(payload)
        .map_err(|e| GfiError::Decode { reason: e.to_string() })?;
    Ok(StateHeader {
        version: FORMAT_VERSION,
        task_dim: task_dim as usize,
        action_dim: action_dim as usize,
    })
}

/// The payload of a state whose magic, version, length and checksum are right.
fn checked_payload(bytes: &[u8]) -> Result<&[u8], GfiError> {
    if bytes.len() < 8 || bytes[..8] != MAGIC {
        return Err(GfiError::BadMagic);
    }
    if bytes.len() < HEADER {
        return Err(GfiError::Truncated { expected: HEADER as u64 + 4, got: bytes.len() as u64 });
    }
    let version = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if version != FORMAT_VERSION {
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
    Ok(&bytes[HEADER..body_end])
}

/// The sense checks of a decoded pending proposal: the next id, a finite action inside the
/// bounds, a finite goal, a known nearest entry with a result, a count within its limit.
fn check_pending<const N: usize, const M: usize>(
    p: PendingRecord,
    learner: &Learner<N, M>,
) -> Result<crate::learner::Pending<N, M>, GfiError> {
    let bad = |reason: &str| GfiError::Decode { reason: format!("pending proposal: {reason}") };
    if p.id != learner.iteration + 1 {
        return Err(GfiError::IterationMismatch { iteration: p.id, entries: learner.iteration });
    }
    let action: [f64; M] = p.action.try_into().map_err(|_| bad("action of the wrong length"))?;
    if action.iter().any(|v| !v.is_finite()) || !learner.bounds.contains(&action) {
        return Err(bad("action not finite or outside the bounds"));
    }
    let goal = match p.goal {
        Some(g) => {
            let g: [f64; N] = g.try_into().map_err(|_| bad("goal of the wrong length"))?;
            if g.iter().any(|v| !v.is_finite()) {
                return Err(bad("goal not finite"));
            }
            Some(g)
        }
        None => None,
    };
    if p.log_p.is_some_and(|l| l.is_nan() || l > 0.0) {
        return Err(bad("log probability NaN or above 0"));
    }
    if p.candidates > limits::MAX_CANDIDATES as u64 {
        return Err(bad("candidate count beyond its limit"));
    }
    if p.checks_lookup && goal.is_none() {
        return Err(bad("a lookup check without a goal"));
    }
    let entries = learner.table.entries();
    let nearest = match p.nearest {
        Some(Some((j, d))) => {
            let ok = (j as usize) < entries.len()
                && entries[j as usize].result.is_some()
                && d.is_finite()
                && d >= 0.0;
            if !ok {
                return Err(bad("nearest entry unknown, failed, or at a bad distance"));
            }
            Some(Some((j as usize, d)))
        }
        Some(None) => Some(None),
        None => None,
    };
    Ok(crate::learner::Pending {
        id: p.id,
        action,
        origin: p.origin,
        goal,
        log_p: p.log_p,
        candidates: p.candidates as usize,
        nearest,
        checks_lookup: p.checks_lookup,
    })
}

/// The sense checks of one decoded entry (see the module docs).
fn check_entry<const N: usize, const M: usize>(
    i: usize,
    e: &Entry<N, M>,
    learner: &Learner<N, M>,
) -> Result<(), GfiError> {
    let bad = |field, value, reason| GfiError::InvalidEntry { entry: i, field, value, reason };
    if let Some(&v) = e.action.iter().find(|v| !v.is_finite()) {
        return Err(bad("action", v, "must be finite"));
    }
    let (lo, hi) = (learner.bounds.lower(), learner.bounds.upper());
    if let Some(k) = (0..M).find(|&k| e.action[k] < lo[k] || e.action[k] > hi[k]) {
        return Err(bad("action", e.action[k], "lies outside the action bounds"));
    }
    match e.result {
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
    let in_range = e.result.is_some_and(|r| learner.config.region.contains(&r));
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
        postcard::from_bytes(checked_payload(bytes).unwrap()).unwrap()
    }

    fn frame(snap: &Snapshot) -> Vec<u8> {
        let payload = postcard::to_allocvec(snap).unwrap();
        let mut out = Vec::new();
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&payload);
        let crc = crc32fast::hash(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }

    fn refused(edit: impl FnOnce(&mut Snapshot)) -> GfiError {
        let mut s = snapshot(&valid().to_bytes().unwrap());
        edit(&mut s);
        Learner::<1, 3>::from_bytes(&frame(&s)).expect_err("a crafted state was loaded")
    }

    fn first_success(s: &Snapshot) -> usize {
        s.entries.iter().position(|e| e.result.is_some()).unwrap()
    }

    #[test]
    fn the_framing_helper_reproduces_a_valid_file() {
        let bytes = valid().to_bytes().unwrap();
        assert_eq!(frame(&snapshot(&bytes)), bytes);
        assert!(Learner::<1, 3>::from_bytes(&bytes).is_ok());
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
            edit(s.pending.as_mut().unwrap());
            Learner::<1, 3>::from_bytes(&frame(&s)).expect_err("a crafted proposal was loaded")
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
