//! The trial over the window: the reference angles of the chain's joints,
//! the pelvis motion as least-squares polynomials in t, and (`--hold
//! motion`) the hip's held rotations at their means.

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector};

use crate::interop::opensim::mot::Storage;
use crate::model::function::Curve;
use crate::problem::schema::{FunctionSpec, PelvisMotionSpec};

use super::chain::Leg;
use super::joint::{pelvis_coordinates, ChainJoint};
use super::planar::{mat_mul, rotation};
use super::{fail, ImportArgs, ImportError, Window, MARGIN_S, PELVIS_DEGREE};

/// The motion's samples within MARGIN_S of the window, as the reference.
pub(super) struct Reference {
    /// The motion's rows taken.
    pub rows: Vec<usize>,
    /// Their time since the window's start, s.
    pub time_s: Vec<f64>,
    /// Each chain joint's angle, degrees.
    pub angles_deg: BTreeMap<String, Vec<f64>>,
    /// The motion's `inDegrees`.
    pub degrees: bool,
}

/// The reference of the chain's joints over `window` of `motion`.
pub(super) fn reference(
    motion: &Storage,
    motion_label: &str,
    window: &Window,
    chain: &[ChainJoint],
) -> Result<Reference, ImportError> {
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
    let mut angles_deg = BTreeMap::new();
    for c in chain {
        let col = column(motion, motion_label, &c.coordinate)?;
        angles_deg.insert(
            c.joint.name.clone(),
            rows.iter().map(|&r| to_deg(col[r])).collect(),
        );
    }
    Ok(Reference {
        rows,
        time_s,
        angles_deg,
        degrees,
    })
}

/// A coordinate's column of the motion.
fn column<'m>(
    motion: &'m Storage,
    motion_label: &str,
    name: &str,
) -> Result<&'m [f64], ImportError> {
    motion.column(name).ok_or_else(|| {
        ImportError(format!(
            "{motion_label}: no column `{name}` (a coordinate of the model's leg); its columns: {}",
            motion.columns.join(", ")
        ))
    })
}

/// The pelvis motion: tilt about z and the origin's x and y, each a
/// least-squares polynomial of degree PELVIS_DEGREE in t through the
/// reference's samples, the origin shifted by the joint's parent frame on
/// ground; and the tilt at t = 0.
pub(super) fn pelvis_motion(
    leg: &Leg,
    motion: &Storage,
    motion_label: &str,
    reference: &Reference,
    args: &ImportArgs,
    notes: &mut Vec<String>,
) -> Result<(PelvisMotionSpec, f64), ImportError> {
    let pelvis_joint = leg.pelvis_joint;
    // The pelvis: tilt about z, translations along x and y.
    let (tilt_c, tx_c, ty_c) = pelvis_coordinates(pelvis_joint, args, notes)?;
    let fit = |name: &str, angle: bool| -> Result<(Vec<f64>, f64), ImportError> {
        let col = column(motion, motion_label, name)?;
        let y: Vec<f64> = reference
            .rows
            .iter()
            .map(|&r| {
                if angle && reference.degrees {
                    col[r].to_radians()
                } else {
                    col[r]
                }
            })
            .collect();
        polyfit(&reference.time_s, &y, PELVIS_DEGREE).ok_or_else(|| {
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
    // The tilt at t = 0: the polynomial's constant term.
    let tilt0 = *tilt.last().expect("a fitted polynomial has coefficients");
    let spec = PelvisMotionSpec {
        tilt_rad: FunctionSpec::Polynomial { coefficients: tilt },
        origin_x_m: FunctionSpec::Polynomial { coefficients: ox },
        origin_y_m: FunctionSpec::Polynomial { coefficients: oy },
        hip_in_pelvis_m: leg.hip_in_pelvis(),
        source: Some(format!(
            "{motion_label}: least-squares polynomials of degree {PELVIS_DEGREE} in t through {tilt_c} (rad), {tx_c} and {ty_c} (m) over the reference's samples; RMS residuals {:.3} deg, {:.2} mm, {:.2} mm. Hip centre: {}'s parent frame on {}",
            tilt_rms.to_degrees(),
            ox_rms * 1e3,
            oy_rms * 1e3,
            leg.chain[0].joint.element,
            leg.pelvis
        )),
    };
    Ok((spec, tilt0))
}

/// `--hold motion`: the hip's held rotations at their coordinates' means
/// over the window's motion samples, composed in the SpatialTransform's
/// order (OpenSim turns the child by rotation1, then 2, then 3, each about
/// its axis in the frame the previous ones turned), as the one rotation of
/// the thigh after its flexion; each held value is a note. None without
/// --hold motion or held rotations; held rotations at the knee or the
/// ankle are refused (they would turn the joints' axes out of the plane).
pub(super) fn held_hip_turn(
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
