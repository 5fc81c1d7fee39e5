//! Runs a sweep's variants as `colloc run` processes (each Ipopt solve is
//! one thread; Ipopt and MUMPS are not re-entrant, so processes, not
//! threads), at most `jobs` at a time, each warm-started from the nearest
//! solved variant along the sweep. Every run writes its outputs whole (see
//! `crate::output`), so a crash or Ctrl-C of the sweep loses no finished
//! result, and a re-run skips what is solved.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::SystemTime;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Deserialize;

use super::order::{nearest_solved, pick_next};
use super::plan::{Manifest, SweepDir};
use super::record::{read_record, Record, Resumed, RunStatus};
use super::spec::Variant;
use super::verify;
use crate::backend::Status;
use crate::output::digest::sha256_hex;
use crate::output::{read_regular, write_file_atomically, KindError, MAX_SOLUTION_BYTES};

/// What stops the local runner (a run that fails is recorded, not an
/// error): a file of the sweep it cannot write, or a run it cannot start or
/// wait for.
#[derive(Debug, thiserror::Error)]
pub enum RunnerError {
    #[error(transparent)]
    Layout(#[from] KindError),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: it is {kind}; expected a log file colloc writes", path.display())]
    NotALog { path: PathBuf, kind: &'static str },
    #[error("waiting for a run: {0}")]
    Wait(std::io::Error),
    #[error("cannot start {}: {source}", colloc.display())]
    Start {
        colloc: PathBuf,
        source: std::io::Error,
    },
}

/// `path: error` of an I/O failure.
fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> RunnerError + '_ {
    move |source| RunnerError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The variant's own interrupted result, if it has one that checks (see
/// `verify`) and holds Ipopt's point: what a resumed run starts from.
fn interrupted_result(dir: &SweepDir, e: &super::plan::Entry) -> Option<Interrupted> {
    let verify::Check::Good { text, .. } = verify::check(dir, e) else {
        return None;
    };
    interrupted(text)
}

/// [`Interrupted`] from a `solution.json`'s text: None unless its status is
/// `interrupted` and it holds Ipopt's point.
fn interrupted(text: String) -> Option<Interrupted> {
    #[derive(Deserialize)]
    struct Point {
        point: Option<serde::de::IgnoredAny>,
        #[serde(default)]
        options: Options,
    }
    #[derive(Deserialize, Default)]
    struct Options {
        alpha_for_y: Option<String>,
    }
    #[derive(Deserialize)]
    struct Iter {
        mu: Option<f64>,
    }
    #[derive(Deserialize)]
    struct Head {
        status: Status,
        iterations: usize,
        ipopt: Option<Point>,
        #[serde(default)]
        history: Vec<Iter>,
    }
    let h: Head = serde_json::from_str(&text).ok()?;
    let ipopt = h.ipopt.filter(|p| p.point.is_some())?;
    if h.status != Status::Interrupted {
        return None;
    }
    let mu = h
        .history
        .last()
        .and_then(|i| i.mu)
        .filter(|m| m.is_finite() && *m > 0.0);
    let alpha_for_y = ipopt.options.alpha_for_y.unwrap_or_else(|| "primal".into());
    Some(Interrupted {
        text,
        iterations: h.iterations,
        mu,
        alpha_for_y,
    })
}

/// A variant's interrupted result that its next run resumes from: the
/// `solution.json` text, its iterations, and what the resumed run keeps of
/// the interrupted one's Ipopt (its barrier parameter at the last iterate
/// and its rule for the constraint multipliers' step, which a warm start
/// would otherwise set to its own, [`colloc_ipopt::Start::warm_start_options`]).
struct Interrupted {
    text: String,
    iterations: usize,
    mu: Option<f64>,
    alpha_for_y: String,
}

/// The signals that stop a sweep. Ctrl-C at a terminal reaches only the
/// sweep (its runs have process groups of their own), so the sweep passes
/// it on at once; SIGTERM and SIGHUP may have reached the runs too (Slurm
/// signals every process of a job), so the sweep first gives them time to
/// write their last iterate and stop, and signals only those still running:
/// a second signal would end a run without writing it.
#[derive(Debug, Clone, Default)]
pub struct StopSignals {
    pub interrupt: Arc<AtomicBool>,
    pub terminate: Arc<AtomicBool>,
}

impl StopSignals {
    pub fn any(&self) -> bool {
        self.interrupt.load(Ordering::Relaxed) || self.terminate.load(Ordering::Relaxed)
    }
}

/// How long runs get to stop on their own after a SIGTERM or SIGHUP, in
/// a local sweep.
pub const GRACE: Duration = Duration::from_secs(3);

/// The same in a Slurm array task: Slurm signals every process of a
/// cancelled or timed-out task, its run too, and kills what is left after
/// its KillWait (30 s by default); a second signal from the task before
/// the run has written its last iterate would lose it.
pub const TASK_GRACE: Duration = Duration::from_secs(20);

/// What the runner is asked to do.
#[derive(Debug, Clone)]
pub struct RunnerSettings {
    /// The `colloc` executable the runs use.
    pub colloc: PathBuf,
    pub jobs: usize,
    /// Start every run from the problem file's own start (no warm starts).
    pub cold: bool,
    /// No progress bar and no per-run lines.
    pub quiet: bool,
    /// How long runs get to stop on their own after a SIGTERM or SIGHUP
    /// before the sweep signals them itself.
    pub grace: Duration,
}

/// Counts after a run of the runner.
#[derive(Debug, Clone, Copy, Default)]
pub struct Tally {
    pub solved: usize,
    pub failed: usize,
    pub skipped: usize,
    pub interrupted: bool,
}

/// (inode, modification time) of a file, if it exists.
fn file_identity(path: &Path) -> Option<(u64, SystemTime)> {
    use std::os::unix::fs::MetadataExt;
    let m = std::fs::symlink_metadata(path).ok()?;
    Some((m.ino(), m.modified().ok()?))
}

/// The status and SHA-256 of the solution a run just wrote; None if it
/// wrote none (the file is still the one from before it started, or there
/// is none, or it is not a regular file of bounded size).
fn fresh_solution(
    dir: &SweepDir,
    id: &str,
    before: Option<(u64, SystemTime)>,
) -> Option<(Status, String)> {
    let now = file_identity(&dir.solution(id))?;
    if Some(now) == before {
        return None;
    }
    let bytes = read_regular(&dir.solution(id), MAX_SOLUTION_BYTES, "solution").ok()?;
    let status = std::str::from_utf8(&bytes)
        .ok()
        .and_then(verify::solution_status)?;
    Some((status, sha256_hex(&bytes)))
}

struct Running {
    k: usize,
    child: Child,
    /// The run's solution.json before it started (inode, modification
    /// time): a run that writes none must not pass for the previous one's.
    before: Option<(u64, SystemTime)>,
    /// SHA-256 of the variant's problem file when the run was started.
    problem_sha256: Option<String>,
    warm: Option<usize>,
    started: Instant,
    /// Wall time of an earlier, failed warm attempt.
    earlier_s: f64,
    args: Vec<String>,
    warm_failed: bool,
    resumed: Option<Resumed>,
}

/// Runs the given variants (indices into the manifest's), skipping solved
/// ones. `stop` ends it early: no new run starts, each running one is asked
/// to stop (SIGTERM: it writes its last iterate) and waited for.
pub fn run_variants(
    dir: &SweepDir,
    manifest: &Manifest,
    todo: &[usize],
    settings: &RunnerSettings,
    stop: &StopSignals,
) -> Result<Tally, RunnerError> {
    let mut s = Scheduler::new(dir, manifest, todo, settings);
    let result = s.drive(stop);
    if result.is_err() {
        // Nothing left running without a record.
        let _ = s.stop_all(false);
    }
    s.bar.finish_and_clear();
    result.map(|_| s.tally)
}

/// The state of a sweep's local run: what is solved, pending, running and
/// to be retried cold; the counts and the progress bar.
struct Scheduler<'a> {
    dir: &'a SweepDir,
    manifest: &'a Manifest,
    settings: &'a RunnerSettings,
    variants: Vec<&'a Variant>,
    solved: Vec<bool>,
    pending: Vec<usize>,
    running: Vec<Running>,
    /// Variants a failed warm start sends back, with the time it took.
    cold_retry: Vec<(usize, f64)>,
    tally: Tally,
    bar: ProgressBar,
}

impl<'a> Scheduler<'a> {
    fn drive(&mut self, stop: &StopSignals) -> Result<(), RunnerError> {
        loop {
            while self.running.len() < self.settings.jobs.max(1) && !stop.any() {
                if !self.start_next()? {
                    break;
                }
            }
            if self.running.is_empty() {
                return Ok(());
            }
            if stop.any() {
                return self.stop_all(stop.terminate.load(Ordering::Relaxed));
            }
            std::thread::sleep(Duration::from_millis(20));
            self.collect_finished(stop)?;
        }
    }

    fn new(
        dir: &'a SweepDir,
        manifest: &'a Manifest,
        todo: &[usize],
        settings: &'a RunnerSettings,
    ) -> Self {
        let variants: Vec<&Variant> = manifest.variants.iter().map(|e| &e.variant).collect();
        // Solved only as far as it checks (a foreign or tampered result is
        // run again).
        let solved: Vec<bool> = manifest
            .variants
            .iter()
            .map(|e| e.invalid.is_none() && verify::check(dir, e).solved())
            .collect();
        let mut tally = Tally::default();
        let mut pending = Vec::new();
        for &k in todo {
            if solved[k] {
                tally.skipped += 1;
            } else {
                pending.push(k);
            }
        }
        let bar = progress_bar(pending.len(), settings.quiet);
        let s = Scheduler {
            dir,
            manifest,
            settings,
            variants,
            solved,
            pending,
            running: Vec::new(),
            cold_retry: Vec::new(),
            tally,
            bar,
        };
        if s.tally.skipped > 0 {
            s.say(format!(
                "{} variants already solved: skipped",
                s.tally.skipped
            ));
        }
        s.update();
        s
    }

    /// A line above the bar unless quiet.
    fn say(&self, line: String) {
        if !self.settings.quiet {
            say(&self.bar, line);
        }
    }

    fn update(&self) {
        self.bar.set_message(format!(
            "solved {}, failed {}, running {}, remaining {}",
            self.tally.solved,
            self.tally.failed,
            self.running.len(),
            self.pending.len() + self.cold_retry.len()
        ));
    }

    /// Starts the next run (a cold retry first); false if none is left.
    fn start_next(&mut self) -> Result<bool, RunnerError> {
        refresh_solved(self.dir, self.manifest, &mut self.solved);
        let (k, mut warm, earlier_s, warm_failed) = if let Some((k, s)) = self.cold_retry.pop() {
            (k, None, s, true)
        } else {
            let running: Vec<usize> = self.running.iter().map(|r| r.k).collect();
            let Some(i) = pick_next(&self.pending, &running, &self.solved, &self.variants) else {
                return Ok(false);
            };
            let k = self.pending.remove(i);
            let warm = if self.settings.cold {
                None
            } else {
                nearest_solved(k, &self.solved, &self.variants)
            };
            (k, warm, 0.0, false)
        };
        let id = &self.variants[k].id;
        // A variant interrupted before resumes from its last iterate
        // (not after a failed resume, nor with --cold).
        let mut resumed = None;
        let mut warm_file = warm.map(|w| self.dir.solution(&self.variants[w].id));
        let mut extra = Vec::new();
        if !warm_failed && !self.settings.cold {
            if let Some(Interrupted {
                text,
                iterations: n,
                mu,
                alpha_for_y,
            }) = interrupted_result(self.dir, &self.manifest.variants[k])
            {
                let copy = self.dir.resume(id);
                let parent = copy.parent().expect("a file in resume/");
                crate::output::check_owned_dir(parent)?;
                std::fs::create_dir_all(parent).map_err(io_error(parent))?;
                write_file_atomically(&copy, text.as_bytes()).map_err(io_error(&copy))?;
                if let Some(mu) = mu {
                    extra = vec!["--ipopt".into(), format!("mu_init={mu:e}")];
                }
                extra.extend(["--ipopt".into(), format!("alpha_for_y={alpha_for_y}")]);
                resumed = Some(Resumed {
                    interrupted_after: n,
                    mu,
                    warm_start_file: copy.display().to_string(),
                    sha256: sha256_hex(text.as_bytes()),
                });
                warm_file = Some(copy);
                warm = None;
            }
        }
        let before = file_identity(&self.dir.solution(id));
        let problem_sha256 = verify::variant_digest(self.dir, id);
        let (child, args) = spawn(self.dir, id, warm_file.as_deref(), &extra, self.settings)?;
        self.running.push(Running {
            k,
            child,
            before,
            problem_sha256,
            args,
            warm,
            started: Instant::now(),
            earlier_s,
            warm_failed,
            resumed,
        });
        self.update();
        Ok(true)
    }

    /// Asks every running run to stop (once: a second signal would end it
    /// without writing), waits for them and records them. After a SIGTERM
    /// or SIGHUP (`grace`), first waits for the runs that got it too.
    fn stop_all(&mut self, grace: bool) -> Result<(), RunnerError> {
        self.tally.interrupted = true;
        let deadline = Instant::now()
            + if grace {
                self.settings.grace
            } else {
                Duration::ZERO
            };
        while Instant::now() < deadline
            && self
                .running
                .iter_mut()
                .any(|r| matches!(r.child.try_wait(), Ok(None)))
        {
            std::thread::sleep(Duration::from_millis(20));
        }
        for r in &mut self.running {
            if matches!(r.child.try_wait(), Ok(None)) {
                // SAFETY: kill(2) on our own child's pid has no memory effects.
                unsafe {
                    libc::kill(r.child.id() as i32, libc::SIGTERM);
                }
            }
        }
        for mut r in std::mem::take(&mut self.running) {
            let code = r.child.wait().ok().and_then(|c| c.code());
            finish(
                self.dir,
                &self.variants,
                r,
                code,
                &mut self.tally,
                &mut self.solved,
            )?;
        }
        Ok(())
    }

    /// Records the runs that have ended; a warm-started one that did not
    /// solve goes back to be run cold.
    fn collect_finished(&mut self, stop: &StopSignals) -> Result<(), RunnerError> {
        let mut i = 0;
        while i < self.running.len() {
            let code = match self.running[i].child.try_wait() {
                Ok(Some(code)) => code,
                Ok(None) => {
                    i += 1;
                    continue;
                }
                Err(e) => return Err(RunnerError::Wait(e)),
            };
            let r = self.running.swap_remove(i);
            let v = self.variants[r.k];
            let status = fresh_solution(self.dir, &v.id, r.before).map(|(s, _)| s);
            // Exit 2 is bad input or a run directory another run holds:
            // a cold start would not change it.
            let unsolved = status != Some(Status::Solved)
                && status != Some(Status::Interrupted)
                && code.code() != Some(2)
                && !stop.any();
            let from = match (r.warm, &r.resumed) {
                (Some(w), _) => Some(format!("warm start from {}", self.variants[w].id)),
                (None, Some(_)) => Some("resumed from its interrupted iterate, it".to_string()),
                (None, None) => None,
            };
            if let (Some(from), true) = (from, unsolved) {
                self.say(format!(
                    "{} {}: {from} did not solve ({}); again from the problem's own start",
                    v.id,
                    self.manifest.describe(v),
                    status.map(|s| s.as_str()).unwrap_or("no solution")
                ));
                self.cold_retry
                    .push((r.k, r.earlier_s + r.started.elapsed().as_secs_f64()));
                continue;
            }
            let line = finish(
                self.dir,
                &self.variants,
                r,
                code.code(),
                &mut self.tally,
                &mut self.solved,
            )?;
            self.say(format!("{} {}: {line}", v.id, self.manifest.describe(v)));
            self.bar.inc(1);
            self.update();
        }
        Ok(())
    }
}

/// Writes a finished run's record and counts it; a line for the console.
fn finish(
    dir: &SweepDir,
    variants: &[&Variant],
    r: Running,
    code: Option<i32>,
    tally: &mut Tally,
    solved: &mut [bool],
) -> Result<String, RunnerError> {
    let id = &variants[r.k].id;
    let wall = r.earlier_s + r.started.elapsed().as_secs_f64();
    let fresh = fresh_solution(dir, id, r.before);
    let status = fresh.as_ref().map(|(s, _)| *s);
    let record = Record {
        id: id.clone(),
        status: status.map_or(RunStatus::Error, RunStatus::Solution),
        warm_start_from: r.warm.map(|w| variants[w].id.clone()),
        warm_start_failed: r.warm_failed,
        wall_s: wall,
        exit_code: code,
        problem_sha256: r.problem_sha256.clone(),
        solution_sha256: fresh.map(|(_, d)| d),
        command: r.args.clone(),
        resumed: r.resumed.clone(),
    };
    let json = serde_json::to_string_pretty(&record).expect("a record serializes") + "\n";
    let path = dir.record(id);
    write_file_atomically(&path, json.as_bytes()).map_err(io_error(&path))?;
    match status {
        Some(Status::Solved) => {
            tally.solved += 1;
            solved[r.k] = true;
        }
        Some(Status::Interrupted) => {}
        _ => tally.failed += 1,
    }
    let warm = match (&record.warm_start_from, r.warm_failed, &record.resumed) {
        (Some(w), _, _) => format!(" (warm from {w})"),
        (None, true, _) => " (cold, after a failed warm start)".into(),
        (None, false, Some(p)) => format!(
            " (resumed from its interrupted iterate after {} iterations)",
            p.interrupted_after
        ),
        (None, false, None) => String::new(),
    };
    Ok(match status {
        Some(s) => format!("{} in {wall:.2} s{warm}", s.as_str()),
        None => format!(
            "no solution (exit {}; see {}){warm}",
            code.map(|c| c.to_string())
                .unwrap_or_else(|| "by signal".into()),
            dir.log(id).display()
        ),
    })
}

/// Marks what other processes (Slurm tasks of the same sweep) solved since:
/// their records, written once a run's outputs are in place, and only as
/// far as the result checks.
fn refresh_solved(dir: &SweepDir, m: &Manifest, solved: &mut [bool]) {
    for (k, e) in m.variants.iter().enumerate() {
        if !solved[k]
            && e.invalid.is_none()
            && read_record(dir, &e.variant.id)
                .is_ok_and(|r| r.is_some_and(|r| r.status == RunStatus::Solution(Status::Solved)))
            && verify::check(dir, e).solved()
        {
            solved[k] = true;
        }
    }
}

fn spawn(
    dir: &SweepDir,
    id: &str,
    warm_file: Option<&Path>,
    extra: &[String],
    settings: &RunnerSettings,
) -> Result<(Child, Vec<String>), RunnerError> {
    let log_path = dir.log(id);
    // Appended: a cold retry keeps the failed warm attempt's log above it.
    // Neither a link out of the sweep (O_NOFOLLOW) nor a FIFO (O_NONBLOCK,
    // then refused) nor a device: a regular file of the sweep's.
    let mut log = {
        use std::os::unix::fs::OpenOptionsExt;
        std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
            .open(&log_path)
            .map_err(io_error(&log_path))?
    };
    match log.metadata() {
        Ok(m) if m.is_file() => {}
        Ok(m) => {
            return Err(RunnerError::NotALog {
                path: log_path,
                kind: crate::output::kind::describe(&m),
            })
        }
        Err(e) => return Err(io_error(&log_path)(e)),
    }
    let err = log.try_clone().map_err(io_error(&log_path))?;
    let mut args: Vec<String> = vec![
        "run".into(),
        dir.variant_file(id).display().to_string(),
        "--out".into(),
        dir.run_dir(id).display().to_string(),
        "--sweep-run".into(),
    ];
    if let Some(w) = warm_file {
        args.push("--warm-start".into());
        args.push(w.display().to_string());
    }
    args.extend(extra.iter().cloned());
    {
        use std::io::Write;
        let _ = writeln!(log, "== {} {}", settings.colloc.display(), args.join(" "));
    }
    let mut cmd = Command::new(&settings.colloc);
    cmd.args(&args);
    cmd.stdin(Stdio::null())
        .stdout(Stdio::from(log))
        .stderr(Stdio::from(err));
    // Its own process group: a Ctrl-C at the terminal reaches the sweep,
    // which then asks each run once to stop (a second signal would end a
    // run without writing it).
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        cmd.process_group(0);
        // If the sweep dies (kill -9), its runs get SIGTERM: they write
        // their last iterate and stop instead of running on unwatched.
        #[cfg(target_os = "linux")]
        // SAFETY: prctl(2) is async-signal-safe, as pre_exec requires.
        unsafe {
            cmd.pre_exec(|| {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
    }
    let child = cmd.spawn().map_err(|source| RunnerError::Start {
        colloc: settings.colloc.clone(),
        source,
    })?;
    Ok((child, args))
}

fn progress_bar(total: usize, quiet: bool) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} {msg} [{elapsed}]")
            .expect("a valid template"),
    );
    bar
}

/// Whether `path` is an executable file (the `--colloc` given).
pub fn is_executable(path: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        path.metadata()
            .map(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
            .unwrap_or(false)
    }
    #[cfg(not(unix))]
    {
        path.is_file()
    }
}

/// A line above the progress bar, or on stderr when there is no bar (not a
/// terminal: a Slurm task's log).
fn say(bar: &ProgressBar, line: String) {
    if bar.is_hidden() {
        crate::errln!("{line}");
    } else {
        bar.println(line);
    }
}

#[cfg(test)]
mod tests {
    use super::interrupted;

    fn solution(status: &str, options: &str) -> String {
        format!(
            r#"{{"status": "{status}", "iterations": 7,
                "ipopt": {{"point": {{"x": [1.0]}}{options}}},
                "history": [{{"mu": 1e-3}}, {{"mu": 2.5e-4}}]}}"#
        )
    }

    #[test]
    fn a_resume_keeps_the_interrupted_runs_barrier_and_multiplier_step() {
        // A cold run records no alpha_for_y: Ipopt's default, primal.
        let r = interrupted(solution("interrupted", "")).unwrap();
        assert_eq!((r.iterations, r.mu), (7, Some(2.5e-4)));
        assert_eq!(r.alpha_for_y, "primal");
        let r = interrupted(solution("interrupted", r#", "options": {"tol": 1e-6}"#)).unwrap();
        assert_eq!(r.alpha_for_y, "primal");
        // A warm-started one records the warm starts' rule (or the user's).
        let warm = r#", "options": {"alpha_for_y": "safer-min-dual-infeas"}"#;
        let r = interrupted(solution("interrupted", warm)).unwrap();
        assert_eq!(r.alpha_for_y, "safer-min-dual-infeas");
        assert!(r.text.contains("safer-min-dual-infeas"));
        // Not interrupted, or no point: nothing to resume.
        assert!(interrupted(solution("solved", warm)).is_none());
        let no_point = r#"{"status": "interrupted", "iterations": 7, "ipopt": {}}"#;
        assert!(interrupted(no_point.into()).is_none());
        assert!(interrupted("not json".into()).is_none());
    }
}
