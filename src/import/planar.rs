//! Small helpers of the sagittal plane: axes, rotations, OpenSim functions
//! as the problem file's, a body's point in its segment's frame.

use crate::interop::opensim::osim::{FrameRef, OsimFunction, OsimJoint};
use crate::problem::schema::FunctionSpec;

use super::{fail, ImportError, PLANAR_TOL};

/// Where a body of the model enters a colloc segment: the segment, and the
/// body's origin in the segment's frame (orientations are checked zero).
#[derive(Debug, Clone)]
pub(super) struct Placement {
    pub segment: String,
    pub offset: [f64; 2],
    /// The body origin's lateral (z) coordinate, relative to the pelvis'.
    pub lateral: f64,
    /// The coordinates of the non-welded joints lumped above it (held at
    /// their default values).
    pub lumped_at_default: Vec<String>,
}

/// A joint's `which` frame must be aligned with its body (no orientation).
pub(super) fn planar_frame(j: &OsimJoint, f: &FrameRef, which: &str) -> Result<(), ImportError> {
    if f.orientation.iter().any(|a| a.abs() > PLANAR_TOL) {
        return fail(format!(
            "{}: the {which} frame on {} is rotated ({:?} rad); the sagittal import needs frames aligned with their bodies",
            j.element, f.body, f.orientation
        ));
    }
    Ok(())
}

pub(super) fn xy(v: &[f64; 3]) -> [f64; 2] {
    [v[0], v[1]]
}

pub(super) fn is_z(axis: &[f64; 3]) -> bool {
    axis[0].abs() < PLANAR_TOL && axis[1].abs() < PLANAR_TOL && (axis[2] - 1.0).abs() < PLANAR_TOL
}

pub(super) fn function_spec(f: &OsimFunction) -> FunctionSpec {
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
pub(super) fn constant_of(f: &OsimFunction) -> Option<f64> {
    match f {
        OsimFunction::Constant(v) => Some(*v),
        OsimFunction::Multiplier { scale, inner } => constant_of(inner).map(|v| v * scale),
        OsimFunction::Linear { slope, intercept } if *slope == 0.0 => Some(*intercept),
        _ => None,
    }
}

/// The rotation by `angle` about the unit vector along `axis` (Rodrigues).
pub(super) fn rotation(axis: &[f64; 3], angle: f64) -> [[f64; 3]; 3] {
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

pub(super) fn mat_mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

pub(super) fn mat_vec(a: &[[f64; 3]; 3], v: &[f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
}

/// The angle between `axis` and z, rad.
pub(super) fn angle_from_z(axis: &[f64; 3]) -> f64 {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    (axis[2] / n).clamp(-1.0, 1.0).acos()
}

/// A point of a body placed in a segment, in that segment's frame; points
/// on the pelvis relative to the hip centre (colloc's convention).
pub(super) fn local_point(p: &Placement, loc: [f64; 2], hip: &[f64; 2]) -> [f64; 2] {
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
