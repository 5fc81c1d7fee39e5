//! Forward simulation of the state equations for given stimulation
//! histories, on the problem's grid (classical Runge-Kutta, substeps per
//! grid interval).

use serde::{Deserialize, Serialize};

use crate::model::{Model, NodeEval};
use crate::ocp::Trajectory;

/// Forward simulation settings (the problem file's `simulation`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSettings {
    /// Classical Runge-Kutta steps per grid interval.
    pub substeps: usize,
    /// Initial calcium for `simulate` when the initial state leaves it free
    /// (the CE length then starts where SE and CE forces balance).
    pub calcium: f64,
}

impl Default for SimulationSettings {
    fn default() -> Self {
        SimulationSettings {
            substeps: 8,
            calcium: 0.01,
        }
    }
}

/// A stimulation CSV that cannot be used: the line and column, and what
/// was expected.
/// (`expected` is the header that would do.)
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StimulationCsvError {
    #[error("the stimulation CSV is empty; {expected}")]
    Empty { expected: String },
    #[error("the stimulation CSV has a header but no data rows; {expected}")]
    NoRows { expected: String },
    #[error(
        "the stimulation CSV covers [{a}, {b}] s; expected it to cover the grid [{t0}, {tf}] s"
    )]
    Uncovered { a: f64, b: f64, t0: f64, tf: f64 },
    #[error("stimulation CSV header: column {column} has no name; {expected}")]
    Unnamed { column: usize, expected: String },
    #[error("stimulation CSV header: column `{name}` appears twice")]
    Twice { name: String },
    #[error("the stimulation CSV has no `time` column; {expected}")]
    NoTime { expected: String },
    #[error("the stimulation CSV has both a `time` and a `time_s` column; expected one")]
    TwoTimes,
    #[error("the stimulation CSV has no column for muscle `{muscle}`; {expected}")]
    NoMuscle { muscle: String, expected: String },
    #[error(
        "the stimulation CSV has a column `{name}` that names no muscle of the problem; {expected}"
    )]
    Unknown { name: String, expected: String },
    #[error("stimulation CSV line {row}: expected {fields} fields (as in the header), got {got}")]
    Fields {
        row: usize,
        fields: usize,
        got: usize,
    },
    #[error("stimulation CSV line {row}, column `{column}`: expected a number, got `{text}`")]
    NotANumber {
        row: usize,
        column: String,
        text: String,
    },
    #[error("stimulation CSV line {row}, column `{column}`: expected a finite time in s, got {t}")]
    Time { row: usize, column: String, t: f64 },
    #[error("stimulation CSV line {row}, column `{column}`: expected strictly increasing times, got {t} after {last}")]
    NotIncreasing {
        row: usize,
        column: String,
        t: f64,
        last: f64,
    },
    #[error(
        "stimulation CSV line {row}, column `{column}`: expected a stimulation in [0, 1], got {v}"
    )]
    Stimulation { row: usize, column: String, v: f64 },
}

/// A simulation that stopped: when, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimulationError {
    #[error("at t = {t:.4} s: {source}")]
    Model {
        t: f64,
        source: crate::model::system::EvalError,
    },
    #[error("the state stopped being finite at t = {t:.4} s")]
    NotFinite { t: f64 },
}

/// Stimulation histories: per muscle, a piecewise-linear function of time.
#[derive(Debug, Clone)]
pub enum Stimulation {
    Constant(f64),
    /// time (s) and per-muscle values at those times.
    Table {
        time: Vec<f64>,
        values: Vec<Vec<f64>>,
    },
}

impl Stimulation {
    /// Stimulation of every muscle at t, into `u`.
    pub fn at(&self, t: f64, u: &mut [f64]) {
        match self {
            Stimulation::Constant(s) => u.fill(*s),
            Stimulation::Table { time, values } => {
                let n = time.len();
                let i = match time.iter().position(|&x| x > t) {
                    Some(0) => 0,
                    Some(i) => i - 1,
                    None => n - 1,
                };
                if i + 1 >= n || t <= time[0] {
                    let idx = if t <= time[0] { 0 } else { n - 1 };
                    for (k, v) in values.iter().enumerate() {
                        u[k] = v[idx];
                    }
                } else {
                    let w = (t - time[i]) / (time[i + 1] - time[i]);
                    for (k, v) in values.iter().enumerate() {
                        u[k] = v[i] + w * (v[i + 1] - v[i]);
                    }
                }
            }
        }
    }

    /// Reads a CSV with a `time` column (s; also `time_s`) and one column
    /// per muscle (by name), in any order. Blank lines and lines starting
    /// with `#` are skipped. Times must be finite and strictly increasing,
    /// stimulations within [0, 1]. Errors name the line and the column.
    pub fn from_csv(text: &str, muscles: &[String]) -> Result<Stimulation, StimulationCsvError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        // (line number in the file, line)
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l))
            .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let expected = format!("expected a header `time,{}`", muscles.join(","));
        let (_, header) = lines.next().ok_or_else(|| StimulationCsvError::Empty {
            expected: expected.clone(),
        })?;
        let columns = CsvColumns::from_header(header, muscles, &expected)?;
        let mut time = Vec::new();
        let mut values = vec![Vec::new(); muscles.len()];
        for (row, line) in lines {
            columns.read_row(row, line, muscles, &mut time, &mut values)?;
        }
        if time.is_empty() {
            return Err(StimulationCsvError::NoRows { expected });
        }
        Ok(Stimulation::Table { time, values })
    }

    /// Checks that a table covers [t0, tf] (a constant always does). Outside
    /// its times, [`Stimulation::at`] holds the first or last row.
    pub fn covers(&self, t0: f64, tf: f64) -> Result<(), StimulationCsvError> {
        match self {
            Stimulation::Constant(_) => Ok(()),
            Stimulation::Table { time, .. } => {
                let (a, b) = (time[0], time[time.len() - 1]);
                // Allow rounding in the last digits of a written grid.
                let tol = 1e-9 * (1.0 + tf.abs().max(t0.abs()));
                if a > t0 + tol || b < tf - tol {
                    Err(StimulationCsvError::Uncovered { a, b, t0, tf })
                } else {
                    Ok(())
                }
            }
        }
    }
}

/// A CSV field: trimmed, and unquoted if in double quotes.
fn csv_field(s: &str) -> String {
    let t = s.trim();
    t.strip_prefix('"')
        .and_then(|t| t.strip_suffix('"'))
        .unwrap_or(t)
        .trim()
        .to_string()
}

/// Whether a header names the time column.
fn is_time(h: &str) -> bool {
    h == "time" || h == "time_s"
}

/// The columns of a stimulation CSV: the header's names, the time column
/// and each muscle's column (in the problem's muscle order).
struct CsvColumns {
    header: Vec<String>,
    time: usize,
    muscles: Vec<usize>,
}

impl CsvColumns {
    /// The columns of `header`: every column named, once; one time column;
    /// a column for every muscle and none for anything else (`expected`
    /// says what header would do).
    fn from_header(
        header: &str,
        muscles: &[String],
        expected: &str,
    ) -> Result<Self, StimulationCsvError> {
        let header: Vec<String> = header.split(',').map(csv_field).collect();
        for (c, h) in header.iter().enumerate() {
            if h.is_empty() {
                return Err(StimulationCsvError::Unnamed {
                    column: c + 1,
                    expected: expected.into(),
                });
            }
            if header[..c].contains(h) {
                return Err(StimulationCsvError::Twice { name: h.clone() });
            }
        }
        let tcols: Vec<usize> = (0..header.len()).filter(|&c| is_time(&header[c])).collect();
        let time = match tcols.as_slice() {
            [c] => *c,
            [] => {
                return Err(StimulationCsvError::NoTime {
                    expected: expected.into(),
                })
            }
            _ => return Err(StimulationCsvError::TwoTimes),
        };
        let mut cols = Vec::new();
        for m in muscles {
            cols.push(header.iter().position(|h| h == m).ok_or_else(|| {
                StimulationCsvError::NoMuscle {
                    muscle: m.clone(),
                    expected: expected.into(),
                }
            })?);
        }
        for h in &header {
            if !is_time(h) && !muscles.contains(h) {
                return Err(StimulationCsvError::Unknown {
                    name: h.clone(),
                    expected: expected.into(),
                });
            }
        }
        Ok(CsvColumns {
            header,
            time,
            muscles: cols,
        })
    }

    /// Data line `row` of the file: its time (finite, after the previous
    /// one) onto `time`, each muscle's stimulation (in [0, 1]) onto
    /// `values`.
    fn read_row(
        &self,
        row: usize,
        line: &str,
        muscles: &[String],
        time: &mut Vec<f64>,
        values: &mut [Vec<f64>],
    ) -> Result<(), StimulationCsvError> {
        let (header, tcol) = (&self.header, self.time);
        let f: Vec<String> = line.split(',').map(csv_field).collect();
        if f.len() != header.len() {
            return Err(StimulationCsvError::Fields {
                row,
                fields: header.len(),
                got: f.len(),
            });
        }
        let parse = |s: &str, what: &str| -> Result<f64, StimulationCsvError> {
            s.parse::<f64>()
                .map_err(|_| StimulationCsvError::NotANumber {
                    row,
                    column: what.into(),
                    text: s.into(),
                })
        };
        let t = parse(&f[tcol], &header[tcol])?;
        if !t.is_finite() {
            return Err(StimulationCsvError::Time {
                row,
                column: header[tcol].clone(),
                t,
            });
        }
        if let Some(&last) = time.last() {
            if t <= last {
                return Err(StimulationCsvError::NotIncreasing {
                    row,
                    column: header[tcol].clone(),
                    t,
                    last,
                });
            }
        }
        time.push(t);
        for (k, &c) in self.muscles.iter().enumerate() {
            let v = parse(&f[c], &muscles[k])?;
            if !(0.0..=1.0).contains(&v) {
                return Err(StimulationCsvError::Stimulation {
                    row,
                    column: muscles[k].clone(),
                    v,
                });
            }
            values[k].push(v);
        }
        Ok(())
    }
}

/// Integrates from `x0` over `time` with `substeps` RK4 steps per interval.
/// Stops early with an error message if the state stops being finite.
pub fn simulate(
    model: &Model,
    time: &[f64],
    x0: &[f64],
    stim: &Stimulation,
    substeps: usize,
) -> Result<Trajectory, (Trajectory, SimulationError)> {
    let l = model.layout();
    let nx = l.num_states();
    let mut ev = NodeEval::<f64>::new(model);
    let mut x = x0.to_vec();
    let mut u = vec![0.0; l.muscles];
    let mut out = Trajectory {
        time: vec![time[0]],
        states: vec![x.clone()],
        controls: Vec::new(),
    };
    stim.at(time[0], &mut u);
    out.controls.push(u.clone());
    let mut k1 = vec![0.0; nx];
    let mut k2 = vec![0.0; nx];
    let mut k3 = vec![0.0; nx];
    let mut k4 = vec![0.0; nx];
    let mut xt = vec![0.0; nx];
    let mut f = |t: f64, x: &[f64], k: &mut [f64], u: &mut [f64]| -> Result<(), SimulationError> {
        stim.at(t, u);
        model
            .eval(x, u, t, false, &mut ev)
            .map_err(|source| SimulationError::Model { t, source })?;
        k.copy_from_slice(&ev.f);
        Ok(())
    };
    for w in time.windows(2) {
        let h = (w[1] - w[0]) / substeps as f64;
        for s in 0..substeps {
            let t = w[0] + s as f64 * h;
            let step = (|| -> Result<(), SimulationError> {
                f(t, &x, &mut k1, &mut u)?;
                for i in 0..nx {
                    xt[i] = x[i] + 0.5 * h * k1[i];
                }
                f(t + 0.5 * h, &xt, &mut k2, &mut u)?;
                for i in 0..nx {
                    xt[i] = x[i] + 0.5 * h * k2[i];
                }
                f(t + 0.5 * h, &xt, &mut k3, &mut u)?;
                for i in 0..nx {
                    xt[i] = x[i] + h * k3[i];
                }
                f(t + h, &xt, &mut k4, &mut u)?;
                for i in 0..nx {
                    x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
                Ok(())
            })();
            if let Err(e) = step {
                return Err((out, e));
            }
            if x.iter().any(|v| !v.is_finite()) {
                return Err((out, SimulationError::NotFinite { t: t + h }));
            }
        }
        out.time.push(w[1]);
        out.states.push(x.clone());
        stim.at(w[1], &mut u);
        out.controls.push(u.clone());
    }
    Ok(out)
}
