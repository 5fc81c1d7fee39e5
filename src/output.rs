//! Where outputs go: refusing a target that is one of the user's inputs,
//! and putting a run's output directory in place as a whole ([`staged`]).

pub mod digest;
pub mod kind;
mod staged;

pub use kind::{
    check_output_file, check_owned_dir, read_regular, InputError, KindError, MAX_SOLUTION_BYTES,
};
pub use staged::{test_delay, OutputTarget};

use std::fs;
use std::path::{Path, PathBuf};

/// The default output directory: `colloc-out/<problem stem>-<tag>`.
pub fn default_out(problem: &Path, tag: &str) -> PathBuf {
    let stem = problem
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "problem".into());
    PathBuf::from("colloc-out").join(format!("{stem}-{tag}"))
}

/// Whether two paths name the same file: the same (device, inode) on Unix,
/// so hard and symbolic links are caught too; the same canonical path
/// elsewhere. False if either does not exist.
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (fs::metadata(a), fs::metadata(b)) {
            (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        match (fs::canonicalize(a), fs::canonicalize(b)) {
            (Ok(x), Ok(y)) => x == y,
            _ => false,
        }
    }
}

/// An output directory that cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum OutputError {
    #[error("--out {0}: expected a directory, it is a file")]
    NotADirectory(String),
    #[error("refusing to write {0}: it is an input of this run; choose another --out directory")]
    WouldOverwriteInput(String),
    #[error("--out {dir}: {reason}")]
    Unusable { dir: String, reason: String },
    #[error("--out {0}: another colloc run is writing to this directory (it holds its lock); wait for it to finish or choose another --out directory")]
    Busy(String),
    #[error(
        "cannot put the outputs in place in {dir}: {reason}; the new outputs are in {staging}"
    )]
    Commit {
        dir: String,
        reason: String,
        staging: String,
    },
}

/// Refuses an output directory where writing `files` would replace one of
/// the user's `inputs`.
pub fn check_output_dir(out: &Path, files: &[&str], inputs: &[&Path]) -> Result<(), OutputError> {
    if out.exists() && !out.is_dir() {
        return Err(OutputError::NotADirectory(out.display().to_string()));
    }
    for name in files {
        let target = out.join(name);
        if inputs.iter().any(|input| same_file(&target, input)) {
            return Err(OutputError::WouldOverwriteInput(
                target.display().to_string(),
            ));
        }
    }
    Ok(())
}

/// Writes `bytes` to `path` through a temporary file beside it (fsynced,
/// then renamed over `path`): a reader sees the old file or the new one,
/// never a truncated one. Refuses (InvalidInput) a `path` that is anything
/// but a regular file or nothing ([`check_output_file`]): renaming over a
/// device, a FIFO or a symbolic link would replace the node itself.
pub fn write_file_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_file_inner(path, bytes, true)
}

/// [`write_file_atomically`] without the fsync: still all or nothing for a
/// reader and for a killed process, not across a power loss. For the many
/// small files of a sweep's plan, which the caller flushes at once
/// ([`sync_filesystem`]).
pub fn write_file_atomically_unsynced(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_file_inner(path, bytes, false)
}

/// Flushes the file system holding `dir` (`syncfs`): one flush for many
/// files written unsynced.
pub fn sync_filesystem(dir: &Path) -> std::io::Result<()> {
    let f = fs::File::open(dir)?;
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::io::AsRawFd;
        // SAFETY: syncfs on a valid, open descriptor.
        if unsafe { libc::syncfs(f.as_raw_fd()) } != 0 {
            return Err(std::io::Error::last_os_error());
        }
        Ok(())
    }
    #[cfg(not(target_os = "linux"))]
    {
        f.sync_all()
    }
}

fn write_file_inner(path: &Path, bytes: &[u8], sync: bool) -> std::io::Result<()> {
    use std::io::Write;
    check_output_file(path)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))?;
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::other("expected a file name"))?;
    let tmp = path.with_file_name(format!(
        ".{}.colloc-{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    // Our own name (the pid): a leftover of a killed process with the same
    // pid goes first; create_new never follows a link someone put there.
    let _ = fs::remove_file(&tmp);
    let result = (|| {
        let mut f = fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)?;
        f.write_all(bytes)?;
        if sync {
            f.sync_all()?;
        }
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}
