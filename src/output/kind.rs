//! What kind of file a path is, and the two rules every file colloc
//! touches follows (docs/hostile-input.md):
//!
//! - an input is opened as a regular file or refused: a FIFO, a device, a
//!   socket or a directory is named with what it is, without reading it
//!   (the open does not block on a FIFO), and a regular file is read with a
//!   size cap that the error names ([`read_regular`]);
//! - an output file is written only where there is nothing yet or a regular
//!   file colloc may replace ([`check_output_file`]); a directory colloc
//!   writes into inside a directory it owns (a sweep's `runs/`,
//!   `figures/`, ...) is a real directory, not a symbolic link leading
//!   elsewhere ([`check_owned_dir`]).

use std::fs::{self, File, Metadata};
use std::io::{self, Read};
use std::path::{Path, PathBuf};

/// Largest `solution.json` colloc reads back (warm starts, `compare`,
/// `plot`, `sweep collect`), bytes. A 100 000-node flagship solution is
/// about 150 MB.
pub const MAX_SOLUTION_BYTES: u64 = 512 << 20;

/// What a file is, for messages: `a directory`, `a FIFO`, ...
pub fn describe(meta: &Metadata) -> &'static str {
    let ft = meta.file_type();
    if ft.is_file() {
        return "a regular file";
    }
    if ft.is_dir() {
        return "a directory";
    }
    if ft.is_symlink() {
        return "a symbolic link";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if ft.is_char_device() {
            return "a character device";
        }
        if ft.is_block_device() {
            return "a block device";
        }
        if ft.is_socket() {
            return "a socket";
        }
    }
    "a special file"
}

/// Why an input could not be read. The caller names the file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum InputError {
    #[error("cannot read the {what}: {reason}")]
    Io { what: String, reason: String },
    #[error("the {what} is {kind}; expected a regular file")]
    NotRegular { what: String, kind: &'static str },
    #[error("the {what} is too large ({size} bytes); expected at most {limit} bytes ({} MiB)", limit >> 20)]
    TooLarge { what: String, size: u64, limit: u64 },
}

/// Opens `path` for reading without blocking (a FIFO's open would wait for
/// a writer), and checks it is a regular file.
pub fn open_regular(path: &Path, what: &str) -> Result<(File, Metadata), InputError> {
    let io_err = |e: io::Error| InputError::Io {
        what: what.to_string(),
        reason: e.to_string(),
    };
    let mut opts = fs::OpenOptions::new();
    opts.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        opts.custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY);
    }
    let f = opts.open(path).map_err(io_err)?;
    let meta = f.metadata().map_err(io_err)?;
    if !meta.is_file() {
        return Err(InputError::NotRegular {
            what: what.to_string(),
            kind: describe(&meta),
        });
    }
    Ok((f, meta))
}

/// Reads a regular file of at most `limit` bytes (the size is checked
/// before reading, and the read stops one byte past the cap in case the
/// file grows meanwhile).
pub fn read_regular(path: &Path, limit: u64, what: &str) -> Result<Vec<u8>, InputError> {
    let (f, meta) = open_regular(path, what)?;
    let too_big = |size: u64| InputError::TooLarge {
        what: what.to_string(),
        size,
        limit,
    };
    if meta.len() > limit {
        return Err(too_big(meta.len()));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    f.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| InputError::Io {
            what: what.to_string(),
            reason: e.to_string(),
        })?;
    if bytes.len() as u64 > limit {
        return Err(too_big(bytes.len() as u64));
    }
    Ok(bytes)
}

/// Why colloc refuses to write a path ([`check_output_file`],
/// [`check_owned_dir`]), naming it.
#[derive(Debug, thiserror::Error)]
pub enum KindError {
    /// Its metadata could not be read.
    #[error("{}: {source}", path.display())]
    Stat { path: PathBuf, source: io::Error },
    #[error("{}: it is {kind}; colloc writes only regular files it creates or replaces", path.display())]
    NotAFile { path: PathBuf, kind: &'static str },
    #[error("{}: it is {kind}; expected a directory colloc created (a symbolic link would lead its writes elsewhere)", path.display())]
    NotADirectory { path: PathBuf, kind: &'static str },
}

/// Checks that colloc may write the file `path` (through a temporary file
/// renamed over it): nothing is there yet, or a regular file. A device, a
/// FIFO, a socket, a directory or a symbolic link is refused, named with
/// what it is (renaming over it would replace the node itself).
pub fn check_output_file(path: &Path) -> Result<(), KindError> {
    match fs::symlink_metadata(path) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(source) => Err(KindError::Stat {
            path: path.to_path_buf(),
            source,
        }),
        Ok(m) if m.is_file() => Ok(()),
        Ok(m) => Err(KindError::NotAFile {
            path: path.to_path_buf(),
            kind: describe(&m),
        }),
    }
}

/// Checks a directory colloc creates and writes into inside one it owns
/// (a sweep's `runs/`, `records/`, `figures/`, ...): missing, or a real
/// directory, not a symbolic link (which would lead the writes elsewhere)
/// nor any other kind of file.
pub fn check_owned_dir(path: &Path) -> Result<(), KindError> {
    match fs::symlink_metadata(path) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(source) => Err(KindError::Stat {
            path: path.to_path_buf(),
            source,
        }),
        Ok(m) if m.is_dir() => Ok(()),
        Ok(m) => Err(KindError::NotADirectory {
            path: path.to_path_buf(),
            kind: describe(&m),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn special_files_are_named_not_read() {
        let e = read_regular(Path::new("/dev/zero"), 10, "problem file").unwrap_err();
        assert!(e.to_string().contains("a character device"), "{e}");
        let d = tempfile::tempdir().unwrap();
        let e = read_regular(d.path(), 10, "problem file").unwrap_err();
        assert!(e.to_string().contains("a directory"), "{e}");
        let f = d.path().join("f");
        fs::write(&f, b"0123456789ab").unwrap();
        let e = read_regular(&f, 10, "problem file").unwrap_err();
        assert!(e.to_string().contains("at most 10 bytes"), "{e}");
        assert_eq!(read_regular(&f, 12, "x").unwrap().len(), 12);
        assert!(check_output_file(Path::new("/dev/null")).is_err());
        assert!(check_output_file(&f).is_ok());
        assert!(check_output_file(&d.path().join("new")).is_ok());
        assert!(check_owned_dir(&f).is_err());
    }
}
