//! The references between a model's elements: every body and coordinate a
//! joint, path point or constraint names must exist.

use super::xml::R;
use super::{OsimModel, OsimMuscle, OsimPath, OsimPathPoint};
use crate::interop::opensim::error;

/// Every body and coordinate a joint, path point or constraint names must
/// exist.
pub(super) fn check_references(m: &OsimModel, file: &str) -> R<()> {
    let body_ok = |b: &str| b == "ground" || m.body(b).is_some();
    let coord_ok = |c: &str| m.coordinate(c).is_some();
    for j in &m.joints {
        for (side, f) in [
            ("socket_parent_frame", &j.parent),
            ("socket_child_frame", &j.child),
        ] {
            if !body_ok(&f.body) {
                return Err(error(
                    file,
                    &format!("{}/{side}", j.element),
                    format!("body {} is not in the BodySet", f.body),
                ));
            }
        }
    }
    for mu in &m.muscles {
        check_muscle(mu, file, &body_ok, &coord_ok)?;
    }
    for c in &m.coupler_constraints {
        for n in c.independent.iter().chain(std::iter::once(&c.dependent)) {
            if !coord_ok(n) {
                return Err(error(
                    file,
                    &format!("/constraintset/{}", c.name),
                    format!("coordinate {n} is not a coordinate of any joint"),
                ));
            }
        }
    }
    Ok(())
}

/// The class, name, body and coordinates a path point names.
fn point_references(p: &OsimPathPoint) -> (&str, &str, &str, Vec<&str>) {
    match p {
        OsimPathPoint::Fixed { name, body, .. } => ("PathPoint", name, body, vec![]),
        OsimPathPoint::Conditional {
            name,
            body,
            coordinate,
            ..
        } => ("ConditionalPathPoint", name, body, vec![coordinate]),
        OsimPathPoint::Moving {
            name,
            body,
            x,
            y,
            z,
        } => (
            "MovingPathPoint",
            name,
            body,
            [x, y, z]
                .iter()
                .filter_map(|a| a.coordinate.as_deref())
                .collect(),
        ),
    }
}

/// The bodies and coordinates a muscle's path names.
fn check_muscle(
    mu: &OsimMuscle,
    file: &str,
    body_ok: &dyn Fn(&str) -> bool,
    coord_ok: &dyn Fn(&str) -> bool,
) -> R<()> {
    match &mu.path {
        OsimPath::Geometry { points, .. } => {
            for p in points {
                let (class, name, body, coords) = point_references(p);
                let el = format!("{}/GeometryPath/PathPointSet/{class}[{name}]", mu.element);
                if !body_ok(body) {
                    return Err(error(
                        file,
                        &el,
                        format!("body {body} is not in the BodySet"),
                    ));
                }
                for c in coords {
                    if !coord_ok(c) {
                        return Err(error(
                            file,
                            &el,
                            format!("coordinate {c} is not a coordinate of any joint"),
                        ));
                    }
                }
            }
        }
        OsimPath::FunctionBased { coordinates, .. } => {
            for c in coordinates {
                if !coord_ok(c) {
                    return Err(error(
                        file,
                        &format!("{}/FunctionBasedPath/coordinate_paths", mu.element),
                        format!("coordinate {c} is not a coordinate of any joint"),
                    ));
                }
            }
        }
    }
    Ok(())
}
