//! The joints of the leg's chain as colloc reads them: a PinJoint, or a
//! CustomJoint whose one driven rotation about z (or, with
//! `--oblique-as-z`, nearest z) is the joint angle, its other rotations
//! held (`--hold`) and its translations functions of that angle; and the
//! pelvis joint's three planar coordinates.

use crate::interop::opensim::osim::{JointKind, OsimFunction, OsimJoint, TransformAxis};

use super::planar::{angle_from_z, constant_of, is_z, planar_frame};
use super::{fail, Hold, ImportArgs, ImportError, OBLIQUE_MAX_DEG, PLANAR_TOL};

/// A joint of the chain: its sagittal coordinate and, for a CustomJoint,
/// the translation functions of that coordinate (x, y in the parent frame).
pub(super) struct ChainJoint<'a> {
    pub joint: &'a OsimJoint,
    pub coordinate: String,
    pub translation: Option<(OsimFunction, OsimFunction)>,
    pub constant_shift: [f64; 2],
    pub lateral_shift: f64,
    /// What the import approximates at this joint (--hold, --oblique-as-z),
    /// for the note that names the muscles crossing it.
    pub approximated: Vec<String>,
    /// The rotations `--hold motion` holds at the window's mean (their index
    /// in the SpatialTransform, after the sagittal one).
    pub held: Vec<(usize, TransformAxis)>,
}

/// A joint of the leg's chain, read as colloc's: a PinJoint, or a
/// CustomJoint (`custom_joint`); its frames aligned with their bodies.
pub(super) fn chain_joint<'a>(
    j: &'a OsimJoint,
    notes: &mut Vec<String>,
    args: &ImportArgs,
) -> Result<ChainJoint<'a>, ImportError> {
    planar_frame(j, &j.parent, "parent")?;
    planar_frame(j, &j.child, "child")?;
    match &j.kind {
        JointKind::Pin => {
            let c = j.coordinates.first().ok_or_else(|| {
                ImportError(format!("{}: a PinJoint without a coordinate", j.element))
            })?;
            Ok(ChainJoint {
                joint: j,
                coordinate: c.name.clone(),
                translation: None,
                constant_shift: [0.0, 0.0],
                lateral_shift: 0.0,
                approximated: Vec::new(),
                held: Vec::new(),
            })
        }
        JointKind::Custom => {
            let axes = j.transform.as_ref().ok_or_else(|| {
                ImportError(format!("{}: a CustomJoint without a SpatialTransform", j.element))
            })?;
            custom_joint(j, axes, notes, args)
        }
        other => fail(format!(
            "{}: a {other:?} joint in the leg's chain; the sagittal import reads PinJoint and CustomJoint",
            j.element
        )),
    }
}

/// What a CustomJoint's SpatialTransform gives, axis by axis: its sagittal
/// coordinate, its varying translations along x and y (coordinates, function),
/// its constant shifts, the rotations it holds and what that approximates.
#[derive(Default)]
struct Transform {
    sagittal: Option<usize>,
    coordinate: Option<String>,
    tx: Option<(Vec<String>, OsimFunction)>,
    ty: Option<(Vec<String>, OsimFunction)>,
    shift: [f64; 2],
    lateral_shift: f64,
    held: Vec<(usize, TransformAxis)>,
    approximated: Vec<String>,
}

fn custom_joint<'a>(
    j: &'a OsimJoint,
    axes: &[TransformAxis],
    notes: &mut Vec<String>,
    args: &ImportArgs,
) -> Result<ChainJoint<'a>, ImportError> {
    let mut t = Transform {
        sagittal: sagittal_rotation(j, axes, args)?,
        ..Transform::default()
    };
    for (k, a) in axes.iter().enumerate() {
        let el = format!("{}/SpatialTransform/{}", j.element, a.name);
        if k < 3 {
            t.rotation(k, a, &el, notes, args)?;
        } else {
            t.translation(a, &el)?;
        }
    }
    let coordinate = t.coordinate.ok_or_else(|| {
        ImportError(format!(
            "{}: no rotation about z driven by a coordinate",
            j.element
        ))
    })?;
    for (c, _) in t.tx.iter().chain(t.ty.iter()) {
        if c.as_slice() != [coordinate.clone()] {
            return fail(format!(
                "{}: a translation driven by {} rather than the joint's own angle {coordinate}",
                j.element,
                c.join(", ")
            ));
        }
    }
    let translation = match (t.tx, t.ty) {
        (None, None) => None,
        (x, y) => Some((
            x.map(|v| v.1).unwrap_or(OsimFunction::Constant(0.0)),
            y.map(|v| v.1).unwrap_or(OsimFunction::Constant(0.0)),
        )),
    };
    Ok(ChainJoint {
        joint: j,
        coordinate,
        translation,
        constant_shift: t.shift,
        lateral_shift: t.lateral_shift,
        approximated: t.approximated,
        held: t.held,
    })
}

impl Transform {
    /// Rotation `k` (0..3) of the SpatialTransform: a constant 0, a held
    /// out-of-plane rotation, or the sagittal angle (LinearFunction 1 0).
    fn rotation(
        &mut self,
        k: usize,
        a: &TransformAxis,
        el: &str,
        notes: &mut Vec<String>,
        args: &ImportArgs,
    ) -> Result<(), ImportError> {
        if let Some(v) = constant_of(&a.function) {
            if v.abs() > PLANAR_TOL {
                return fail(format!("{el}: a constant rotation of {v} rad about {:?}; the sagittal import needs rotations about z only", a.axis));
            }
            return Ok(());
        }
        if Some(k) != self.sagittal {
            if is_z(&a.axis) && self.coordinate.is_some() {
                return fail(format!("{el}: a second rotation about z"));
            }
            let c = hold_rotation(el, a, args, notes)?;
            if args.hold == Some(Hold::Motion) {
                if self.sagittal.is_some_and(|s| s > k) {
                    return fail(format!("{el}: --hold motion: {c} turns the joint before its sagittal rotation; colloc holds rotations that come after it"));
                }
                self.held.push((k, a.clone()));
                self.approximated.push(format!("{c} held at its mean over the window (--hold motion; exact for the muscles between the pelvis and the thigh at that value)"));
            } else {
                self.approximated.push(format!(
                    "{c} held at 0 (--hold zero; exact where the trial's {c} is 0)"
                ));
            }
            return Ok(());
        }
        match (&a.function, a.coordinates.as_slice()) {
            (OsimFunction::Linear { slope, intercept }, [c])
                if *slope == 1.0 && *intercept == 0.0 =>
            {
                if self.coordinate.replace(c.clone()).is_some() {
                    return fail(format!("{el}: a second rotation about z"));
                }
            }
            _ => {
                return fail(format!(
                    "{el}: expected the rotation about z to be its coordinate itself (LinearFunction 1 0 of one coordinate)"
                ))
            }
        }
        if !is_z(&a.axis) {
            self.approximated.push(format!(
                "its oblique axis taken as z (--oblique-as-z: lengths equal OpenSim's only at {} = 0, moment arms are about z instead of the axis)",
                a.coordinates.join(", ")
            ));
            notes.push(format!(
                "{el}: the axis {:?} of {} is {:.2} deg from z, taken as z with the same angle (--oblique-as-z): the distal bodies turn in the sagittal plane instead of about the oblique axis; the error of the muscle lengths and moment arms against OpenSim is in docs/import.md",
                a.axis,
                a.coordinates.join(", "),
                angle_from_z(&a.axis).to_degrees()
            ));
        }
        Ok(())
    }

    /// A translation of the SpatialTransform: along x or y, constant or a
    /// function of a coordinate; along z, constant.
    fn translation(&mut self, a: &TransformAxis, el: &str) -> Result<(), ImportError> {
        let comp = if a.axis == [1.0, 0.0, 0.0] {
            0
        } else if a.axis == [0.0, 1.0, 0.0] {
            1
        } else if a.axis == [0.0, 0.0, 1.0] {
            2
        } else {
            return fail(format!("{el}: a translation along {:?}; the sagittal import reads translations along x, y (and a constant z)", a.axis));
        };
        if let Some(v) = constant_of(&a.function) {
            if comp < 2 {
                self.shift[comp] += v;
            } else {
                self.lateral_shift += v;
            }
            return Ok(());
        }
        if comp == 2 {
            return fail(format!(
                "{el}: a lateral translation that varies with {}: not planar",
                a.coordinates.join(", ")
            ));
        }
        let slot = if comp == 0 {
            &mut self.tx
        } else {
            &mut self.ty
        };
        *slot = Some((a.coordinates.clone(), a.function.clone()));
        Ok(())
    }
}

/// Which of a CustomJoint's rotations (0..3) is its sagittal angle: the one
/// about z driven by a coordinate or, with `--oblique-as-z`, the driven one
/// nearest z within OBLIQUE_MAX_DEG. A joint whose only candidate is oblique
/// is refused without the flag, naming the element and the angle.
fn sagittal_rotation(
    j: &OsimJoint,
    axes: &[TransformAxis],
    args: &ImportArgs,
) -> Result<Option<usize>, ImportError> {
    let driven = |k: &usize| constant_of(&axes[*k].function).is_none();
    let n = axes.len().min(3);
    if let Some(k) = (0..n).filter(driven).find(|&k| is_z(&axes[k].axis)) {
        return Ok(Some(k));
    }
    let nearest = (0..n)
        .filter(driven)
        .map(|k| (k, angle_from_z(&axes[k].axis)))
        .filter(|(_, a)| a.to_degrees() < OBLIQUE_MAX_DEG)
        .min_by(|a, b| a.1.total_cmp(&b.1));
    match nearest {
        None => Ok(None),
        Some((k, _)) if args.oblique_as_z => Ok(Some(k)),
        Some((k, a)) => fail(format!(
            "{}/SpatialTransform/{}: the sagittal rotation of {} is about the oblique axis {:?}, {:.2} deg from z: not planar; --oblique-as-z takes it as z (the error against OpenSim is reported in docs/import.md)",
            j.element,
            axes[k].name,
            axes[k].coordinates.join(", "),
            axes[k].axis,
            a.to_degrees()
        )),
    }
}

/// A rotation driven by a coordinate other than the joint's sagittal angle:
/// with `--hold zero` it is held at 0 (its function must give 0 there) and
/// noted; without, refused naming the element.
fn hold_rotation(
    el: &str,
    a: &TransformAxis,
    args: &ImportArgs,
    notes: &mut Vec<String>,
) -> Result<String, ImportError> {
    let Some(hold) = args.hold else {
        return fail(format!(
            "{el}: a rotation about {:?} driven by {}: 3-D joints are not planarised by default (the sagittal import reads rotations about z); --hold zero holds such coordinates at 0, --hold motion the hip's at their mean over the window",
            a.axis,
            a.coordinates.join(", ")
        ));
    };
    if a.coordinates.len() != 1 {
        return fail(format!(
            "{el}: a rotation driven by {} coordinates ({}); --hold zero holds a rotation of one coordinate",
            a.coordinates.len(),
            a.coordinates.join(", ")
        ));
    }
    let v: f64 = a
        .function
        .curve()
        .map_err(|e| ImportError(format!("{el}: {e}")))?
        .eval(0.0)[0];
    if hold == Hold::Motion {
        // Its value and the note come with the window (held_hip_rotation).
        return Ok(a.coordinates[0].clone());
    }
    if v.abs() > PLANAR_TOL {
        return fail(format!(
            "{el}: {} held at 0 still rotates by {v} rad about {:?}: not planar",
            a.coordinates[0], a.axis
        ));
    }
    notes.push(format!(
        "{el}: {} held at 0 (--hold zero): its rotation about {:?} is left out",
        a.coordinates[0], a.axis
    ));
    Ok(a.coordinates[0].clone())
}

/// The pelvis joint's three planar coordinates (tilt about z, translations
/// along x and y) of a PlanarJoint or a CustomJoint; its out-of-plane
/// coordinates held with `--hold` (noted) or refused.
pub(super) fn pelvis_coordinates(
    j: &OsimJoint,
    args: &ImportArgs,
    notes: &mut Vec<String>,
) -> Result<(String, String, String), ImportError> {
    if j.kind == JointKind::Other("PlanarJoint".into()) {
        // A PlanarJoint's coordinates are, in order, the rotation about z
        // and the translations along the parent frame's x and y.
        return match j.coordinates.as_slice() {
            [a, b, c] => Ok((a.name.clone(), b.name.clone(), c.name.clone())),
            _ => fail(format!(
                "{}: a PlanarJoint with {} coordinates; expected 3 (tilt, tx, ty)",
                j.element,
                j.coordinates.len()
            )),
        };
    }
    let axes = j.transform.as_ref().ok_or_else(|| {
        ImportError(format!(
            "{}: the pelvis joint must be a CustomJoint or a PlanarJoint (tilt, tx, ty)",
            j.element
        ))
    })?;
    let mut found = [None, None, None];
    for (k, a) in axes.iter().enumerate() {
        let [c] = a.coordinates.as_slice() else {
            continue;
        };
        let slot = if k < 3 && is_z(&a.axis) {
            0
        } else if k >= 3 && a.axis == [1.0, 0.0, 0.0] {
            1
        } else if k >= 3 && a.axis == [0.0, 1.0, 0.0] {
            2
        } else {
            // Pelvis list, rotation, tz: out of the plane.
            let el = format!("{}/SpatialTransform/{}", j.element, a.name);
            let Some(hold) = args.hold else {
                return fail(format!(
                    "{el}: {c} moves the pelvis out of the sagittal plane (along or about {:?}); --hold zero holds it at 0",
                    a.axis
                ));
            };
            notes.push(format!(
                "{el}: {c} held at 0 (--hold {}): the pelvis' {} {:?} is left out",
                if hold == Hold::Zero {
                    "zero"
                } else {
                    "motion: it moves the leg with the pelvis, no muscle length"
                },
                if k < 3 {
                    "rotation about"
                } else {
                    "translation along"
                },
                a.axis
            ));
            continue;
        };
        if !matches!(a.function, OsimFunction::Linear { slope, intercept } if slope == 1.0 && intercept == 0.0)
        {
            return fail(format!(
                "{}/SpatialTransform/{}: expected the coordinate itself (LinearFunction 1 0)",
                j.element, a.name
            ));
        }
        found[slot] = Some(c.clone());
    }
    match found {
        [Some(a), Some(b), Some(c)] => Ok((a, b, c)),
        _ => fail(format!(
            "{}: expected a rotation about z and translations along x and y, each a coordinate (pelvis_tilt, pelvis_tx, pelvis_ty)",
            j.element
        )),
    }
}
