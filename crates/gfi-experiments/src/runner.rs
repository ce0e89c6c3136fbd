//! What every experiment shares: parallel, bit-reproducible runs with progress, a worker pool
//! of a chosen size, and an output directory written atomically (JSON results, a Markdown
//! report, figures). Table 2 and the flexible-PUMA experiment are built on it.
//!
//! Reproducibility rests on one rule: a job's result is a pure function of its inputs (each
//! job derives its random stream from the master seed and its own index, never from the
//! thread that runs it or from the order in which jobs finish), and results are collected in
//! job order. [`par_map`] enforces the second half; the experiments' stream indices the first.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::Serialize;

use crate::error::ExperimentError;
use crate::persist::{prepare_output_dir, write_atomic};

/// Runs `f` on every item in parallel and returns the results in item order, calling
/// `progress` after each job (from worker threads, in any order). The first error wins (by
/// item order, so the reported error does not depend on scheduling either).
pub fn par_map<T: Sync, R: Send>(
    items: &[T],
    f: impl Fn(usize, &T) -> Result<R, ExperimentError> + Sync,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<R>, ExperimentError> {
    let results: Vec<Result<R, ExperimentError>> = items
        .par_iter()
        .enumerate()
        .map(|(i, item)| {
            let out = f(i, item);
            progress();
            out
        })
        .collect();
    results.into_iter().collect()
}

/// Runs `f` inside a worker pool of `threads` threads (`None` or 0: one per core).
pub fn in_pool<R: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> R + Send,
) -> Result<R, ExperimentError> {
    let pool =
        rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build().map_err(|e| {
            ExperimentError::InvalidSetting {
                name: "threads",
                value: threads.map_or_else(|| "one per core".to_owned(), |t| t.to_string()),
                reason: format!("cannot start the worker pool: {e}"),
            }
        })?;
    Ok(pool.install(f))
}

/// A progress bar for `len` jobs, drawn on standard error and hidden by indicatif when
/// standard error is not a terminal.
pub fn progress_bar(len: u64, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    let template = format!("{{bar:40}} {{pos}}/{{len}} {what} [{{elapsed}}]");
    bar.set_style(
        indicatif::ProgressStyle::with_template(&template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

/// An experiment's output directory: prepared (created, cleaned of stale temporaries, proven
/// writable) before the work starts, then written file by file, atomically.
#[derive(Debug, Clone)]
pub struct OutputDir {
    dir: PathBuf,
    removed_stale: Vec<PathBuf>,
}

impl OutputDir {
    /// Prepares `dir` (see [`prepare_output_dir`]).
    pub fn prepare(dir: &Path) -> Result<Self, ExperimentError> {
        let removed_stale = prepare_output_dir(dir)?;
        Ok(Self { dir: dir.to_path_buf(), removed_stale })
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Stale temporary files of killed runs that preparing removed.
    pub fn removed_stale(&self) -> &[PathBuf] {
        &self.removed_stale
    }

    /// Writes `value` as pretty JSON to `name`.
    pub fn write_json<T: Serialize>(&self, name: &str, value: &T) -> Result<(), ExperimentError> {
        let json = serde_json::to_string_pretty(value)
            .map_err(|e| ExperimentError::Json(e.to_string()))?;
        write_atomic(&self.dir.join(name), json.as_bytes())
    }

    /// Writes `text` to `name`.
    pub fn write_text(&self, name: &str, text: &str) -> Result<(), ExperimentError> {
        write_atomic(&self.dir.join(name), text.as_bytes())
    }
}
