//! Crash-safe checkpoint files. A file is written to a temporary sibling, flushed to disk
//! (fsync), renamed over the target (atomic on POSIX file systems) and the directory is synced,
//! so a crash leaves either the old file or the new one, never a mix. Reading checks gfi-core's
//! magic, version and checksum, so a truncated or corrupted file loads nothing.

use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};

use gfi_core::Learner;

use crate::error::ExperimentError;

fn io<'a>(op: &'static str, path: &'a Path) -> impl FnOnce(std::io::Error) -> ExperimentError + 'a {
    move |source| ExperimentError::Io { op, path: path.to_path_buf(), source }
}

fn temporary_sibling(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExperimentError> {
    let tmp = temporary_sibling(path);
    let result = (|| {
        let mut f = File::create(&tmp).map_err(io("create", &tmp))?;
        f.write_all(bytes).map_err(io("write", &tmp))?;
        f.sync_all().map_err(io("fsync", &tmp))?;
        drop(f);
        fs::rename(&tmp, path).map_err(io("rename", path))?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            // Make the rename itself durable.
            File::open(dir).and_then(|d| d.sync_all()).map_err(io("fsync directory", dir))?;
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Saves a learner's whole state to `path` atomically.
pub fn save_learner<const N: usize, const M: usize>(
    learner: &Learner<N, M>,
    path: &Path,
) -> Result<(), ExperimentError> {
    write_atomic(path, &learner.to_bytes()?)
}

/// Loads a learner saved by [`save_learner`].
pub fn load_learner<const N: usize, const M: usize>(
    path: &Path,
) -> Result<Learner<N, M>, ExperimentError> {
    let bytes = fs::read(path).map_err(io("read", path))?;
    Ok(Learner::from_bytes(&bytes)?)
}
