//! OpenSim storage files (`.mot`, `.sto`): a header ended by `endheader`
//! (with `inDegrees=yes|no` and optionally `nRows`, `nColumns`, `version`
//! and free text), then a table of whitespace- or tab-separated columns whose
//! first is `time`.

use std::path::Path;

use super::{error, read_text, OsimError};

/// A table read from a `.mot`/`.sto` file.
#[derive(Debug, Clone, PartialEq)]
pub struct Storage {
    /// `inDegrees=yes` (Some(true)), `no` (Some(false)), or absent (None).
    pub in_degrees: Option<bool>,
    /// The column labels, without `time`.
    pub columns: Vec<String>,
    /// s, strictly increasing.
    pub time: Vec<f64>,
    /// `data[col][row]`.
    pub data: Vec<Vec<f64>>,
}

impl Storage {
    /// The column of that label.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns
            .iter()
            .position(|c| c == name)
            .map(|i| self.data[i].as_slice())
    }
}

/// Reads a `.mot` or `.sto` file.
pub fn read_storage(path: &Path) -> Result<Storage, OsimError> {
    let (text, label) = read_text(path)?;
    parse_storage(&text, &label)
}

/// Parses a `.mot` or `.sto` table; `label` names it in errors, which give
/// the 1-based line of the file (and the column label).
pub fn parse_storage(text: &str, label: &str) -> Result<Storage, OsimError> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let in_degrees = header(&mut lines, label)?;
    // The column labels: the first non-blank line after the header.
    let (label_line, labels) = loop {
        match lines.next() {
            Some((_, l)) if l.trim().is_empty() => continue,
            Some((n, l)) => break (n, split(l)),
            None => return Err(error(label, "(table)", "no column labels after endheader")),
        }
    };
    if !labels[0].eq_ignore_ascii_case("time") {
        return Err(error(
            label,
            &format!("line {label_line}, column 1"),
            format!("the first column is \"{}\"; expected time", labels[0]),
        ));
    }
    let columns: Vec<String> = labels[1..].iter().map(|s| s.to_string()).collect();
    for (i, c) in columns.iter().enumerate() {
        if columns[..i].contains(c) {
            return Err(error(
                label,
                &format!("line {label_line}, column {}", i + 2),
                format!("column {c} appears twice"),
            ));
        }
    }
    let (time, data) = rows(lines, label, label_line, &labels)?;
    Ok(Storage {
        in_degrees,
        columns,
        time,
        data,
    })
}

/// The header up to `endheader`: its `inDegrees` (None when absent); the
/// integers `nRows`, `nColumns` and `version` checked, free text skipped.
fn header<'t>(
    lines: &mut impl Iterator<Item = (usize, &'t str)>,
    label: &str,
) -> Result<Option<bool>, OsimError> {
    let mut in_degrees = None;
    for (n, raw) in lines {
        let l = raw.trim();
        if l.eq_ignore_ascii_case("endheader") {
            return Ok(in_degrees);
        }
        let Some((k, v)) = l.split_once('=') else {
            continue;
        };
        let (k, v) = (k.trim(), v.trim());
        match k {
            "inDegrees" => {
                in_degrees = Some(match v.to_ascii_lowercase().as_str() {
                    "yes" => true,
                    "no" => false,
                    _ => {
                        return Err(error(
                            label,
                            &format!("line {n}"),
                            format!("inDegrees={v}: expected yes or no"),
                        ))
                    }
                })
            }
            "nRows" | "nColumns" | "version" if v.parse::<u64>().is_err() => {
                return Err(error(
                    label,
                    &format!("line {n}"),
                    format!("{k}={v}: expected a non-negative integer"),
                ));
            }
            _ => {}
        }
    }
    Err(error(
        label,
        "(header)",
        "no `endheader` line: not an OpenSim .mot/.sto file",
    ))
}

/// The table's rows after the labels (line `label_line`): the times,
/// strictly increasing, and `data[col][row]`; every cell a finite number.
fn rows<'t>(
    lines: impl Iterator<Item = (usize, &'t str)>,
    label: &str,
    label_line: usize,
    labels: &[&str],
) -> Result<(Vec<f64>, Vec<Vec<f64>>), OsimError> {
    let mut time = Vec::new();
    let mut data = vec![Vec::new(); labels.len() - 1];
    for (n, l) in lines {
        if l.trim().is_empty() {
            continue;
        }
        let cells = split(l);
        if cells.len() != labels.len() {
            return Err(error(
                label,
                &format!("line {n}"),
                format!(
                    "{} values; the labels (line {label_line}) name {} columns",
                    cells.len(),
                    labels.len()
                ),
            ));
        }
        for (j, cell) in cells.iter().enumerate() {
            let col = labels[j];
            let v = match cell.parse::<f64>() {
                Ok(v) if v.is_finite() => v,
                _ => {
                    return Err(error(
                        label,
                        &format!("line {n}, column {col}"),
                        format!("\"{cell}\" is not a finite number"),
                    ))
                }
            };
            if j == 0 {
                if let Some(&last) = time.last() {
                    if v <= last {
                        return Err(error(
                            label,
                            &format!("line {n}, column {col}"),
                            format!("time {v} is not after the previous row's {last}"),
                        ));
                    }
                }
                time.push(v);
            } else {
                data[j - 1].push(v);
            }
        }
    }
    if time.is_empty() {
        return Err(error(
            label,
            &format!("line {label_line}"),
            "the table has no rows",
        ));
    }
    Ok((time, data))
}

/// Cells separated by tabs (labels may then hold spaces) or, without a tab,
/// by white space.
fn split(l: &str) -> Vec<&str> {
    if l.contains('\t') {
        l.split('\t')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .collect()
    } else {
        l.split_whitespace().collect()
    }
}
