//! How far a sweep directory is trusted: a variant's result counts only if
//! it checks. The plan records the SHA-256 of each variant's problem file
//! in the manifest; the runner records, in `records/ID.json`, the digest of
//! the problem file it ran and of the `solution.json` the run wrote. A
//! result is the variant's if the run directory is a real directory, the
//! solution is a regular file of bounded size whose digest is the
//! record's, and the record's problem digest is the manifest's (and the
//! variant's file still has it). Anything else is reported for what it is:
//! `missing`, `foreign`, `tampered`, `unrecorded` or `unreadable`, never as
//! the status the file claims.

use super::plan::{Entry, SweepDir};
use super::record::{read_record, Record, RunStatus};
use crate::backend::Status;
use crate::output::digest::sha256_hex;
use crate::output::{check_owned_dir, read_regular, MAX_SOLUTION_BYTES};

/// What a variant's run directory holds, as far as it checks.
#[derive(Debug)]
pub enum Check {
    /// No solution: not run, or a run that wrote none (its record, if any).
    NoSolution(Option<Record>),
    /// A result that does not check: its status (`missing`, `foreign`, ...)
    /// and why.
    Bad { status: &'static str, why: String },
    /// The variant's own result: its record (if the sweep wrote one) and
    /// the solution's text.
    Good {
        record: Option<Record>,
        text: String,
    },
}

impl Check {
    /// Whether this is a good result whose status is `solved`.
    pub fn solved(&self) -> bool {
        match self {
            Check::Good { text, .. } => solution_status(text) == Some(Status::Solved),
            _ => false,
        }
    }
}

/// The `status` field of a solution's text, if it has one.
pub fn solution_status(text: &str) -> Option<Status> {
    #[derive(serde::Deserialize)]
    struct Head {
        status: Status,
    }
    serde_json::from_str::<Head>(text).ok().map(|h| h.status)
}

/// The `problem_sha256` field of a solution's text, if it has one.
pub fn solution_problem_digest(text: &str) -> Option<String> {
    #[derive(serde::Deserialize)]
    struct Head {
        problem_sha256: Option<String>,
    }
    serde_json::from_str::<Head>(text)
        .ok()
        .and_then(|h| h.problem_sha256)
}

/// The digest of a variant's problem file as it is now, if it can be read.
pub fn variant_digest(dir: &SweepDir, id: &str) -> Option<String> {
    read_regular(
        &dir.variant_file(id),
        crate::problem::MAX_PROBLEM_BYTES,
        "variant",
    )
    .ok()
    .map(|b| sha256_hex(&b))
}

/// Checks a (valid) variant's run directory.
pub fn check(dir: &SweepDir, e: &Entry) -> Check {
    let id = &e.variant.id;
    let bad = |status, why: String| Check::Bad { status, why };
    let run = dir.run_dir(id);
    if let Err(why) = check_owned_dir(&run) {
        return bad("tampered", why.to_string());
    }
    let file = dir.solution(id);
    let record = match read_record(dir, id) {
        Ok(r) => r,
        Err(why) => return bad("tampered", why.to_string()),
    };
    let present = std::fs::symlink_metadata(&file).is_ok();
    if !present {
        // A record of a run that wrote a result (a digest, or a status
        // only a solution has) without the result is a missing one.
        return match record {
            Some(r) if r.solution_sha256.is_some() || r.status != RunStatus::Error => bad(
                "missing",
                format!(
                    "{}: missing, though {} records a `{}` result of the run",
                    file.display(),
                    dir.record(id).display(),
                    r.status
                ),
            ),
            r => Check::NoSolution(r),
        };
    }
    let bytes = match read_regular(&file, MAX_SOLUTION_BYTES, "solution") {
        Ok(b) => b,
        Err(err) => return bad("unreadable", format!("{}: {err}", file.display())),
    };
    if let Some(bad) = check_ties(dir, e, &bytes, record.as_ref()) {
        return bad;
    }
    match String::from_utf8(bytes) {
        Ok(text) => Check::Good { record, text },
        Err(_) => bad("unreadable", format!("{}: not UTF-8 text", file.display())),
    }
}

/// The ties of a present result (`bytes`, the solution's) to its variant:
/// the problem digest it names is the manifest's, the record (if any)
/// names this very file and the same problem, and the variant's file is
/// unchanged; the first that fails as a `foreign` or `tampered` check.
fn check_ties(dir: &SweepDir, e: &Entry, bytes: &[u8], record: Option<&Record>) -> Option<Check> {
    let id = &e.variant.id;
    let file = dir.solution(id);
    let bad = |status, why: String| Some(Check::Bad { status, why });
    let digest = sha256_hex(bytes);
    // The result's own tie to its problem file: the digest the run wrote
    // into it must be the manifest's for this variant.
    let expected = e.sha256.as_deref();
    let named = std::str::from_utf8(bytes)
        .ok()
        .and_then(solution_problem_digest);
    if expected.is_none() || named.as_deref() != expected {
        return bad(
            "foreign",
            format!(
                "{}: the result of another problem file than this variant's (its `problem_sha256` is not the manifest's)",
                file.display()
            ),
        );
    }
    // The record, if the sweep wrote one (it is written after the run's
    // result is in place: a sweep killed in between leaves none), must
    // name this very file and the same problem.
    if let Some(r) = record {
        if r.solution_sha256.as_deref().is_some_and(|d| d != digest) {
            return bad(
                "foreign",
                format!(
                    "{}: not the result the sweep's run wrote (its SHA-256 {digest} differs from the one in {})",
                    file.display(),
                    dir.record(id).display()
                ),
            );
        }
        if r.problem_sha256
            .as_deref()
            .is_some_and(|d| Some(d) != expected)
        {
            return bad(
                "foreign",
                format!(
                    "{}: records a run of another problem file than this variant's",
                    dir.record(id).display()
                ),
            );
        }
    }
    if variant_digest(dir, id).as_deref() != expected {
        return bad(
            "tampered",
            format!(
                "{}: changed since the sweep was planned (its SHA-256 is not the manifest's)",
                dir.variant_file(id).display()
            ),
        );
    }
    None
}
