//! The thigh, the shank and the foot as colloc segments: the mass, centre
//! of mass and inertia of the bodies placed in each (lumped by the
//! parallel-axis theorem in the x-y plane), the distal joint and the
//! joint's translation functions.

use crate::interop::opensim::osim::{OsimBody, OsimModel};
use crate::problem::schema::{SegmentSpec, TranslationSpec};

use super::chain::{Leg, SEGMENTS};
use super::planar::function_spec;
use super::planar::Placement;
use super::{fail, ImportError, PLANAR_TOL};

/// The segments of `leg`, in the order of SEGMENTS (dropped products of
/// inertia are noted).
pub(super) fn segments(
    model: &OsimModel,
    model_label: &str,
    leg: &Leg,
    notes: &mut Vec<String>,
) -> Result<Vec<SegmentSpec>, ImportError> {
    let mut segments = Vec::new();
    for (i, seg) in SEGMENTS.iter().enumerate() {
        let members: Vec<(&OsimBody, &Placement)> = leg
            .placements
            .iter()
            .filter(|(_, p)| p.segment == *seg)
            .map(|(b, p)| (model.body(b).expect("placed bodies exist in the model"), p))
            .collect();
        let (mass, com, inertia) = lumped_body(&members, notes);
        if mass <= 0.0 {
            return fail(format!("{model_label}: the {seg}'s bodies have no mass"));
        }
        let chain = &leg.chain;
        let distal = (i + 1 < SEGMENTS.len()).then(|| {
            let cj = &chain[i + 1];
            let own = leg
                .place(&cj.joint.parent.body)
                .expect("chain bodies are placed");
            [
                own.offset[0] + cj.joint.parent.translation[0] + cj.constant_shift[0],
                own.offset[1] + cj.joint.parent.translation[1] + cj.constant_shift[1],
            ]
        });
        segments.push(SegmentSpec {
            name: seg.to_string(),
            mass_kg: mass,
            com_m: com,
            inertia_kg_m2: inertia,
            distal_joint_m: distal,
            joint_translation_m: chain[i].translation.as_ref().map(|(x, y)| TranslationSpec {
                x: function_spec(x),
                y: function_spec(y),
            }),
            source: Some(source(model_label, leg, i, &members)),
        });
    }
    Ok(segments)
}

/// The mass, the centre of mass in the segment's frame and the inertia
/// about it (z) of the bodies of one segment; a body's own centre of mass
/// exactly when it is alone. Products of inertia out of the plane are
/// dropped, noted.
fn lumped_body(
    members: &[(&OsimBody, &Placement)],
    notes: &mut Vec<String>,
) -> (f64, [f64; 2], f64) {
    let mass: f64 = members.iter().map(|(b, _)| b.mass).sum();
    let mut com = [0.0, 0.0];
    if let [(b, p)] = members {
        // One body: its own centre of mass, exactly.
        com = [
            b.mass_center[0] + p.offset[0],
            b.mass_center[1] + p.offset[1],
        ];
    } else {
        for (b, p) in members {
            com[0] += b.mass * (b.mass_center[0] + p.offset[0]) / mass;
            com[1] += b.mass * (b.mass_center[1] + p.offset[1]) / mass;
        }
    }
    let mut inertia = 0.0;
    for (b, p) in members {
        let d = [
            b.mass_center[0] + p.offset[0] - com[0],
            b.mass_center[1] + p.offset[1] - com[1],
        ];
        inertia += b.inertia[2] + b.mass * (d[0] * d[0] + d[1] * d[1]);
        if b.inertia[4].abs() > PLANAR_TOL || b.inertia[5].abs() > PLANAR_TOL {
            notes.push(format!(
                "{}: products of inertia Ixz {} and Iyz {} couple out of the plane and are dropped",
                b.element, b.inertia[4], b.inertia[5]
            ));
        }
    }
    (mass, com, inertia)
}

/// The `source` of segment `i`: its bodies, its frame and its distal joint.
fn source(model_label: &str, leg: &Leg, i: usize, members: &[(&OsimBody, &Placement)]) -> String {
    let chain = &leg.chain;
    let names: Vec<String> = members.iter().map(|(b, _)| b.element.clone()).collect();
    format!(
        "{model_label}: {} (mass, mass_center, inertia Izz about the COM{}); frame at {}'s child frame{}",
        names.join(" + "),
        if members.len() > 1 { ", lumped by the parallel-axis theorem in the x-y plane" } else { "" },
        chain[i].joint.element,
        match (i + 1 < SEGMENTS.len(), chain.get(i + 1)) {
            (true, Some(n)) => format!(
                "; distal joint: {}'s parent frame{}",
                n.joint.element,
                if n.translation.is_some() {
                    format!(", which the next segment's joint_translation_m moves with {}", n.coordinate)
                } else {
                    String::new()
                }
            ),
            _ => String::new(),
        }
    )
}
