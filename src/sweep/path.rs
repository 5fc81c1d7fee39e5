//! JSON paths into a problem file, as `check` prints them:
//! `joints[1].damping_N_m_s_per_rad`, `muscles[5].shortening_rate_per_s`,
//! `grid.nodes`. An index may also name an element by its `name` field:
//! `muscles[vasti].shortening_rate_per_s`.

use std::fmt;

use serde_json::Value;

use crate::problem::value_kind as kind;

/// One step of a path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Step {
    /// An object's key.
    Key(String),
    /// An array's element by position.
    Index(usize),
    /// An array's element whose `name` is this.
    Named(String),
}

/// A parsed path; `Display` gives it back as written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JsonPath {
    pub steps: Vec<Step>,
}

impl fmt::Display for JsonPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, s) in self.steps.iter().enumerate() {
            match s {
                Step::Key(k) if i == 0 => write!(f, "{k}")?,
                Step::Key(k) => write!(f, ".{k}")?,
                Step::Index(n) => write!(f, "[{n}]")?,
                Step::Named(n) => write!(f, "[{n}]")?,
            }
        }
        Ok(())
    }
}

/// Text that is not a JSON path: the text and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{text}` is not a JSON path ({why}); expected e.g. `joints[1].damping_N_m_s_per_rad`")]
pub struct PathSyntaxError {
    pub text: String,
    pub why: String,
}

/// A path that does not fit a problem file ([`JsonPath::set`]): the path,
/// the part of it that does not fit (`part`: `the problem`, or the
/// part in backquotes) and how.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SetError {
    #[error("{path}: {part} is {kind}, not an object with key `{key}`")]
    NotAnObject {
        path: JsonPath,
        part: String,
        kind: &'static str,
        key: String,
    },
    #[error("{path}: {part} is {kind}, not an array")]
    NotAnArray {
        path: JsonPath,
        part: String,
        kind: &'static str,
    },
    #[error("{path}: {part} has {len} elements, no index {index}")]
    NoIndex {
        path: JsonPath,
        part: String,
        len: usize,
        index: usize,
    },
    #[error("{path}: no element of {part} is named `{name}` (names: {})", names.join(", "))]
    NoName {
        path: JsonPath,
        part: String,
        name: String,
        names: Vec<String>,
    },
}

impl std::str::FromStr for JsonPath {
    type Err = PathSyntaxError;

    fn from_str(s: &str) -> Result<JsonPath, PathSyntaxError> {
        let bad = |why: &str| PathSyntaxError {
            text: s.to_string(),
            why: why.to_string(),
        };
        let mut steps = Vec::new();
        let mut rest = s.trim();
        if rest.is_empty() {
            return Err(bad("empty"));
        }
        let mut first = true;
        while !rest.is_empty() {
            if let Some(r) = rest.strip_prefix('[') {
                let end = r.find(']').ok_or_else(|| bad("a `[` without `]`"))?;
                let inner = r[..end].trim();
                if inner.is_empty() {
                    return Err(bad("an empty `[]`"));
                }
                steps.push(match inner.parse::<usize>() {
                    Ok(n) => Step::Index(n),
                    Err(_) => Step::Named(inner.to_string()),
                });
                rest = &r[end + 1..];
            } else {
                let r = if first {
                    rest
                } else {
                    rest.strip_prefix('.')
                        .ok_or_else(|| bad("expected `.` or `[` between steps"))?
                };
                let end = r.find(['.', '[']).unwrap_or(r.len());
                let key = &r[..end];
                if key.is_empty() {
                    return Err(bad("an empty key"));
                }
                if key.contains(']') || key.contains(char::is_whitespace) {
                    return Err(bad(&format!("the key `{key}`")));
                }
                steps.push(Step::Key(key.to_string()));
                rest = &r[end..];
            }
            first = false;
        }
        Ok(JsonPath { steps })
    }
}

impl JsonPath {
    /// The value at this path, if every step exists.
    pub fn get<'a>(&self, root: &'a Value) -> Option<&'a Value> {
        let mut v = root;
        for s in &self.steps {
            v = match (s, v) {
                (Step::Key(k), Value::Object(m)) => m.get(k)?,
                (Step::Index(i), Value::Array(a)) => a.get(*i)?,
                (Step::Named(n), Value::Array(a)) => a.iter().find(|e| has_name(e, n))?,
                _ => return None,
            };
        }
        Some(v)
    }

    /// The path with every named element replaced by its index in `root`
    /// (as far as `root` has them), for telling whether two paths name the
    /// same value.
    pub fn canonical(&self, root: &Value) -> JsonPath {
        let mut v = Some(root);
        let steps = self
            .steps
            .iter()
            .map(|s| {
                let step = match (s, v) {
                    (Step::Named(n), Some(Value::Array(a))) => a
                        .iter()
                        .position(|e| has_name(e, n))
                        .map_or(s.clone(), Step::Index),
                    _ => s.clone(),
                };
                v = v.and_then(|x| {
                    JsonPath {
                        steps: vec![step.clone()],
                    }
                    .get(x)
                });
                step
            })
            .collect();
        JsonPath { steps }
    }

    /// Whether this path is `other` or lies inside it (or the reverse).
    pub fn overlaps(&self, other: &JsonPath) -> bool {
        let n = self.steps.len().min(other.steps.len());
        self.steps[..n] == other.steps[..n]
    }

    /// Sets the value at this path. The last key may be new (the problem's
    /// validation then says whether the file may have it); missing objects on
    /// the way are created; an array element must exist. The error names the
    /// part of the path that does not fit the file.
    pub fn set(&self, root: &mut Value, value: Value) -> Result<(), SetError> {
        let mut v = root;
        let mut here = String::new();
        for (i, s) in self.steps.iter().enumerate() {
            let last = i + 1 == self.steps.len();
            v = self.step_into(v, s, last, &here)?;
            match s {
                Step::Key(k) if here.is_empty() => here.push_str(k),
                Step::Key(k) => {
                    here.push('.');
                    here.push_str(k);
                }
                Step::Index(n) => here.push_str(&format!("[{n}]")),
                Step::Named(n) => here.push_str(&format!("[{n}]")),
            }
        }
        *v = value;
        Ok(())
    }

    /// One step of [`JsonPath::set`] from `v`, the value at `here` (the
    /// path so far; empty at the root): into the key (created if missing,
    /// `null` if `last`, else an object), or the array element by index or
    /// name.
    fn step_into<'v>(
        &self,
        v: &'v mut Value,
        s: &Step,
        last: bool,
        here: &str,
    ) -> Result<&'v mut Value, SetError> {
        let shown = if here.is_empty() {
            "the problem".to_string()
        } else {
            format!("`{here}`")
        };
        Ok(match s {
            Step::Key(k) => {
                if v.is_null() && !here.is_empty() {
                    *v = Value::Object(Default::default());
                }
                let Value::Object(m) = v else {
                    return Err(SetError::NotAnObject {
                        path: self.clone(),
                        part: shown,
                        kind: kind(v),
                        key: k.clone(),
                    });
                };
                if !m.contains_key(k) {
                    m.insert(
                        k.clone(),
                        if last {
                            Value::Null
                        } else {
                            Value::Object(Default::default())
                        },
                    );
                }
                m.get_mut(k).expect("inserted above")
            }
            Step::Index(n) => {
                let Value::Array(a) = v else {
                    return Err(SetError::NotAnArray {
                        path: self.clone(),
                        part: shown,
                        kind: kind(v),
                    });
                };
                let len = a.len();
                a.get_mut(*n).ok_or_else(|| SetError::NoIndex {
                    path: self.clone(),
                    part: shown,
                    len,
                    index: *n,
                })?
            }
            Step::Named(n) => {
                let Value::Array(a) = v else {
                    return Err(SetError::NotAnArray {
                        path: self.clone(),
                        part: shown,
                        kind: kind(v),
                    });
                };
                let names: Vec<String> = a
                    .iter()
                    .filter_map(|e| e.get("name").and_then(Value::as_str).map(String::from))
                    .collect();
                a.iter_mut()
                    .find(|e| has_name(e, n))
                    .ok_or_else(|| SetError::NoName {
                        path: self.clone(),
                        part: shown,
                        name: n.clone(),
                        names,
                    })?
            }
        })
    }
}

/// A reader's name for the value at `path` in `root`, for plots: the
/// element's `name` where the path goes through one, the last key's words
/// and its unit suffix (`joints[1].damping_N_m_s_per_rad` in the flagship:
/// `knee damping (N m s/rad)`; `grid.nodes`: `nodes`).
pub fn axis_label(path: &JsonPath, root: &Value) -> String {
    const UNITS: [&str; 14] = [
        "N", "m", "s", "kg", "rad", "deg", "Hz", "W", "J", "per", "m2", "m3", "m4", "s2",
    ];
    let mut owner = None;
    let mut v = Some(root);
    for s in &path.steps {
        v = v.and_then(|x| {
            JsonPath {
                steps: vec![s.clone()],
            }
            .get(x)
        });
        if let (Step::Index(_) | Step::Named(_), Some(e)) = (s, v) {
            owner = e.get("name").and_then(Value::as_str).map(String::from);
        }
    }
    let Some(Step::Key(key)) = path.steps.last() else {
        return path.to_string();
    };
    let words: Vec<&str> = key.split('_').collect();
    let cut = (1..words.len())
        .find(|&i| UNITS.contains(&words[i]))
        .unwrap_or(words.len());
    let quantity = words[..cut].join(" ");
    let unit = match &words[cut..] {
        [] => String::new(),
        ["per", rest @ ..] => format!(" (1/{})", rest.join(" ")),
        u => {
            let text = u.join(" ");
            format!(" ({})", text.replace(" per ", "/"))
        }
    };
    match owner {
        Some(o) => format!("{o} {quantity}{unit}"),
        None => format!("{quantity}{unit}"),
    }
}

fn has_name(e: &Value, name: &str) -> bool {
    e.get("name").and_then(Value::as_str) == Some(name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn parses_and_prints_paths() {
        for s in [
            "grid.nodes",
            "joints[1].damping_N_m_s_per_rad",
            "muscles[vasti].path[0]",
        ] {
            assert_eq!(s.parse::<JsonPath>().unwrap().to_string(), s);
        }
        for s in ["", "a..b", "a[", "a[]", ".a", "a b"] {
            assert!(s.parse::<JsonPath>().is_err(), "{s}");
        }
    }

    #[test]
    fn axis_labels_read_as_the_field_names() {
        let v =
            json!({"joints": [{"name": "hip"}, {"name": "knee"}], "muscles": [{"name": "vasti"}]});
        let l = |p: &str| axis_label(&p.parse().unwrap(), &v);
        assert_eq!(
            l("joints[1].damping_N_m_s_per_rad"),
            "knee damping (N m s/rad)"
        );
        assert_eq!(
            l("muscles[vasti].shortening_rate_per_s"),
            "vasti shortening rate (1/s)"
        );
        assert_eq!(
            l("muscles[0].max_isometric_force_N"),
            "vasti max isometric force (N)"
        );
        assert_eq!(l("grid.nodes"), "nodes");
    }

    #[test]
    fn sets_by_index_and_by_name() {
        let mut v = json!({"joints": [{"name": "hip", "c": 1}, {"name": "knee", "c": 2}]});
        "joints[1].c"
            .parse::<JsonPath>()
            .unwrap()
            .set(&mut v, json!(5))
            .unwrap();
        "joints[hip].c"
            .parse::<JsonPath>()
            .unwrap()
            .set(&mut v, json!(7))
            .unwrap();
        assert_eq!(v["joints"][1]["c"], json!(5));
        assert_eq!(v["joints"][0]["c"], json!(7));
        let e = "joints[4].c"
            .parse::<JsonPath>()
            .unwrap()
            .set(&mut v, json!(1));
        assert_eq!(
            e.unwrap_err().to_string(),
            "joints[4].c: `joints` has 2 elements, no index 4"
        );
        let e = "joints[ankle].c"
            .parse::<JsonPath>()
            .unwrap()
            .set(&mut v, json!(1));
        assert!(e.unwrap_err().to_string().contains("names: hip, knee"));
        let a = "joints[knee].c".parse::<JsonPath>().unwrap().canonical(&v);
        let b = "joints[1].c".parse::<JsonPath>().unwrap();
        assert!(a.overlaps(&b) && a.to_string() == "joints[1].c");
        assert!("joints[1]".parse::<JsonPath>().unwrap().overlaps(&b));
        assert!(!"joints[0].c".parse::<JsonPath>().unwrap().overlaps(&b));
        let e = "joints.c"
            .parse::<JsonPath>()
            .unwrap()
            .set(&mut v, json!(1));
        assert!(e
            .unwrap_err()
            .to_string()
            .contains("is an array, not an object"));
    }
}
