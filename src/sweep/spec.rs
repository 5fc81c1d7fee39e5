//! What a sweep varies: parameters (a JSON path and its values) given as
//! `--set PATH=VALUES` or in a sweep file, combined as a full grid or
//! zipped, and the variants that result.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::path::{JsonPath, PathSyntaxError};

/// Largest number of variants one sweep may have.
pub const MAX_VARIANTS: usize = 100_000;

/// One swept parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Parameter {
    /// JSON path into the problem file, as written.
    pub path: String,
    pub values: Vec<Value>,
}

impl Parameter {
    /// The parsed path (checked when the parameter was made).
    pub fn json_path(&self) -> JsonPath {
        self.path.parse().expect("checked when parsed")
    }
}

/// How several parameters combine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Combine {
    /// Every combination (the first parameter varies slowest).
    Grid,
    /// The k-th values of every parameter together (equal lengths).
    Zip,
}

/// The parameters and how they combine.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Spec {
    pub parameters: Vec<Parameter>,
    pub combine: Combine,
}

/// One variant: its values, one per parameter, and its position along each
/// parameter (for finding neighbours).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Variant {
    /// `0000`, `0001`, ...: the name of its problem file and run directory.
    pub id: String,
    pub values: Vec<Value>,
    pub position: Vec<usize>,
}

/// Values that do not read ([`parse_values`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ValuesError {
    #[error("no values")]
    None,
    #[error("`{0}`: a range is START:STOP:COUNT (three fields, e.g. 0:3.5:15)")]
    RangeFields(String),
    #[error("an empty value in the list")]
    EmptyItem,
    #[error("range {end} `{text}` is not a finite number")]
    NotFinite { end: &'static str, text: String },
    #[error("range count `{0}` is not a whole number")]
    NotACount(String),
    #[error("range count {0}: expected 1 to {MAX_VARIANTS} values")]
    Count(usize),
    #[error("range {start}:{stop}:1 has one value but two ends; give START:START:1 or a count of at least 2")]
    OneValueTwoEnds { start: String, stop: String },
}

/// A sweep's parameters that are refused: from `--set` (named with the
/// argument), a sweep file (named with the file and the JSON path in it)
/// or together.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    #[error("--set {0}: expected PATH=VALUES, e.g. grid.nodes=51,101")]
    SetSyntax(String),
    #[error("--set {arg}: {source}")]
    SetPath {
        arg: String,
        source: PathSyntaxError,
    },
    #[error("--set {arg}: {source}")]
    SetValues { arg: String, source: ValuesError },
    /// The sweep file cannot be read (the reader's message).
    #[error("{}: {reason}", file.display())]
    FileRead {
        file: PathBuf,
        reason: crate::problem::ReadTextError,
    },
    #[error("{}: {path}: {source}", file.display())]
    FileSyntax {
        file: PathBuf,
        path: String,
        source: serde_json::Error,
    },
    #[error("{}: set[{i}].path: {source}", file.display())]
    FilePath {
        file: PathBuf,
        i: usize,
        source: PathSyntaxError,
    },
    #[error("{}: set[{i}].values: {source}", file.display())]
    FileValues {
        file: PathBuf,
        i: usize,
        source: ValuesError,
    },
    #[error("{}: set[{i}].values: expected a non-empty array or a range \"START:STOP:COUNT\", got {got}", file.display())]
    FileValuesKind { file: PathBuf, i: usize, got: Value },
    #[error("nothing to sweep: give at least one --set PATH=VALUES (or --file)")]
    Nothing,
    #[error("--set {0}: the path is swept twice")]
    Twice(String),
    #[error(
        "--zip: every parameter needs the same number of values; {first} has {n}, {other} has {m}"
    )]
    ZipLengths {
        first: String,
        n: usize,
        other: String,
        m: usize,
    },
    #[error("the sweep has {0} variants; expected 1 to {MAX_VARIANTS}")]
    Count(usize),
}

/// `PATH=VALUES`: VALUES is `START:STOP:COUNT` (COUNT evenly spaced values
/// from START to STOP, both included) or a comma-separated list: of JSON
/// values (`3.17`, `true`, `"a,b"`, `[0.014,-0.228]`), or else of bare
/// words (`trapezoidal,hermite-simpson`, each JSON if it parses).
pub fn parse_set(arg: &str) -> Result<Parameter, SpecError> {
    let (path, values) = arg
        .split_once('=')
        .ok_or_else(|| SpecError::SetSyntax(arg.into()))?;
    let path = path.trim();
    path.parse::<JsonPath>()
        .map_err(|source| SpecError::SetPath {
            arg: arg.into(),
            source,
        })?;
    let values = parse_values(values.trim()).map_err(|source| SpecError::SetValues {
        arg: arg.into(),
        source,
    })?;
    Ok(Parameter {
        path: path.to_string(),
        values,
    })
}

/// A range `START:STOP:COUNT` or a comma-separated list.
pub fn parse_values(s: &str) -> Result<Vec<Value>, ValuesError> {
    if s.is_empty() {
        return Err(ValuesError::None);
    }
    let parts: Vec<&str> = s.split(':').collect();
    if parts.len() == 3 {
        return range(parts[0], parts[1], parts[2]);
    }
    if parts.len() != 1 {
        return Err(ValuesError::RangeFields(s.into()));
    }
    // JSON items first, so strings and arrays may hold commas
    // (`"a,b"`, `[0.014,-0.228]`); else plain comma-separated words.
    if let Ok(Value::Array(items)) = serde_json::from_str::<Value>(&format!("[{s}]")) {
        if !items.is_empty() {
            return Ok(items);
        }
    }
    s.split(',').map(|v| list_item(v.trim())).collect()
}

fn list_item(s: &str) -> Result<Value, ValuesError> {
    if s.is_empty() {
        return Err(ValuesError::EmptyItem);
    }
    Ok(serde_json::from_str::<Value>(s).unwrap_or_else(|_| Value::String(s.to_string())))
}

fn range(start: &str, stop: &str, count: &str) -> Result<Vec<Value>, ValuesError> {
    let num = |s: &str, end: &'static str| {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| ValuesError::NotFinite {
                end,
                text: s.into(),
            })
    };
    let (a, b) = (num(start, "start")?, num(stop, "stop")?);
    let n: usize = count
        .trim()
        .parse()
        .map_err(|_| ValuesError::NotACount(count.into()))?;
    if n == 0 || n > MAX_VARIANTS {
        return Err(ValuesError::Count(n));
    }
    if n == 1 && a != b {
        return Err(ValuesError::OneValueTwoEnds {
            start: start.into(),
            stop: stop.into(),
        });
    }
    let integers = [start, stop]
        .iter()
        .all(|s| s.trim().parse::<i64>().is_ok());
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let x = if n == 1 {
            a
        } else {
            a + (b - a) * i as f64 / (n - 1) as f64
        };
        // Integer ends with integer steps stay integers (`grid.nodes=51:201:4`).
        let v = if integers && x.fract() == 0.0 && x.abs() < 9.0e15 {
            Value::from(x as i64)
        } else {
            Value::from(tidy(x))
        };
        out.push(v);
    }
    Ok(out)
}

/// Rounds away the last-bit noise of `a + (b - a) i / (n - 1)` (0.7500000000000001
/// becomes 0.75), keeping 15 significant digits.
fn tidy(x: f64) -> f64 {
    if x == 0.0 {
        return 0.0;
    }
    format!("{x:.14e}").parse().unwrap_or(x)
}

/// A sweep file: `{"set": [{"path": P, "values": [..] or "START:STOP:COUNT"}, ...], "zip": false}`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    set: Vec<SetEntry>,
    #[serde(default)]
    zip: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SetEntry {
    path: String,
    values: Value,
}

/// Reads a sweep file; errors name the JSON path in it.
pub fn read_sweep_file(file: &Path) -> Result<(Vec<Parameter>, bool), SpecError> {
    let text =
        crate::problem::read_text_limited(file, 16 << 20, "sweep file").map_err(|reason| {
            SpecError::FileRead {
                file: file.into(),
                reason,
            }
        })?;
    let de = &mut serde_json::Deserializer::from_str(&text);
    let f: SweepFile = serde_path_to_error::deserialize(de).map_err(|e| SpecError::FileSyntax {
        file: file.into(),
        path: e.path().to_string(),
        source: e.into_inner(),
    })?;
    let mut params = Vec::new();
    for (i, s) in f.set.iter().enumerate() {
        s.path
            .parse::<JsonPath>()
            .map_err(|source| SpecError::FilePath {
                file: file.into(),
                i,
                source,
            })?;
        let values = match &s.values {
            Value::String(r) => parse_values(r).map_err(|source| SpecError::FileValues {
                file: file.into(),
                i,
                source,
            })?,
            Value::Array(a) if !a.is_empty() => a.clone(),
            other => {
                return Err(SpecError::FileValuesKind {
                    file: file.into(),
                    i,
                    got: other.clone(),
                })
            }
        };
        params.push(Parameter {
            path: s.path.clone(),
            values,
        });
    }
    Ok((params, f.zip))
}

impl Spec {
    /// Checks the parameters: at least one, no path twice, equal lengths
    /// when zipped, a bounded number of variants.
    pub fn new(parameters: Vec<Parameter>, combine: Combine) -> Result<Spec, SpecError> {
        if parameters.is_empty() {
            return Err(SpecError::Nothing);
        }
        for (i, p) in parameters.iter().enumerate() {
            if parameters[..i].iter().any(|q| q.path == p.path) {
                return Err(SpecError::Twice(p.path.clone()));
            }
        }
        if combine == Combine::Zip {
            let n = parameters[0].values.len();
            if let Some(p) = parameters.iter().find(|p| p.values.len() != n) {
                return Err(SpecError::ZipLengths {
                    first: parameters[0].path.clone(),
                    n,
                    other: p.path.clone(),
                    m: p.values.len(),
                });
            }
        }
        let spec = Spec {
            parameters,
            combine,
        };
        let n = spec.count();
        if n == 0 || n > MAX_VARIANTS {
            return Err(SpecError::Count(n));
        }
        Ok(spec)
    }

    /// Number of variants.
    pub fn count(&self) -> usize {
        match self.combine {
            Combine::Zip => self.parameters[0].values.len(),
            Combine::Grid => self
                .parameters
                .iter()
                .try_fold(1usize, |n, p| n.checked_mul(p.values.len()))
                .unwrap_or(usize::MAX),
        }
    }

    /// The variants in sweep order (grid: the last parameter varies fastest).
    pub fn variants(&self) -> Vec<Variant> {
        let n = self.count();
        let width = n.saturating_sub(1).to_string().len().max(4);
        (0..n)
            .map(|k| {
                let position: Vec<usize> = match self.combine {
                    Combine::Zip => vec![k; self.parameters.len()],
                    Combine::Grid => {
                        let mut rest = k;
                        let mut pos = vec![0; self.parameters.len()];
                        for (i, p) in self.parameters.iter().enumerate().rev() {
                            pos[i] = rest % p.values.len();
                            rest /= p.values.len();
                        }
                        pos
                    }
                };
                Variant {
                    id: format!("{k:0width$}"),
                    values: position
                        .iter()
                        .zip(&self.parameters)
                        .map(|(&i, p)| p.values[i].clone())
                        .collect(),
                    position,
                }
            })
            .collect()
    }
}

impl Variant {
    /// Distance along the sweep: the sum over parameters of how many steps
    /// apart the two are.
    pub fn distance(&self, other: &Variant) -> usize {
        self.position
            .iter()
            .zip(&other.position)
            .map(|(a, b)| a.abs_diff(*b))
            .fold(0usize, usize::saturating_add)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn ranges_and_lists() {
        let v = parse_values("0:3.5:15").unwrap();
        assert_eq!(v.len(), 15);
        assert_eq!(v[1], json!(0.25));
        assert_eq!(v[14], json!(3.5));
        assert_eq!(
            parse_values("51:201:4").unwrap(),
            vec![json!(51), json!(101), json!(151), json!(201)]
        );
        assert_eq!(
            parse_values("1,2.5,trapezoidal,\"x\",true").unwrap(),
            vec![
                json!(1),
                json!(2.5),
                json!("trapezoidal"),
                json!("x"),
                json!(true)
            ]
        );
        assert_eq!(
            parse_values("0:1"),
            Err(ValuesError::RangeFields("0:1".into()))
        );
        assert_eq!(parse_values("0:1:0"), Err(ValuesError::Count(0)));
        let e = parse_values("a:1:3").unwrap_err();
        assert_eq!(e.to_string(), "range start `a` is not a finite number");
        assert_eq!(parse_values("1,,2"), Err(ValuesError::EmptyItem));
        assert_eq!(
            parse_values("1:2:1").unwrap_err().to_string(),
            "range 1:2:1 has one value but two ends; give START:START:1 or a count of at least 2"
        );
        assert_eq!(
            parse_values(r#""a,b",[0.01,-0.2]"#).unwrap(),
            vec![json!("a,b"), json!([0.01, -0.2])]
        );
        assert_eq!(parse_values("-1,2").unwrap(), vec![json!(-1), json!(2)]);
    }

    #[test]
    fn grid_and_zip() {
        let a = parse_set("grid.nodes=51,101").unwrap();
        let b = parse_set("joints[1].damping_N_m_s_per_rad=0:1:3").unwrap();
        let g = Spec::new(vec![a.clone(), b.clone()], Combine::Grid).unwrap();
        let v = g.variants();
        assert_eq!(v.len(), 6);
        assert_eq!(v[4].values, vec![json!(101), json!(0.5)]);
        assert_eq!(v[4].position, vec![1, 1]);
        assert_eq!(v[0].distance(&v[5]), 3);
        let e = Spec::new(vec![a.clone(), b], Combine::Zip).unwrap_err();
        assert_eq!(
            e.to_string(),
            "--zip: every parameter needs the same number of values; grid.nodes has 2, joints[1].damping_N_m_s_per_rad has 3"
        );
        let e = Spec::new(vec![a.clone(), a], Combine::Grid).unwrap_err();
        assert!(
            matches!(&e, SpecError::Twice(p) if p == "grid.nodes"),
            "{e}"
        );
        let e = parse_set("grid.nodes").unwrap_err();
        assert!(
            matches!(&e, SpecError::SetSyntax(a) if a == "grid.nodes"),
            "{e}"
        );
        assert_eq!(
            e.to_string(),
            "--set grid.nodes: expected PATH=VALUES, e.g. grid.nodes=51,101"
        );
        let e = parse_set("a..b=1").unwrap_err();
        assert!(matches!(e, SpecError::SetPath { .. }), "{e}");
    }
}
