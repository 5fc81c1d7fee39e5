//! One table per sweep, from whatever runs are there: the swept values,
//! status, iterations, times, the objective (1) and its parts, tracking RMS,
//! and every finding of the paper (yes/no and its measured value). Written
//! as CSV (every value unrounded) and Markdown.

use std::fmt::Write as _;

use indexmap::IndexMap;
use serde_json::Value;

use super::plan::{Manifest, SweepDir};
use super::record::RunStatus;
use super::verify::{self, Check};
use crate::backend::Status;
use crate::report::compare::solution_from_text;
use crate::solution::Objective;

/// One finding of one run.
#[derive(Debug, Clone)]
pub struct Finding {
    pub holds: Option<bool>,
    pub measured: String,
}

/// A row's status: its solution's, or why it has none (written as the
/// text `Display` gives: `solved`, `failed`, ..., `error`, `not run`,
/// `invalid`, `unreadable`, or the check's `missing`, `foreign`, ...).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RowStatus {
    /// The solution's status (or the record's, when it has no solution).
    Solution(Status),
    /// The run wrote no solution (its record's `error`).
    Error,
    #[default]
    NotRun,
    /// The variant's problem is invalid.
    Invalid,
    /// The solution does not read.
    Unreadable,
    /// The result does not check (`verify::Check::Bad`).
    Unchecked(&'static str),
}

impl RowStatus {
    pub fn as_str(&self) -> &'static str {
        match self {
            RowStatus::Solution(s) => s.as_str(),
            RowStatus::Error => RunStatus::Error.as_str(),
            RowStatus::NotRun => "not run",
            RowStatus::Invalid => "invalid",
            RowStatus::Unreadable => "unreadable",
            RowStatus::Unchecked(s) => s,
        }
    }

    /// Whether the row's solution is solved.
    pub fn solved(&self) -> bool {
        *self == RowStatus::Solution(Status::Solved)
    }
}

impl From<RunStatus> for RowStatus {
    fn from(s: RunStatus) -> Self {
        match s {
            RunStatus::Solution(s) => RowStatus::Solution(s),
            RunStatus::Error => RowStatus::Error,
        }
    }
}

impl std::fmt::Display for RowStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One row: a variant and what its run gave (if it ran).
#[derive(Debug, Clone, Default)]
pub struct Row {
    pub id: String,
    pub values: Vec<Value>,
    /// `solved`, `failed`, `interrupted`, `invalid`, `not run`, ...
    pub status: RowStatus,
    /// Why, when not solved (the solver's message or the validation error).
    pub message: String,
    pub iterations: Option<usize>,
    pub solve_time_s: Option<f64>,
    pub wall_s: Option<f64>,
    pub warm_start_from: Option<String>,
    /// `total`, `tracking`, `terminal`, `energy`, `stimulation_rate`, `initial_state`.
    pub objective: IndexMap<&'static str, Option<f64>>,
    /// Metabolic energy of the swing, J.
    pub energy_j: Option<f64>,
    pub tracking_rms_deg: IndexMap<String, Option<f64>>,
    pub claims_holding: Option<usize>,
    /// By the paper's claim.
    pub findings: IndexMap<String, Finding>,
}

/// The sweep's rows, in sweep order.
pub struct SweepTable {
    /// The swept JSON paths, as given.
    pub parameters: Vec<String>,
    /// Their names for plots (`knee damping (N m s/rad)`).
    pub labels: Vec<String>,
    pub rows: Vec<Row>,
}

/// One part of the objective (1): its key in `solution.json`, its name
/// for readers, and where a solution has it.
pub struct Part {
    pub key: &'static str,
    pub name: &'static str,
    pub of: fn(&Objective) -> Option<f64>,
}

/// The objective parts, in the solution file's order.
pub const PARTS: [Part; 6] = [
    Part {
        key: "total",
        name: "objective (1)",
        of: |o| o.total,
    },
    Part {
        key: "tracking",
        name: "tracking",
        of: |o| o.tracking,
    },
    Part {
        key: "terminal",
        name: "terminal",
        of: |o| o.terminal,
    },
    Part {
        key: "energy",
        name: "energy",
        of: |o| o.energy,
    },
    Part {
        key: "stimulation_rate",
        name: "stimulation rate",
        of: |o| o.stimulation_rate,
    },
    Part {
        key: "initial_state",
        name: "initial state",
        of: |o| o.initial_state,
    },
];

impl SweepTable {
    /// Reads every variant's run; a variant without a readable solution is
    /// a row with its status only.
    pub fn collect(dir: &SweepDir, m: &Manifest) -> SweepTable {
        let rows = m
            .variants
            .iter()
            .map(|e| {
                let v = &e.variant;
                let mut row = Row {
                    id: v.id.clone(),
                    values: v.values.clone(),
                    ..Default::default()
                };
                if let Some(why) = &e.invalid {
                    row.status = RowStatus::Invalid;
                    row.message = why.clone();
                    return row;
                }
                // Only as far as it checks (see `verify`): a missing,
                // foreign or tampered result is reported as such.
                match verify::check(dir, e) {
                    Check::NoSolution(record) => {
                        row.status = match &record {
                            Some(r) => r.status.into(),
                            None => RowStatus::NotRun,
                        };
                        if let Some(r) = &record {
                            row.wall_s = Some(r.wall_s);
                            row.warm_start_from = warm_start_of(r);
                            row.message = format!("no solution; see {}", dir.log(&v.id).display());
                        }
                    }
                    Check::Bad { status, why } => {
                        row.status = RowStatus::Unchecked(status);
                        row.message = why;
                    }
                    Check::Good { record, text } => {
                        if let Some(r) = record {
                            row.wall_s = Some(r.wall_s);
                            row.warm_start_from = warm_start_of(&r);
                        }
                        match solution_from_text(&dir.solution(&v.id), &text) {
                            Ok(sol) => fill(&mut row, &sol),
                            Err(e) => {
                                row.status = RowStatus::Unreadable;
                                row.message = e.to_string();
                            }
                        }
                    }
                }
                row
            })
            .collect();
        let base: Value = crate::problem::read_text_limited(
            &dir.base_problem(),
            crate::problem::MAX_PROBLEM_BYTES,
            "base problem",
        )
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(Value::Null);
        SweepTable {
            parameters: m.spec.parameters.iter().map(|p| p.path.clone()).collect(),
            labels: m
                .spec
                .parameters
                .iter()
                .map(|p| super::path::axis_label(&p.json_path(), &base))
                .collect(),
            rows,
        }
    }

    /// Every claim of the paper any row has, in order of first appearance.
    pub fn claims(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for r in &self.rows {
            for c in r.findings.keys() {
                if !out.contains(c) {
                    out.push(c.clone());
                }
            }
        }
        out
    }

    /// Joint names of the tracking RMS columns.
    pub fn joints(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for r in &self.rows {
            for j in r.tracking_rms_deg.keys() {
                if !out.contains(j) {
                    out.push(j.clone());
                }
            }
        }
        out
    }

    /// Counts by status.
    pub fn counts(&self) -> IndexMap<String, usize> {
        let mut c = IndexMap::new();
        for r in &self.rows {
            *c.entry(r.status.to_string()).or_insert(0) += 1;
        }
        c
    }

    /// The CSV: one row per variant, every number unrounded.
    pub fn csv(&self) -> std::io::Result<Vec<u8>> {
        let claims = self.claims();
        let joints = self.joints();
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut header: Vec<String> = vec!["variant".into()];
        header.extend(self.parameters.iter().cloned());
        header.extend(
            [
                "status",
                "message",
                "iterations",
                "solve_time_s",
                "wall_s",
                "warm_start_from",
            ]
            .map(String::from),
        );
        header.extend(PARTS.iter().map(|p| format!("objective_{}", p.key)));
        header.push("energy_J".into());
        header.extend(joints.iter().map(|j| format!("tracking_rms_{j}_deg")));
        header.push("claims_holding".into());
        for c in &claims {
            header.push(format!("holds: {c}"));
            header.push(format!("measured: {c}"));
        }
        w.write_record(&header)?;
        for r in &self.rows {
            let mut rec: Vec<String> = vec![r.id.clone()];
            rec.extend(r.values.iter().map(plain));
            rec.push(r.status.to_string());
            rec.push(r.message.clone());
            rec.push(opt(r.iterations));
            rec.push(opt(r.solve_time_s));
            rec.push(opt(r.wall_s));
            rec.push(r.warm_start_from.clone().unwrap_or_default());
            for p in &PARTS {
                rec.push(opt(r.objective.get(p.key).copied().flatten()));
            }
            rec.push(opt(r.energy_j));
            for j in &joints {
                rec.push(opt(r.tracking_rms_deg.get(j).copied().flatten()));
            }
            rec.push(opt(r.claims_holding));
            for c in &claims {
                match r.findings.get(c) {
                    Some(f) => {
                        rec.push(yes_no(f.holds).to_string());
                        rec.push(f.measured.clone());
                    }
                    None => rec.extend([String::new(), String::new()]),
                }
            }
            w.write_record(&rec)?;
        }
        w.into_inner().map_err(|e| e.into_error())
    }

    /// Markdown: the runs, then the findings (a row per claim, a column per
    /// variant), then the variants that did not solve, with why.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        self.runs_markdown(&mut s);
        self.findings_markdown(&mut s);
        let jumps = self.jumps(crate::report::bench::DEFAULT_JUMP_TOL);
        if !jumps.is_empty() {
            s.push('\n');
            for j in jumps {
                let _ = writeln!(s, "- {j}");
            }
        }
        let failed: Vec<&Row> = self
            .rows
            .iter()
            .filter(|r| !r.status.solved() && !r.message.is_empty())
            .collect();
        if !failed.is_empty() {
            s.push('\n');
            for r in failed {
                let _ = writeln!(s, "- {} ({}): {}", r.id, r.status, r.message);
            }
        }
        s
    }

    /// The table of the runs: a row per variant, its values, how it ran and
    /// its objective's parts.
    fn runs_markdown(&self, s: &mut String) {
        let joints = self.joints();
        let mut head: Vec<String> = vec!["variant".into()];
        head.extend(self.parameters.iter().cloned());
        head.extend(
            [
                "status",
                "iterations",
                "wall time (s)",
                "warm start",
                "objective",
                "tracking",
                "energy term",
                "stimulation rate",
            ]
            .map(String::from),
        );
        head.push(format!("tracking RMS {} (deg)", joints.join(" / ")));
        head.push("findings holding".into());
        table_head(s, &head);
        for r in &self.rows {
            let part = |p: &str| num(r.objective.get(p).copied().flatten(), 6);
            let mut cells: Vec<String> = vec![r.id.clone()];
            cells.extend(r.values.iter().map(plain));
            cells.push(r.status.to_string());
            cells.push(opt(r.iterations));
            cells.push(num(r.wall_s.or(r.solve_time_s), 3));
            cells.push(r.warm_start_from.clone().unwrap_or_else(|| "-".into()));
            cells.extend(["total", "tracking", "energy", "stimulation_rate"].map(part));
            cells.push(
                joints
                    .iter()
                    .map(|j| num(r.tracking_rms_deg.get(j).copied().flatten(), 2))
                    .collect::<Vec<_>>()
                    .join(" / "),
            );
            let n = r.findings.len();
            cells.push(match r.claims_holding {
                Some(h) => format!("{h} of {n}"),
                None => "-".into(),
            });
            table_row(s, &cells);
        }
    }

    /// The table of the paper's findings, if any: a row per claim, a column
    /// per variant, whether it holds.
    fn findings_markdown(&self, s: &mut String) {
        let claims = self.claims();
        if claims.is_empty() {
            return;
        }
        s.push('\n');
        let mut head = vec![format!("the paper \\ {}", self.parameters.join(", "))];
        head.extend(
            self.rows
                .iter()
                .map(|r| r.values.iter().map(plain).collect::<Vec<_>>().join(", ")),
        );
        table_head(s, &head);
        for c in &claims {
            let mut cells = vec![c.clone()];
            cells.extend(self.rows.iter().map(|r| {
                r.findings
                    .get(c)
                    .map(|f| yes_no(f.holds).to_string())
                    .unwrap_or_else(|| "-".into())
            }));
            table_row(s, &cells);
        }
    }
}

impl SweepTable {
    /// Neighbouring values of one parameter (the others equal, both solved)
    /// whose objectives differ by more than `tol`, relative: a sentence
    /// each. A smooth dependence on a parameter changes the objective little
    /// between close values; a jump is another local optimum or a failure,
    /// which a sweep would otherwise report as an answer.
    pub fn jumps(&self, tol: f64) -> Vec<String> {
        let mut out = Vec::new();
        for p in 0..self.parameters.len() {
            let key = |r: &Row| -> String {
                r.values
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != p)
                    .map(|(_, v)| plain(v))
                    .collect::<Vec<_>>()
                    .join(",")
            };
            let mut solved: Vec<(&Row, f64, f64)> = self
                .rows
                .iter()
                .filter(|r| r.status.solved())
                .filter_map(|r| {
                    let x = r.values.get(p)?.as_f64()?;
                    let j = r.objective.get("total").copied().flatten()?;
                    Some((r, x, j))
                })
                .collect();
            solved.sort_by(|a, b| key(a.0).cmp(&key(b.0)).then(a.1.total_cmp(&b.1)));
            for w in solved.windows(2) {
                let ((a, xa, ja), (b, xb, jb)) = (w[0], w[1]);
                if key(a) != key(b) || xa == xb {
                    continue;
                }
                let rel = (jb - ja).abs() / jb.abs().max(ja.abs()).max(f64::MIN_POSITIVE);
                if rel > tol {
                    out.push(format!(
                        "jump: {} from {} ({}) to {} ({}): the objective changes from {:.6} to {:.6}, {:.1} % (more than {} %): check for another local optimum (a cold run, or a finer mesh) before reading it as the parameter's effect.",
                        self.parameters[p],
                        plain(&a.values[p]),
                        a.id,
                        plain(&b.values[p]),
                        b.id,
                        ja,
                        jb,
                        100.0 * rel,
                        100.0 * tol
                    ));
                }
            }
        }
        out
    }
}

fn fill(row: &mut Row, sol: &crate::solution::Solution) {
    row.status = RowStatus::Solution(sol.status);
    if sol.status != crate::solution::Status::Solved {
        row.message = sol.message.clone();
    }
    row.iterations = Some(sol.iterations);
    row.solve_time_s = Some(sol.solve_time_s);
    let o = &sol.objective;
    row.objective = PARTS.iter().map(|p| (p.key, (p.of)(o))).collect();
    row.energy_j = sol.energy.as_ref().map(|e| e.muscles_J.total);
    row.tracking_rms_deg = sol
        .tracking_rms_deg
        .iter()
        .map(|(k, v)| (k.clone(), *v))
        .collect();
    if let Some(f) = &sol.findings {
        row.claims_holding = Some(f.claims_holding);
        row.findings = f
            .claims
            .iter()
            .map(|c| {
                (
                    c.paper.clone(),
                    Finding {
                        holds: c.holds,
                        measured: c.measured.clone(),
                    },
                )
            })
            .collect();
    }
}

/// A swept value as text: strings without quotes.
pub fn plain(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn yes_no(h: Option<bool>) -> &'static str {
    match h {
        Some(true) => "yes",
        Some(false) => "no",
        None => "n/a",
    }
}

fn opt<T: std::fmt::Display>(x: Option<T>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}

fn num(x: Option<f64>, digits: usize) -> String {
    match x {
        Some(v) => format!("{v:.digits$}"),
        None => "-".into(),
    }
}

fn table_head(s: &mut String, head: &[String]) {
    table_row(s, head);
    let _ = writeln!(s, "|{}", "---|".repeat(head.len()));
}

fn table_row(s: &mut String, cells: &[String]) {
    let cells: Vec<String> = cells
        .iter()
        .map(|c| c.replace('|', "\\|").replace(['\n', '\r'], " "))
        .collect();
    let _ = writeln!(s, "| {} |", cells.join(" | "));
}

/// The table's warm start of a run: the variant it started from, or, for
/// a run that resumed its own interrupted one, `resumed after N iterations`.
fn warm_start_of(r: &super::record::Record) -> Option<String> {
    match (&r.warm_start_from, &r.resumed) {
        (Some(w), _) => Some(w.clone()),
        (None, Some(p)) => Some(format!("resumed after {} iterations", p.interrupted_after)),
        (None, None) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(id: &str, damping: f64, objective: f64) -> Row {
        let mut r = Row {
            id: id.into(),
            values: vec![serde_json::json!(damping)],
            status: RowStatus::Solution(Status::Solved),
            ..Row::default()
        };
        r.objective.insert("total", Some(objective));
        r
    }

    #[test]
    fn neighbouring_values_whose_objectives_jump_are_flagged() {
        let t = SweepTable {
            parameters: vec!["joints[knee].damping_N_m_s_per_rad".into()],
            labels: vec!["knee damping".into()],
            // In sweep order, not value order: 0, 2, 1, 3.
            rows: vec![
                row("0000", 0.0, 0.300),
                row("0001", 2.0, 0.320),
                row("0002", 1.0, 0.310),
                row("0003", 3.0, 0.420),
            ],
        };
        let j = t.jumps(0.05);
        assert_eq!(j.len(), 1, "{j:?}");
        assert!(j[0].contains("from 2.0 (0001) to 3.0 (0003)"), "{}", j[0]);
        assert!(t.jumps(0.5).is_empty());
        assert!(t.markdown().contains("- jump: joints[knee]"));
    }
}
