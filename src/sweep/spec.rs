//! What a sweep varies: parameters (a JSON path and its values) given as
//! `--set PATH=VALUES` or in a sweep file, combined as a full grid or
//! zipped, and the variants that result.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::path::JsonPath;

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

/// `PATH=VALUES`: VALUES is `START:STOP:COUNT` (COUNT evenly spaced values
/// from START to STOP, both included) or a comma-separated list: of JSON
/// values (`3.17`, `true`, `"a,b"`, `[0.014,-0.228]`), or else of bare
/// words (`trapezoidal,hermite-simpson`, each JSON if it parses).
pub fn parse_set(arg: &str) -> Result<Parameter, String> {
    let (path, values) = arg
        .split_once('=')
        .ok_or_else(|| format!("--set {arg}: expected PATH=VALUES, e.g. grid.nodes=51,101"))?;
    let path = path.trim();
    path.parse::<JsonPath>()
        .map_err(|e| format!("--set {arg}: {e}"))?;
    let values = parse_values(values.trim()).map_err(|e| format!("--set {arg}: {e}"))?;
    Ok(Parameter {
        path: path.to_string(),
        values,
    })
}

/// A range `START:STOP:COUNT` or a comma-separated list.
pub fn parse_values(s: &str) -> Result<Vec<Value>, String> {
    if s.is_empty() {
        return Err("no values".into());
    }
    let parts: Vec<&str> = s.split(':').collect();
    if parts.len() == 3 {
        return range(parts[0], parts[1], parts[2]);
    }
    if parts.len() != 1 {
        return Err(format!(
            "`{s}`: a range is START:STOP:COUNT (three fields, e.g. 0:3.5:15)"
        ));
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

fn list_item(s: &str) -> Result<Value, String> {
    if s.is_empty() {
        return Err("an empty value in the list".into());
    }
    Ok(serde_json::from_str::<Value>(s).unwrap_or_else(|_| Value::String(s.to_string())))
}

fn range(start: &str, stop: &str, count: &str) -> Result<Vec<Value>, String> {
    let num = |s: &str, what: &str| {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("range {what} `{s}` is not a finite number"))
    };
    let (a, b) = (num(start, "start")?, num(stop, "stop")?);
    let n: usize = count
        .trim()
        .parse()
        .map_err(|_| format!("range count `{count}` is not a whole number"))?;
    if n == 0 || n > MAX_VARIANTS {
        return Err(format!(
            "range count {n}: expected 1 to {MAX_VARIANTS} values"
        ));
    }
    if n == 1 && a != b {
        return Err(format!(
            "range {start}:{stop}:1 has one value but two ends; give START:START:1 or a count of at least 2"
        ));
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
pub fn read_sweep_file(file: &Path) -> Result<(Vec<Parameter>, bool), String> {
    let shown = file.display();
    let text = crate::problem::read_text_limited(file, 16 << 20, "sweep file")
        .map_err(|e| format!("{shown}: {e}"))?;
    let de = &mut serde_json::Deserializer::from_str(&text);
    let f: SweepFile = serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        format!("{shown}: {path}: {}", e.into_inner())
    })?;
    let mut params = Vec::new();
    for (i, s) in f.set.iter().enumerate() {
        s.path
            .parse::<JsonPath>()
            .map_err(|e| format!("{shown}: set[{i}].path: {e}"))?;
        let values = match &s.values {
            Value::String(r) => {
                parse_values(r).map_err(|e| format!("{shown}: set[{i}].values: {e}"))?
            }
            Value::Array(a) if !a.is_empty() => a.clone(),
            other => {
                return Err(format!(
                    "{shown}: set[{i}].values: expected a non-empty array or a range \"START:STOP:COUNT\", got {other}"
                ))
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
    pub fn new(parameters: Vec<Parameter>, combine: Combine) -> Result<Spec, String> {
        if parameters.is_empty() {
            return Err("nothing to sweep: give at least one --set PATH=VALUES (or --file)".into());
        }
        for (i, p) in parameters.iter().enumerate() {
            if parameters[..i].iter().any(|q| q.path == p.path) {
                return Err(format!("--set {}: the path is swept twice", p.path));
            }
        }
        if combine == Combine::Zip {
            let n = parameters[0].values.len();
            if let Some(p) = parameters.iter().find(|p| p.values.len() != n) {
                return Err(format!(
                    "--zip: every parameter needs the same number of values; {} has {n}, {} has {}",
                    parameters[0].path,
                    p.path,
                    p.values.len()
                ));
            }
        }
        let spec = Spec {
            parameters,
            combine,
        };
        let n = spec.count();
        if n == 0 || n > MAX_VARIANTS {
            return Err(format!(
                "the sweep has {n} variants; expected 1 to {MAX_VARIANTS}"
            ));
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
        assert!(parse_values("0:1").is_err());
        assert!(parse_values("0:1:0").is_err());
        assert!(parse_values("a:1:3").is_err());
        assert!(parse_values("1,,2").is_err());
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
        assert!(Spec::new(vec![a.clone(), b], Combine::Zip).is_err());
        assert!(Spec::new(vec![a.clone(), a], Combine::Grid).is_err());
        assert!(parse_set("grid.nodes").is_err());
    }
}
