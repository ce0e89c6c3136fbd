//! The crate's single error type.

/// Everything that can go wrong in `gfi-core`. Each variant carries the offending values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GfiError {
    /// A configuration value is out of range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidConfig {
        /// Parameter name.
        name: &'static str,
        /// The value.
        value: f64,
        /// The valid range.
        reason: &'static str,
    },
    /// A vector has the wrong length.
    #[error("dimension mismatch for {what}: expected {expected}, got {got}")]
    DimensionMismatch {
        /// Which quantity.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Supplied length.
        got: usize,
    },
    /// An action, goal or seed has a NaN or infinite component.
    #[error("non-finite {what}: component {index} = {value}")]
    NonFinite {
        /// Which quantity.
        what: &'static str,
        /// Component index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// An action lies outside the plant's bounds.
    #[error("action component {index} = {value} outside its bounds [{lower}, {upper}]")]
    ActionOutOfBounds {
        /// Component index.
        index: usize,
        /// The value.
        value: f64,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// The plant reported a NaN or infinite result or effort; the trial is not stored.
    #[error("plant returned a non-finite {what} (component {index} = {value})")]
    NonFiniteOutcome {
        /// "result" or "effort".
        what: &'static str,
        /// Component index (0 for the effort).
        index: usize,
        /// The value.
        value: f64,
    },
    /// The table has no entry with a result, so nothing can be looked up or combined.
    #[error("the table has no successful entry")]
    EmptyTable,
    /// A goal lies outside the region the operation is defined on.
    #[error("goal component {index} = {value} outside [{lower}, {upper}]")]
    GoalOutOfRange {
        /// Component index.
        index: usize,
        /// The value.
        value: f64,
        /// Lower end.
        lower: f64,
        /// Upper end.
        upper: f64,
    },
    /// A saved state does not start with the learner file's magic bytes.
    #[error("not a gfi learner state (bad magic bytes)")]
    BadMagic,
    /// A saved state has a format version this build cannot read.
    #[error(
        "unsupported learner state version {found} (this build reads versions {} to {supported})",
        crate::persist::OLDEST_FORMAT_VERSION
    )]
    UnsupportedVersion {
        /// Version in the file.
        found: u32,
        /// The newest version this build reads (and the one it writes); it reads back to
        /// [`crate::OLDEST_FORMAT_VERSION`].
        supported: u32,
    },
    /// A saved state is shorter than its header says.
    #[error("truncated learner state: {got} bytes, header needs {expected}")]
    Truncated {
        /// Bytes the header requires.
        expected: u64,
        /// Bytes present.
        got: u64,
    },
    /// A saved state's checksum does not match its contents.
    #[error("corrupted learner state: checksum {stored:#010x} stored, {computed:#010x} computed")]
    ChecksumMismatch {
        /// Checksum in the file.
        stored: u32,
        /// Checksum of the contents.
        computed: u32,
    },
    /// A saved state passed its checksum but could not be decoded.
    #[error("learner state could not be decoded: {reason}")]
    Decode {
        /// What the decoder said.
        reason: String,
    },
    /// Action bounds with a lower bound above its upper bound.
    #[error("action bound {index}: lower {lower} exceeds upper {upper}")]
    InvalidBounds {
        /// Component index.
        index: usize,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// The plant reported a negative effort (efforts are sums of squares: p_eff ≥ 0); the trial
    /// is not stored.
    #[error("plant returned a negative effort {value}")]
    NegativeEffort {
        /// The value.
        value: f64,
    },
    /// A count or size beyond what can be allocated or indexed (see [`crate::limits`]).
    #[error("{what} of {requested} is too large (at most {limit})")]
    TooLarge {
        /// Which count.
        what: &'static str,
        /// The size asked for (saturated at `u128::MAX`).
        requested: u128,
        /// The largest size accepted.
        limit: u128,
    },
    /// A decoded state holds an entry no learner can have stored (it passed its checksum, so
    /// it was written so, or crafted).
    #[error("learner state entry {entry}: {field} = {value} {reason}")]
    InvalidEntry {
        /// Entry index.
        entry: usize,
        /// Which field ("action", "result", "effort", "in_range").
        field: &'static str,
        /// The offending value (for flags: 0 or 1).
        value: f64,
        /// Why it is refused.
        reason: &'static str,
    },
    /// A decoded state's iteration counter disagrees with its entries (every execution,
    /// seeds included, stores exactly one entry).
    #[error("learner state counts {iteration} iterations but holds {entries} entries")]
    IterationMismatch {
        /// The stored counter.
        iteration: u64,
        /// Entries stored.
        entries: u64,
    },
    /// A decoded state's sensitivity history holds a value no learner can have recorded.
    #[error("learner state sensitivity list {list}, value {index} = {value}: {reason}")]
    InvalidSensitivity {
        /// Which list (task dimension, then effort).
        list: usize,
        /// Position in the list.
        index: usize,
        /// The value.
        value: f64,
        /// Why it is refused.
        reason: &'static str,
    },
    /// `record` got an id that was never proposed (newer than every id issued, or 0 with
    /// nothing pending).
    #[error("no proposal {id} (oldest pending: {pending:?})")]
    UnknownProposal {
        /// The id given.
        id: u64,
        /// The oldest pending proposal's id, if any.
        pending: Option<u64>,
    },
    /// `record` got an id that no proposal has and that is older than the pending ones (id 0;
    /// every issued id is either pending or recorded).
    #[error("proposal {id} is stale: proposal {pending} is pending")]
    StaleProposal {
        /// The id given.
        id: u64,
        /// The oldest pending proposal's id.
        pending: u64,
    },
    /// `record` got an id whose outcome is already stored.
    #[error("proposal {id} is already recorded")]
    AlreadyRecorded {
        /// The id given.
        id: u64,
    },
    /// An operation that executes its own trial was called while a proposal is pending.
    #[error("proposal {id} is pending: record its outcome first")]
    ProposalPending {
        /// The (oldest) pending proposal's id.
        id: u64,
    },
}
