//! The crate's single error type.

use std::path::PathBuf;

/// Everything that can go wrong in `gfi-experiments`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// A file operation failed.
    #[error("{op} {path}: {source}")]
    Io {
        /// What was being done.
        op: &'static str,
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The learner layer failed (including a damaged checkpoint).
    #[error(transparent)]
    Gfi(#[from] gfi_core::GfiError),
    /// The thrower layer failed.
    #[error(transparent)]
    Throw(#[from] thrower_rigid::ThrowError),
    /// The flexible thrower failed (a bad configuration, or a model that cannot be built).
    #[error(transparent)]
    Flex(#[from] thrower_flex::FlexError),
    /// An experiment setting is out of range.
    #[error("invalid experiment setting {name} = {value}")]
    InvalidConfig {
        /// Setting.
        name: &'static str,
        /// Value.
        value: f64,
    },
    /// A command-line setting is out of range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidSetting {
        /// Setting.
        name: &'static str,
        /// The value given.
        value: String,
        /// What is accepted.
        reason: String,
    },
    /// An output file exists and replacing it was not asked for.
    #[error("{path} exists; pass --force to replace it")]
    WouldOverwrite {
        /// The file.
        path: PathBuf,
    },
    /// A saved state holds a learner of a shape no task of this tool has.
    #[error(
        "the state holds a learner with {task_dim}-d results and {action_dim}-d actions; \
         this tool knows 1-d/12-d (the 1-d tasks) and 2-d/18-d (the 2-d task)"
    )]
    UnsupportedShape {
        /// Task dimension in the file.
        task_dim: usize,
        /// Action dimension in the file.
        action_dim: usize,
    },
    /// A plant process could not be started.
    #[error("cannot start the plant `{program}`: {source}")]
    PlantStart {
        /// The program.
        program: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The plant's hello is not acceptable.
    #[error("plant hello refused: {reason}")]
    PlantHello {
        /// Why.
        reason: String,
    },
    /// The plant process ended (or closed its output) before answering.
    #[error("the plant exited or closed its output ({status})")]
    PlantExited {
        /// Its exit status, as far as known.
        status: String,
    },
    /// The plant did not answer within the per-trial timeout (it was killed).
    #[error("the plant did not answer trial {id:?} within {seconds} s (killed)")]
    PlantTimeout {
        /// The trial's id (`None`: the hello).
        id: Option<u64>,
        /// The timeout.
        seconds: f64,
    },
    /// The plant printed a line that is not a valid message.
    #[error("the plant printed garbage ({reason}): {line:?}")]
    PlantGarbage {
        /// The line (its first 200 characters).
        line: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The plant answered another trial's id.
    #[error("the plant answered trial {got}, expected {expected}")]
    PlantWrongId {
        /// The trial asked.
        expected: u64,
        /// The id in the answer.
        got: u64,
    },
    /// The plant reported a result or effort that is not a finite (non-negative) number.
    #[error("the plant reported a non-finite or negative {what} for trial {id}")]
    PlantNonFinite {
        /// The trial.
        id: u64,
        /// "result" or "effort".
        what: &'static str,
    },
    /// A figure could not be drawn.
    #[error("plot: {0}")]
    Plot(String),
    /// A results file could not be encoded or decoded.
    #[error("results JSON: {0}")]
    Json(String),
}
