//! The problem file of one leg over one window: the chain (`chain.rs`,
//! `joint.rs`), its segments (`segments.rs`), the reference and the pelvis
//! motion (`trial.rs`), the muscles (`muscles.rs`), with the paper's
//! constants (`paper.rs`) where OpenSim has none.

use crate::interop::opensim::mot::Storage;
use crate::interop::opensim::osim::OsimModel;
use crate::problem::schema::*;

use super::chain::{leg, Leg};
use super::muscles::muscles;
use super::segments::segments;
use super::trial::{held_hip_turn, pelvis_motion, reference, Reference};
use super::{groups, paper, ImportArgs, ImportError, Window, MARGIN_S};

/// The problem file for `side`'s leg of `model` over `window` of `motion`.
pub fn build(
    model: &OsimModel,
    model_label: &str,
    motion: &Storage,
    motion_label: &str,
    side: &str,
    window: &Window,
    args: &ImportArgs,
) -> Result<ProblemFile, ImportError> {
    let mut notes = Vec::new();
    let leg = leg(model, model_label, side, args, &mut notes)?;
    let segments = segments(model, model_label, &leg, &mut notes)?;
    if !leg.lumped.is_empty() {
        notes.push(format!(
            "bodies welded to the foot and lumped into it: {}",
            leg.lumped.join(", ")
        ));
    }
    // The paper's passive joints.
    let joints: Vec<JointSpec> = leg
        .chain
        .iter()
        .enumerate()
        .map(|(i, c)| paper::passive_joint(i, &c.joint.name, &c.coordinate))
        .collect();
    let reference = reference(motion, motion_label, window, &leg.chain)?;
    let (pelvis, tilt0) = pelvis_motion(&leg, motion, motion_label, &reference, args, &mut notes)?;
    // --hold motion: the hip's held rotations at their window means, as one
    // constant rotation of the thigh after flexion.
    let hip_turn = held_hip_turn(
        &leg.chain,
        motion,
        window,
        reference.degrees,
        motion_label,
        &mut notes,
    )?;
    let imported = muscles(model, model_label, side, &leg, hip_turn, args, &mut notes)?;
    notes.insert(
        0,
        format!(
            "Time: t = 0 at {:.4} s of {motion_label} (the window's start); the reference extends {MARGIN_S} s beyond the window where the motion has samples",
            window.t0
        ),
    );
    let n = joints.len();
    let mut file = ProblemFile {
        name: format!("{}_{side}_swing", model.name),
        description: format!(
            "The {} leg of OpenSim model `{}` ({model_label}) in the swing of {motion_label}, imported by colloc import: {}.",
            if side == "r" { "right" } else { "left" },
            model.name,
            window.source
        ),
        notes,
        gravity_m_per_s2: -model.gravity[1],
        subject: Some(subject(model, model_label)),
        linkage: linkage(model_label, side, tilt0, pelvis, segments),
        joints,
        muscles: imported.muscles,
        smoothing: SmoothingSpec::default(),
        reference: reference_spec(reference, &leg, motion_label),
        grid: GridSpec {
            t0_s: 0.0,
            tf_s: window.t1 - window.t0,
            nodes: args.nodes,
        },
        initial_state: InitialStateSpec {
            from_static: true,
            ..InitialStateSpec::default()
        },
        objective: paper::objective(n),
        bounds: BoundsSpec::default(),
        solver: paper::solver(),
        simulation: crate::simulate::SimulationSettings::default(),
        joint_damping_velocity: crate::model::passive::DampingVelocity::Segment,
    };
    if let (Some(sel), Some(members)) = (&imported.selection, imported.lumped_from) {
        groups::measure(&mut file, sel, model, members)?;
    }
    Ok(file)
}

/// The problem file's reference: the chain's angles over the window.
fn reference_spec(r: Reference, leg: &Leg, motion_label: &str) -> ReferenceSpec {
    ReferenceSpec {
        time_s: r.time_s,
        angles_deg: r.angles_deg,
        source: Some(format!(
            "{motion_label}: {} ({}), degrees, time since the window's start",
            leg.chain
                .iter()
                .map(|c| format!("{} = {}", c.joint.name, c.coordinate))
                .collect::<Vec<_>>()
                .join(", "),
            if r.degrees {
                "inDegrees=yes"
            } else {
                "inDegrees=no, converted"
            }
        )),
    }
}

/// The subject: the sum of the model's bodies' masses, and the height
/// estimated from the model (paper::HEIGHT_NOTE).
fn subject(model: &OsimModel, model_label: &str) -> SubjectSpec {
    SubjectSpec {
        mass_kg: model.bodies.iter().map(|b| b.mass).sum(),
        height_m: paper::height_from_model(model),
        source: Some(format!(
            "{model_label}: the sum of the bodies' masses; height: {}",
            paper::HEIGHT_NOTE
        )),
    }
}

/// The linkage: the pelvis motion prescribed (the hip path unused), and the
/// leg's segments.
fn linkage(
    model_label: &str,
    side: &str,
    tilt0: f64,
    pelvis: PelvisMotionSpec,
    segments: Vec<SegmentSpec>,
) -> LinkageSpec {
    LinkageSpec {
        pelvis_tilt_rad: tilt0,
        hip_path: HipPathSpec {
            forward_speed_m_per_s: 0.0,
            vertical_amplitude_m: 0.0,
            stride_frequency_hz: 0.0,
            phase_rad: 0.0,
            source: Some("not used: the pelvis motion is prescribed by pelvis_motion".into()),
        },
        pelvis_motion: Some(pelvis),
        segments,
        source: Some(format!(
            "{model_label}: bodies and joints of the {} leg, planar (x-y)",
            side
        )),
    }
}
