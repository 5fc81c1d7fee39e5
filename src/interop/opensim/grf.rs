//! Force-plate data: swing windows from a vertical ground reaction force,
//! and OpenSim's ExternalLoads description (`.xml`) of which columns are
//! which foot's force.

use std::path::Path;

use super::mot::Storage;
use super::{error, opensim_tag_names, parse_xml, read_text, OsimError};

/// Why the swing windows of a force table cannot be found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SwingError {
    #[error("threshold {0} N is not a finite number")]
    Threshold(f64),
    /// `columns`: the table's columns, comma-separated.
    #[error("no column {column} in the force table (its columns: {columns})")]
    NoColumn { column: String, columns: String },
}

/// The intervals (start, end), s, where `vertical_column` of `grf` is below
/// `threshold_n`: from the downward crossing (toe-off) to the next upward
/// crossing (heel strike), each crossing time by linear interpolation
/// between the two samples around it. Only complete intervals, with the
/// force at or above the threshold before and after, are returned.
pub fn swing_windows(
    grf: &Storage,
    vertical_column: &str,
    threshold_n: f64,
) -> Result<Vec<(f64, f64)>, SwingError> {
    if !threshold_n.is_finite() {
        return Err(SwingError::Threshold(threshold_n));
    }
    let f = grf
        .column(vertical_column)
        .ok_or_else(|| SwingError::NoColumn {
            column: vertical_column.to_string(),
            columns: grf.columns.join(", "),
        })?;
    let t = &grf.time;
    let crossing = |i: usize| {
        // Between samples i-1 and i, where the force passes the threshold.
        let (f0, f1) = (f[i - 1], f[i]);
        t[i - 1] + (threshold_n - f0) * (t[i] - t[i - 1]) / (f1 - f0)
    };
    let mut out = Vec::new();
    let mut start = None;
    for i in 1..f.len() {
        let (above0, above1) = (f[i - 1] >= threshold_n, f[i] >= threshold_n);
        if above0 && !above1 {
            start = Some(crossing(i));
        } else if !above0 && above1 {
            if let Some(s) = start.take() {
                out.push((s, crossing(i)));
            }
        }
    }
    Ok(out)
}

/// One ExternalForce of an ExternalLoads file.
#[derive(Debug, Clone, PartialEq)]
pub struct ExternalForce {
    pub name: String,
    /// The body the force acts on ("calcn_r").
    pub applied_to_body: String,
    /// The prefix of the force columns: `<force_identifier>x`, `y`, `z`.
    pub force_identifier: String,
    /// The prefix of the point columns.
    pub point_identifier: String,
    /// The prefix of the torque columns ("" if absent).
    pub torque_identifier: String,
    /// The frame the force is expressed in ("ground" if absent).
    pub force_expressed_in_body: String,
    /// The frame the point is expressed in ("ground" if absent).
    pub point_expressed_in_body: String,
}

fn el<'a, 'i>(n: roxmltree::Node<'a, 'i>) -> impl Iterator<Item = roxmltree::Node<'a, 'i>> {
    n.children().filter(|c| c.is_element())
}

/// Reads an ExternalLoads `.xml` file (any OpenSimDocument version: the
/// ExternalForce properties read are the same in 3.x and 4.x). Defaults as
/// `Simulation/Model/ExternalForce.cpp`: both frames "ground". OpenSim lets
/// a force have no point (then it acts at the body origin); here
/// `point_identifier` is required, since a ground reaction always has one.
pub fn read_external_loads(path: &Path) -> Result<Vec<ExternalForce>, OsimError> {
    let (text, label) = read_text(path)?;
    parse_external_loads(&text, &label)
}

/// Parses an ExternalLoads document; `label` names it in errors.
pub fn parse_external_loads(text: &str, label: &str) -> Result<Vec<ExternalForce>, OsimError> {
    let text = opensim_tag_names(text);
    let doc = parse_xml(&text, label)?;
    let root = doc.root_element();
    let line = |n: roxmltree::Node| doc.text_pos_at(n.range().start).row;
    let loads = if root.tag_name().name() == "ExternalLoads" {
        Some(root)
    } else {
        el(root).find(|c| c.tag_name().name() == "ExternalLoads")
    };
    let Some(loads) = loads else {
        return Err(error(
            label,
            &format!("/{}", root.tag_name().name()),
            "no <ExternalLoads> element: not an ExternalLoads file",
        ));
    };
    let Some(objects) = el(loads).find(|c| c.tag_name().name() == "objects") else {
        return Err(error(
            label,
            "/ExternalLoads",
            format!("missing required element <objects> (line {})", line(loads)),
        ));
    };
    let mut out = Vec::new();
    for f in el(objects) {
        let name = f.attribute("name").unwrap_or("").to_string();
        let path = format!("/ExternalLoads/objects/{}[{name}]", f.tag_name().name());
        if f.tag_name().name() != "ExternalForce" {
            return Err(error(
                label,
                &path,
                format!(
                    "<{}>: only ExternalForce is read (line {})",
                    f.tag_name().name(),
                    line(f)
                ),
            ));
        }
        let get = |t: &str| {
            el(f)
                .find(|c| c.tag_name().name() == t)
                .map(|c| c.text().unwrap_or("").trim().to_string())
        };
        let required = |t: &str| {
            get(t).filter(|s| !s.is_empty()).ok_or_else(|| {
                error(
                    label,
                    &format!("{path}/{t}"),
                    format!("missing or empty required element <{t}> (line {})", line(f)),
                )
            })
        };
        out.push(ExternalForce {
            applied_to_body: required("applied_to_body")?,
            force_identifier: required("force_identifier")?,
            point_identifier: required("point_identifier")?,
            torque_identifier: get("torque_identifier").unwrap_or_default(),
            force_expressed_in_body: get("force_expressed_in_body")
                .filter(|s| !s.is_empty())
                .unwrap_or_else(|| "ground".into()),
            point_expressed_in_body: get("point_expressed_in_body")
                .filter(|s| !s.is_empty())
                .unwrap_or_else(|| "ground".into()),
            name,
        });
    }
    Ok(out)
}
