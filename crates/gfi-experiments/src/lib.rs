//! Reproduction of the GFI paper's tables and figures. The only library crate that touches the
//! file system.
//!
//! Built so far: [`persist`], crash-safe files for learner checkpoints. The Table 2 runs, the
//! report and the command-line tool are the subject of the issue "gfi-experiments and
//! `cargo xtask reproduce-table2`".

mod error;
pub mod persist;

pub use error::ExperimentError;
