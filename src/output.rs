//! Where outputs go: refusing a target that is one of the user's inputs,
//! and putting a run's output directory in place as a whole ([`staged`]).

mod staged;

pub use staged::{test_delay, OutputTarget};

use std::fs;
use std::path::Path;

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
/// never a truncated one.
pub fn write_file_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::other("expected a file name"))?;
    let tmp = path.with_file_name(format!(
        ".{}.colloc-{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}
