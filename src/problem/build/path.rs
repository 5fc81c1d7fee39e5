//! A muscle's path from the problem file: its points (fixed, moving with a
//! joint's angle, or active within a range of it), or a polynomial of the
//! joint angles; errors name the JSON path.

use super::{build_curve, joint_index, segment_index};
use crate::interop::opensim::osim::monomial_exponents;
use crate::model::geometry::{
    ActiveRange, MovingLocation, MusclePath, PathPoint, PolynomialLength,
};
use crate::problem::checks::{err, finite};
use crate::problem::{ProblemError, ProblemFile};

/// A muscle's path points (origin, via points, insertion).
pub(super) fn muscle_path(
    file: &ProblemFile,
    p: &str,
    m: &crate::problem::MuscleSpec,
) -> Result<MusclePath, ProblemError> {
    if let Some(poly) = &m.path_polynomial {
        return polynomial_path(file, p, m, poly);
    }
    if m.path.len() < 2 {
        return Err(err(
            format!("{p}.path"),
            format!(
                "expected at least 2 path points (origin and insertion), got {}",
                m.path.len()
            ),
        ));
    }
    let mut points: Vec<PathPoint> = Vec::new();
    for (i, pt) in m.path.iter().enumerate() {
        let point = path_point(file, &format!("{p}.path[{i}]"), pt, points.last())?;
        points.push(point);
    }
    let path = MusclePath {
        points,
        polynomial: None,
    };
    if !(0..file.linkage.segments.len()).any(|j| path.crosses(j)) {
        return Err(err(
            format!("{p}.path"),
            "the path crosses no joint: its points all lie on one segment",
        ));
    }
    Ok(path)
}

/// Path point `pp` (`previous`: the one before it, if any): its segment,
/// its location, and whether it moves or is conditional.
fn path_point(
    file: &ProblemFile,
    pp: &str,
    pt: &crate::problem::PathPointSpec,
    previous: Option<&PathPoint>,
) -> Result<PathPoint, ProblemError> {
    let seg = segment_index(file, &pt.segment).ok_or_else(|| {
        let mut names = vec!["pelvis".to_string()];
        names.extend(file.linkage.segments.iter().map(|s| s.name.clone()));
        err(
            format!("{pp}.segment"),
            format!(
                "unknown segment `{}`; expected one of: {}",
                pt.segment,
                names.join(", ")
            ),
        )
    })?;
    for (a, v) in pt.point_m.iter().enumerate() {
        finite(&format!("{pp}.point_m[{a}]"), *v)?;
    }
    if pt.moving.is_none()
        && pt.active_when.is_none()
        && previous.is_some_and(|q: &PathPoint| {
            q.segment == seg
                && q.local == pt.point_m
                && q.lateral == pt.lateral_m
                && q.moving.is_none()
        })
    {
        return Err(err(pp, "expected a point different from the previous one on the same segment (a zero-length path piece has no direction)"));
    }
    let mut point = PathPoint::fixed(seg, pt.point_m);
    point.lateral = finite(&format!("{pp}.lateral_m"), pt.lateral_m)?;
    if let Some(mv) = &pt.moving {
        if seg == 0 {
            return Err(err(
                format!("{pp}.moving"),
                "a point on the pelvis cannot move (a moving point belongs to a moving segment)",
            ));
        }
        point.moving = Some(moving_location(file, pp, mv)?);
    }
    if let Some(a) = &pt.active_when {
        let ap = format!("{pp}.active_when");
        let joint = joint_index(file, &format!("{ap}.joint"), &a.joint)?;
        for (i, v) in a.range_rad.iter().enumerate() {
            finite(&format!("{ap}.range_rad[{i}]"), *v)?;
        }
        if a.range_rad[0] > a.range_rad[1] {
            return Err(err(
                format!("{ap}.range_rad"),
                format!("expected [lo, hi] with lo <= hi, got {:?}", a.range_rad),
            ));
        }
        point.active_when = Some(ActiveRange {
            joint,
            range: a.range_rad,
        });
    }
    Ok(point)
}

/// The `moving` of path point `pp`: its joint, its x and y functions of
/// that joint's angle, and the range the angle is clamped to.
fn moving_location(
    file: &ProblemFile,
    pp: &str,
    mv: &crate::problem::MovingPointSpec,
) -> Result<MovingLocation, ProblemError> {
    if let Some(r) = &mv.range_rad {
        for (i, v) in r.iter().enumerate() {
            finite(&format!("{pp}.moving.range_rad[{i}]"), *v)?;
        }
        if r[0] >= r[1] {
            return Err(err(
                format!("{pp}.moving.range_rad"),
                format!("expected [lo, hi] with lo < hi, got {r:?}"),
            ));
        }
    }
    Ok(MovingLocation {
        joint: joint_index(file, &format!("{pp}.moving.joint"), &mv.joint)?,
        x: build_curve(&format!("{pp}.moving.x_m"), &mv.x_m)?,
        y: build_curve(&format!("{pp}.moving.y_m"), &mv.y_m)?,
        range: mv.range_rad,
    })
}

/// A muscle whose length is a polynomial of joint angles (`path_polynomial`,
/// with `path` empty): joints known and distinct, one finite coefficient per
/// monomial of OpenSim's order.
fn polynomial_path(
    file: &ProblemFile,
    p: &str,
    m: &crate::problem::MuscleSpec,
    poly: &crate::problem::PathPolynomialSpec,
) -> Result<MusclePath, ProblemError> {
    let pp = format!("{p}.path_polynomial");
    if !m.path.is_empty() {
        return Err(err(
            format!("{p}.path"),
            "expected no path points with path_polynomial (the polynomial is the length)",
        ));
    }
    if poly.joints.is_empty() {
        return Err(err(format!("{pp}.joints"), "expected at least one joint"));
    }
    let mut joints = Vec::new();
    for (i, name) in poly.joints.iter().enumerate() {
        let jp = format!("{pp}.joints[{i}]");
        let j = joint_index(file, &jp, name)?;
        if joints.contains(&j) {
            return Err(err(jp, format!("joint `{name}` named twice")));
        }
        joints.push(j);
    }
    if poly.order > 20 {
        return Err(err(
            format!("{pp}.order"),
            format!("expected an order of at most 20, got {}", poly.order),
        ));
    }
    let exponents = monomial_exponents(joints.len(), poly.order);
    if poly.coefficients.len() != exponents.len() {
        return Err(err(
            format!("{pp}.coefficients"),
            format!(
                "expected {} coefficients (the monomials of {} joints up to order {}), got {}",
                exponents.len(),
                joints.len(),
                poly.order,
                poly.coefficients.len()
            ),
        ));
    }
    for (i, v) in poly.coefficients.iter().enumerate() {
        finite(&format!("{pp}.coefficients[{i}]"), *v)?;
    }
    let path = MusclePath {
        points: Vec::new(),
        polynomial: Some(PolynomialLength {
            joints,
            exponents,
            coefficients: poly.coefficients.clone(),
        }),
    };
    if !(0..file.linkage.segments.len()).any(|j| path.crosses(j)) {
        return Err(err(
            pp,
            "the polynomial depends on no joint angle (every non-constant coefficient is 0)",
        ));
    }
    Ok(path)
}
