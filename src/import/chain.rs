//! The leg's chain of one side: the pelvis joint, the joints to the thigh,
//! the shank and the foot, and where each body of the model enters a
//! colloc segment (bodies welded below the foot, or below joints at rest
//! there, lumped into it).

use crate::interop::opensim::osim::{JointKind, OsimJoint, OsimModel};

use super::joint::{chain_joint, ChainJoint};
use super::planar::{planar_frame, Placement};
use super::{fail, ImportArgs, ImportError, PLANAR_TOL};

/// The segments of the chain below the pelvis, in order.
pub(super) const SEGMENTS: [&str; 3] = ["thigh", "shank", "foot"];

/// A joint lumped at its coordinates' default values must not move its
/// child there: every transform axis gives 0 (a pin at 0).
fn identity_at_defaults(j: &OsimJoint) -> Result<(), ImportError> {
    let default_of = |c: &str| {
        j.coordinates
            .iter()
            .find(|k| k.name == c)
            .map(|k| k.default_value)
    };
    match (&j.kind, &j.transform) {
        (JointKind::Custom, Some(axes)) => {
            for a in axes {
                let el = format!("{}/SpatialTransform/{}", j.element, a.name);
                let x = match a.coordinates.as_slice() {
                    [] => 0.0,
                    [c] => default_of(c).ok_or_else(|| {
                        ImportError(format!("{el}: no coordinate {c} in the joint"))
                    })?,
                    _ => return fail(format!("{el}: a function of several coordinates below the foot")),
                };
                let v = a
                    .function
                    .curve()
                    .map_err(|e| ImportError(format!("{el}: {e}")))?
                    .eval(x)[0];
                if v.abs() > PLANAR_TOL {
                    return fail(format!("{el}: at the default values of its coordinates it moves by {v} (rad or m); colloc lumps bodies below the foot only where their joint is at rest"));
                }
            }
            Ok(())
        }
        (JointKind::Pin, _) => match j.coordinates.first() {
            Some(c) if c.default_value.abs() > PLANAR_TOL => fail(format!(
                "{}: {} defaults to {} rad; colloc lumps bodies below the foot only where their joint is at rest",
                j.element, c.name, c.default_value
            )),
            _ => Ok(()),
        },
        _ => fail(format!(
            "{}: a {:?} joint below the foot; colloc lumps welded bodies, and CustomJoints or pins at rest",
            j.element, j.kind
        )),
    }
}

/// The leg as colloc reads it: the pelvis joint (to ground), the joints to
/// the thigh, the shank and the foot, every body placed in its segment, and
/// the bodies lumped into the foot.
pub(super) struct Leg<'a> {
    pub pelvis_joint: &'a OsimJoint,
    /// The pelvis body's name.
    pub pelvis: String,
    pub chain: Vec<ChainJoint<'a>>,
    pub placements: Vec<(String, Placement)>,
    /// The bodies lumped into the foot, in the order they were found.
    pub lumped: Vec<String>,
}

impl Leg<'_> {
    /// Where `body` enters a segment, if it is on the leg.
    pub fn place(&self, body: &str) -> Option<&Placement> {
        self.placements
            .iter()
            .find(|(b, _)| b == body)
            .map(|(_, p)| p)
    }

    /// The hip centre in the pelvis frame: the hip joint's parent frame.
    pub fn hip_in_pelvis(&self) -> [f64; 2] {
        let pelvis = self.place(&self.pelvis).expect("the pelvis is placed");
        let hip = &self.chain[0].joint.parent;
        [
            pelvis.offset[0] + hip.translation[0],
            pelvis.offset[1] + hip.translation[1],
        ]
    }
}

/// The chain of `side`'s leg in `model`, its joints read by `chain_joint`
/// (the notes say what they approximate).
pub(super) fn leg<'a>(
    model: &'a OsimModel,
    model_label: &str,
    side: &str,
    args: &ImportArgs,
    notes: &mut Vec<String>,
) -> Result<Leg<'a>, ImportError> {
    let roots: Vec<&OsimJoint> = model
        .joints
        .iter()
        .filter(|j| j.parent.body == "ground")
        .collect();
    let [pelvis_joint] = roots.as_slice() else {
        return fail(format!(
            "{model_label}: expected one joint to ground (the pelvis'), found {}",
            roots.len()
        ));
    };
    let pelvis = pelvis_joint.child.body.clone();
    planar_frame(pelvis_joint, &pelvis_joint.parent, "parent")?;
    planar_frame(pelvis_joint, &pelvis_joint.child, "child")?;
    let suffix = format!("_{side}");
    let mut chain: Vec<ChainJoint> = Vec::new();
    let mut parent = pelvis.clone();
    // The pelvis joint moves its child frame: the pelvis "origin" of the
    // motion is that frame's, and the pelvis body's points are placed
    // relative to it, as every other body's to its joint's child frame.
    let mut placements: Vec<(String, Placement)> = vec![(
        pelvis.clone(),
        Placement {
            segment: "pelvis".into(),
            offset: [
                -pelvis_joint.child.translation[0],
                -pelvis_joint.child.translation[1],
            ],
            lateral: -pelvis_joint.child.translation[2],
            lumped_at_default: Vec::new(),
        },
    )];
    for seg in SEGMENTS {
        let j = next_joint(model, model_label, &parent, &suffix, seg, side)?;
        let cj = chain_joint(j, notes, args)?;
        let parent_lateral = placements
            .iter()
            .find(|(b, _)| *b == parent)
            .map(|(_, p)| p.lateral)
            .unwrap_or(0.0);
        let lateral =
            parent_lateral + j.parent.translation[2] + cj.lateral_shift - j.child.translation[2];
        chain.push(cj);
        placements.push((
            j.child.body.clone(),
            Placement {
                segment: seg.into(),
                offset: [-j.child.translation[0], -j.child.translation[1]],
                lateral,
                lumped_at_default: Vec::new(),
            },
        ));
        parent = j.child.body.clone();
    }
    let lumped = lump_below_foot(model, &mut placements, notes)?;
    Ok(Leg {
        pelvis_joint,
        pelvis,
        chain,
        placements,
        lumped,
    })
}

/// The one joint from `parent` to the body of segment `seg` (its name ending
/// in `suffix`, or, in a model of one leg without suffixes, the only joint
/// that leaves `parent`).
fn next_joint<'a>(
    model: &'a OsimModel,
    model_label: &str,
    parent: &str,
    suffix: &str,
    seg: &str,
    side: &str,
) -> Result<&'a OsimJoint, ImportError> {
    let mut next: Vec<&OsimJoint> = model
        .joints
        .iter()
        .filter(|j| j.parent.body == parent && j.child.body.ends_with(suffix))
        .collect();
    if next.is_empty() {
        // A model of one leg whose bodies carry no side suffix (such as
        // colloc's own export): the one joint that leaves the parent.
        let only: Vec<&OsimJoint> = model
            .joints
            .iter()
            .filter(|j| j.parent.body == parent)
            .collect();
        if only.len() == 1 {
            next = only;
        }
    }
    match next.as_slice() {
        [j] => Ok(*j),
        [] => fail(format!(
            "{model_label}: no joint from {parent} to a body ending in {suffix} (the {seg}); --side {side}"
        )),
        many => fail(format!(
            "{model_label}: several joints from {parent} to bodies ending in {suffix}: {}",
            many.iter().map(|j| j.name.as_str()).collect::<Vec<_>>().join(", ")
        )),
    }
}

/// Bodies welded below the foot (or below any body lumped into it), and
/// those below joints at rest at their coordinates' defaults (noted), join
/// the foot; their names, in the order they were found.
fn lump_below_foot(
    model: &OsimModel,
    placements: &mut Vec<(String, Placement)>,
    notes: &mut Vec<String>,
) -> Result<Vec<String>, ImportError> {
    let mut lumped = Vec::new();
    loop {
        let mut grew = false;
        for j in &model.joints {
            if placements.iter().any(|(b, _)| *b == j.child.body) {
                continue;
            }
            let Some((_, p)) = placements.iter().find(|(b, _)| *b == j.parent.body) else {
                continue;
            };
            if p.segment != "foot" {
                continue;
            }
            let welded = j.kind == JointKind::Weld
                || (!j.coordinates.is_empty() && j.coordinates.iter().all(|c| c.locked));
            let mut below = p.lumped_at_default.clone();
            if !welded {
                below.extend(j.coordinates.iter().map(|c| c.name.clone()));
            }
            if !welded {
                notes.push(format!(
                    "{}: a {:?} joint below the foot, lumped into the foot with its coordinates at their default values",
                    j.element, j.kind
                ));
                identity_at_defaults(j)?;
            }
            planar_frame(j, &j.parent, "parent")?;
            planar_frame(j, &j.child, "child")?;
            let offset = [
                p.offset[0] + j.parent.translation[0] - j.child.translation[0],
                p.offset[1] + j.parent.translation[1] - j.child.translation[1],
            ];
            let lateral = p.lateral + j.parent.translation[2] - j.child.translation[2];
            lumped.push(j.child.body.clone());
            placements.push((
                j.child.body.clone(),
                Placement {
                    segment: "foot".into(),
                    offset,
                    lateral,
                    lumped_at_default: below,
                },
            ));
            grew = true;
        }
        if !grew {
            break;
        }
    }
    Ok(lumped)
}
