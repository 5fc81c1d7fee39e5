//! Loading and validating a problem file, and building the model from it.

pub mod schema;

use std::fmt;
use std::path::Path;

use crate::model::energy::Lengthening;
use crate::model::geometry::{MusclePath, PathPoint};
use crate::model::linkage::{HipPath, Linkage, Segment, MAX_JOINTS};
use crate::model::muscle::{MuscleParams, Smoothing};
use crate::model::passive::PassiveJoint;
use crate::model::{Model, Muscle};
use crate::reference::CubicSpline;
pub use schema::*;

/// A problem-file error: where (a JSON path) and what was expected.
#[derive(Debug, Clone, PartialEq)]
pub struct ProblemError {
    /// JSON path of the offending value, e.g. `linkage.segments[1].mass_kg`.
    pub path: String,
    pub message: String,
}

impl fmt::Display for ProblemError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.path.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "{}: {}", self.path, self.message)
        }
    }
}

impl std::error::Error for ProblemError {}

fn err(path: impl Into<String>, message: impl Into<String>) -> ProblemError {
    ProblemError {
        path: path.into(),
        message: message.into(),
    }
}

/// A loaded, validated problem.
#[derive(Debug, Clone)]
pub struct Problem {
    pub file: ProblemFile,
    pub model: Model,
    /// One spline per joint, angles in rad.
    pub reference: Vec<CubicSpline>,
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

impl Problem {
    /// Reads and validates a problem file.
    pub fn load(path: &Path) -> Result<Problem, ProblemError> {
        // The caller names the file; the message says what went wrong.
        let text = std::fs::read_to_string(path)
            .map_err(|e| err("", format!("cannot read the problem file: {e}")))?;
        Self::from_json(&text)
    }

    /// Parses and validates a problem from JSON text. Errors name the JSON
    /// path of the offending value and, for syntax and type errors, the line
    /// and column.
    pub fn from_json(text: &str) -> Result<Problem, ProblemError> {
        if text.trim().is_empty() {
            return Err(err(
                "",
                "the file is empty; expected a JSON object (the problem)",
            ));
        }
        // 1. Syntax: any valid JSON parses as a Value.
        let de = &mut serde_json::Deserializer::from_str(text);
        let value: serde_json::Value = serde_path_to_error::deserialize(de).map_err(json_error)?;
        // 2. Shape: serde's derived structs also accept arrays (fields by
        //    position); a problem file must spell out its objects.
        check_objects(&value, &mut String::new(), Shape::Problem)?;
        // 3. Types, required and unknown fields, from the text (for line and column).
        let de = &mut serde_json::Deserializer::from_str(text);
        let file: ProblemFile = serde_path_to_error::deserialize(de).map_err(json_error)?;
        Self::from_file(file)
    }

    /// Validates a parsed problem file and builds the model.
    pub fn from_file(file: ProblemFile) -> Result<Problem, ProblemError> {
        let model = build_model(&file)?;
        let reference = build_reference(&file, &model)?;
        validate_rest(&file, &model)?;
        Ok(Problem {
            file,
            model,
            reference,
        })
    }

    /// The time grid: `nodes` equally spaced instants from t0 to tf.
    pub fn grid(&self) -> Vec<f64> {
        grid(
            self.file.grid.t0_s,
            self.file.grid.tf_s,
            self.file.grid.nodes,
        )
    }

    /// Reference angle, velocity and acceleration of joint j at t (rad, rad/s, rad/s^2).
    pub fn reference_at(&self, j: usize, t: f64) -> (f64, f64, f64) {
        self.reference[j].eval(t)
    }

    /// Joint names, in order.
    pub fn joint_names(&self) -> Vec<String> {
        self.file.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// Muscle names, in order.
    pub fn muscle_names(&self) -> Vec<String> {
        self.file.muscles.iter().map(|m| m.name.clone()).collect()
    }
}

/// Equally spaced grid.
pub fn grid(t0: f64, tf: f64, nodes: usize) -> Vec<f64> {
    let n = nodes.max(2);
    (0..n)
        .map(|i| t0 + (tf - t0) * i as f64 / (n - 1) as f64)
        .collect()
}

/// Largest accepted `grid.nodes` (a guard against typos such as 1e9 nodes).
pub const MAX_NODES: usize = 100_000;

/// Largest accepted `simulation.substeps`.
pub const MAX_SUBSTEPS: usize = 100_000;

/// The JSON path of a serde_path_to_error path, in the loader's notation
/// (`muscles[2].path[0].segment`); segments serde could not name are dropped.
fn json_path(p: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut out = String::new();
    for seg in p.iter() {
        match seg {
            Segment::Seq { index } => out.push_str(&format!("[{index}]")),
            Segment::Map { key } | Segment::Enum { variant: key } => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(key);
            }
            Segment::Unknown => break,
        }
    }
    out
}

/// One clear message from a serde_json error at a path.
fn json_error(e: serde_path_to_error::Error<serde_json::Error>) -> ProblemError {
    use serde_json::error::Category;
    let mut path = json_path(e.path());
    let inner = e.into_inner();
    let (line, column) = (inner.line(), inner.column());
    let full = inner.to_string();
    let what = full
        .strip_suffix(&format!(" at line {line} column {column}"))
        .unwrap_or(&full)
        .to_string();
    let at = if line > 0 {
        format!(" (line {line}, column {column})")
    } else {
        String::new()
    };
    let message = match inner.classify() {
        Category::Syntax => format!("invalid JSON: {what}{at}"),
        Category::Eof => {
            format!("invalid JSON: the file ends early (is it truncated?): {what}{at}")
        }
        Category::Io => format!("cannot read the JSON: {what}"),
        Category::Data => {
            if let Some(field) = what
                .strip_prefix("missing field `")
                .and_then(|r| r.strip_suffix('`'))
            {
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(field);
                let ends = if line > 0 {
                    format!(" (the object ends at line {line})")
                } else {
                    String::new()
                };
                format!("missing; this field is required{ends}")
            } else {
                format!("{}{at}", plain_types(&what))
            }
        }
    };
    err(path, message)
}

/// serde's type names in words.
fn plain_types(msg: &str) -> String {
    let mut m = msg
        .replace("expected f64", "expected a number")
        .replace("expected usize", "expected a non-negative integer")
        .replace("expected a sequence", "expected an array")
        .replace("expected a map", "expected an object")
        .replace("invalid type: map", "invalid type: object")
        .replace("invalid type: sequence", "invalid type: array");
    // `expected struct GridSpec` -> `expected an object`
    while let Some(i) = m.find("expected struct ") {
        let rest = &m[i + "expected struct ".len()..];
        let end = rest
            .find(|c: char| !c.is_alphanumeric() && c != '_')
            .unwrap_or(rest.len());
        m = format!("{}expected an object{}", &m[..i], &rest[end..]);
    }
    m
}

/// The structs of the schema that hold other structs; `Leaf` is any other
/// struct.
#[derive(Clone, Copy)]
enum Shape {
    Problem,
    Linkage,
    Muscle,
    Solver,
    Leaf,
}

/// What the schema has under `key` of a struct of shape `shape`.
enum Child {
    Object(Shape),
    ListOf(Shape),
    Other,
}

fn child(shape: Shape, key: &str) -> Child {
    match (shape, key) {
        (Shape::Problem, "linkage") => Child::Object(Shape::Linkage),
        (Shape::Problem, "solver") => Child::Object(Shape::Solver),
        (
            Shape::Problem,
            "smoothing" | "reference" | "grid" | "initial_state" | "objective" | "bounds"
            | "simulation",
        ) => Child::Object(Shape::Leaf),
        (Shape::Problem, "joints") => Child::ListOf(Shape::Leaf),
        (Shape::Problem, "muscles") => Child::ListOf(Shape::Muscle),
        (Shape::Linkage, "hip_path") => Child::Object(Shape::Leaf),
        (Shape::Linkage, "segments") => Child::ListOf(Shape::Leaf),
        (Shape::Muscle, "path") => Child::ListOf(Shape::Leaf),
        (Shape::Solver, "static" | "cg") => Child::Object(Shape::Leaf),
        _ => Child::Other,
    }
}

/// Rejects an array where the schema has an object: serde's derived structs
/// would read it field by field, by position.
fn check_objects(
    v: &serde_json::Value,
    path: &mut String,
    shape: Shape,
) -> Result<(), ProblemError> {
    use serde_json::Value;
    let obj = match v {
        Value::Object(o) => o,
        Value::Array(_) => {
            let what = if path.is_empty() {
                "expected the problem as a JSON object at the top level"
            } else {
                "expected an object with named fields"
            };
            return Err(err(path.clone(), format!("{what}, got an array")));
        }
        // Other types: serde reports them, with line and column.
        _ => return Ok(()),
    };
    for (key, val) in obj {
        let len = path.len();
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(key);
        match (child(shape, key), val) {
            (Child::Object(sh), _) => check_objects(val, path, sh)?,
            (Child::ListOf(sh), Value::Array(items)) => {
                for (i, item) in items.iter().enumerate() {
                    let l2 = path.len();
                    path.push_str(&format!("[{i}]"));
                    check_objects(item, path, sh)?;
                    path.truncate(l2);
                }
            }
            _ => {}
        }
        path.truncate(len);
    }
    Ok(())
}

/// Names end up in CSV headers, OpenSim labels and stimulation-CSV columns:
/// letters, digits, `_`, `-` and `.` only.
fn check_name(path: &str, name: &str, what: &str) -> Result<(), ProblemError> {
    if name.is_empty() {
        return Err(err(path, format!("expected a non-empty {what} name")));
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.')))
    {
        return Err(err(
            path,
            format!("expected a {what} name of letters, digits, `_`, `-` and `.` (it is used in CSV headers), got `{name}` (contains {c:?})"),
        ));
    }
    Ok(())
}

fn finite(path: &str, v: f64) -> Result<f64, ProblemError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(err(path, format!("expected a finite number, got {v}")))
    }
}

fn positive(path: &str, v: f64, what: &str) -> Result<f64, ProblemError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(err(path, format!("expected a positive {what}, got {v}")))
    }
}

fn nonnegative(path: &str, v: f64, what: &str) -> Result<f64, ProblemError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(err(
            path,
            format!("expected a non-negative {what}, got {v}"),
        ))
    }
}

fn build_model(file: &ProblemFile) -> Result<Model, ProblemError> {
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
    let mut segments = Vec::new();
    for (i, s) in segs.iter().enumerate() {
        let p = format!("linkage.segments[{i}]");
        check_name(&format!("{p}.name"), &s.name, "segment")?;
        if s.name == "pelvis" {
            return Err(err(
                format!("{p}.name"),
                "expected a segment name other than `pelvis` (segment 0, the pelvis, is implicit)",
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
            None if i + 1 < segs.len() => {
                return Err(err(
                    format!("{p}.distal_joint_m"),
                    "expected the distal joint position [x, y] in m (every segment but the last needs one)",
                ))
            }
            None => [0.0, 0.0],
        };
        segments.push(Segment {
            mass: s.mass_kg,
            com: s.com_m,
            inertia: s.inertia_kg_m2,
            distal_joint: distal,
        });
    }
    let hp = &file.linkage.hip_path;
    let hip = HipPath {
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
    };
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
        if !(j.theta1_rad < j.theta2_rad) {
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
    if file.muscles.is_empty() {
        return Err(err("muscles", "expected at least one muscle"));
    }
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
    let mut muscles = Vec::new();
    for (k, m) in file.muscles.iter().enumerate() {
        let p = format!("muscles[{k}]");
        check_name(&format!("{p}.name"), &m.name, "muscle")?;
        if m.name == "time" || m.name == "time_s" {
            return Err(err(format!("{p}.name"), format!("`{}` is reserved for the time column of CSV files; expected another muscle name", m.name)));
        }
        if file.muscles[..k].iter().any(|o| o.name == m.name) {
            return Err(err(
                format!("{p}.name"),
                format!("muscle name `{}` is used twice", m.name),
            ));
        }
        let f = |name: &str, v: f64, what: &str| positive(&format!("{p}.{name}"), v, what);
        let params = MuscleParams {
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
            mass: f(
                "density_kg_per_m3",
                m.density_kg_per_m3,
                "density in kg/m^3",
            )? * f(
                "cross_section_area_m2",
                m.cross_section_area_m2,
                "area in m^2",
            )? * m.rest_length_m,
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
        };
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
        if m.path.len() < 2 {
            return Err(err(
                format!("{p}.path"),
                format!(
                    "expected at least 2 path points (origin and insertion), got {}",
                    m.path.len()
                ),
            ));
        }
        let mut points = Vec::new();
        for (i, pt) in m.path.iter().enumerate() {
            let pp = format!("{p}.path[{i}]");
            let seg = segment_index(file, &pt.segment).ok_or_else(|| {
                let mut names = vec!["pelvis".to_string()];
                names.extend(segs.iter().map(|s| s.name.clone()));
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
            if points
                .last()
                .is_some_and(|q: &PathPoint| q.segment == seg && q.local == pt.point_m)
            {
                return Err(err(pp, "expected a point different from the previous one on the same segment (a zero-length path piece has no direction)"));
            }
            points.push(PathPoint {
                segment: seg,
                local: pt.point_m,
            });
        }
        let path = MusclePath { points };
        if !(0..segs.len()).any(|j| path.crosses(j)) {
            return Err(err(
                format!("{p}.path"),
                "the path crosses no joint: its points all lie on one segment",
            ));
        }
        muscles.push(Muscle { params, path });
    }
    Ok(Model {
        linkage: Linkage {
            segments,
            pelvis_tilt: file.linkage.pelvis_tilt_rad,
            gravity: file.gravity_m_per_s2,
            hip,
        },
        joints,
        joint_names: file.joints.iter().map(|j| j.name.clone()).collect(),
        muscles,
        smoothing,
        ce_dynamics: crate::model::system::CeDynamics::Explicit,
        lengthening: match file.objective.lengthening_energy.as_str() {
            "signed" => Lengthening::Signed,
            "positive-part" => Lengthening::PositivePart(positive(
                "objective.positive_part_width_W",
                file.objective.positive_part_width_W,
                "width in W",
            )?),
            other => {
                return Err(err(
                    "objective.lengthening_energy",
                    format!("unknown value `{other}`; expected `positive-part` or `signed`"),
                ))
            }
        },
    })
}

fn build_reference(file: &ProblemFile, model: &Model) -> Result<Vec<CubicSpline>, ProblemError> {
    let r = &file.reference;
    let t = &r.time_s;
    if t.len() < 4 {
        return Err(err(
            "reference.time_s",
            format!("expected at least 4 samples, got {}", t.len()),
        ));
    }
    for (i, v) in t.iter().enumerate() {
        finite(&format!("reference.time_s[{i}]"), *v)?;
        if i > 0 && *v <= t[i - 1] {
            return Err(err(
                format!("reference.time_s[{i}]"),
                format!(
                    "expected strictly increasing times, got {} after {}",
                    v,
                    t[i - 1]
                ),
            ));
        }
    }
    for name in r.angles_deg.keys() {
        if !model.joint_names.contains(name) {
            return Err(err(
                format!("reference.angles_deg.{name}"),
                format!(
                    "unknown joint `{name}`; expected one of: {}",
                    model.joint_names.join(", ")
                ),
            ));
        }
    }
    let mut out = Vec::new();
    for name in &model.joint_names {
        let p = format!("reference.angles_deg.{name}");
        let a = r.angles_deg.get(name).ok_or_else(|| {
            err(
                &p,
                format!("missing: the reference needs angles for joint `{name}`"),
            )
        })?;
        if a.len() != t.len() {
            return Err(err(
                &p,
                format!(
                    "expected {} samples (as many as reference.time_s), got {}",
                    t.len(),
                    a.len()
                ),
            ));
        }
        let mut rad = Vec::with_capacity(a.len());
        for (i, v) in a.iter().enumerate() {
            rad.push(finite(&format!("{p}[{i}]"), *v)?.to_radians());
        }
        out.push(CubicSpline::new(t, &rad));
    }
    let g = &file.grid;
    finite("grid.t0_s", g.t0_s)?;
    finite("grid.tf_s", g.tf_s)?;
    if g.tf_s <= g.t0_s {
        return Err(err(
            "grid.tf_s",
            format!(
                "expected a final time after t0_s = {}, got {}",
                g.t0_s, g.tf_s
            ),
        ));
    }
    if g.nodes < 3 || g.nodes > MAX_NODES {
        return Err(err(
            "grid.nodes",
            format!("expected 3 to {MAX_NODES} nodes, got {}", g.nodes),
        ));
    }
    if g.t0_s < t[0] || g.tf_s > t[t.len() - 1] {
        return Err(err(
            "reference.time_s",
            format!(
                "expected the reference to cover the grid [{}, {}] s, it covers [{}, {}] s",
                g.t0_s,
                g.tf_s,
                t[0],
                t[t.len() - 1]
            ),
        ));
    }
    Ok(out)
}

fn validate_rest(file: &ProblemFile, model: &Model) -> Result<(), ProblemError> {
    let nj = model.linkage.num_joints();
    let nm = model.muscles.len();
    let o = &file.objective;
    let check_weights = |path: &str, w: &Option<Vec<f64>>| -> Result<(), ProblemError> {
        if let Some(w) = w {
            if w.len() != nj {
                return Err(err(
                    path,
                    format!("expected {nj} weights (one per joint), got {}", w.len()),
                ));
            }
            for (i, v) in w.iter().enumerate() {
                nonnegative(&format!("{path}[{i}]"), *v, "weight")?;
            }
        }
        Ok(())
    };
    check_weights("objective.angle_weight", &Some(o.angle_weight.clone()))?;
    check_weights("objective.velocity_weight", &o.velocity_weight)?;
    check_weights("objective.terminal_angle_weight", &o.terminal_angle_weight)?;
    check_weights(
        "objective.terminal_velocity_weight",
        &o.terminal_velocity_weight,
    )?;
    nonnegative("objective.energy_weight", o.energy_weight, "weight")?;
    nonnegative(
        "objective.stimulation_rate_weight",
        o.stimulation_rate_weight,
        "weight",
    )?;
    let b = &file.bounds;
    for (name, v) in [
        ("calcium", b.calcium),
        ("ce_length_norm", b.ce_length_norm),
        ("stimulation", b.stimulation),
        ("velocity_rad_per_s", b.velocity_rad_per_s),
    ] {
        if !(v[0].is_finite() && v[1].is_finite() && v[0] < v[1]) {
            return Err(err(
                format!("bounds.{name}"),
                format!(
                    "expected [lower, upper] with lower < upper, got [{}, {}]",
                    v[0], v[1]
                ),
            ));
        }
    }
    if b.stimulation[0] < 0.0 || b.stimulation[1] > 1.0 {
        return Err(err(
            "bounds.stimulation",
            format!(
                "expected bounds within [0, 1], got [{}, {}]",
                b.stimulation[0], b.stimulation[1]
            ),
        ));
    }
    if b.ce_length_norm[0] <= 0.0 {
        return Err(err(
            "bounds.ce_length_norm",
            format!(
                "expected a positive lower bound on the normalized CE length, got {}",
                b.ce_length_norm[0]
            ),
        ));
    }
    let init = &file.initial_state;
    for (name, v, lim) in [
        ("calcium", &init.calcium, b.calcium),
        ("ce_length_norm", &init.ce_length_norm, b.ce_length_norm),
    ] {
        if let Some(v) = v {
            if v.len() != nm {
                return Err(err(
                    format!("initial_state.{name}"),
                    format!("expected {nm} values (one per muscle), got {}", v.len()),
                ));
            }
            for (i, x) in v.iter().enumerate() {
                if !(x.is_finite() && *x >= lim[0] && *x <= lim[1]) {
                    return Err(err(
                        format!("initial_state.{name}[{i}]"),
                        format!(
                            "expected a value within bounds.{name} [{}, {}], got {x}",
                            lim[0], lim[1]
                        ),
                    ));
                }
            }
        }
    }
    let s = &file.solver;
    if !["ipopt", "static", "cg"].contains(&s.name.as_str()) {
        return Err(err(
            "solver.name",
            format!(
                "unknown solver `{}`; expected one of: ipopt, static, cg",
                s.name
            ),
        ));
    }
    if !["solver", "nominal"].contains(&s.nlp_scaling.as_str()) {
        return Err(err(
            "solver.nlp_scaling",
            format!(
                "unknown value `{}`; expected `solver` or `nominal`",
                s.nlp_scaling
            ),
        ));
    }
    if !["implicit", "explicit"].contains(&s.muscle_dynamics.as_str()) {
        return Err(err(
            "solver.muscle_dynamics",
            format!(
                "unknown value `{}`; expected `implicit` or `explicit`",
                s.muscle_dynamics
            ),
        ));
    }
    if !["trapezoidal", "hermite-simpson"].contains(&s.scheme.as_str()) {
        return Err(err(
            "solver.scheme",
            format!(
                "unknown scheme `{}`; expected trapezoidal or hermite-simpson",
                s.scheme
            ),
        ));
    }
    for (k, v) in &s.ipopt {
        if !(v.is_string() || v.is_number()) {
            return Err(err(
                format!("solver.ipopt.{k}"),
                format!("expected a string or a number, got {v}"),
            ));
        }
    }
    if !(s.start_stimulation >= b.stimulation[0] && s.start_stimulation <= b.stimulation[1]) {
        return Err(err(
            "solver.start_stimulation",
            format!(
                "expected a value within bounds.stimulation, got {}",
                s.start_stimulation
            ),
        ));
    }
    let st = &s.static_opt;
    use crate::static_opt::nerd::{MAX_HALF_LENGTH, MIN_RIPPLE};
    if st.nerd_half_length == 0 || st.nerd_half_length > MAX_HALF_LENGTH {
        return Err(err(
            "solver.static.nerd_half_length",
            format!(
                "expected a half-length of 1 to {MAX_HALF_LENGTH} samples, got {}",
                st.nerd_half_length
            ),
        ));
    }
    if !(st.nerd_passband > 0.0 && st.nerd_passband < 1.0) {
        return Err(err(
            "solver.static.nerd_passband",
            format!(
                "expected a fraction of Nyquist in (0, 1), got {}",
                st.nerd_passband
            ),
        ));
    }
    if !(st.nerd_ripple >= MIN_RIPPLE && st.nerd_ripple < 1.0) {
        return Err(err(
            "solver.static.nerd_ripple",
            format!(
                "expected a ripple in [{MIN_RIPPLE:e}, 1), got {}",
                st.nerd_ripple
            ),
        ));
    }
    if !(st.exponent > 1.0) {
        return Err(err(
            "solver.static.exponent",
            format!("expected an exponent above 1, got {}", st.exponent),
        ));
    }
    let cg = &s.cg;
    if cg.max_iter == 0 {
        return Err(err("solver.cg.max_iter", "expected at least 1 iteration"));
    }
    positive("solver.cg.tol", cg.tol, "tolerance")?;
    if file.simulation.substeps == 0 || file.simulation.substeps > MAX_SUBSTEPS {
        return Err(err(
            "simulation.substeps",
            format!(
                "expected 1 to {MAX_SUBSTEPS} substeps, got {}",
                file.simulation.substeps
            ),
        ));
    }
    if !(file.simulation.calcium >= b.calcium[0] && file.simulation.calcium <= b.calcium[1]) {
        return Err(err(
            "simulation.calcium",
            format!(
                "expected a value within bounds.calcium, got {}",
                file.simulation.calcium
            ),
        ));
    }
    Ok(())
}
