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

impl std::str::FromStr for JsonPath {
    type Err = String;

    fn from_str(s: &str) -> Result<JsonPath, String> {
        let bad = |why: &str| {
            format!(
                "`{s}` is not a JSON path ({why}); expected e.g. `joints[1].damping_N_m_s_per_rad`"
            )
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
    pub fn set(&self, root: &mut Value, value: Value) -> Result<(), String> {
        let mut v = root;
        let mut here = String::new();
        for (i, s) in self.steps.iter().enumerate() {
            let last = i + 1 == self.steps.len();
            let shown = if here.is_empty() {
                "the problem".to_string()
            } else {
                format!("`{here}`")
            };
            v = match s {
                Step::Key(k) => {
                    if v.is_null() && !here.is_empty() {
                        *v = Value::Object(Default::default());
                    }
                    let Value::Object(m) = v else {
                        return Err(format!(
                            "{self}: {shown} is {}, not an object with key `{k}`",
                            kind(v)
                        ));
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
                        return Err(format!("{self}: {shown} is {}, not an array", kind(v)));
                    };
                    let len = a.len();
                    a.get_mut(*n).ok_or_else(|| {
                        format!("{self}: {shown} has {len} elements, no index {n}")
                    })?
                }
                Step::Named(n) => {
                    let Value::Array(a) = v else {
                        return Err(format!("{self}: {shown} is {}, not an array", kind(v)));
                    };
                    let names: Vec<String> = a
                        .iter()
                        .filter_map(|e| e.get("name").and_then(Value::as_str).map(String::from))
                        .collect();
                    a.iter_mut().find(|e| has_name(e, n)).ok_or_else(|| {
                        format!(
                            "{self}: no element of {shown} is named `{n}` (names: {})",
                            names.join(", ")
                        )
                    })?
                }
            };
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
            e.unwrap_err(),
            "joints[4].c: `joints` has 2 elements, no index 4"
        );
        let e = "joints[ankle].c"
            .parse::<JsonPath>()
            .unwrap()
            .set(&mut v, json!(1));
        assert!(e.unwrap_err().contains("names: hip, knee"));
        let a = "joints[knee].c".parse::<JsonPath>().unwrap().canonical(&v);
        let b = "joints[1].c".parse::<JsonPath>().unwrap();
        assert!(a.overlaps(&b) && a.to_string() == "joints[1].c");
        assert!("joints[1]".parse::<JsonPath>().unwrap().overlaps(&b));
        assert!(!"joints[0].c".parse::<JsonPath>().unwrap().overlaps(&b));
        let e = "joints.c"
            .parse::<JsonPath>()
            .unwrap()
            .set(&mut v, json!(1));
        assert!(e.unwrap_err().contains("is an array, not an object"));
    }
}
