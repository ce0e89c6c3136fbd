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
    /// An experiment setting is out of range.
    #[error("invalid experiment setting {name} = {value}")]
    InvalidConfig {
        /// Setting.
        name: &'static str,
        /// Value.
        value: f64,
    },
    /// A figure could not be drawn.
    #[error("plot: {0}")]
    Plot(String),
    /// A results file could not be encoded or decoded.
    #[error("results JSON: {0}")]
    Json(String),
}
