//! The JSON path of a value that serde could not read, in the notation every
//! error message of colloc uses (`muscles[2].path[0].segment`): the
//! problem file's loader and the reader of `solution.json` both name keys
//! this way.

/// The JSON path of a serde_path_to_error path, in the loader's notation
/// (`muscles[2].path[0].segment`); segments serde could not name are dropped.
pub fn json_path(p: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut out = String::new();
    for seg in p.iter() {
        match seg {
            Segment::Seq { index } => out.push_str(&format!("[{index}]")),
            Segment::Map { key } | Segment::Enum { variant: key } => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(key);
            }
            Segment::Unknown => break,
        }
    }
    out
}
