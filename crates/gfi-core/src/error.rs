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
    #[error("unsupported learner state version {found} (this build reads version {supported})")]
    UnsupportedVersion {
        /// Version in the file.
        found: u32,
        /// Version this build reads.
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
}
