//! Reproduction of the GFI paper's tables and figures. The only library crate that touches the
//! file system.
//!
//! - [`table2`]: the paper's Table 2 (rigid throwers; Opt, GFI with and without range
//!   expansion, RFI, Moore, RFI catch-up), many seeds per cell, parallel and bit-reproducible.
//! - [`report`]: the JSON results file and the Markdown report beside the paper's numbers.
//! - [`family`]: a benchmark family of redundant plants whose optimum is known in closed form.
//! - [`tails`]: every learner for many seeds at a ladder of budgets on Table 2's rows and the
//!   family: mean, median, 90th percentile and worst seed against the optimum.
//! - [`puma`]: the flexible PUMA (§3.2, §4.2) on `thrower-flex`: GFI, Moore and RFI from three
//!   teacher throws into a range not known in advance, the whip, the max-throw study.
//! - [`plots`]: learning curves, effort against distance, action profiles (PNG and SVG).
//! - [`single`]: one learner on one task: run, resume, evaluate (the `gfi` tool's commands).
//! - [`runner`]: what every experiment shares (parallel bit-reproducible jobs, progress, the
//!   worker pool, the output directory).
//! - [`sim2real`]: the paper's §4.3, learning on a "real" plant in another process with
//!   mental practice on a calibrated crude model, against learning on it alone.
//! - [`stats`]: what the experiments share: the statistics cell over runs and the learned
//!   range of the operation-mode test.
//! - [`protocol`]: plants in other processes, speaking JSON lines (`docs/plant-protocol.md`).
//! - [`persist`]: crash-safe files for learner checkpoints, and the rules for replacing them.
//! - [`lock`]: one owner per run directory (an OS lock).
//! - [`process`]: the plants' processes: groups of their own, ended with gfi.
//! - [`state`]: what any tool reads from any state (the stored hello, inspect, evaluate).
//! - [`cup_depth`]: the cup with walls — the same commands' landings against the cup's depth
//!   on the crude and the converged flexible model.

pub mod convergence;
pub mod cup_depth;
mod error;
pub mod family;
pub mod lock;
pub mod persist;
pub mod plots;
pub mod process;
pub mod protocol;
pub mod puma;
pub mod report;
pub mod runner;
pub mod serve;
pub mod sim2real;
pub mod single;
pub mod state;
pub mod stats;
pub mod table2;
pub mod tails;

pub use error::ExperimentError;
