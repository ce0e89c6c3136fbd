//! The learner's whole state as bytes: magic, format version, length, postcard payload and a
//! CRC-32 checksum. The table's indices and goodness are derived state: they are rebuilt on
//! load by replaying the entries in order, which gives the same values bit for bit.
//!
//! Layout (little endian): `b"GFILRNR\0"` (8 bytes), version u32, payload length u64, payload,
//! CRC-32 (IEEE) u32 of everything before it.
//!
//! gfi-core touches no file; `gfi-experiments` writes these bytes to disk atomically.

use serde::{Deserialize, Serialize};

use crate::error::GfiError;
use crate::learner::{Learner, LearnerConfig};
use crate::plant::ActionBounds;
use crate::rng::RngState;
use crate::screen::RunningMedian;
use crate::table::{Entry, Origin};

/// Magic bytes at the start of a saved learner.
pub const MAGIC: [u8; 8] = *b"GFILRNR\0";
/// The format version this build writes and reads. 2: the screen configuration gained
/// `action_search` (version 1 files are refused with `UnsupportedVersion`).
pub const FORMAT_VERSION: u32 = 2;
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
struct Snapshot {
    task_dim: u32,
    action_dim: u32,
    config: LearnerConfig,
    bounds: ActionBounds,
    iteration: u64,
    rng: RngState,
    sensitivity: Vec<RunningMedian>,
    entries: Vec<EntryRecord>,
}

impl<const N: usize, const M: usize> Learner<N, M> {
    /// The whole state as bytes (see the module docs for the layout).
    pub fn to_bytes(&self) -> Result<Vec<u8>, GfiError> {
        let snap = Snapshot {
            task_dim: N as u32,
            action_dim: M as u32,
            config: self.config.clone(),
            bounds: self.bounds.clone(),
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

    /// Rebuilds a learner from [`Learner::to_bytes`] output. Truncated, corrupted or
    /// future-version input gives a typed error and nothing is loaded.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, GfiError> {
        if bytes.len() < 8 || bytes[..8] != MAGIC {
            return Err(GfiError::BadMagic);
        }
        if bytes.len() < HEADER {
            return Err(GfiError::Truncated {
                expected: HEADER as u64 + 4,
                got: bytes.len() as u64,
            });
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
        let snap: Snapshot = postcard::from_bytes(&bytes[HEADER..body_end])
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
        let mut learner = Learner::new(snap.config, snap.bounds)?;
        for rec in snap.entries {
            let action: [f64; M] = rec
                .action
                .try_into()
                .map_err(|_| GfiError::Decode { reason: "action of the wrong length".into() })?;
            let result = match rec.result {
                Some(r) => Some(<[f64; N]>::try_from(r).map_err(|_| GfiError::Decode {
                    reason: "result of the wrong length".into(),
                })?),
                None => None,
            };
            learner.table.push(Entry {
                action,
                result,
                effort: rec.effort,
                goodness: 0.0,
                in_range: rec.in_range,
                origin: rec.origin,
            });
        }
        learner.iteration = snap.iteration;
        learner.rng = snap.rng.restore();
        learner.sensitivity = snap.sensitivity;
        for m in &mut learner.sensitivity {
            m.rebuild();
        }
        Ok(learner)
    }
}
