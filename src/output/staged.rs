//! An output directory put in place as a whole.
//!
//! A run reserves its `--out` directory before it solves
//! ([`OutputTarget::prepare`]): it creates the directory if it is missing,
//! locks it (`flock` on the directory, held until the process ends, so a
//! second run into the same directory is refused), refuses what it could not
//! swap safely, and creates a staging directory beside it (same parent,
//! hidden name with the pid), which also proves the parent writable. Every
//! output, Ipopt's own `output_file` included, is written into the staging
//! directory; [`OutputTarget::commit`] then fsyncs the files and the
//! directory and exchanges the staging directory with the target in one
//! `renameat2(RENAME_EXCHANGE)`, so a reader (or a `kill -9` at any moment)
//! sees the complete old result or the complete new one, never a mix.
//!
//! Files in the target that colloc did not write (anything but
//! [`crate::solution::writers::OUTPUT_FILES`]: a problem file kept next to
//! its results, notes) are carried over as hard links (symbolic links are
//! re-created), so they are in the new directory before it is swapped in
//! and nothing of the user's is lost at any moment. Old output files are not
//! carried over: a static run over a dynamic one leaves no stale
//! `controls.csv`. A target holding subdirectories or special files is
//! refused before the solve.

use std::ffi::{CString, OsStr, OsString};
use std::fs::{self, File};
use std::io;
use std::path::{Path, PathBuf};

use super::OutputError;

/// Prefix of the staging directories beside a target named `name`.
fn staging_prefix(name: &OsStr) -> String {
    format!(".{}.colloc-", name.to_string_lossy())
}

/// Test hook: `COLLOC_TEST_WRITE_DELAY_MS` milliseconds of sleep between the
/// steps of a write (each output file, each step of the commit), so that the
/// tests can kill a run in the middle of its write. Unset: no delay. Compiled
/// only with the `test-hooks` feature, which the tests turn on (Cargo.toml).
#[cfg(feature = "test-hooks")]
pub fn test_delay() {
    if let Some(ms) = std::env::var_os("COLLOC_TEST_WRITE_DELAY_MS")
        .and_then(|v| v.to_str().and_then(|s| s.parse::<u64>().ok()))
    {
        std::thread::sleep(std::time::Duration::from_millis(ms));
    }
}

/// Without the `test-hooks` feature (every build but the tests'): nothing.
#[cfg(not(feature = "test-hooks"))]
#[inline(always)]
pub fn test_delay() {}

/// What sits in a target directory.
enum Entry {
    /// One of colloc's output files (or the Ipopt output file of this run).
    Ours,
    /// A regular file colloc did not write: carried over as a hard link.
    File,
    /// A symbolic link colloc did not write: re-created.
    Symlink(PathBuf),
    /// Anything else: a reason to refuse the target.
    Other(&'static str),
}

fn classify(path: &Path, name: &OsStr, ours: &[String]) -> io::Result<Entry> {
    if ours.iter().any(|o| OsStr::new(o) == name) {
        return Ok(Entry::Ours);
    }
    let meta = fs::symlink_metadata(path)?;
    let ft = meta.file_type();
    Ok(if ft.is_file() {
        Entry::File
    } else if ft.is_symlink() {
        Entry::Symlink(fs::read_link(path)?)
    } else if ft.is_dir() {
        Entry::Other("a directory")
    } else {
        Entry::Other("a special file")
    })
}

/// The entries of `dir`, classified.
fn entries(dir: &Path, ours: &[String]) -> io::Result<Vec<(OsString, Entry)>> {
    let mut out = Vec::new();
    for e in fs::read_dir(dir)? {
        let e = e?;
        let name = e.file_name();
        let entry = classify(&e.path(), &name, ours)?;
        out.push((name, entry));
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(out)
}

/// A `--out` directory reserved for one run (see the module docs).
#[derive(Debug)]
pub struct OutputTarget {
    /// The target as the user named it (for messages).
    shown: PathBuf,
    /// Its canonical parent and its name there.
    parent: PathBuf,
    name: OsString,
    /// The target directory, open and locked.
    #[cfg_attr(not(unix), allow(dead_code))]
    lock: File,
    /// The staging directory beside it.
    staging: PathBuf,
    /// File names colloc owns in the target.
    ours: Vec<String>,
    /// The target did not exist before this run.
    created: bool,
    committed: bool,
    /// A failed commit: the staging directory holds the new outputs.
    keep_staging: bool,
}

impl OutputTarget {
    /// Reserves `out` for a run that writes `files` (its output files and,
    /// if any, Ipopt's `output_file`) and reads `inputs`: refuses a target
    /// where a written file would replace an input, a target that is not a
    /// directory or cannot be created, one another run is writing to, one
    /// that holds subdirectories or special files, and a parent where no
    /// staging directory can be made. Nothing is solved yet; every refusal is
    /// bad input (exit 2).
    pub fn prepare(
        out: &Path,
        files: &[String],
        inputs: &[&Path],
    ) -> Result<OutputTarget, OutputError> {
        let shown = out.to_path_buf();
        let refs: Vec<&str> = files.iter().map(String::as_str).collect();
        super::check_output_dir(out, &refs, inputs)?;
        let cannot = |what: &str, e: io::Error| OutputError::Unusable {
            dir: shown.display().to_string(),
            reason: format!("{what}: {e}"),
        };
        if let Ok(meta) = fs::symlink_metadata(out) {
            if meta.file_type().is_symlink() && fs::metadata(out).is_err() {
                return Err(OutputError::Unusable {
                    dir: shown.display().to_string(),
                    reason: "it is a symbolic link to nothing".into(),
                });
            }
        }
        // Created here, or by someone else (a run started at the same time):
        // only a directory this run created is removed again on a refusal.
        let created = if out.exists() {
            false
        } else {
            if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
                fs::create_dir_all(parent).map_err(|e| cannot("cannot create the directory", e))?;
            }
            match fs::create_dir(out) {
                Ok(()) => true,
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists && out.is_dir() => false,
                Err(e) => return Err(cannot("cannot create the directory", e)),
            }
        };
        let target = match Self::lock_and_check(out, &shown, files, created) {
            Ok(t) => t,
            Err(e) => {
                // (Busy: the run holding the lock uses the directory.)
                if created && !matches!(e, OutputError::Busy(_)) {
                    let _ = fs::remove_dir(out);
                }
                return Err(e);
            }
        };
        target.remove_stale_staging();
        fs::create_dir(&target.staging).map_err(|e| {
            target.undo_creation();
            cannot(
                &format!(
                    "cannot create a staging directory beside it ({})",
                    target.parent.display()
                ),
                e,
            )
        })?;
        Ok(target)
    }

    /// Locks the (existing) target and checks its contents.
    fn lock_and_check(
        out: &Path,
        shown: &Path,
        files: &[String],
        created: bool,
    ) -> Result<OutputTarget, OutputError> {
        let dir = shown.display().to_string();
        let unusable = |reason: String| OutputError::Unusable {
            dir: dir.clone(),
            reason,
        };
        let canonical = fs::canonicalize(out)
            .map_err(|e| unusable(format!("cannot resolve the directory: {e}")))?;
        if !canonical.is_dir() {
            return Err(OutputError::NotADirectory(dir));
        }
        // The swap would move the working directory of whoever started the
        // run (`--out .`, `--out ..`) out from under it.
        if let Ok(cwd) = std::env::current_dir().and_then(fs::canonicalize) {
            if cwd.starts_with(&canonical) {
                return Err(unusable(
                    "it is the working directory or holds it; a run swaps its output directory in place as a whole: choose a directory below it, e.g. --out out".into(),
                ));
            }
        }
        let (Some(parent), Some(name)) = (canonical.parent(), canonical.file_name()) else {
            return Err(unusable(
                "expected a directory with a parent (a run swaps its output directory into place)"
                    .into(),
            ));
        };
        let lock = File::open(&canonical)
            .map_err(|e| unusable(format!("cannot open the directory: {e}")))?;
        lock_exclusive(&lock).map_err(|e| match e {
            LockError::Busy => OutputError::Busy(dir.clone()),
            LockError::Io(e) => unusable(format!("cannot lock the directory: {e}")),
        })?;
        let target = OutputTarget {
            shown: shown.to_path_buf(),
            parent: parent.to_path_buf(),
            name: name.to_os_string(),
            lock,
            staging: parent.join(format!(
                "{}{}-{}",
                staging_prefix(name),
                std::process::id(),
                std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map(|d| d.as_nanos())
                    .unwrap_or(0)
            )),
            ours: files.to_vec(),
            created,
            committed: false,
            keep_staging: false,
        };
        #[cfg(unix)]
        {
            // The path may have been swapped between open and lock (by a
            // run that just committed): then the lock is on the old directory.
            use std::os::unix::fs::MetadataExt;
            let (a, b) = (target.lock.metadata(), fs::metadata(target.path()));
            if let (Ok(a), Ok(b)) = (a, b) {
                if (a.dev(), a.ino()) != (b.dev(), b.ino()) {
                    return Err(OutputError::Busy(dir));
                }
            }
        }
        let listed = entries(&target.path(), files)
            .map_err(|e| unusable(format!("cannot list the directory: {e}")))?;
        for (name, entry) in &listed {
            if let Entry::Other(what) = entry {
                return Err(unusable(format!(
                    "it holds {what} `{}` that colloc did not write; a run puts its output directory in place as a whole and would have to move it: choose an empty directory or one holding only files",
                    name.to_string_lossy()
                )));
            }
        }
        Ok(target)
    }

    /// The target's canonical path.
    pub fn path(&self) -> PathBuf {
        self.parent.join(&self.name)
    }

    /// The target as the user named it.
    pub fn shown(&self) -> &Path {
        &self.shown
    }

    /// The staging directory: write every output here.
    pub fn staging(&self) -> &Path {
        &self.staging
    }

    /// Removes staging directories of this target left by runs that were
    /// killed (this run holds the target's lock, so no live run owns them):
    /// their colloc output files, and files that also live elsewhere (hard
    /// links, nlink > 1) or symbolic links. A directory holding anything
    /// else is left alone.
    fn remove_stale_staging(&self) {
        let prefix = staging_prefix(&self.name);
        let Ok(rd) = fs::read_dir(&self.parent) else {
            return;
        };
        for e in rd.flatten() {
            let name = e.file_name();
            if !name.to_string_lossy().starts_with(&prefix) || e.path() == self.staging {
                continue;
            }
            let dir = e.path();
            if !fs::symlink_metadata(&dir).is_ok_and(|m| m.is_dir()) {
                continue;
            }
            let _ = remove_known(&dir, &self.ours, Leftover::Stale(&self.path()));
        }
    }

    /// Puts the staging directory in place of the target (see the module
    /// docs); returns the target's path. On an error the new outputs stay in
    /// the staging directory (the message says where) and the target is
    /// unchanged.
    pub fn commit(mut self) -> Result<PathBuf, OutputError> {
        let r = self.commit_inner();
        if r.is_err() && !self.committed {
            // Keep the new outputs where the message says they are.
            self.keep_staging = true;
        }
        r
    }

    /// The steps of [`OutputTarget::commit`]: flush the outputs, carry the
    /// user's files over, lock the new directory, swap it in, remove the old
    /// result.
    fn commit_inner(&mut self) -> Result<PathBuf, OutputError> {
        let target = self.path();
        sync_files(&self.staging).map_err(|e| self.commit_error("cannot flush the outputs", e))?;
        test_delay();
        let existed = target.is_dir();
        let carried = if existed {
            let carried = self.carry_over(&target)?;
            copy_mode(&target, &self.staging);
            carried
        } else {
            Vec::new()
        };
        sync_dir(&self.staging).map_err(|e| self.commit_error("cannot flush", e))?;
        // Whoever opens the target after the swap must find it locked too.
        let new_lock = File::open(&self.staging)
            .map_err(|e| self.commit_error("cannot open the staging directory", e))?;
        let _ = lock_exclusive(&new_lock);
        test_delay();
        self.swap_in(&target, existed)?;
        self.committed = true;
        let _ = sync_dir(&self.parent);
        test_delay();
        // The old result now sits at the staging path.
        if existed {
            self.remove_swapped_out(&target, carried);
        }
        drop(new_lock);
        Ok(target)
    }

    /// A failed commit step: `what` failed with `e`; the new outputs stay in
    /// the staging directory.
    fn commit_error(&self, what: &str, e: io::Error) -> OutputError {
        OutputError::Commit {
            dir: self.shown.display().to_string(),
            reason: format!("{what}: {e}"),
            staging: self.staging.display().to_string(),
        }
    }

    /// Carries the files of the existing `target` that colloc did not write
    /// into the staging directory (hard links; symbolic links re-created),
    /// unless a new output has the same name; returns their names.
    fn carry_over(&self, target: &Path) -> Result<Vec<OsString>, OutputError> {
        let listed = entries(target, &self.ours)
            .map_err(|e| self.commit_error("cannot list the directory", e))?;
        let mut carried = Vec::new();
        for (name, entry) in listed {
            let (from, to) = (target.join(&name), self.staging.join(&name));
            if to.exists() || fs::symlink_metadata(&to).is_ok() {
                continue; // a new output of the same name replaces it
            }
            let cannot = |e| self.commit_error(&format!("cannot carry over {}", from.display()), e);
            match entry {
                Entry::Ours => continue,
                Entry::File => fs::hard_link(&from, &to).map_err(cannot)?,
                Entry::Symlink(link) => symlink(&link, &to).map_err(cannot)?,
                Entry::Other(what) => {
                    return Err(self.commit_error(
                        &format!("{} is {what}", from.display()),
                        io::Error::other("not carried over"),
                    ))
                }
            }
            carried.push(name);
        }
        Ok(carried)
    }

    /// Puts the staging directory in place of `target`: one exchange if the
    /// target `existed` (two renames where the system cannot exchange),
    /// else one rename.
    fn swap_in(&self, target: &Path, existed: bool) -> Result<(), OutputError> {
        if !existed {
            return fs::rename(&self.staging, target)
                .map_err(|e| self.commit_error("cannot put the result in place", e));
        }
        match exchange(&self.staging, target) {
            Ok(()) => Ok(()),
            Err(e) if exchange_unsupported(&e) => {
                // No RENAME_EXCHANGE on this system or file system: move
                // the old result aside, then the new one in. Between the
                // two renames the target is briefly missing; a kill there
                // leaves the old result complete under the aside name and
                // the new one complete in the staging directory.
                let aside = PathBuf::from(format!("{}-old", self.staging.display()));
                fs::rename(target, &aside)
                    .map_err(|e| self.commit_error("cannot move the old result aside", e))?;
                if let Err(e) = fs::rename(&self.staging, target) {
                    let _ = fs::rename(&aside, target);
                    return Err(self.commit_error("cannot put the new result in place", e));
                }
                fs::rename(&aside, &self.staging).ok();
                Ok(())
            }
            Err(e) => Err(self.commit_error("cannot swap the result into place", e)),
        }
    }

    /// Removes the old result, now at the staging path, if it holds only
    /// colloc's outputs and the `carried` files (still the same files in
    /// `target`); else keeps it and warns.
    fn remove_swapped_out(&self, target: &Path, carried: Vec<OsString>) {
        let carried_in: Vec<(OsString, PathBuf)> = carried
            .into_iter()
            .map(|n| {
                let p = target.join(&n);
                (n, p)
            })
            .collect();
        if let Err(kept) =
            remove_known(&self.staging, &self.ours, Leftover::SwappedOut(&carried_in))
        {
            crate::errln!(
                "warning: the previous contents of {} are kept in {}: {kept}",
                self.shown.display(),
                self.staging.display()
            );
        }
    }

    /// Removes the target if this run created it and it is still empty.
    fn undo_creation(&self) {
        if self.created && !self.committed {
            let _ = fs::remove_dir(self.path());
        }
    }
}

impl Drop for OutputTarget {
    fn drop(&mut self) {
        if !self.committed && !self.keep_staging {
            let _ = remove_known(&self.staging, &self.ours, Leftover::Unused);
            self.undo_creation();
        }
    }
}

/// What a directory colloc is about to remove held.
enum Leftover<'a> {
    /// This run's staging directory, never swapped in: its outputs only.
    Unused,
    /// The old target after the swap, and the files carried over from it
    /// (name, new path): those must be the same files in the new target.
    SwappedOut(&'a [(OsString, PathBuf)]),
    /// A staging directory of a killed run beside this target: files that
    /// have another hard link, and symbolic links the target has too.
    Stale(&'a Path),
}

/// Why [`remove_known`] kept a directory.
#[derive(Debug, thiserror::Error)]
enum Kept {
    /// Listing or removing the directory itself failed.
    #[error("{0}")]
    Unlisted(io::Error),
    #[error("it holds files colloc did not write or carry over: {}", .0.join(", "))]
    Foreign(Vec<String>),
    #[error("{}: {source}", path.display())]
    Remove { path: PathBuf, source: io::Error },
}

/// Empties and removes `dir` if it holds only what colloc may delete: its
/// output files (`ours`) and what `what` says lives elsewhere too. Returns
/// why it was kept.
fn remove_known(dir: &Path, ours: &[String], what: Leftover<'_>) -> Result<(), Kept> {
    let listed = match entries(dir, ours) {
        Ok(l) => l,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(Kept::Unlisted(e)),
    };
    let mut keep = Vec::new();
    let mut remove = Vec::new();
    for (name, entry) in listed {
        let path = dir.join(&name);
        let deletable = match (&entry, &what) {
            (Entry::Ours, _) => true,
            (Entry::Other(_), _) | (_, Leftover::Unused) => false,
            (Entry::File | Entry::Symlink(_), Leftover::SwappedOut(c)) => {
                c.iter().any(|(n, p)| *n == name && same_entry(&path, p))
            }
            (Entry::File, Leftover::Stale(_)) => nlink(&path) > 1,
            (Entry::Symlink(_), Leftover::Stale(t)) => same_entry(&path, &t.join(&name)),
        };
        if deletable {
            remove.push(path);
        } else {
            keep.push(name.to_string_lossy().into_owned());
        }
    }
    if !keep.is_empty() {
        return Err(Kept::Foreign(keep));
    }
    for p in remove {
        fs::remove_file(&p).map_err(|source| Kept::Remove { path: p, source })?;
    }
    fs::remove_dir(dir).map_err(Kept::Unlisted)
}

/// The same file (hard links), or two symbolic links with the same text.
fn same_entry(a: &Path, b: &Path) -> bool {
    match (fs::read_link(a), fs::read_link(b)) {
        (Ok(x), Ok(y)) => x == y,
        (Err(_), Err(_)) => {
            #[cfg(unix)]
            {
                use std::os::unix::fs::MetadataExt;
                match (fs::symlink_metadata(a), fs::symlink_metadata(b)) {
                    (Ok(x), Ok(y)) => (x.dev(), x.ino()) == (y.dev(), y.ino()),
                    _ => false,
                }
            }
            #[cfg(not(unix))]
            {
                super::same_file(a, b)
            }
        }
        _ => false,
    }
}

fn sync_files(dir: &Path) -> io::Result<()> {
    for e in fs::read_dir(dir)? {
        let e = e?;
        if e.file_type()?.is_file() {
            File::open(e.path())?.sync_all()?;
        }
    }
    Ok(())
}

fn sync_dir(dir: &Path) -> io::Result<()> {
    File::open(dir)?.sync_all()
}

fn nlink(p: &Path) -> u64 {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        fs::symlink_metadata(p).map(|m| m.nlink()).unwrap_or(1)
    }
    #[cfg(not(unix))]
    {
        let _ = p;
        1
    }
}

fn copy_mode(from: &Path, to: &Path) {
    if let Ok(m) = fs::metadata(from) {
        let _ = fs::set_permissions(to, m.permissions());
    }
}

#[cfg(unix)]
fn symlink(link: &Path, to: &Path) -> io::Result<()> {
    std::os::unix::fs::symlink(link, to)
}

#[cfg(not(unix))]
fn symlink(_link: &Path, _to: &Path) -> io::Result<()> {
    Err(io::Error::other("symbolic links are not carried over here"))
}

enum LockError {
    Busy,
    Io(io::Error),
}

/// `flock(LOCK_EX | LOCK_NB)` on an open file (a directory here); released
/// when the file is closed, or when the process ends however it ends.
#[cfg(unix)]
fn lock_exclusive(f: &File) -> Result<(), LockError> {
    use std::os::unix::io::AsRawFd;
    // SAFETY: flock on a valid, open descriptor.
    let r = unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    if r == 0 {
        return Ok(());
    }
    let e = io::Error::last_os_error();
    if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
        Err(LockError::Busy)
    } else {
        Err(LockError::Io(e))
    }
}

#[cfg(not(unix))]
fn lock_exclusive(_f: &File) -> Result<(), LockError> {
    Ok(())
}

fn cstr(p: &Path) -> io::Result<CString> {
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        CString::new(p.as_os_str().as_bytes()).map_err(|_| io::Error::other("NUL in a path"))
    }
    #[cfg(not(unix))]
    {
        CString::new(p.to_string_lossy().as_bytes()).map_err(|_| io::Error::other("NUL in a path"))
    }
}

/// Exchanges two directories atomically (`renameat2(RENAME_EXCHANGE)`).
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> io::Result<()> {
    let (ca, cb) = (cstr(a)?, cstr(b)?);
    // SAFETY: two NUL-terminated paths, resolved from the working directory
    // (both are absolute here).
    let r = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            ca.as_ptr(),
            libc::AT_FDCWD,
            cb.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if r == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

#[cfg(not(target_os = "linux"))]
fn exchange(a: &Path, b: &Path) -> io::Result<()> {
    let _ = (cstr(a)?, cstr(b)?);
    Err(io::Error::from(io::ErrorKind::Unsupported))
}

/// Whether an exchange failed because the system or file system lacks it.
fn exchange_unsupported(e: &io::Error) -> bool {
    #[cfg(unix)]
    if matches!(e.raw_os_error(), Some(libc::EINVAL) | Some(libc::ENOSYS)) {
        return true;
    }
    e.kind() == io::ErrorKind::Unsupported
}
