//! Crash-safe files. A file is written to a temporary sibling, flushed to disk (fsync), renamed
//! over the target (atomic on POSIX file systems) and the directory is synced, so a crash
//! leaves either the old file or the new one, never a mix; a failed write (a full disk, say)
//! removes its temporary file and leaves the target as it was. Reading a learner checks
//! gfi-core's magic, version, checksum and the sense of what was decoded, so a truncated,
//! corrupted or crafted file loads nothing.
//!
//! Temporary siblings are named `.<name>.tmp-<pid>`. A run killed between creating one and
//! renaming it leaves it behind; [`remove_stale_temporaries`] (called by every command before
//! it writes into a directory) removes those whose process is gone.

use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};

use gfi_core::Learner;

use crate::error::ExperimentError;
use crate::lock::RunLock;

pub(crate) fn io<'a>(
    op: &'static str,
    path: &'a Path,
) -> impl FnOnce(std::io::Error) -> ExperimentError + 'a {
    move |source| ExperimentError::Io { op, path: path.to_path_buf(), source }
}

const TMP_MARK: &str = ".tmp-";

fn temporary_sibling(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}{TMP_MARK}{}", std::process::id()))
}

/// Makes the rename of a file in `path`'s directory durable.
fn sync_parent(path: &Path) -> Result<(), ExperimentError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        File::open(dir).and_then(|d| d.sync_all()).map_err(io("fsync directory", dir))?;
    }
    Ok(())
}

/// Writes the file at `path` atomically: `fill` writes the content to the temporary path it
/// is given (by any means: a plotting backend, say), which is then synced and renamed over
/// `path`. On any error the temporary file is removed and `path` is untouched.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&Path) -> Result<(), ExperimentError>,
) -> Result<(), ExperimentError> {
    let tmp = temporary_sibling(path);
    let result = (|| {
        fill(&tmp)?;
        let f = File::options().read(true).write(true).open(&tmp).map_err(io("reopen", &tmp))?;
        f.sync_all().map_err(io("fsync", &tmp))?;
        drop(f);
        fs::rename(&tmp, path).map_err(io("rename", path))?;
        sync_parent(path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExperimentError> {
    write_atomic_with(path, |tmp| {
        let mut f = File::create(tmp).map_err(io("create", tmp))?;
        f.write_all(bytes).map_err(io("write", tmp))?;
        f.flush().map_err(io("write", tmp))
    })
}

/// Whether process `pid` is alive. Where the system does not say (no `/proc`), every process
/// is taken for gone except this one.
fn process_alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    let proc_root = Path::new("/proc");
    proc_root.join("self").exists() && proc_root.join(pid.to_string()).exists()
}

/// Removes the temporary files left in `dir` by killed writers (`.<name>.tmp-<pid>` whose
/// process is gone) and returns their paths. A missing directory has none.
pub fn remove_stale_temporaries(dir: &Path) -> Result<Vec<PathBuf>, ExperimentError> {
    let entries = match fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io("read directory", dir)(e)),
    };
    let mut removed = Vec::new();
    for entry in entries {
        let entry = entry.map_err(io("read directory", dir))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.strip_prefix('.') else { continue };
        let Some(pos) = rest.rfind(TMP_MARK) else { continue };
        let Ok(pid) = rest[pos + TMP_MARK.len()..].parse::<u32>() else { continue };
        if pos == 0 || process_alive(pid) {
            continue;
        }
        let p = entry.path();
        if p.is_file() {
            fs::remove_file(&p).map_err(io("remove stale temporary file", &p))?;
            removed.push(p);
        }
    }
    Ok(removed)
}

/// Makes `dir` ready for outputs before any work is done: creates it (and its parents),
/// removes stale temporary files, and proves it writable by writing, syncing and removing a
/// probe file (so a read-only or full directory fails now, not after the run). The probe is
/// named like this process's temporary files, so that concurrent commands in one directory do
/// not collide and a killed one's probe is cleaned as stale. Returns the stale files removed.
pub fn prepare_output_dir(dir: &Path) -> Result<Vec<PathBuf>, ExperimentError> {
    fs::create_dir_all(dir).map_err(io("create directory", dir))?;
    let removed = remove_stale_temporaries(dir)?;
    let probe = temporary_sibling(&dir.join("gfi-write-probe"));
    let written = (|| {
        let mut f = File::create(&probe).map_err(io("create", &probe))?;
        f.write_all(b"probe").map_err(io("write", &probe))?;
        f.sync_all().map_err(io("fsync", &probe))
    })();
    let removed_probe = fs::remove_file(&probe).map_err(io("remove", &probe));
    written?;
    removed_probe?;
    Ok(removed)
}

/// The file that marks a directory as one gfi wrote its results into.
pub const OUTPUT_MARKER: &str = ".gfi-output";

/// What the file type of `meta` is, in words.
fn kind_of(meta: &fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_symlink() {
        "a symbolic link"
    } else if t.is_dir() {
        "a directory"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_socket() {
        "a socket"
    } else if t.is_file() {
        "a regular file"
    } else {
        "not a regular file"
    }
}

/// Whether a file of gfi's may be written at `path`: nothing there, or a regular file when
/// `force` is given. A device, FIFO, socket, directory or symbolic link is never replaced (a
/// symbolic link is not followed either: the rename would replace the link, not its target),
/// whether or not `force` is given; an existing regular file without `force` is
/// [`ExperimentError::WouldOverwrite`].
pub fn check_replaceable(path: &Path, force: bool) -> Result<(), ExperimentError> {
    match fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(io("inspect", path)(e)),
        Ok(meta) if !meta.file_type().is_file() => Err(ExperimentError::NotRegularFile {
            path: path.to_path_buf(),
            kind: kind_of(&meta),
            wanted: "a regular file",
        }),
        Ok(_) if !force => Err(ExperimentError::WouldOverwrite { path: path.to_path_buf() }),
        Ok(_) => Ok(()),
    }
}

/// Makes `dir` ready to receive an experiment's results, by the one rule of every command:
/// a directory that does not exist is created; an empty one is taken; one that gfi wrote
/// earlier (it holds [`OUTPUT_MARKER`]) is replaced only with `force`
/// ([`ExperimentError::WouldOverwrite`] without); one with other files is never written into
/// ([`ExperimentError::ForeignDirectory`]); a path that is not a directory (a file, a device, a
/// symbolic link) is refused. The directory's [`RunLock`] is taken (so two commands never write
/// one directory at once) and the checks are made again under it; then the marker is written
/// (naming `what` wrote it) and the directory is prepared as [`prepare_output_dir`] does.
/// Nothing in an existing directory is changed before every check has passed. Returns the lock
/// (hold it until the results are written) and the stale temporaries removed.
pub fn prepare_result_dir(
    dir: &Path,
    force: bool,
    what: &str,
) -> Result<(RunLock, Vec<PathBuf>), ExperimentError> {
    check_result_dir(dir, force)?;
    fs::create_dir_all(dir).map_err(io("create directory", dir))?;
    let lock = RunLock::acquire(dir)?;
    check_result_dir(dir, force)?;
    let removed = prepare_output_dir(dir)?;
    write_atomic(
        &dir.join(OUTPUT_MARKER),
        format!("results of {what}, written by gfi\n").as_bytes(),
    )?;
    Ok((lock, removed))
}

/// The checks of [`prepare_result_dir`], which change nothing.
fn check_result_dir(dir: &Path, force: bool) -> Result<(), ExperimentError> {
    match fs::symlink_metadata(dir) {
        // Not there (or not reachable: creating it will say why).
        Err(_) => Ok(()),
        Ok(meta) if !meta.file_type().is_dir() => Err(ExperimentError::NotRegularFile {
            path: dir.to_path_buf(),
            kind: kind_of(&meta),
            wanted: "a directory",
        }),
        Ok(_) => {
            let marked = fs::symlink_metadata(dir.join(OUTPUT_MARKER))
                .is_ok_and(|m| m.file_type().is_file());
            if marked && !force {
                Err(ExperimentError::WouldOverwrite { path: dir.to_path_buf() })
            } else if !marked && !only_gfi_files(dir)? {
                Err(ExperimentError::ForeignDirectory {
                    path: dir.to_path_buf(),
                    marker: OUTPUT_MARKER,
                })
            } else {
                Ok(())
            }
        }
    }
}

/// Whether `dir` holds nothing but gfi's own bookkeeping (its lock file, stale temporaries).
fn only_gfi_files(dir: &Path) -> Result<bool, ExperimentError> {
    for entry in fs::read_dir(dir).map_err(io("read directory", dir))? {
        let name = entry.map_err(io("read directory", dir))?.file_name();
        let name = name.to_string_lossy();
        if name != crate::lock::LOCK_FILE && !name.contains(TMP_MARK) {
            return Ok(false);
        }
    }
    Ok(true)
}

/// Saves a learner's whole state to `path` atomically.
pub fn save_learner<const N: usize, const M: usize>(
    learner: &Learner<N, M>,
    path: &Path,
) -> Result<(), ExperimentError> {
    write_atomic(path, &learner.to_bytes()?)
}

/// Reads a saved state's bytes.
pub fn read_state(path: &Path) -> Result<Vec<u8>, ExperimentError> {
    fs::read(path).map_err(io("read", path))
}

/// Loads a learner saved by [`save_learner`].
pub fn load_learner<const N: usize, const M: usize>(
    path: &Path,
) -> Result<Learner<N, M>, ExperimentError> {
    Ok(Learner::from_bytes(&read_state(path)?)?)
}
