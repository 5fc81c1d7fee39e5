//! The reference (measured angles) and the grid of a problem file.

use crate::model::Model;
use crate::ocp::{Grid, Reference};

use super::checks::{err, finite};
use super::{ProblemError, ProblemFile};

/// One spline per joint through the measured angles (degrees in the file).
pub(super) fn build_reference(
    file: &ProblemFile,
    model: &Model,
) -> Result<Reference, ProblemError> {
    let r = &file.reference;
    let t = &r.time_s;
    if t.len() < 4 {
        return Err(err(
            "reference.time_s",
            format!("expected at least 4 samples, got {}", t.len()),
        ));
    }
    for (i, v) in t.iter().enumerate() {
        finite(&format!("reference.time_s[{i}]"), *v)?;
        if i > 0 && *v <= t[i - 1] {
            return Err(err(
                format!("reference.time_s[{i}]"),
                format!(
                    "expected strictly increasing times, got {} after {}",
                    v,
                    t[i - 1]
                ),
            ));
        }
    }
    for name in r.angles_deg.keys() {
        if !model.joint_names.contains(name) {
            return Err(err(
                format!("reference.angles_deg.{name}"),
                format!(
                    "unknown joint `{name}`; expected one of: {}",
                    model.joint_names.join(", ")
                ),
            ));
        }
    }
    let mut out = Vec::new();
    for name in &model.joint_names {
        let p = format!("reference.angles_deg.{name}");
        let a = r.angles_deg.get(name).ok_or_else(|| {
            err(
                &p,
                format!("missing: the reference needs angles for joint `{name}`"),
            )
        })?;
        if a.len() != t.len() {
            return Err(err(
                &p,
                format!(
                    "expected {} samples (as many as reference.time_s), got {}",
                    t.len(),
                    a.len()
                ),
            ));
        }
        let mut rad = Vec::with_capacity(a.len());
        for (i, v) in a.iter().enumerate() {
            rad.push(finite(&format!("{p}[{i}]"), *v)?.to_radians());
        }
        out.push(rad);
    }
    Ok(Reference::new(t, &out))
}

/// The grid, which the reference must cover.
/// Smallest accepted time between two grid nodes, s (the flagship's
/// swing of 0.4 s on the largest grid, 100 000 nodes, has 4e-6 s).
pub const MIN_NODE_SPACING_S: f64 = 1e-6;

pub(super) fn build_grid(file: &ProblemFile) -> Result<Grid, ProblemError> {
    let t = &file.reference.time_s;
    let g = &file.grid;
    finite("grid.t0_s", g.t0_s)?;
    finite("grid.tf_s", g.tf_s)?;
    if g.tf_s <= g.t0_s {
        return Err(err(
            "grid.tf_s",
            format!(
                "expected a final time after t0_s = {}, got {}",
                g.t0_s, g.tf_s
            ),
        ));
    }
    super::check_nodes(g.nodes).map_err(|m| err("grid.nodes", m.to_string()))?;
    // A degenerate grid (tf_s = 1e-9) would pass every check of the model
    // and leave the post-processing with steps of no duration. (The
    // spacing is a number: t0 and tf are finite and tf > t0.)
    let spacing = (g.tf_s - g.t0_s) / (g.nodes - 1) as f64;
    if spacing < MIN_NODE_SPACING_S {
        return Err(err(
            "grid.tf_s",
            format!(
                "the grid [{}, {}] s with {} nodes has nodes {spacing:e} s apart; expected at least {MIN_NODE_SPACING_S:e} s (a longer horizon or fewer nodes)",
                g.t0_s, g.tf_s, g.nodes
            ),
        ));
    }
    if g.t0_s < t[0] || g.tf_s > t[t.len() - 1] {
        return Err(err(
            "reference.time_s",
            format!(
                "expected the reference to cover the grid [{}, {}] s, it covers [{}, {}] s",
                g.t0_s,
                g.tf_s,
                t[0],
                t[t.len() - 1]
            ),
        ));
    }
    Ok(Grid::new(g.t0_s, g.tf_s, g.nodes))
}
