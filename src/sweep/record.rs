//! A variant's run record (`DIR/records/ID.json`): how the sweep ran it,
//! written by the runner and read by the checks, the table and the next run.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::plan::SweepDir;
use crate::backend::Status;
use crate::output::{read_regular, InputError};

/// A record's status: the status of the solution the run wrote, or
/// `error` if it wrote none.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(into = "String", try_from = "String")]
pub enum RunStatus {
    Solution(Status),
    #[default]
    Error,
}

impl RunStatus {
    pub fn as_str(&self) -> &'static str {
        match self {
            RunStatus::Solution(s) => s.as_str(),
            RunStatus::Error => "error",
        }
    }
}

impl std::fmt::Display for RunStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl From<RunStatus> for String {
    fn from(s: RunStatus) -> String {
        s.as_str().to_string()
    }
}

impl TryFrom<String> for RunStatus {
    type Error = crate::backend::UnknownStatus;

    fn try_from(s: String) -> Result<Self, <Self as TryFrom<String>>::Error> {
        if s == RunStatus::Error.as_str() {
            Ok(RunStatus::Error)
        } else {
            s.parse().map(RunStatus::Solution)
        }
    }
}

/// A record that does not read, named with its file.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{}: {source}", path.display())]
    Read { path: PathBuf, source: InputError },
    #[error("{}: not a run record: {source}", path.display())]
    NotARecord {
        path: PathBuf,
        source: serde_json::Error,
    },
}

/// Largest record file read, bytes (a record is a few hundred bytes).
pub const MAX_RECORD_BYTES: u64 = 1 << 20;

/// How the sweep ran one variant (`DIR/records/ID.json`).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Record {
    pub id: String,
    /// The run's status (`solved`, `failed`, `interrupted`), or `error` if
    /// `colloc run` wrote no solution.
    pub status: RunStatus,
    /// The solved variant it was warm-started from, if any (a failed warm
    /// start is retried cold: then `None` and `warm_start_failed`).
    pub warm_start_from: Option<String>,
    pub warm_start_failed: bool,
    /// Wall time of the `colloc run` process(es), s.
    pub wall_s: f64,
    pub exit_code: Option<i32>,
    /// SHA-256 of the variant's problem file the run was given (the
    /// manifest's, unless the file was changed; see `verify`).
    #[serde(default)]
    pub problem_sha256: Option<String>,
    /// SHA-256 of the `solution.json` the run wrote (None: it wrote none).
    #[serde(default)]
    pub solution_sha256: Option<String>,
    /// The `colloc` arguments of the run that gave the result (its warm
    /// start included), to reproduce it alone.
    pub command: Vec<String>,
    /// Set when the run resumed the variant's own interrupted result (a
    /// cancelled Slurm task, a time limit, Ctrl-C) instead of starting over.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resumed: Option<Resumed>,
}

/// Where a resumed run started: the last iterate of the variant's
/// interrupted run (`ipopt.point`, with its multipliers), copied to
/// `DIR/resume/ID.json`, and Ipopt's barrier parameter there.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Resumed {
    /// Iterations of the interrupted run.
    pub interrupted_after: usize,
    /// Its barrier parameter at the last iterate, the resumed run's
    /// `mu_init` (None if its history has none).
    pub mu: Option<f64>,
    /// The copy it started from and its SHA-256 (the interrupted
    /// `solution.json`, byte for byte).
    pub warm_start_file: String,
    pub sha256: String,
}

/// A variant's record (`DIR/records/ID.json`): None if the sweep wrote
/// none; an error if it is not a regular file of bounded size holding a
/// record.
pub fn read_record(dir: &SweepDir, id: &str) -> Result<Option<Record>, RecordError> {
    let path = dir.record(id);
    if std::fs::symlink_metadata(&path).is_err() {
        return Ok(None);
    }
    let bytes = match read_regular(&path, MAX_RECORD_BYTES, "record") {
        Ok(b) => b,
        Err(source) => return Err(RecordError::Read { path, source }),
    };
    serde_json::from_slice(&bytes)
        .map(Some)
        .map_err(|source| RecordError::NotARecord { path, source })
}
