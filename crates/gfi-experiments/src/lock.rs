//! One owner per run: an exclusive OS lock on the run directory's `DIR/.gfi-lock` (`gfi plant`,
//! the experiments' result directories) or on a state file's `.<name>.lock` (`gfi run`,
//! `gfi resume`), held for as long as a command writes there (and, for `gfi plant`, drives the
//! plant).
//!
//! The lock is the operating system's (`flock` on Unix, through [`std::fs::File::try_lock`]): it
//! is released by the kernel when the process exits for any reason, SIGKILL included, so a
//! killed run never leaves a lock that blocks the next one. The file holds the owner's PID while
//! the lock is held and is emptied on a clean release; a file that still names a PID when the
//! lock is taken is the trace of a run that was killed, and is reported as such
//! ([`RunLock::stale_pid`]). The file is never removed: removing it could let two processes
//! lock two different files of the same name.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::error::ExperimentError;
use crate::persist::io;

/// The lock file's name inside a run directory.
pub const LOCK_FILE: &str = ".gfi-lock";

/// An exclusive lock on a run directory, released when dropped (or when the process ends).
#[derive(Debug)]
pub struct RunLock {
    file: File,
    path: PathBuf,
    stale_pid: Option<u32>,
}

fn read_pid(file: &mut File) -> Option<u32> {
    let mut text = String::new();
    file.seek(SeekFrom::Start(0)).ok()?;
    file.read_to_string(&mut text).ok()?;
    text.trim().parse().ok()
}

impl RunLock {
    /// Takes the lock of the run directory `dir` (which must exist), or fails with
    /// [`ExperimentError::RunLocked`] naming the PID of the process that holds it.
    pub fn acquire(dir: &Path) -> Result<Self, ExperimentError> {
        Self::acquire_file(dir.join(LOCK_FILE), dir)
    }

    /// Takes the lock of the one state file `state` (whose directory must exist): the lock file
    /// `.<name>.lock` beside it, so that commands writing different states of one directory do
    /// not exclude each other.
    pub fn acquire_state(state: &Path) -> Result<Self, ExperimentError> {
        let name = state.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        Self::acquire_file(state.with_file_name(format!(".{name}.lock")), state)
    }

    fn acquire_file(path: PathBuf, owned: &Path) -> Result<Self, ExperimentError> {
        let dir = owned;
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io("open lock file", &path))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(ExperimentError::RunLocked {
                    dir: dir.to_path_buf(),
                    pid: read_pid(&mut file),
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io("lock", &path)(e)),
        }
        let stale_pid = read_pid(&mut file).filter(|&p| p != std::process::id());
        file.set_len(0).map_err(io("write lock file", &path))?;
        file.seek(SeekFrom::Start(0)).map_err(io("write lock file", &path))?;
        writeln!(file, "{}", std::process::id()).map_err(io("write lock file", &path))?;
        file.sync_all().map_err(io("fsync lock file", &path))?;
        Ok(Self { file, path, stale_pid })
    }

    /// The PID a killed earlier owner left in the lock file, if any.
    pub fn stale_pid(&self) -> Option<u32> {
        self.stale_pid
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        // A clean release empties the file, so that the next owner does not report a killed run.
        let _ = self.file.set_len(0);
        let _ = self.file.sync_all();
        let _ = self.file.unlock();
    }
}
