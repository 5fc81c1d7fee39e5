//! Loading and validating a problem file, and building the model from it.

pub mod schema;

use std::fmt;
use std::path::Path;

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
    ProblemError { path: path.into(), message: message.into() }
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
    file.linkage.segments.iter().position(|s| s.name == name).map(|i| i + 1)
}

impl Problem {
    /// Reads and validates a problem file.
    pub fn load(path: &Path) -> Result<Problem, ProblemError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| err("", format!("cannot read {}: {e}", path.display())))?;
        Self::from_json(&text)
    }

    /// Parses and validates a problem from JSON text.
    pub fn from_json(text: &str) -> Result<Problem, ProblemError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let file: ProblemFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            let path = if path == "." { String::new() } else { path };
            err(path, format!("{inner}"))
        })?;
        Self::from_file(file)
    }

    /// Validates a parsed problem file and builds the model.
    pub fn from_file(file: ProblemFile) -> Result<Problem, ProblemError> {
        let model = build_model(&file)?;
        let reference = build_reference(&file, &model)?;
        validate_rest(&file, &model)?;
        Ok(Problem { file, model, reference })
    }

    /// The time grid: `nodes` equally spaced instants from t0 to tf.
    pub fn grid(&self) -> Vec<f64> {
        grid(self.file.grid.t0_s, self.file.grid.tf_s, self.file.grid.nodes)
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
    (0..n).map(|i| t0 + (tf - t0) * i as f64 / (n - 1) as f64).collect()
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
        Err(err(path, format!("expected a non-negative {what}, got {v}")))
    }
}

fn build_model(file: &ProblemFile) -> Result<Model, ProblemError> {
    positive("gravity_m_per_s2", file.gravity_m_per_s2, "gravitational acceleration in m/s^2")?;
    let segs = &file.linkage.segments;
    if segs.is_empty() || segs.len() > MAX_JOINTS {
        return Err(err(
            "linkage.segments",
            format!("expected 1 to {MAX_JOINTS} moving segments, got {}", segs.len()),
        ));
    }
    finite("linkage.pelvis_tilt_rad", file.linkage.pelvis_tilt_rad)?;
    let mut segments = Vec::new();
    for (i, s) in segs.iter().enumerate() {
        let p = format!("linkage.segments[{i}]");
        if s.name.is_empty() || s.name == "pelvis" {
            return Err(err(format!("{p}.name"), "expected a segment name other than `pelvis`"));
        }
        if segs[..i].iter().any(|o| o.name == s.name) {
            return Err(err(format!("{p}.name"), format!("segment name `{}` is used twice", s.name)));
        }
        positive(&format!("{p}.mass_kg"), s.mass_kg, "mass in kg")?;
        positive(&format!("{p}.inertia_kg_m2"), s.inertia_kg_m2, "moment of inertia in kg m^2")?;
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
        segments.push(Segment { mass: s.mass_kg, com: s.com_m, inertia: s.inertia_kg_m2, distal_joint: distal });
    }
    let hp = &file.linkage.hip_path;
    let hip = HipPath {
        amplitude: finite("linkage.hip_path.vertical_amplitude_m", hp.vertical_amplitude_m)?,
        stride_frequency: nonnegative("linkage.hip_path.stride_frequency_hz", hp.stride_frequency_hz, "frequency in Hz")?,
        phase: finite("linkage.hip_path.phase_rad", hp.phase_rad)?,
        forward_speed: finite("linkage.hip_path.forward_speed_m_per_s", hp.forward_speed_m_per_s)?,
    };
    if file.joints.len() != segs.len() {
        return Err(err(
            "joints",
            format!("expected one joint per moving segment ({}), got {}", segs.len(), file.joints.len()),
        ));
    }
    let mut joints = Vec::new();
    for (i, j) in file.joints.iter().enumerate() {
        let p = format!("joints[{i}]");
        if file.joints[..i].iter().any(|o| o.name == j.name) {
            return Err(err(format!("{p}.name"), format!("joint name `{}` is used twice", j.name)));
        }
        joints.push(PassiveJoint {
            k1: nonnegative(&format!("{p}.k1_N_m"), j.k1_N_m, "stiffness scale in N m")?,
            k2: nonnegative(&format!("{p}.k2_per_rad"), j.k2_per_rad, "exponent in 1/rad")?,
            k3: nonnegative(&format!("{p}.k3_N_m"), j.k3_N_m, "stiffness scale in N m")?,
            k4: nonnegative(&format!("{p}.k4_per_rad"), j.k4_per_rad, "exponent in 1/rad")?,
            theta1: finite(&format!("{p}.theta1_rad"), j.theta1_rad)?,
            theta2: finite(&format!("{p}.theta2_rad"), j.theta2_rad)?,
            damping: nonnegative(&format!("{p}.damping_N_m_s_per_rad"), j.damping_N_m_s_per_rad, "damping in N m s/rad")?,
        });
    }
    if file.muscles.is_empty() {
        return Err(err("muscles", "expected at least one muscle"));
    }
    let sm = &file.smoothing;
    let smoothing = Smoothing {
        tendon_slack: positive("smoothing.tendon_slack", sm.tendon_slack, "width")?,
        parallel_slack: positive("smoothing.parallel_slack_m", sm.parallel_slack_m, "width in m")?,
        branch_blend: positive("smoothing.branch_blend", sm.branch_blend, "width")?,
        yield_margin: positive("smoothing.yield_margin", sm.yield_margin, "margin")?,
    };
    if smoothing.branch_blend >= 0.25 {
        return Err(err("smoothing.branch_blend", format!("expected a blend half-width below 0.25, got {}", smoothing.branch_blend)));
    }
    let mut muscles = Vec::new();
    for (k, m) in file.muscles.iter().enumerate() {
        let p = format!("muscles[{k}]");
        if file.muscles[..k].iter().any(|o| o.name == m.name) {
            return Err(err(format!("{p}.name"), format!("muscle name `{}` is used twice", m.name)));
        }
        let f = |name: &str, v: f64, what: &str| positive(&format!("{p}.{name}"), v, what);
        let params = MuscleParams {
            name: m.name.clone(),
            active_state_rate: f("active_state_rate", m.active_state_rate, "rate")?,
            length_tension_width: f("length_tension_width", m.length_tension_width, "width")?,
            max_isometric_force: f("max_isometric_force_N", m.max_isometric_force_N, "force in N")?,
            optimal_ce_length: f("optimal_ce_length_m", m.optimal_ce_length_m, "length in m")?,
            tendon_slack_length: nonnegative(&format!("{p}.tendon_slack_length_m"), m.tendon_slack_length_m, "length in m")?,
            tendon_stretch_at_max_force: f("tendon_stretch_at_max_force_m", m.tendon_stretch_at_max_force_m, "length in m")?,
            excitation_rate: f("excitation_rate_per_s", m.excitation_rate_per_s, "rate in 1/s")?,
            shortening_rate: f("shortening_rate_per_s", m.shortening_rate_per_s, "rate in 1/s")?,
            lengthening_rate: f("lengthening_rate_per_s", m.lengthening_rate_per_s, "rate in 1/s")?,
            hill_a: f("hill_a_over_p0", m.hill_a_over_p0, "ratio")?,
            yield_ratio: f("yield_force_ratio", m.yield_force_ratio, "ratio")?,
            parallel_scale: nonnegative(&format!("{p}.parallel_scale_N"), m.parallel_scale_N, "force in N")?,
            parallel_exponent: nonnegative(&format!("{p}.parallel_exponent_per_m"), m.parallel_exponent_per_m, "exponent in 1/m")?,
            rest_length: f("rest_length_m", m.rest_length_m, "length in m")?,
            damping: nonnegative(&format!("{p}.damping_N_s_per_m"), m.damping_N_s_per_m, "damping in N s/m")?,
            mass: f("density_kg_per_m3", m.density_kg_per_m3, "density in kg/m^3")?
                * f("cross_section_area_m2", m.cross_section_area_m2, "area in m^2")?
                * m.rest_length_m,
            activation_heat_rate: nonnegative(&format!("{p}.activation_heat_W_per_kg"), m.activation_heat_W_per_kg, "heat rate in W/kg")?,
            maintenance_heat_rate: nonnegative(&format!("{p}.maintenance_heat_W_per_kg"), m.maintenance_heat_W_per_kg, "heat rate in W/kg")?,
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
            return Err(err(format!("{p}.path"), format!("expected at least 2 path points (origin and insertion), got {}", m.path.len())));
        }
        let mut points = Vec::new();
        for (i, pt) in m.path.iter().enumerate() {
            let pp = format!("{p}.path[{i}]");
            let seg = segment_index(file, &pt.segment).ok_or_else(|| {
                let mut names = vec!["pelvis".to_string()];
                names.extend(segs.iter().map(|s| s.name.clone()));
                err(format!("{pp}.segment"), format!("unknown segment `{}`; expected one of: {}", pt.segment, names.join(", ")))
            })?;
            for (a, v) in pt.point_m.iter().enumerate() {
                finite(&format!("{pp}.point_m[{a}]"), *v)?;
            }
            points.push(PathPoint { segment: seg, local: pt.point_m });
        }
        let path = MusclePath { points };
        if !(0..segs.len()).any(|j| path.crosses(j)) {
            return Err(err(format!("{p}.path"), "the path crosses no joint: its points all lie on one segment"));
        }
        muscles.push(Muscle { params, path });
    }
    Ok(Model {
        linkage: Linkage { segments, pelvis_tilt: file.linkage.pelvis_tilt_rad, gravity: file.gravity_m_per_s2, hip },
        joints,
        joint_names: file.joints.iter().map(|j| j.name.clone()).collect(),
        muscles,
        smoothing,
    })
}

fn build_reference(file: &ProblemFile, model: &Model) -> Result<Vec<CubicSpline>, ProblemError> {
    let r = &file.reference;
    let t = &r.time_s;
    if t.len() < 4 {
        return Err(err("reference.time_s", format!("expected at least 4 samples, got {}", t.len())));
    }
    for (i, v) in t.iter().enumerate() {
        finite(&format!("reference.time_s[{i}]"), *v)?;
        if i > 0 && *v <= t[i - 1] {
            return Err(err(
                format!("reference.time_s[{i}]"),
                format!("expected strictly increasing times, got {} after {}", v, t[i - 1]),
            ));
        }
    }
    for name in r.angles_deg.keys() {
        if !model.joint_names.contains(name) {
            return Err(err(
                format!("reference.angles_deg.{name}"),
                format!("unknown joint `{name}`; expected one of: {}", model.joint_names.join(", ")),
            ));
        }
    }
    let mut out = Vec::new();
    for name in &model.joint_names {
        let p = format!("reference.angles_deg.{name}");
        let a = r.angles_deg.get(name).ok_or_else(|| err(&p, format!("missing: the reference needs angles for joint `{name}`")))?;
        if a.len() != t.len() {
            return Err(err(&p, format!("expected {} samples (as many as reference.time_s), got {}", t.len(), a.len())));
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
        return Err(err("grid.tf_s", format!("expected a final time after t0_s = {}, got {}", g.t0_s, g.tf_s)));
    }
    if g.nodes < 3 {
        return Err(err("grid.nodes", format!("expected at least 3 nodes, got {}", g.nodes)));
    }
    if g.t0_s < t[0] || g.tf_s > t[t.len() - 1] {
        return Err(err(
            "reference.time_s",
            format!("expected the reference to cover the grid [{}, {}] s, it covers [{}, {}] s", g.t0_s, g.tf_s, t[0], t[t.len() - 1]),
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
                return Err(err(path, format!("expected {nj} weights (one per joint), got {}", w.len())));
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
    check_weights("objective.terminal_velocity_weight", &o.terminal_velocity_weight)?;
    nonnegative("objective.energy_weight", o.energy_weight, "weight")?;
    nonnegative("objective.stimulation_rate_weight", o.stimulation_rate_weight, "weight")?;
    let b = &file.bounds;
    for (name, v) in [
        ("calcium", b.calcium),
        ("ce_length_norm", b.ce_length_norm),
        ("stimulation", b.stimulation),
        ("velocity_rad_per_s", b.velocity_rad_per_s),
    ] {
        if !(v[0].is_finite() && v[1].is_finite() && v[0] < v[1]) {
            return Err(err(format!("bounds.{name}"), format!("expected [lower, upper] with lower < upper, got [{}, {}]", v[0], v[1])));
        }
    }
    if b.stimulation[0] < 0.0 || b.stimulation[1] > 1.0 {
        return Err(err("bounds.stimulation", "expected bounds within [0, 1]"));
    }
    let init = &file.initial_state;
    for (name, v, lim) in [("calcium", &init.calcium, b.calcium), ("ce_length_norm", &init.ce_length_norm, b.ce_length_norm)] {
        if let Some(v) = v {
            if v.len() != nm {
                return Err(err(format!("initial_state.{name}"), format!("expected {nm} values (one per muscle), got {}", v.len())));
            }
            for (i, x) in v.iter().enumerate() {
                if !(x.is_finite() && *x >= lim[0] && *x <= lim[1]) {
                    return Err(err(
                        format!("initial_state.{name}[{i}]"),
                        format!("expected a value within bounds.{name} [{}, {}], got {x}", lim[0], lim[1]),
                    ));
                }
            }
        }
    }
    let s = &file.solver;
    if !["ipopt", "static", "cg"].contains(&s.name.as_str()) {
        return Err(err("solver.name", format!("unknown solver `{}`; expected one of: ipopt, static, cg", s.name)));
    }
    if !["trapezoidal", "hermite-simpson"].contains(&s.scheme.as_str()) {
        return Err(err("solver.scheme", format!("unknown scheme `{}`; expected trapezoidal or hermite-simpson", s.scheme)));
    }
    for (k, v) in &s.ipopt {
        if !(v.is_string() || v.is_number()) {
            return Err(err(format!("solver.ipopt.{k}"), format!("expected a string or a number, got {v}")));
        }
    }
    if !(s.start_stimulation >= b.stimulation[0] && s.start_stimulation <= b.stimulation[1]) {
        return Err(err("solver.start_stimulation", format!("expected a value within bounds.stimulation, got {}", s.start_stimulation)));
    }
    let st = &s.static_opt;
    if st.nerd_half_length == 0 {
        return Err(err("solver.static.nerd_half_length", "expected a positive half-length"));
    }
    if !(st.exponent > 1.0) {
        return Err(err("solver.static.exponent", format!("expected an exponent above 1, got {}", st.exponent)));
    }
    if file.simulation.substeps == 0 {
        return Err(err("simulation.substeps", "expected at least 1 substep"));
    }
    if !(file.simulation.calcium >= b.calcium[0] && file.simulation.calcium <= b.calcium[1]) {
        return Err(err("simulation.calcium", format!("expected a value within bounds.calcium, got {}", file.simulation.calcium)));
    }
    Ok(())
}
