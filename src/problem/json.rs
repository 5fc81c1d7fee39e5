//! JSON syntax, shape and type errors of a problem file, in words and at
//! their JSON path (with line and column where serde knows them).

use super::checks::err;
use super::ProblemError;

/// One clear message from a serde_json error at a path.
pub(super) fn json_error(e: serde_path_to_error::Error<serde_json::Error>) -> ProblemError {
    use serde_json::error::Category;
    let mut path = crate::json::json_path(e.path());
    let inner = e.into_inner();
    let (line, column) = (inner.line(), inner.column());
    let full = inner.to_string();
    let what = full
        .strip_suffix(&format!(" at line {line} column {column}"))
        .unwrap_or(&full)
        .to_string();
    let at = if line > 0 {
        format!(" (line {line}, column {column})")
    } else {
        String::new()
    };
    let message = match inner.classify() {
        Category::Syntax => format!("invalid JSON: {what}{at}"),
        Category::Eof => {
            format!("invalid JSON: the file ends early (is it truncated?): {what}{at}")
        }
        Category::Io => format!("cannot read the JSON: {what}"),
        Category::Data => {
            if let Some(field) = what
                .strip_prefix("missing field `")
                .and_then(|r| r.strip_suffix('`'))
            {
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(field);
                let ends = if line > 0 {
                    format!(" (the object ends at line {line})")
                } else {
                    String::new()
                };
                format!("missing; this field is required{ends}")
            } else {
                format!("{}{at}", plain_types(&what))
            }
        }
    };
    err(path, message)
}

/// serde's type names in words.
fn plain_types(msg: &str) -> String {
    let mut m = msg
        .replace("expected f64", "expected a number")
        .replace("expected usize", "expected a non-negative integer")
        .replace("expected a sequence", "expected an array")
        .replace("expected a map", "expected an object")
        .replace("invalid type: map", "invalid type: object")
        .replace("invalid type: sequence", "invalid type: array");
    // `expected struct GridSpec` -> `expected an object`
    while let Some(i) = m.find("expected struct ") {
        let rest = &m[i + "expected struct ".len()..];
        let end = rest
            .find(|c: char| !c.is_alphanumeric() && c != '_')
            .unwrap_or(rest.len());
        m = format!("{}expected an object{}", &m[..i], &rest[end..]);
    }
    m
}

/// The structs of the schema that hold other structs; `Leaf` is any other
/// struct.
#[derive(Clone, Copy)]
pub(super) enum Shape {
    Problem,
    Linkage,
    Muscle,
    Solver,
    Leaf,
}

/// What the schema has under `key` of a struct of shape `shape`.
enum Child {
    Object(Shape),
    ListOf(Shape),
    Other,
}

fn child(shape: Shape, key: &str) -> Child {
    match (shape, key) {
        (Shape::Problem, "linkage") => Child::Object(Shape::Linkage),
        (Shape::Problem, "solver") => Child::Object(Shape::Solver),
        (
            Shape::Problem,
            "smoothing" | "reference" | "grid" | "initial_state" | "objective" | "bounds"
            | "subject" | "simulation",
        ) => Child::Object(Shape::Leaf),
        (Shape::Problem, "joints") => Child::ListOf(Shape::Leaf),
        (Shape::Problem, "muscles") => Child::ListOf(Shape::Muscle),
        (Shape::Linkage, "hip_path") => Child::Object(Shape::Leaf),
        (Shape::Linkage, "segments") => Child::ListOf(Shape::Leaf),
        (Shape::Muscle, "path") => Child::ListOf(Shape::Leaf),
        (Shape::Solver, "static" | "cg") => Child::Object(Shape::Leaf),
        _ => Child::Other,
    }
}

/// Rejects an array where the schema has an object: serde's derived structs
/// would read it field by field, by position.
pub(super) fn check_objects(
    v: &serde_json::Value,
    path: &mut String,
    shape: Shape,
) -> Result<(), ProblemError> {
    use serde_json::Value;
    let obj = match v {
        Value::Object(o) => o,
        Value::Array(_) => {
            let what = if path.is_empty() {
                "expected the problem as a JSON object at the top level"
            } else {
                "expected an object with named fields"
            };
            return Err(err(path.clone(), format!("{what}, got an array")));
        }
        // Other types: serde reports them, with line and column.
        _ => return Ok(()),
    };
    for (key, val) in obj {
        let len = path.len();
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(key);
        match (child(shape, key), val) {
            (Child::Object(sh), _) => check_objects(val, path, sh)?,
            (Child::ListOf(sh), Value::Array(items)) => {
                for (i, item) in items.iter().enumerate() {
                    let l2 = path.len();
                    path.push_str(&format!("[{i}]"));
                    check_objects(item, path, sh)?;
                    path.truncate(l2);
                }
            }
            _ => {}
        }
        path.truncate(len);
    }
    Ok(())
}
