//! `colloc import`: a problem file from a user's OpenSim model and trial.
//!
//! The sagittal leg of one side is read from the model: the pelvis (its
//! motion prescribed from the trial), the thigh, the shank and the foot
//! (bodies welded below it lumped in), the joints between them (pins, or
//! CustomJoints whose translations are functions of the joint angle), and
//! the muscles whose paths lie on those bodies (or are polynomials of the
//! leg's joint angles, OpenSim's FunctionBasedPath), with their own forces and
//! lengths. What OpenSim's muscles have no counterpart for (the paper's
//! activation, Hill and heat constants, the passive joints) takes Davy &
//! Audu (1987)'s values, and every number says where it came from.
//! See docs/import.md.

mod groups;
mod paper;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;
use nalgebra::{DMatrix, DVector};

use self::groups::{lump, parse_selection};
use crate::interop::opensim::grf::swing_windows;
use crate::interop::opensim::mot::{read_storage, Storage};
use crate::interop::opensim::osim::{
    read_osim, FrameRef, JointKind, OsimFunction, OsimJoint, OsimModel, OsimPath, OsimPathPoint,
};
use crate::model::function::Curve;
use crate::problem::schema::*;

/// The flags of `colloc import`.
#[derive(Debug, Args)]
pub struct ImportArgs {
    /// The OpenSim model (.osim, format 4.0 or later).
    pub model: PathBuf,
    /// The inverse-kinematics result of the trial (.mot): the model's
    /// coordinates over time, `inDegrees` in its header.
    #[arg(long)]
    pub motion: PathBuf,
    /// Ground reaction forces (.mot): the swing window is found where the
    /// side's vertical force is below `--threshold`.
    #[arg(long, conflicts_with = "window")]
    pub grf: Option<PathBuf>,
    /// The GRF column of the side's vertical force (default
    /// `ground_force_vy` for r, `1_ground_force_vy` for l, as OpenSim's
    /// example trials name them; see the trial's ExternalLoads file).
    #[arg(long, requires = "grf")]
    pub grf_column: Option<String>,
    /// Vertical force below which the foot is in swing, N.
    #[arg(long, default_value_t = 20.0)]
    pub threshold: f64,
    /// Which complete swing of the GRF file to take, 1 for the first.
    #[arg(long, default_value_t = 1)]
    pub swing: usize,
    /// The window T0:T1 in the motion's time, s (instead of --grf).
    #[arg(long, value_parser = parse_window)]
    pub window: Option<(f64, f64)>,
    /// The leg: r or l (the suffix of the model's body names).
    #[arg(long, default_value = "r")]
    pub side: String,
    /// Muscles to import, comma-separated (default: every muscle of the
    /// side). An entry GROUP=A+B+... lumps OpenSim muscles A, B, ... into
    /// one colloc muscle GROUP (forces summed, lengths force-weighted, the
    /// path of the strongest member; docs/import.md).
    #[arg(long, value_delimiter = ',')]
    pub muscles: Option<Vec<String>>,
    /// Grid nodes of the problem.
    #[arg(long, default_value_t = 101)]
    pub nodes: usize,
    /// Planarise a 3-D model: hold the coordinates that rotate the leg out
    /// of the sagittal plane (hip adduction and rotation, pelvis list and
    /// rotation, pelvis_tz) at `zero`, or (`motion`) the hip's at their
    /// mean over the window, applied to the points of the muscles between
    /// the pelvis and the thigh (docs/import.md). Default: refuse them,
    /// naming the element.
    #[arg(long, value_enum)]
    pub hold: Option<Hold>,
    /// Take a joint's oblique rotation axis (the ankle of Delp's models,
    /// about 11.8 degrees from z) as z, the angle unchanged. The foot's
    /// points then move in the plane; the error against OpenSim is in
    /// docs/import.md. Default: refuse, naming the element.
    #[arg(long)]
    pub oblique_as_z: bool,
    /// The problem file to write.
    #[arg(long)]
    pub out: PathBuf,
}

/// What `--hold` holds the out-of-plane coordinates at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Hold {
    /// At 0: the leg stays in the plane if the held rotations come after
    /// the sagittal one (or their frames are aligned).
    Zero,
    /// The hip's at their mean over the window: the thigh turned by them
    /// after flexion, exactly for the muscles between the pelvis and the
    /// thigh (their thigh points turned); the linkage, and the muscles that
    /// reach below the knee, as with `zero`. The pelvis' at 0.
    Motion,
}

/// Largest angle between an oblique axis and z that `--oblique-as-z` takes.
const OBLIQUE_MAX_DEG: f64 = 30.0;

fn parse_window(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s
        .split_once(':')
        .ok_or_else(|| format!("expected T0:T1 in s, got `{s}`"))?;
    let t0: f64 = a
        .trim()
        .parse()
        .map_err(|_| format!("T0 `{a}` is not a number"))?;
    let t1: f64 = b
        .trim()
        .parse()
        .map_err(|_| format!("T1 `{b}` is not a number"))?;
    if !(t0.is_finite() && t1.is_finite() && t1 > t0) {
        return Err(format!("expected finite T0 < T1, got {t0}:{t1}"));
    }
    Ok((t0, t1))
}

/// An import that cannot go on: what, and where (an XML element, a column,
/// a flag).
#[derive(Debug)]
pub struct ImportError(pub String);

impl std::fmt::Display for ImportError {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

fn fail<T>(msg: impl Into<String>) -> Result<T, ImportError> {
    Err(ImportError(msg.into()))
}

/// Time margin of the reference and the pelvis fit beyond the window, s
/// (a spline through more than the window gives better end velocities).
const MARGIN_S: f64 = 0.1;
/// Degree of the least-squares polynomials of the pelvis motion.
const PELVIS_DEGREE: usize = 5;
/// Orientations and out-of-plane values below this are taken as zero.
const PLANAR_TOL: f64 = 1e-9;

/// `colloc import`: read, build, check, write. Exit 2 on bad input (nothing
/// written), 1 if the file cannot be written.
pub fn main(args: &ImportArgs) -> ExitCode {
    for input in [Some(&args.model), Some(&args.motion), args.grf.as_ref()]
        .into_iter()
        .flatten()
    {
        if crate::output::same_file(&args.out, input) {
            crate::errln!(
                "error: refusing to write {}: it is an input; choose another --out",
                args.out.display()
            );
            return ExitCode::from(2);
        }
    }
    if args.out.is_dir() {
        crate::errln!(
            "error: --out {}: expected a file name, it is a directory",
            args.out.display()
        );
        return ExitCode::from(2);
    }
    let file = match import(args) {
        Ok(f) => f,
        Err(e) => {
            crate::errln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let mut text = match serde_json::to_string_pretty(&file) {
        Ok(t) => t,
        Err(e) => {
            crate::errln!("error: cannot serialize the problem: {e}");
            return ExitCode::from(1);
        }
    };
    text.push('\n');
    // What `colloc check` would say, before anything is written.
    if let Err(e) = crate::problem::Problem::from_json(&text) {
        crate::errln!("error: the imported problem does not pass its own check: {e}");
        return ExitCode::from(2);
    }
    if let Err(e) = crate::output::write_file_atomically(&args.out, text.as_bytes()) {
        crate::errln!("error: cannot write {}: {e}", args.out.display());
        return ExitCode::from(1);
    }
    crate::outln!(
        "wrote {}: {} segments ({}), joints {}, {} muscles ({}), swing {:.4} s",
        args.out.display(),
        file.linkage.segments.len(),
        file.linkage
            .segments
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        file.joints
            .iter()
            .map(|j| j.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        file.muscles.len(),
        file.muscles
            .iter()
            .map(|m| m.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        file.grid.tf_s
    );
    for n in &file.notes {
        crate::outln!("  note: {n}");
    }
    ExitCode::SUCCESS
}

/// The problem file from the flags' files.
pub fn import(args: &ImportArgs) -> Result<ProblemFile, ImportError> {
    let model = read_osim(&args.model).map_err(|e| ImportError(e.to_string()))?;
    let motion = read_storage(&args.motion).map_err(|e| ImportError(e.to_string()))?;
    let side = match args.side.as_str() {
        "r" | "l" => args.side.as_str(),
        s => return fail(format!("--side: expected r or l, got `{s}`")),
    };
    let window = match (args.window, &args.grf) {
        (Some(w), _) => Window {
            t0: w.0,
            t1: w.1,
            source: format!("--window {}:{} s", w.0, w.1),
        },
        (None, Some(grf)) => grf_window(grf, args, side)?,
        (None, None) => return fail("give the swing window: --grf GRF.mot or --window T0:T1"),
    };
    let label = args.model.display().to_string();
    build(
        &model,
        &label,
        &motion,
        &args.motion.display().to_string(),
        side,
        &window,
        args,
    )
}

/// The swing window: from t0 to t1 of the motion's time.
pub struct Window {
    pub t0: f64,
    pub t1: f64,
    pub source: String,
}

fn grf_window(grf: &Path, args: &ImportArgs, side: &str) -> Result<Window, ImportError> {
    let table = read_storage(grf).map_err(|e| ImportError(e.to_string()))?;
    let column = args.grf_column.clone().unwrap_or_else(|| {
        if side == "r" {
            "ground_force_vy"
        } else {
            "1_ground_force_vy"
        }
        .to_string()
    });
    let swings = swing_windows(&table, &column, args.threshold)
        .map_err(|e| ImportError(format!("{}: {e}", grf.display())))?;
    if swings.is_empty() {
        return fail(format!(
            "{}: column {column}: no complete swing (the force below {} N between two stances)",
            grf.display(),
            args.threshold
        ));
    }
    if args.swing == 0 || args.swing > swings.len() {
        return fail(format!(
            "--swing {}: {} has {} complete swing(s) in column {column}: {}",
            args.swing,
            grf.display(),
            swings.len(),
            swings
                .iter()
                .map(|(a, b)| format!("{a:.4}-{b:.4} s"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    let (t0, t1) = swings[args.swing - 1];
    let name = grf
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    Ok(Window {
        t0,
        t1,
        source: format!(
            "swing {} of {name}: {column} below {} N from {t0:.4} s (toe-off) to {t1:.4} s (heel strike), crossings interpolated linearly between samples",
            args.swing, args.threshold
        ),
    })
}

/// A body of the model as it enters a colloc segment: the segment, and the
/// body's origin in the segment's frame (orientations are checked zero).
#[derive(Debug, Clone)]
struct Placement {
    segment: String,
    offset: [f64; 2],
    /// The body origin's lateral (z) coordinate, relative to the pelvis'.
    lateral: f64,
    /// The coordinates of the non-welded joints lumped above it (held at
    /// their default values).
    lumped_at_default: Vec<String>,
}

fn xy(v: &[f64; 3]) -> [f64; 2] {
    [v[0], v[1]]
}

fn planar_frame(j: &OsimJoint, f: &FrameRef, which: &str) -> Result<(), ImportError> {
    if f.orientation.iter().any(|a| a.abs() > PLANAR_TOL) {
        return fail(format!(
            "{}: the {which} frame on {} is rotated ({:?} rad); the sagittal import needs frames aligned with their bodies",
            j.element, f.body, f.orientation
        ));
    }
    Ok(())
}

fn is_z(axis: &[f64; 3]) -> bool {
    axis[0].abs() < PLANAR_TOL && axis[1].abs() < PLANAR_TOL && (axis[2] - 1.0).abs() < PLANAR_TOL
}

fn function_spec(f: &OsimFunction) -> FunctionSpec {
    match f {
        OsimFunction::Constant(v) => FunctionSpec::Constant { value: *v },
        OsimFunction::Linear { slope, intercept } => FunctionSpec::Linear {
            slope: *slope,
            intercept: *intercept,
        },
        OsimFunction::Polynomial(c) => FunctionSpec::Polynomial {
            coefficients: c.clone(),
        },
        OsimFunction::SimmSpline { x, y } => FunctionSpec::SimmSpline {
            x: x.clone(),
            y: y.clone(),
        },
        OsimFunction::NaturalCubicSpline { x, y } => FunctionSpec::NaturalCubicSpline {
            x: x.clone(),
            y: y.clone(),
        },
        OsimFunction::Multiplier { scale, inner } => FunctionSpec::Multiplier {
            scale: *scale,
            function: Box::new(function_spec(inner)),
        },
    }
}

/// The constant value of a function, if it is one.
fn constant_of(f: &OsimFunction) -> Option<f64> {
    match f {
        OsimFunction::Constant(v) => Some(*v),
        OsimFunction::Multiplier { scale, inner } => constant_of(inner).map(|v| v * scale),
        OsimFunction::Linear { slope, intercept } if *slope == 0.0 => Some(*intercept),
        _ => None,
    }
}

/// A joint of the chain: its sagittal coordinate and, for a CustomJoint,
/// the translation functions of that coordinate (x, y in the parent frame).
struct ChainJoint<'a> {
    joint: &'a OsimJoint,
    coordinate: String,
    translation: Option<(OsimFunction, OsimFunction)>,
    constant_shift: [f64; 2],
    lateral_shift: f64,
    /// What the import approximates at this joint (--hold, --oblique-as-z),
    /// for the note that names the muscles crossing it.
    approximated: Vec<String>,
    /// The rotations `--hold motion` holds at the window's mean (their index
    /// in the SpatialTransform, after the sagittal one).
    held: Vec<(usize, crate::interop::opensim::osim::TransformAxis)>,
}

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

/// The rotation by `angle` about the unit vector along `axis` (Rodrigues).
fn rotation(axis: &[f64; 3], angle: f64) -> [[f64; 3]; 3] {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let [x, y, z] = [axis[0] / n, axis[1] / n, axis[2] / n];
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    [
        [c + t * x * x, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, c + t * y * y, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, c + t * z * z],
    ]
}

fn mat_mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

fn mat_vec(a: &[[f64; 3]; 3], v: &[f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
}

/// `--hold motion`: the hip's held rotations at their coordinates' means
/// over the window's motion samples, composed in the SpatialTransform's
/// order (OpenSim turns the child by rotation1, then 2, then 3, each about
/// its axis in the frame the previous ones turned), as the one rotation of
/// the thigh after its flexion; each held value is a note. None without
/// --hold motion or held rotations; held rotations at the knee or the
/// ankle are refused (they would turn the joints' axes out of the plane).
fn held_hip_turn(
    chain: &[ChainJoint],
    motion: &Storage,
    window: &Window,
    degrees: bool,
    motion_label: &str,
    notes: &mut Vec<String>,
) -> Result<Option<[[f64; 3]; 3]>, ImportError> {
    if let Some(c) = chain[1..].iter().find(|c| !c.held.is_empty()) {
        return fail(format!(
            "{}: --hold motion holds the hip's out-of-plane rotations only; this joint's ({}) would turn the distal axes out of the plane; use --hold zero",
            c.joint.element,
            c.held.iter().map(|(_, a)| a.coordinates.join(", ")).collect::<Vec<_>>().join(", ")
        ));
    }
    let hip = &chain[0];
    if hip.held.is_empty() {
        return Ok(None);
    }
    let rows: Vec<usize> = (0..motion.time.len())
        .filter(|&r| motion.time[r] >= window.t0 && motion.time[r] <= window.t1)
        .collect();
    if rows.is_empty() {
        return fail(format!(
            "--hold motion: {motion_label} has no sample inside the window {:.4}-{:.4} s",
            window.t0, window.t1
        ));
    }
    let mut r = rotation(&[0.0, 0.0, 1.0], 0.0);
    for (_, a) in &hip.held {
        let c = &a.coordinates[0];
        let el = format!("{}/SpatialTransform/{}", hip.joint.element, a.name);
        let col = motion.column(c).ok_or_else(|| {
            ImportError(format!(
                "--hold motion: {motion_label} has no column `{c}` ({el})"
            ))
        })?;
        let mean_raw = rows.iter().map(|&k| col[k]).sum::<f64>() / rows.len() as f64;
        let mean = if degrees {
            mean_raw.to_radians()
        } else {
            mean_raw
        };
        let angle = a
            .function
            .curve()
            .map_err(|e| ImportError(format!("{el}: {e}")))?
            .eval(mean)[0];
        notes.push(format!(
            "{el}: {c} held at {mean:.6} rad ({:.3} deg; --hold motion: its mean over the window's {} samples of {motion_label}), a rotation of {angle:.6} rad about {:?} after the flexion: the points on the thigh of the muscles between the pelvis and the thigh turn with it (exact at that value); the linkage and the muscles that reach below the knee are as with --hold zero",
            mean.to_degrees(),
            rows.len(),
            a.axis
        ));
        r = mat_mul(&r, &rotation(&a.axis, angle));
    }
    Ok(Some(r))
}

/// The angle between `axis` and z, rad.
fn angle_from_z(axis: &[f64; 3]) -> f64 {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    (axis[2] / n).clamp(-1.0, 1.0).acos()
}

/// Which of a CustomJoint's rotations (0..3) is its sagittal angle: the one
/// about z driven by a coordinate or, with `--oblique-as-z`, the driven one
/// nearest z within OBLIQUE_MAX_DEG. A joint whose only candidate is oblique
/// is refused without the flag, naming the element and the angle.
fn sagittal_rotation(
    j: &OsimJoint,
    axes: &[crate::interop::opensim::osim::TransformAxis],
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
    a: &crate::interop::opensim::osim::TransformAxis,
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

fn chain_joint<'a>(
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
            let sagittal = sagittal_rotation(j, axes, args)?;
            let mut approximated = Vec::new();
            let mut coordinate = None;
            let mut tx = None;
            let mut ty = None;
            let mut shift = [0.0, 0.0];
            let mut lateral_shift = 0.0;
            let mut held = Vec::new();
            for (k, a) in axes.iter().enumerate() {
                let el = format!("{}/SpatialTransform/{}", j.element, a.name);
                let rotation = k < 3;
                if rotation {
                    if let Some(v) = constant_of(&a.function) {
                        if v.abs() > PLANAR_TOL {
                            return fail(format!("{el}: a constant rotation of {v} rad about {:?}; the sagittal import needs rotations about z only", a.axis));
                        }
                        continue;
                    }
                    if Some(k) != sagittal {
                        if is_z(&a.axis) && coordinate.is_some() {
                            return fail(format!("{el}: a second rotation about z"));
                        }
                        let c = hold_rotation(&el, a, args, notes)?;
                        if args.hold == Some(Hold::Motion) {
                            if sagittal.is_some_and(|s| s > k) {
                                return fail(format!("{el}: --hold motion: {c} turns the joint before its sagittal rotation; colloc holds rotations that come after it"));
                            }
                            held.push((k, a.clone()));
                            approximated.push(format!("{c} held at its mean over the window (--hold motion; exact for the muscles between the pelvis and the thigh at that value)"));
                        } else {
                            approximated.push(format!("{c} held at 0 (--hold zero; exact where the trial's {c} is 0)"));
                        }
                        continue;
                    }
                    match (&a.function, a.coordinates.as_slice()) {
                        (OsimFunction::Linear { slope, intercept }, [c])
                            if *slope == 1.0 && *intercept == 0.0 =>
                        {
                            if coordinate.replace(c.clone()).is_some() {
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
                        approximated.push(format!(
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
                } else {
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
                            shift[comp] += v;
                        } else {
                            lateral_shift += v;
                        }
                        continue;
                    }
                    if comp == 2 {
                        return fail(format!("{el}: a lateral translation that varies with {}: not planar", a.coordinates.join(", ")));
                    }
                    let slot = if comp == 0 { &mut tx } else { &mut ty };
                    *slot = Some((a.coordinates.clone(), a.function.clone()));
                }
            }
            let coordinate = coordinate.ok_or_else(|| {
                ImportError(format!("{}: no rotation about z driven by a coordinate", j.element))
            })?;
            for (c, _) in tx.iter().chain(ty.iter()) {
                if c.as_slice() != [coordinate.clone()] {
                    return fail(format!(
                        "{}: a translation driven by {} rather than the joint's own angle {coordinate}",
                        j.element,
                        c.join(", ")
                    ));
                }
            }
            let translation = match (tx, ty) {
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
                constant_shift: shift,
                lateral_shift,
                approximated,
                held,
            })
        }
        other => fail(format!(
            "{}: a {other:?} joint in the leg's chain; the sagittal import reads PinJoint and CustomJoint",
            j.element
        )),
    }
}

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
    // -- the pelvis and the chain --------------------------------------------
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
    const SEGMENTS: [&str; 3] = ["thigh", "shank", "foot"];
    for seg in SEGMENTS {
        let mut next: Vec<&OsimJoint> = model
            .joints
            .iter()
            .filter(|j| j.parent.body == parent && j.child.body.ends_with(&suffix))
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
        let j = match next.as_slice() {
            [j] => *j,
            [] => {
                return fail(format!(
                    "{model_label}: no joint from {parent} to a body ending in {suffix} (the {seg}); --side {side}"
                ))
            }
            many => {
                return fail(format!(
                    "{model_label}: several joints from {parent} to bodies ending in {suffix}: {}",
                    many.iter().map(|j| j.name.as_str()).collect::<Vec<_>>().join(", ")
                ))
            }
        };
        let cj = chain_joint(j, &mut notes, args)?;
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
    // Bodies welded below the foot (or below any welded body) join it.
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
    let place = |body: &str| {
        placements
            .iter()
            .find(|(b, _)| b == body)
            .map(|(_, p)| p.clone())
    };

    // -- segments -----------------------------------------------------------
    let mut segments = Vec::new();
    for (i, seg) in SEGMENTS.iter().enumerate() {
        let members: Vec<(&crate::interop::opensim::osim::OsimBody, Placement)> = placements
            .iter()
            .filter(|(_, p)| p.segment == *seg)
            .map(|(b, p)| {
                (
                    model.body(b).expect("placed bodies exist in the model"),
                    p.clone(),
                )
            })
            .collect();
        let mass: f64 = members.iter().map(|(b, _)| b.mass).sum();
        if mass <= 0.0 {
            return fail(format!("{model_label}: the {seg}'s bodies have no mass"));
        }
        let mut com = [0.0, 0.0];
        if let [(b, p)] = members.as_slice() {
            // One body: its own centre of mass, exactly.
            com = [
                b.mass_center[0] + p.offset[0],
                b.mass_center[1] + p.offset[1],
            ];
        } else {
            for (b, p) in &members {
                com[0] += b.mass * (b.mass_center[0] + p.offset[0]) / mass;
                com[1] += b.mass * (b.mass_center[1] + p.offset[1]) / mass;
            }
        }
        let mut inertia = 0.0;
        for (b, p) in &members {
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
        let names: Vec<String> = members.iter().map(|(b, _)| b.element.clone()).collect();
        let distal = (i + 1 < SEGMENTS.len()).then(|| {
            let cj = &chain[i + 1];
            let own = place(&cj.joint.parent.body).expect("chain bodies are placed");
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
            source: Some(format!(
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
            )),
        });
    }
    if !lumped.is_empty() {
        notes.push(format!(
            "bodies welded to the foot and lumped into it: {}",
            lumped.join(", ")
        ));
    }

    // -- joints: the paper's passive joints ---------------------------------
    let joint_names: Vec<String> = chain.iter().map(|c| c.joint.name.clone()).collect();
    let joints: Vec<JointSpec> = chain
        .iter()
        .enumerate()
        .map(|(i, c)| paper::passive_joint(i, &c.joint.name, &c.coordinate))
        .collect();

    // -- the window, the reference, the pelvis motion ------------------------
    let t_first = motion.time[0];
    let t_last = *motion.time.last().expect("a storage has rows");
    if window.t0 < t_first || window.t1 > t_last {
        return fail(format!(
            "the window {:.4}-{:.4} s ({}) lies outside {motion_label}, which covers {t_first}-{t_last} s",
            window.t0, window.t1, window.source
        ));
    }
    let degrees = match motion.in_degrees {
        Some(d) => d,
        None => {
            return fail(format!(
                "{motion_label}: the header has no inDegrees=yes|no; say which by adding it"
            ))
        }
    };
    let column = |name: &str| -> Result<&[f64], ImportError> {
        motion.column(name).ok_or_else(|| {
            ImportError(format!(
                "{motion_label}: no column `{name}` (a coordinate of the model's leg); its columns: {}",
                motion.columns.join(", ")
            ))
        })
    };
    let rows: Vec<usize> = (0..motion.time.len())
        .filter(|&r| {
            motion.time[r] >= window.t0 - MARGIN_S && motion.time[r] <= window.t1 + MARGIN_S
        })
        .collect();
    if rows.len() < 8 {
        return fail(format!(
            "{motion_label}: only {} samples within {MARGIN_S} s of the window; expected at least 8",
            rows.len()
        ));
    }
    let time_s: Vec<f64> = rows.iter().map(|&r| motion.time[r] - window.t0).collect();
    let to_deg = |v: f64| if degrees { v } else { v.to_degrees() };
    let mut angles_deg = std::collections::BTreeMap::new();
    for c in &chain {
        let col = column(&c.coordinate)?;
        angles_deg.insert(
            c.joint.name.clone(),
            rows.iter().map(|&r| to_deg(col[r])).collect(),
        );
    }
    // The pelvis: tilt about z, translations along x and y.
    let (tilt_c, tx_c, ty_c) = pelvis_coordinates(pelvis_joint, args, &mut notes)?;
    let fit = |name: &str, angle: bool| -> Result<(Vec<f64>, f64), ImportError> {
        let col = column(name)?;
        let y: Vec<f64> = rows
            .iter()
            .map(|&r| {
                if angle && degrees {
                    col[r].to_radians()
                } else {
                    col[r]
                }
            })
            .collect();
        polyfit(&time_s, &y, PELVIS_DEGREE).ok_or_else(|| {
            ImportError(format!(
                "{motion_label}: column {name}: the least-squares fit failed"
            ))
        })
    };
    let (tilt, tilt_rms) = fit(&tilt_c, true)?;
    let (mut ox, ox_rms) = fit(&tx_c, false)?;
    let (mut oy, oy_rms) = fit(&ty_c, false)?;
    // The joint's parent frame on ground shifts the origin (its orientation
    // is checked zero above).
    for (c, t) in [&mut ox, &mut oy]
        .into_iter()
        .zip(pelvis_joint.parent.translation)
    {
        if t != 0.0 {
            if let Some(last) = c.last_mut() {
                *last += t;
            }
        }
    }
    let hip_joint = chain[0].joint;
    let pelvis_place = place(&pelvis).expect("the pelvis is placed");
    let hip_in_pelvis = [
        pelvis_place.offset[0] + hip_joint.parent.translation[0],
        pelvis_place.offset[1] + hip_joint.parent.translation[1],
    ];
    // The tilt at t = 0: the polynomial's constant term.
    let tilt0 = *tilt.last().expect("a fitted polynomial has coefficients");
    let tf = window.t1 - window.t0;
    // --hold motion: the hip's held rotations at their window means, as one
    // constant rotation of the thigh after flexion.
    let hip_turn = held_hip_turn(&chain, motion, window, degrees, motion_label, &mut notes)?;
    let thigh_place = place(&chain[0].joint.child.body).expect("the thigh is placed");
    let hip_lateral = thigh_place.lateral + chain[0].joint.child.translation[2];

    // -- muscles ---------------------------------------------------------------
    let selection = match &args.muscles {
        Some(entries) => Some(parse_selection(entries, model, model_label)?),
        None => None,
    };
    let wanted: Option<Vec<String>> = selection
        .as_ref()
        .map(|s| s.iter().flat_map(|e| e.members.iter().cloned()).collect());
    let joint_of_coordinate = |c: &str| chain.iter().position(|j| j.coordinate == c);
    // OpenSim evaluates a MovingPathPoint at its coordinate clamped to the
    // coordinate's range: the point's range_rad.
    let coordinate_range = |c: &str| -> Result<[f64; 2], ImportError> {
        let (j, k) = model
            .coordinate(c)
            .ok_or_else(|| ImportError(format!("{model_label}: no coordinate {c} in the model")))?;
        if !(k.range[0].is_finite() && k.range[1].is_finite() && k.range[0] < k.range[1]) {
            return fail(format!(
                "{}/coordinates/{c}: range {:?}: expected finite lo < hi (a MovingPathPoint is evaluated at its coordinate clamped to it)",
                j.element, k.range
            ));
        }
        Ok(k.range)
    };
    let mut muscles = Vec::new();
    let mut skipped = Vec::new();
    let mut crossing: Vec<groups::Crossing> = Vec::new();
    for m in &model.muscles {
        if let Some(w) = &wanted {
            if !w.contains(&m.name) {
                continue;
            }
        } else if !m.name.ends_with(&suffix) {
            continue;
        }
        let (points, wrap_objects) = match &m.path {
            OsimPath::Geometry {
                points,
                wrap_objects,
            } => (points, wrap_objects),
            OsimPath::FunctionBased {
                coordinates,
                order,
                coefficients,
                unread,
            } => {
                let el = format!("{}/FunctionBasedPath", m.element);
                if !unread.is_empty() {
                    notes.push(format!(
                        "{el}: its {} not read: colloc's moment arms and lengthening speed are the length function's derivatives, where OpenSim uses those functions",
                        unread.join(" and ")
                    ));
                }
                let mut joints = Vec::new();
                let mut on_segments = Vec::new();
                for c in coordinates {
                    let Some(ji) = joint_of_coordinate(c) else {
                        return fail(format!(
                            "{el}: a function of {c}, which is not the angle of a joint of the leg ({})",
                            chain.iter().map(|j| j.coordinate.as_str()).collect::<Vec<_>>().join(", ")
                        ));
                    };
                    joints.push(chain[ji].joint.name.clone());
                    on_segments.extend([ji, ji + 1]);
                }
                let mut spec = paper::muscle(m, Vec::new(), &mut notes);
                spec.path_polynomial = Some(PathPolynomialSpec {
                    joints,
                    order: *order,
                    coefficients: coefficients.clone(),
                });
                if let Some(s) = &mut spec.source {
                    s.push_str(&format!(
                        "; length: {el}, a MultivariatePolynomialFunction of {} of order {order}",
                        coordinates.join(", ")
                    ));
                }
                muscles.push(spec);
                crossing.push((m.name.clone(), on_segments, Vec::new()));
                continue;
            }
        };
        if !wrap_objects.is_empty() {
            notes.push(format!(
                "{}: wrapping over {} is not computed by colloc: the path goes straight between its points",
                m.element,
                wrap_objects.join(", ")
            ));
        }
        // A muscle between the pelvis and the thigh only: with --hold motion
        // its thigh points turn with the held hip rotations (exact).
        let body_of = |pt: &OsimPathPoint| match pt {
            OsimPathPoint::Fixed { body, .. }
            | OsimPathPoint::Conditional { body, .. }
            | OsimPathPoint::Moving { body, .. } => body.clone(),
        };
        let turn = hip_turn.filter(|_| {
            let segs: Vec<Option<String>> = points
                .iter()
                .map(|pt| place(&body_of(pt)).map(|p| p.segment))
                .collect();
            segs.iter()
                .all(|s| matches!(s.as_deref(), Some("pelvis" | "thigh")))
                && segs.iter().any(|s| s.as_deref() == Some("thigh"))
                && !points.iter().any(|pt| {
                    matches!(pt, OsimPathPoint::Moving { .. })
                        && place(&body_of(pt)).is_some_and(|p| p.segment == "thigh")
                })
        });
        let mut path = Vec::new();
        let mut off_chain = None;
        let mut on_segments = Vec::new();
        let mut on_lumped = Vec::new();
        for (k, pt) in points.iter().enumerate() {
            let (name, body) = match pt {
                OsimPathPoint::Fixed { name, body, .. }
                | OsimPathPoint::Conditional { name, body, .. }
                | OsimPathPoint::Moving { name, body, .. } => (name, body),
            };
            let Some(p) = place(body) else {
                off_chain = Some(body.clone());
                break;
            };
            on_segments.push(
                ["pelvis", "thigh", "shank", "foot"]
                    .iter()
                    .position(|s| *s == p.segment)
                    .expect("a placed body is on a segment"),
            );
            on_lumped.extend(p.lumped_at_default.iter().cloned());
            let el = format!("{}/path point {} ({name})", m.element, k + 1);
            let mut spec = match pt {
                OsimPathPoint::Fixed { location, .. }
                | OsimPathPoint::Conditional { location, .. } => PathPointSpec {
                    segment: p.segment.clone(),
                    point_m: local_point(&p, xy(location), &hip_in_pelvis),
                    lateral_m: p.lateral + location[2],
                    moving: None,
                    active_when: None,
                    source: Some(el.clone()),
                },
                OsimPathPoint::Moving { x, y, z, .. } => {
                    let zc = z
                        .function
                        .curve()
                        .map_err(|e| ImportError(format!("{el}: z_location: {e}")))?;
                    let z0 = zc.eval(0.0)[0];
                    if z.coordinate.is_some() && !zc.is_constant() {
                        return fail(format!("{el}: z_location varies with the coordinate: the point leaves the sagittal plane, not representable"));
                    }
                    if p.offset != [0.0, 0.0] {
                        return fail(format!("{el}: a moving point on a body whose origin is not its segment's joint ({:?} m): not representable", p.offset));
                    }
                    let coord = x
                        .coordinate
                        .clone()
                        .or(y.coordinate.clone())
                        .ok_or_else(|| {
                            ImportError(format!("{el}: a MovingPathPoint without a coordinate"))
                        })?;
                    for a in [x, y] {
                        if a.coordinate.as_ref().is_some_and(|c| *c != coord) {
                            return fail(format!("{el}: x and y move with different coordinates"));
                        }
                    }
                    let Some(ji) = joint_of_coordinate(&coord) else {
                        return fail(format!(
                            "{el}: moves with {coord}, which is not a joint of the leg"
                        ));
                    };
                    let x0 = x
                        .function
                        .curve()
                        .map_err(|e| ImportError(format!("{el}: {e}")))?
                        .eval(0.0)[0];
                    let y0 = y
                        .function
                        .curve()
                        .map_err(|e| ImportError(format!("{el}: {e}")))?
                        .eval(0.0)[0];
                    PathPointSpec {
                        segment: p.segment.clone(),
                        point_m: [x0, y0],
                        lateral_m: p.lateral + z0,
                        moving: Some(MovingPointSpec {
                            joint: joint_names[ji].clone(),
                            x_m: function_spec(&x.function),
                            y_m: function_spec(&y.function),
                            range_rad: Some(coordinate_range(&coord)?),
                        }),
                        active_when: None,
                        source: Some(format!("{el}, a MovingPathPoint (z dropped)")),
                    }
                }
            };
            if let OsimPathPoint::Conditional {
                coordinate, range, ..
            } = pt
            {
                let Some(ji) = joint_of_coordinate(coordinate) else {
                    return fail(format!(
                        "{el}: conditional on {coordinate}, which is not a joint of the leg"
                    ));
                };
                spec.active_when = Some(ActiveRangeSpec {
                    joint: joint_names[ji].clone(),
                    range_rad: *range,
                });
                spec.source = Some(format!("{el}, a ConditionalPathPoint on {coordinate}"));
            }
            if let (Some(r), "thigh") = (&turn, p.segment.as_str()) {
                let v = [
                    spec.point_m[0],
                    spec.point_m[1],
                    spec.lateral_m - hip_lateral,
                ];
                let w = mat_vec(r, &v);
                spec.point_m = [w[0], w[1]];
                spec.lateral_m = hip_lateral + w[2];
                if let Some(src) = &mut spec.source {
                    src.push_str(", turned by the hip's held rotations (--hold motion)");
                }
            }
            path.push(spec);
        }
        if let Some(b) = off_chain {
            skipped.push(format!("{} (a point on {b})", m.name));
            continue;
        }
        muscles.push(paper::muscle(m, path, &mut notes));
        crossing.push((m.name.clone(), on_segments, on_lumped));
    }
    // Lumped groups (--muscles GROUP=A+B): one muscle each, in the place of
    // its first member; the notes below name the groups. The members' own
    // specs are kept to measure what the lumping costs (after the file is
    // built).
    let mut lumped_from = None;
    if let Some(sel) = selection.as_ref().filter(|s| s.iter().any(|e| e.grouped)) {
        for e in sel.iter().filter(|e| e.grouped) {
            if let Some(off) = e
                .members
                .iter()
                .find(|n| !muscles.iter().any(|m: &MuscleSpec| m.name == **n))
            {
                return fail(format!(
                    "--muscles: group `{}`: member `{off}` is not on the leg ({}), so it cannot be lumped",
                    e.name,
                    skipped
                        .iter()
                        .find(|s| s.starts_with(&format!("{off} (")))
                        .map(String::as_str)
                        .unwrap_or("not imported")
                ));
            }
        }
        let (grouped, grouped_crossing) = lump(sel, model, &muscles, &crossing)?;
        lumped_from = Some(std::mem::replace(&mut muscles, grouped));
        crossing = grouped_crossing;
    }
    // Which muscles each approximation touches (--hold, --oblique-as-z, joints
    // lumped below the foot at their defaults): named, measured in docs/import.md.
    for (k, c) in chain.iter().enumerate() {
        if c.approximated.is_empty() {
            continue;
        }
        let names: Vec<&str> = crossing
            .iter()
            .filter(|(_, segs, _)| segs.iter().any(|&s| s <= k) && segs.iter().any(|&s| s > k))
            .map(|(n, _, _)| n.as_str())
            .collect();
        notes.push(format!(
            "{}: {}: the lengths and moment arms differ from OpenSim's for the muscles crossing it ({}): {}",
            c.joint.element,
            c.approximated.join("; "),
            names.len(),
            if names.is_empty() { "none".to_string() } else { names.join(", ") }
        ));
    }
    let mut lumped_coords: Vec<&String> = crossing.iter().flat_map(|(_, _, l)| l).collect();
    lumped_coords.sort();
    lumped_coords.dedup();
    for coord in lumped_coords {
        let names: Vec<&str> = crossing
            .iter()
            .filter(|(_, _, l)| l.contains(coord))
            .map(|(n, _, _)| n.as_str())
            .collect();
        notes.push(format!(
            "{coord} held at its default value (a joint lumped into the foot): exact where the trial's {coord} equals it; the muscles with points beyond it ({}): {}",
            names.len(),
            names.join(", ")
        ));
    }
    if !skipped.is_empty() {
        notes.push(format!(
            "muscles with points off the leg, not imported: {}",
            skipped.join(", ")
        ));
    }
    if muscles.is_empty() {
        return fail(format!(
            "{model_label}: no muscle of side {side} lies on the leg's bodies"
        ));
    }

    let total_mass: f64 = model.bodies.iter().map(|b| b.mass).sum();
    let description = format!(
        "The {} leg of OpenSim model `{}` ({model_label}) in the swing of {motion_label}, imported by colloc import: {}.",
        if side == "r" { "right" } else { "left" },
        model.name,
        window.source
    );
    notes.insert(
        0,
        format!(
            "Time: t = 0 at {:.4} s of {motion_label} (the window's start); the reference extends {MARGIN_S} s beyond the window where the motion has samples",
            window.t0
        ),
    );
    let n = joints.len();
    let file = ProblemFile {
        name: format!("{}_{side}_swing", model.name),
        description,
        notes,
        gravity_m_per_s2: -model.gravity[1],
        subject: Some(SubjectSpec {
            mass_kg: total_mass,
            height_m: paper::height_from_model(model),
            source: Some(format!(
                "{model_label}: the sum of the bodies' masses; height: {}",
                paper::HEIGHT_NOTE
            )),
        }),
        linkage: LinkageSpec {
            pelvis_tilt_rad: tilt0,
            hip_path: HipPathSpec {
                forward_speed_m_per_s: 0.0,
                vertical_amplitude_m: 0.0,
                stride_frequency_hz: 0.0,
                phase_rad: 0.0,
                source: Some("not used: the pelvis motion is prescribed by pelvis_motion".into()),
            },
            pelvis_motion: Some(PelvisMotionSpec {
                tilt_rad: FunctionSpec::Polynomial { coefficients: tilt },
                origin_x_m: FunctionSpec::Polynomial { coefficients: ox },
                origin_y_m: FunctionSpec::Polynomial { coefficients: oy },
                hip_in_pelvis_m: hip_in_pelvis,
                source: Some(format!(
                    "{motion_label}: least-squares polynomials of degree {PELVIS_DEGREE} in t through {tilt_c} (rad), {tx_c} and {ty_c} (m) over the reference's samples; RMS residuals {:.3} deg, {:.2} mm, {:.2} mm. Hip centre: {}'s parent frame on {pelvis}",
                    tilt_rms.to_degrees(),
                    ox_rms * 1e3,
                    oy_rms * 1e3,
                    hip_joint.element
                )),
            }),
            segments,
            source: Some(format!("{model_label}: bodies and joints of the {} leg, planar (x-y)", side)),
        },
        joints,
        muscles,
        smoothing: SmoothingSpec::default(),
        reference: ReferenceSpec {
            time_s,
            angles_deg,
            source: Some(format!(
                "{motion_label}: {} ({}), degrees, time since the window's start",
                chain.iter().map(|c| format!("{} = {}", c.joint.name, c.coordinate)).collect::<Vec<_>>().join(", "),
                if degrees { "inDegrees=yes" } else { "inDegrees=no, converted" }
            )),
        },
        grid: GridSpec {
            t0_s: 0.0,
            tf_s: tf,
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
    let mut file = file;
    if let (Some(sel), Some(members)) = (&selection, lumped_from) {
        groups::measure(&mut file, sel, model, members)?;
    }
    Ok(file)
}

/// A point of a body placed in a segment, in that segment's frame; points
/// on the pelvis relative to the hip centre (colloc's convention).
fn local_point(p: &Placement, loc: [f64; 2], hip: &[f64; 2]) -> [f64; 2] {
    if p.segment == "pelvis" {
        // loc + (offset - hip): exact when the body's origin is the hip
        // centre (offset = hip, as colloc's export writes the pelvis), and
        // loc - hip bit for bit when offset is 0.
        [
            loc[0] + (p.offset[0] - hip[0]),
            loc[1] + (p.offset[1] - hip[1]),
        ]
    } else {
        [loc[0] + p.offset[0], loc[1] + p.offset[1]]
    }
}

fn pelvis_coordinates(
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

/// Least-squares polynomial of `degree` through (t, y), OpenSim's order
/// (highest power first), and the RMS residual.
fn polyfit(t: &[f64], y: &[f64], degree: usize) -> Option<(Vec<f64>, f64)> {
    let n = t.len();
    let a = DMatrix::from_fn(n, degree + 1, |r, c| t[r].powi((degree - c) as i32));
    let b = DVector::from_column_slice(y);
    let svd = a.svd(true, true);
    let x = svd.solve(&b, 1e-14).ok()?;
    let coef: Vec<f64> = x.iter().copied().collect();
    let fitted = Curve::polynomial(&coef).ok()?;
    let rms = (t
        .iter()
        .zip(y)
        .map(|(&ti, &yi)| (fitted.eval(ti)[0] - yi).powi(2))
        .sum::<f64>()
        / n as f64)
        .sqrt();
    Some((coef, rms))
}
