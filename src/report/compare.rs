//! `colloc compare A/solution.json B/solution.json [--out table.csv]`: a
//! side-by-side comparison of two solutions from any back-ends
//! (the required keys of docs/solution-format.md only).
//!
//! Per muscle: peak force and its time, impulse (trapezoidal integral of the
//! force) for A and B, and the RMS difference of the forces; per joint: the
//! RMS difference of the muscle moments and each solution's
//! `tracking_rms_deg` if present. Peaks and impulses are computed on each
//! solution's own grid. The RMS differences are taken on A's grid: if the
//! grids differ, B is interpolated linearly onto A's nodes that lie inside
//! B's time range (the header says so and how many nodes were used).
//!
//! The table is always printed; the same rows are written as CSV only with
//! `--out`, which may not name either input. Bad input (missing file, not
//! JSON, missing or malformed keys, different muscles or joints) is an error
//! naming the file and the key; the command then exits with status 2.

use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use serde_json::Value;

use crate::problem::value_kind as kind;

use crate::solution::Solution;

/// The paper's muscle order (docs/solution-format.md); other names follow,
/// alphabetically.
pub(crate) const MUSCLE_ORDER: &[&str] = &[
    "iliopsoas",
    "hamstrings",
    "rectus_femoris",
    "gastrocnemius",
    "biceps_femoris_sh",
    "vasti",
    "tibialis_anterior",
    "soleus",
    "gluteus_maximus",
];
pub(crate) const JOINT_ORDER: &[&str] = &["hip", "knee", "ankle"];

/// Relative tolerance for two time grids to count as the same.
const SAME_GRID_TOL: f64 = 1e-9;

/// Bad input: which file (if one), which key (if one), what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct CompareError {
    pub file: Option<PathBuf>,
    pub key: Option<String>,
    pub message: String,
}

impl CompareError {
    fn new(file: &Path, key: Option<&str>, message: impl Into<String>) -> Self {
        CompareError {
            file: Some(file.to_path_buf()),
            key: key.map(str::to_string),
            message: message.into(),
        }
    }
}

impl fmt::Display for CompareError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(p) = &self.file {
            write!(f, "{}: ", p.display())?;
        }
        if let Some(k) = &self.key {
            write!(f, "key `{k}`: ")?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for CompareError {}

/// The parts of a `solution.json` the comparison reads.
#[derive(Debug, Clone)]
pub struct SolutionData {
    pub path: PathBuf,
    pub solver: String,
    pub status: String,
    pub time: Vec<f64>,
    /// Muscle name and force series, N.
    pub forces: Vec<(String, Vec<f64>)>,
    /// Joint name and muscle-moment series, N m.
    pub muscle_moments: Vec<(String, Vec<f64>)>,
    /// Joint name and `tracking_rms_deg`, where present and a number.
    pub tracking_rms_deg: Vec<(String, f64)>,
}

pub(crate) fn order(names: Vec<String>, preferred: &[&str]) -> Vec<String> {
    let mut out: Vec<String> = preferred
        .iter()
        .filter(|p| names.iter().any(|n| n == *p))
        .map(|p| p.to_string())
        .collect();
    let mut rest: Vec<String> = names
        .into_iter()
        .filter(|n| !preferred.contains(&n.as_str()))
        .collect();
    rest.sort();
    out.extend(rest);
    out
}

/// Reads a `solution.json` as the typed [`Solution`]; errors name the key.
pub fn read_solution(path: &Path) -> Result<Solution, CompareError> {
    // A regular file of bounded size only (a FIFO or /dev/zero is named,
    // not read).
    let bytes = crate::output::read_regular(path, crate::output::MAX_SOLUTION_BYTES, "solution")
        .map_err(|e| CompareError::new(path, None, e.to_string()))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        CompareError::new(
            path,
            None,
            format!(
                "not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })?;
    solution_from_text(path, &text)
}

/// Parses a `solution.json` already read from `path` (named in errors).
pub fn solution_from_text(path: &Path, text: &str) -> Result<Solution, CompareError> {
    let doc: Value = serde_json::from_str(text)
        .map_err(|e| CompareError::new(path, None, format!("not valid JSON: {e}")))?;
    if !doc.is_object() {
        return Err(CompareError::new(
            path,
            None,
            format!("expected a solution.json object, got {}", kind(&doc)),
        ));
    }
    crate::solution::from_document(&doc).map_err(|e| {
        let mut key = crate::json::json_path(e.path());
        let mut msg = e.into_inner().to_string();
        // A back-end's section is read flattened, without its path: find it.
        if key.is_empty() {
            if let Some((k, m)) = crate::solution::locate_report_error(&doc) {
                (key, msg) = (k, m);
            }
        }
        let message = match msg
            .strip_prefix("missing field `")
            .and_then(|r| r.strip_suffix('`'))
        {
            Some(field) => {
                if !key.is_empty() {
                    key.push('.');
                }
                key.push_str(field);
                "missing".to_string()
            }
            None => msg,
        };
        CompareError::new(path, (!key.is_empty()).then_some(key.as_str()), message)
    })
}

/// A series that must have one value per node.
fn per_node(file: &Path, key: &str, v: &[f64], n: usize) -> Result<Vec<f64>, CompareError> {
    if v.len() != n {
        return Err(CompareError::new(
            file,
            Some(key),
            format!("has {} values but `time` has {n}", v.len()),
        ));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(CompareError::new(
            file,
            Some(&format!("{key}[{i}]")),
            "expected a finite number, got null",
        ));
    }
    Ok(v.to_vec())
}

/// Reads the keys the comparison needs from a `solution.json`.
pub fn load(path: &Path) -> Result<SolutionData, CompareError> {
    let sol = read_solution(path)?;
    from_solution(path, &sol)
}

/// The keys the comparison needs, from a solution in memory; `path` names
/// it in errors and in the table (`colloc bench` passes its run's id).
pub fn from_solution(path: &Path, sol: &Solution) -> Result<SolutionData, CompareError> {
    let time = sol.time.clone();
    if time.len() < 2 {
        return Err(CompareError::new(
            path,
            Some("time"),
            format!("expected at least 2 nodes, got {}", time.len()),
        ));
    }
    if let Some(i) = (1..time.len()).find(|&i| time[i] <= time[i - 1]) {
        return Err(CompareError::new(
            path,
            Some("time"),
            format!(
                "not increasing at index {i} ({} after {})",
                time[i],
                time[i - 1]
            ),
        ));
    }
    let n = time.len();
    if sol.muscles.is_empty() {
        return Err(CompareError::new(path, Some("muscles"), "no muscles"));
    }
    let mut forces = Vec::new();
    for name in order(sol.muscles.keys().cloned().collect(), MUSCLE_ORDER) {
        let key = format!("muscles.{name}.force");
        forces.push((
            name.clone(),
            per_node(path, &key, &sol.muscles[&name].force, n)?,
        ));
    }
    if sol.joint_moments.is_empty() {
        return Err(CompareError::new(path, Some("joint_moments"), "no joints"));
    }
    let mut muscle_moments = Vec::new();
    for name in order(sol.joint_moments.keys().cloned().collect(), JOINT_ORDER) {
        let key = format!("joint_moments.{name}.muscle");
        let m = per_node(path, &key, &sol.joint_moments[&name].muscle, n)?;
        muscle_moments.push((name.clone(), m));
    }
    let tracking_rms_deg = muscle_moments
        .iter()
        .filter_map(|(name, _)| {
            sol.tracking_rms_deg
                .get(name)
                .copied()
                .flatten()
                .map(|x| (name.clone(), x))
        })
        .collect();
    Ok(SolutionData {
        path: path.to_path_buf(),
        solver: match sol.solver.name() {
            "" => "?".into(),
            name => name.to_string(),
        },
        status: sol.status.as_str().to_string(),
        time,
        forces,
        muscle_moments,
        tracking_rms_deg,
    })
}

/// One muscle's row.
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleRow {
    pub name: String,
    pub peak_a: f64,
    pub t_peak_a: f64,
    pub peak_b: f64,
    pub t_peak_b: f64,
    pub impulse_a: f64,
    pub impulse_b: f64,
    pub rms_diff: f64,
}

/// One joint's row.
#[derive(Debug, Clone, PartialEq)]
pub struct JointRow {
    pub name: String,
    pub rms_moment_diff: f64,
    pub tracking_rms_a: Option<f64>,
    pub tracking_rms_b: Option<f64>,
}

/// How B's grid was brought onto A's.
#[derive(Debug, Clone, PartialEq)]
pub enum GridMatch {
    /// Same nodes (to 1e-9 relative of the span).
    Same,
    /// B interpolated linearly onto `used` of A's `total` nodes (those inside
    /// B's time range).
    Interpolated { used: usize, total: usize },
}

/// The result of comparing two solutions.
#[derive(Debug, Clone)]
pub struct Comparison {
    pub a: SolutionData,
    pub b: SolutionData,
    pub grid: GridMatch,
    pub muscles: Vec<MuscleRow>,
    pub joints: Vec<JointRow>,
}

/// Largest value and its (first) time.
fn peak(time: &[f64], v: &[f64]) -> (f64, f64) {
    let mut k = 0;
    for i in 1..v.len() {
        if v[i] > v[k] {
            k = i;
        }
    }
    (v[k], time[k])
}

/// Trapezoidal integral.
pub fn trapezoid(time: &[f64], v: &[f64]) -> f64 {
    (1..time.len())
        .map(|i| 0.5 * (time[i] - time[i - 1]) * (v[i] + v[i - 1]))
        .sum()
}

use crate::ocp::trajectory::interpolate as interp;

fn names(v: &[(String, Vec<f64>)]) -> Vec<&str> {
    let mut n: Vec<&str> = v.iter().map(|(s, _)| s.as_str()).collect();
    n.sort();
    n
}

fn difference(a: &[&str], b: &[&str]) -> Vec<String> {
    a.iter()
        .filter(|x| !b.contains(x))
        .map(|s| s.to_string())
        .collect()
}

fn mismatch(
    a: &SolutionData,
    b: &SolutionData,
    key: &str,
    na: Vec<&str>,
    nb: Vec<&str>,
) -> Result<(), CompareError> {
    if na == nb {
        return Ok(());
    }
    let only_a = difference(&na, &nb);
    let only_b = difference(&nb, &na);
    let mut msg = format!("the solutions are not comparable: different `{key}` names");
    if !only_a.is_empty() {
        msg.push_str(&format!(
            "; only in {}: {}",
            a.path.display(),
            only_a.join(", ")
        ));
    }
    if !only_b.is_empty() {
        msg.push_str(&format!(
            "; only in {}: {}",
            b.path.display(),
            only_b.join(", ")
        ));
    }
    Err(CompareError {
        file: Some(b.path.clone()),
        key: Some(key.into()),
        message: msg,
    })
}

/// The nodes of A at which B is compared: all of them when both share a
/// grid, else those inside B's time span, with B interpolated there.
struct Overlap<'s> {
    a_time: &'s [f64],
    b_time: &'s [f64],
    same: bool,
    nodes: Vec<usize>,
}

impl<'s> Overlap<'s> {
    fn of(a: &'s SolutionData, b: &'s SolutionData) -> Result<Self, CompareError> {
        let span = (a.time[a.time.len() - 1] - a.time[0])
            .abs()
            .max(f64::MIN_POSITIVE);
        let same = a.time.len() == b.time.len()
            && a.time
                .iter()
                .zip(&b.time)
                .all(|(x, y)| (x - y).abs() <= SAME_GRID_TOL * span);
        let tol = SAME_GRID_TOL * span;
        let (b0, b1) = (b.time[0], b.time[b.time.len() - 1]);
        let nodes: Vec<usize> = if same {
            (0..a.time.len()).collect()
        } else {
            (0..a.time.len())
                .filter(|&i| a.time[i] >= b0 - tol && a.time[i] <= b1 + tol)
                .collect()
        };
        if nodes.is_empty() {
            return Err(CompareError {
                file: Some(b.path.clone()),
                key: Some("time".into()),
                message: format!(
                    "the time grids do not overlap: {} covers [{}, {}] s, {} covers [{b0}, {b1}] s",
                    a.path.display(),
                    a.time[0],
                    a.time[a.time.len() - 1],
                    b.path.display()
                ),
            });
        }
        Ok(Overlap {
            a_time: &a.time,
            b_time: &b.time,
            same,
            nodes,
        })
    }

    fn grid(&self) -> GridMatch {
        if self.same {
            GridMatch::Same
        } else {
            GridMatch::Interpolated {
                used: self.nodes.len(),
                total: self.a_time.len(),
            }
        }
    }

    /// B's series at A's node `i`.
    fn on_a(&self, vb: &[f64], i: usize) -> f64 {
        if self.same {
            vb[i]
        } else {
            let (b0, b1) = (self.b_time[0], self.b_time[self.b_time.len() - 1]);
            interp(self.b_time, vb, self.a_time[i].clamp(b0, b1))
        }
    }

    /// The RMS difference of A's and B's series over the compared nodes.
    fn rms(&self, va: &[f64], vb: &[f64]) -> f64 {
        (self
            .nodes
            .iter()
            .map(|&i| (va[i] - self.on_a(vb, i)).powi(2))
            .sum::<f64>()
            / self.nodes.len() as f64)
            .sqrt()
    }
}

/// The series of `name` in `v`, empty if it has none.
fn series_of(v: &[(String, Vec<f64>)], name: &str) -> Vec<f64> {
    v.iter()
        .find(|(s, _)| s == name)
        .map(|(_, x)| x.clone())
        .unwrap_or_default()
}

fn muscle_rows(a: &SolutionData, b: &SolutionData, overlap: &Overlap) -> Vec<MuscleRow> {
    a.forces
        .iter()
        .map(|(name, fa)| {
            let fb = series_of(&b.forces, name);
            let (pa, ta) = peak(&a.time, fa);
            let (pb, tb) = peak(&b.time, &fb);
            MuscleRow {
                name: name.clone(),
                peak_a: pa,
                t_peak_a: ta,
                peak_b: pb,
                t_peak_b: tb,
                impulse_a: trapezoid(&a.time, fa),
                impulse_b: trapezoid(&b.time, &fb),
                rms_diff: overlap.rms(fa, &fb),
            }
        })
        .collect()
}

fn joint_rows(a: &SolutionData, b: &SolutionData, overlap: &Overlap) -> Vec<JointRow> {
    let track = |d: &SolutionData, n: &str| {
        d.tracking_rms_deg
            .iter()
            .find(|(s, _)| s == n)
            .map(|(_, x)| *x)
    };
    a.muscle_moments
        .iter()
        .map(|(name, ma)| JointRow {
            name: name.clone(),
            rms_moment_diff: overlap.rms(ma, &series_of(&b.muscle_moments, name)),
            tracking_rms_a: track(a, name),
            tracking_rms_b: track(b, name),
        })
        .collect()
}

/// Compares B with A (muscle and joint names must agree).
pub fn compare(a: SolutionData, b: SolutionData) -> Result<Comparison, CompareError> {
    mismatch(&a, &b, "muscles", names(&a.forces), names(&b.forces))?;
    mismatch(
        &a,
        &b,
        "joint_moments",
        names(&a.muscle_moments),
        names(&b.muscle_moments),
    )?;
    let overlap = Overlap::of(&a, &b)?;
    let grid = overlap.grid();
    let muscles = muscle_rows(&a, &b, &overlap);
    let joints = joint_rows(&a, &b, &overlap);
    Ok(Comparison {
        a,
        b,
        grid,
        muscles,
        joints,
    })
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map(|x| format!("{x:.prec$}"))
        .unwrap_or_else(|| "-".into())
}

impl Comparison {
    /// The grid statement printed above the table.
    pub fn grid_note(&self) -> String {
        match self.grid {
            GridMatch::Same => format!("time grids identical ({} nodes)", self.a.time.len()),
            GridMatch::Interpolated { used, total } => format!(
                "time grids differ (A: {} nodes on [{}, {}] s, B: {} nodes on [{}, {}] s): B interpolated linearly onto A's grid; \
                 RMS differences over the {used} of A's {total} nodes inside B's time range; peaks and impulses on each solution's own grid",
                self.a.time.len(),
                self.a.time[0],
                self.a.time[self.a.time.len() - 1],
                self.b.time.len(),
                self.b.time[0],
                self.b.time[self.b.time.len() - 1]
            ),
        }
    }

    /// The side-by-side table.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let desc = |d: &SolutionData| {
            format!(
                "{} (solver {}, status {}, {} nodes)",
                d.path.display(),
                d.solver,
                d.status,
                d.time.len()
            )
        };
        s.push_str(&format!(
            "A: {}\nB: {}\n{}\n\n",
            desc(&self.a),
            desc(&self.b),
            self.grid_note()
        ));
        s.push_str(&format!(
            "{:<18} {:>11} {:>8} {:>11} {:>8} {:>12} {:>12} {:>12}\n",
            "muscle",
            "peak A (N)",
            "t A (s)",
            "peak B (N)",
            "t B (s)",
            "impulse A",
            "impulse B",
            "RMS diff (N)"
        ));
        s.push_str(&format!(
            "{:<18} {:>11} {:>8} {:>11} {:>8} {:>12} {:>12} {:>12}\n",
            "", "", "", "", "", "(N s)", "(N s)", ""
        ));
        for r in &self.muscles {
            s.push_str(&format!(
                "{:<18} {:>11.1} {:>8.4} {:>11.1} {:>8.4} {:>12.3} {:>12.3} {:>12.2}\n",
                r.name,
                r.peak_a,
                r.t_peak_a,
                r.peak_b,
                r.t_peak_b,
                r.impulse_a,
                r.impulse_b,
                r.rms_diff
            ));
        }
        s.push_str(&format!(
            "\n{:<18} {:>22} {:>16} {:>16}\n",
            "joint", "muscle moment RMS", "tracking RMS A", "tracking RMS B"
        ));
        s.push_str(&format!(
            "{:<18} {:>22} {:>16} {:>16}\n",
            "", "diff (N m)", "(deg)", "(deg)"
        ));
        for r in &self.joints {
            s.push_str(&format!(
                "{:<18} {:>22.3} {:>16} {:>16}\n",
                r.name,
                r.rms_moment_diff,
                opt(r.tracking_rms_a, 3),
                opt(r.tracking_rms_b, 3)
            ));
        }
        s
    }

    /// The same rows as CSV: one header, muscle rows then joint rows, empty
    /// fields where a column does not apply.
    pub fn csv(&self) -> String {
        let mut s = String::from(
            "kind,name,peak_force_a_N,t_peak_a_s,peak_force_b_N,t_peak_b_s,impulse_a_N_s,impulse_b_N_s,rms_force_diff_N,\
             rms_muscle_moment_diff_N_m,tracking_rms_a_deg,tracking_rms_b_deg\n",
        );
        for r in &self.muscles {
            let v = [
                r.peak_a,
                r.t_peak_a,
                r.peak_b,
                r.t_peak_b,
                r.impulse_a,
                r.impulse_b,
                r.rms_diff,
            ];
            s.push_str(&format!("muscle,{},{},,,\n", r.name, v.map(num).join(",")));
        }
        let o = |v: Option<f64>| v.map(num).unwrap_or_default();
        for r in &self.joints {
            s.push_str(&format!(
                "joint,{},,,,,,,,{},{},{}\n",
                r.name,
                num(r.rms_moment_diff),
                o(r.tracking_rms_a),
                o(r.tracking_rms_b)
            ));
        }
        s
    }
}

/// A CSV number: shortest round-trip form, in exponent notation when very
/// small or large.
fn num(x: f64) -> String {
    if x == 0.0 || (1e-4..1e9).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Loads, compares and prints; writes the CSV if `out` is given. Returns the
/// comparison, or the error and the exit status (2 bad input, 1 the CSV
/// could not be written).
pub fn run(a: &Path, b: &Path, out: Option<&Path>) -> Result<Comparison, (u8, String)> {
    if let Some(o) = out {
        crate::output::check_output_file(o).map_err(|e| (2, format!("--out {e}")))?;
        for input in [a, b] {
            if crate::output::same_file(o, input) {
                return Err((
                    2,
                    format!(
                        "--out {}: refusing to overwrite the input {}",
                        o.display(),
                        input.display()
                    ),
                ));
            }
        }
    }
    let da = load(a).map_err(|e| (2, e.to_string()))?;
    let db = load(b).map_err(|e| (2, e.to_string()))?;
    let c = compare(da, db).map_err(|e| (2, e.to_string()))?;
    // A closed stdout (e.g. `| head`) is not an error of the comparison.
    let mut stdout = std::io::stdout().lock();
    let _ = write!(stdout, "{}", c.table());
    if let Some(o) = out {
        crate::output::write_file_atomically(o, c.csv().as_bytes())
            .map_err(|e| (1, format!("{}: cannot write the CSV: {e}", o.display())))?;
        let _ = writeln!(stdout, "\nwrote {}", o.display());
    }
    Ok(c)
}

/// The `colloc compare` command.
pub fn main(a: &Path, b: &Path, out: Option<&Path>) -> ExitCode {
    match run(a, b, out) {
        Ok(_) => ExitCode::SUCCESS,
        Err((code, msg)) => {
            crate::errln!("error: {msg}");
            ExitCode::from(code)
        }
    }
}
