//! The model from a problem file: linkage, passive joints, muscles, with
//! every value checked where it is read (errors name its JSON path).

use crate::model::energy::{Lengthening, LengtheningEnergy, MassLength};
use crate::model::frames::MAX_JOINTS;
use crate::model::function::Curve;
use crate::model::linkage::{HipPath, Linkage, PelvisMotion, Segment};
use crate::model::muscle::{MuscleParams, Smoothing};
use crate::model::passive::PassiveJoint;
use crate::model::system::CeDynamics;
use crate::model::{Model, Muscle};

mod path;

use self::path::muscle_path;
use super::checks::{check_name, err, finite, nonnegative, positive};
use super::{FunctionSpec, HipPathSpec, ProblemError, ProblemFile, SegmentSpec};

/// A function of the problem file as the model's curve; errors name `path`.
pub(super) fn build_curve(path: &str, f: &FunctionSpec) -> Result<Curve, ProblemError> {
    let finite_all = |field: &str, v: &[f64]| -> Result<(), ProblemError> {
        for (i, x) in v.iter().enumerate() {
            finite(&format!("{path}.{field}[{i}]"), *x)?;
        }
        Ok(())
    };
    match f {
        FunctionSpec::Constant { value } => {
            Ok(Curve::constant(finite(&format!("{path}.value"), *value)?))
        }
        FunctionSpec::Linear { slope, intercept } => Ok(Curve::linear(
            finite(&format!("{path}.slope"), *slope)?,
            finite(&format!("{path}.intercept"), *intercept)?,
        )),
        FunctionSpec::Polynomial { coefficients } => {
            finite_all("coefficients", coefficients)?;
            Curve::polynomial(coefficients).map_err(|e| err(path, e.to_string()))
        }
        FunctionSpec::SimmSpline { x, y } => {
            finite_all("x", x)?;
            finite_all("y", y)?;
            Curve::simm_spline(x, y).map_err(|e| err(path, e.to_string()))
        }
        FunctionSpec::NaturalCubicSpline { x, y } => {
            finite_all("x", x)?;
            finite_all("y", y)?;
            Curve::natural_cubic_spline(x, y).map_err(|e| err(path, e.to_string()))
        }
        FunctionSpec::Multiplier { scale, function } => Ok(Curve::multiplier(
            finite(&format!("{path}.scale"), *scale)?,
            build_curve(&format!("{path}.function"), function)?,
        )),
    }
}

/// The index of the joint named `name` (in `joints`), or an error naming `path`.
fn joint_index(file: &ProblemFile, path: &str, name: &str) -> Result<usize, ProblemError> {
    file.joints
        .iter()
        .position(|j| j.name == name)
        .ok_or_else(|| {
            let names: Vec<&str> = file.joints.iter().map(|j| j.name.as_str()).collect();
            err(
                path,
                format!(
                    "unknown joint `{name}`; expected one of: {}",
                    names.join(", ")
                ),
            )
        })
}

/// Names of the segments a path point may name: `pelvis`, then the linkage's.
fn segment_index(file: &ProblemFile, name: &str) -> Option<usize> {
    if name == "pelvis" {
        return Some(0);
    }
    file.linkage
        .segments
        .iter()
        .position(|s| s.name == name)
        .map(|i| i + 1)
}

/// The whole model (explicit CE dynamics; a transcription picks its own form).
pub(super) fn build_model(file: &ProblemFile) -> Result<Model, ProblemError> {
    let linkage = build_linkage(file)?;
    let joints = build_joints(file)?;
    if file.muscles.is_empty() {
        return Err(err("muscles", "expected at least one muscle"));
    }
    let smoothing = build_smoothing(file)?;
    let muscles = file
        .muscles
        .iter()
        .enumerate()
        .map(|(k, m)| build_muscle(file, k, m, &smoothing))
        .collect::<Result<Vec<_>, _>>()?;
    let o = &file.objective;
    let lengthening = match o.lengthening_energy {
        LengtheningEnergy::Signed => Lengthening::Signed,
        LengtheningEnergy::PositivePart => Lengthening::PositivePart(positive(
            "objective.positive_part_width_W",
            o.positive_part_width_W,
            "width in W",
        )?),
    };
    Ok(Model {
        linkage,
        joints,
        joint_names: file.joints.iter().map(|j| j.name.clone()).collect(),
        muscles,
        smoothing,
        ce_dynamics: CeDynamics::Explicit,
        damping_velocity: file.joint_damping_velocity,
        lengthening,
    })
}

/// Segments (masses, centres of mass, inertias, joints) and the hip path (18).
fn build_linkage(file: &ProblemFile) -> Result<Linkage, ProblemError> {
    positive(
        "gravity_m_per_s2",
        file.gravity_m_per_s2,
        "gravitational acceleration in m/s^2",
    )?;
    let segs = &file.linkage.segments;
    if segs.is_empty() || segs.len() > MAX_JOINTS {
        return Err(err(
            "linkage.segments",
            format!(
                "expected 1 to {MAX_JOINTS} moving segments, got {}",
                segs.len()
            ),
        ));
    }
    finite("linkage.pelvis_tilt_rad", file.linkage.pelvis_tilt_rad)?;
    let segments = (0..segs.len())
        .map(|i| build_segment(segs, i))
        .collect::<Result<Vec<_>, _>>()?;
    let hip = build_hip_path(&file.linkage.hip_path)?;
    let pelvis_motion = match &file.linkage.pelvis_motion {
        None => None,
        Some(pm) => {
            let p = "linkage.pelvis_motion";
            for (a, v) in pm.hip_in_pelvis_m.iter().enumerate() {
                finite(&format!("{p}.hip_in_pelvis_m[{a}]"), *v)?;
            }
            Some(PelvisMotion {
                tilt: build_curve(&format!("{p}.tilt_rad"), &pm.tilt_rad)?,
                origin_x: build_curve(&format!("{p}.origin_x_m"), &pm.origin_x_m)?,
                origin_y: build_curve(&format!("{p}.origin_y_m"), &pm.origin_y_m)?,
                hip_in_pelvis: pm.hip_in_pelvis_m,
            })
        }
    };
    let mut joint_translation = Vec::new();
    for (i, s) in segs.iter().enumerate() {
        let Some(t) = &s.joint_translation_m else {
            joint_translation.push(None);
            continue;
        };
        let p = format!("linkage.segments[{i}].joint_translation_m");
        if i == 0 {
            return Err(err(
                p,
                "the first segment's joint (the hip) is a pin: a translation is read for the later joints only",
            ));
        }
        joint_translation.push(Some([
            build_curve(&format!("{p}.x"), &t.x)?,
            build_curve(&format!("{p}.y"), &t.y)?,
        ]));
    }
    if joint_translation.iter().all(|t| t.is_none()) {
        joint_translation.clear();
    }
    Ok(Linkage {
        segments,
        pelvis_tilt: file.linkage.pelvis_tilt_rad,
        gravity: file.gravity_m_per_s2,
        hip,
        pelvis_motion,
        joint_translation,
    })
}

/// Moving segment i: its name checked, its mass, centre of mass, inertia
/// and distal joint (the last segment may omit it).
fn build_segment(segs: &[SegmentSpec], i: usize) -> Result<Segment, ProblemError> {
    let s = &segs[i];
    let p = format!("linkage.segments[{i}]");
    check_name(&format!("{p}.name"), &s.name, "segment")?;
    if s.name == "pelvis" {
        return Err(err(
            format!("{p}.name"),
            "expected a segment name other than `pelvis` (segment 0, the pelvis, is implicit)",
        ));
    }
    if s.name == crate::interop::osim::GROUND {
        return Err(err(
            format!("{p}.name"),
            "expected a segment name other than `ground` (the exported OpenSim model's ground frame)",
        ));
    }
    if segs[..i].iter().any(|o| o.name == s.name) {
        return Err(err(
            format!("{p}.name"),
            format!("segment name `{}` is used twice", s.name),
        ));
    }
    positive(&format!("{p}.mass_kg"), s.mass_kg, "mass in kg")?;
    positive(
        &format!("{p}.inertia_kg_m2"),
        s.inertia_kg_m2,
        "moment of inertia in kg m^2",
    )?;
    for (a, v) in s.com_m.iter().enumerate() {
        finite(&format!("{p}.com_m[{a}]"), *v)?;
    }
    let distal = match s.distal_joint_m {
        Some(d) => {
            for (a, v) in d.iter().enumerate() {
                finite(&format!("{p}.distal_joint_m[{a}]"), *v)?;
            }
            d
        }
        None if i + 1 < segs.len() => return Err(err(
            format!("{p}.distal_joint_m"),
            "expected the distal joint position [x, y] in m (every segment but the last needs one)",
        )),
        None => [0.0, 0.0],
    };
    Ok(Segment {
        mass: s.mass_kg,
        com: s.com_m,
        inertia: s.inertia_kg_m2,
        distal_joint: distal,
    })
}

/// The prescribed hip path (18): vertical amplitude, stride frequency,
/// phase and forward speed.
fn build_hip_path(hp: &HipPathSpec) -> Result<HipPath, ProblemError> {
    Ok(HipPath {
        amplitude: finite(
            "linkage.hip_path.vertical_amplitude_m",
            hp.vertical_amplitude_m,
        )?,
        stride_frequency: nonnegative(
            "linkage.hip_path.stride_frequency_hz",
            hp.stride_frequency_hz,
            "frequency in Hz",
        )?,
        phase: finite("linkage.hip_path.phase_rad", hp.phase_rad)?,
        forward_speed: finite(
            "linkage.hip_path.forward_speed_m_per_s",
            hp.forward_speed_m_per_s,
        )?,
    })
}

/// The passive joints (15)-(16), one per moving segment.
fn build_joints(file: &ProblemFile) -> Result<Vec<PassiveJoint>, ProblemError> {
    let segs = &file.linkage.segments;
    if file.joints.len() != segs.len() {
        return Err(err(
            "joints",
            format!(
                "expected one joint per moving segment ({}), got {}",
                segs.len(),
                file.joints.len()
            ),
        ));
    }
    let mut joints = Vec::new();
    for (i, j) in file.joints.iter().enumerate() {
        let p = format!("joints[{i}]");
        check_name(&format!("{p}.name"), &j.name, "joint")?;
        if file.joints[..i].iter().any(|o| o.name == j.name) {
            return Err(err(
                format!("{p}.name"),
                format!("joint name `{}` is used twice", j.name),
            ));
        }
        if j.name == crate::interop::osim::PELVIS_JOINT {
            return Err(err(
                format!("{p}.name"),
                format!(
                    "expected a joint name other than `{}` (the exported OpenSim model's joint of the pelvis)",
                    j.name
                ),
            ));
        }
        if j.theta1_rad.partial_cmp(&j.theta2_rad) != Some(std::cmp::Ordering::Less) {
            return Err(err(
                format!("{p}.theta2_rad"),
                format!(
                    "expected the upper stiffening angle above theta1_rad = {}, got {}",
                    j.theta1_rad, j.theta2_rad
                ),
            ));
        }
        joints.push(PassiveJoint {
            k1: nonnegative(&format!("{p}.k1_N_m"), j.k1_N_m, "stiffness scale in N m")?,
            k2: nonnegative(
                &format!("{p}.k2_per_rad"),
                j.k2_per_rad,
                "exponent in 1/rad",
            )?,
            k3: nonnegative(&format!("{p}.k3_N_m"), j.k3_N_m, "stiffness scale in N m")?,
            k4: nonnegative(
                &format!("{p}.k4_per_rad"),
                j.k4_per_rad,
                "exponent in 1/rad",
            )?,
            theta1: finite(&format!("{p}.theta1_rad"), j.theta1_rad)?,
            theta2: finite(&format!("{p}.theta2_rad"), j.theta2_rad)?,
            damping: nonnegative(
                &format!("{p}.damping_N_m_s_per_rad"),
                j.damping_N_m_s_per_rad,
                "damping in N m s/rad",
            )?,
        });
    }
    Ok(joints)
}

/// The smooth safeguards' widths.
fn build_smoothing(file: &ProblemFile) -> Result<Smoothing, ProblemError> {
    let sm = &file.smoothing;
    let smoothing = Smoothing {
        tendon_slack: positive("smoothing.tendon_slack", sm.tendon_slack, "width")?,
        parallel_slack: positive(
            "smoothing.parallel_slack_m",
            sm.parallel_slack_m,
            "width in m",
        )?,
        branch_blend: positive("smoothing.branch_blend", sm.branch_blend, "width")?,
        yield_margin: positive("smoothing.yield_margin", sm.yield_margin, "margin")?,
    };
    if smoothing.branch_blend >= 0.25 {
        return Err(err(
            "smoothing.branch_blend",
            format!(
                "expected a blend half-width below 0.25, got {}",
                smoothing.branch_blend
            ),
        ));
    }
    Ok(smoothing)
}

/// Muscle k: its constants (Table 1) and its path.
fn build_muscle(
    file: &ProblemFile,
    k: usize,
    m: &super::MuscleSpec,
    smoothing: &Smoothing,
) -> Result<Muscle, ProblemError> {
    let p = format!("muscles[{k}]");
    check_muscle_name(file, k, &p, m)?;
    let params = muscle_params(file, &p, m)?;
    check_yield_ratio(&p, &params, smoothing)?;
    let path = muscle_path(file, &p, m)?;
    Ok(Muscle { params, path })
}

/// Muscle k's name (at JSON path `p`): valid, not a CSV time column's, and
/// not used by an earlier muscle.
fn check_muscle_name(
    file: &ProblemFile,
    k: usize,
    p: &str,
    m: &super::MuscleSpec,
) -> Result<(), ProblemError> {
    check_name(&format!("{p}.name"), &m.name, "muscle")?;
    if m.name == "time" || m.name == "time_s" {
        return Err(err(
            format!("{p}.name"),
            format!(
                "`{}` is reserved for the time column of CSV files; expected another muscle name",
                m.name
            ),
        ));
    }
    if file.muscles[..k].iter().any(|o| o.name == m.name) {
        return Err(err(
            format!("{p}.name"),
            format!("muscle name `{}` is used twice", m.name),
        ));
    }
    Ok(())
}

/// A muscle's constants (Table 1), each checked at its JSON path under `p`.
fn muscle_params(
    file: &ProblemFile,
    p: &str,
    m: &super::MuscleSpec,
) -> Result<MuscleParams, ProblemError> {
    let f = |name: &str, v: f64, what: &str| positive(&format!("{p}.{name}"), v, what);
    Ok(MuscleParams {
        name: m.name.clone(),
        active_state_rate: f("active_state_rate", m.active_state_rate, "rate")?,
        length_tension_width: f("length_tension_width", m.length_tension_width, "width")?,
        max_isometric_force: f(
            "max_isometric_force_N",
            m.max_isometric_force_N,
            "force in N",
        )?,
        optimal_ce_length: f("optimal_ce_length_m", m.optimal_ce_length_m, "length in m")?,
        tendon_slack_length: nonnegative(
            &format!("{p}.tendon_slack_length_m"),
            m.tendon_slack_length_m,
            "length in m",
        )?,
        tendon_stretch_at_max_force: f(
            "tendon_stretch_at_max_force_m",
            m.tendon_stretch_at_max_force_m,
            "length in m",
        )?,
        excitation_rate: f(
            "excitation_rate_per_s",
            m.excitation_rate_per_s,
            "rate in 1/s",
        )?,
        shortening_rate: f(
            "shortening_rate_per_s",
            m.shortening_rate_per_s,
            "rate in 1/s",
        )?,
        lengthening_rate: f(
            "lengthening_rate_per_s",
            m.lengthening_rate_per_s,
            "rate in 1/s",
        )?,
        hill_a: f("hill_a_over_p0", m.hill_a_over_p0, "ratio")?,
        yield_ratio: f("yield_force_ratio", m.yield_force_ratio, "ratio")?,
        parallel_scale: nonnegative(
            &format!("{p}.parallel_scale_N"),
            m.parallel_scale_N,
            "force in N",
        )?,
        parallel_exponent: nonnegative(
            &format!("{p}.parallel_exponent_per_m"),
            m.parallel_exponent_per_m,
            "exponent in 1/m",
        )?,
        rest_length: f("rest_length_m", m.rest_length_m, "length in m")?,
        damping: nonnegative(
            &format!("{p}.damping_N_s_per_m"),
            m.damping_N_s_per_m,
            "damping in N s/m",
        )?,
        mass: muscle_mass(file, p, m)?,
        activation_heat_rate: nonnegative(
            &format!("{p}.activation_heat_W_per_kg"),
            m.activation_heat_W_per_kg,
            "heat rate in W/kg",
        )?,
        maintenance_heat_rate: nonnegative(
            &format!("{p}.maintenance_heat_W_per_kg"),
            m.maintenance_heat_W_per_kg,
            "heat rate in W/kg",
        )?,
        cross_section_area: m.cross_section_area_m2,
    })
}

/// The muscle mass W_m = rho A_m L (25), L the optimal fibre length or, as
/// the paper words it, the muscle's rest length (`objective.muscle_mass_length`).
fn muscle_mass(file: &ProblemFile, p: &str, m: &super::MuscleSpec) -> Result<f64, ProblemError> {
    let f = |name: &str, v: f64, what: &str| positive(&format!("{p}.{name}"), v, what);
    Ok(f(
        "density_kg_per_m3",
        m.density_kg_per_m3,
        "density in kg/m^3",
    )? * f(
        "cross_section_area_m2",
        m.cross_section_area_m2,
        "area in m^2",
    )? * match file.objective.muscle_mass_length {
        MassLength::OptimalFibre => m.optimal_ce_length_m,
        MassLength::RestLength => m.rest_length_m,
    })
}

/// The yield ratio leaves room for the smoothing: above 1 + branch blend +
/// yield margin.
fn check_yield_ratio(
    p: &str,
    params: &MuscleParams,
    smoothing: &Smoothing,
) -> Result<(), ProblemError> {
    if params.yield_ratio - smoothing.yield_margin <= 1.0 + smoothing.branch_blend {
        return Err(err(
            format!("{p}.yield_force_ratio"),
            format!(
                "expected a yield ratio above 1 + smoothing.branch_blend + smoothing.yield_margin = {}, got {}",
                1.0 + smoothing.branch_blend + smoothing.yield_margin,
                params.yield_ratio
            ),
        ));
    }
    Ok(())
}
