//! colloc's JSON conventions, shared by the layers that read and write it:
//! the path of a value that serde could not read, in the notation every
//! error message uses (`muscles[2].path[0].segment`), for the problem
//! file's loader and the reader of `solution.json`; and [`nullable`]
//! numbers (JSON has no NaN), for every type that goes into
//! `solution.json`, the back-ends' reports among them.

pub(crate) mod nullable;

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
