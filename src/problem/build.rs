//! The model from a problem file: linkage, passive joints, muscles, with
//! every value checked where it is read (errors name its JSON path).

use crate::interop::opensim::osim::monomial_exponents;
use crate::model::energy::{Lengthening, LengtheningEnergy, MassLength};
use crate::model::frames::MAX_JOINTS;
use crate::model::function::Curve;
use crate::model::geometry::{
    ActiveRange, MovingLocation, MusclePath, PathPoint, PolynomialLength,
};
use crate::model::linkage::{HipPath, Linkage, PelvisMotion, Segment};
use crate::model::muscle::{MuscleParams, Smoothing};
use crate::model::passive::PassiveJoint;
use crate::model::system::CeDynamics;
use crate::model::{Model, Muscle};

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

/// A muscle's path points (origin, via points, insertion).
fn muscle_path(
    file: &ProblemFile,
    p: &str,
    m: &super::MuscleSpec,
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
    pt: &super::PathPointSpec,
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
    mv: &super::MovingPointSpec,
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
    m: &super::MuscleSpec,
    poly: &super::PathPolynomialSpec,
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
