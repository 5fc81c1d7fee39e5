//! The problem file: one JSON document that says everything a solve needs.
//! Field names carry their units; every section may carry a `source` note.
//! Unknown fields are rejected. See problems/README.md for the schema.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::backend::collocation::StartPoint;
use crate::backend::shooting::ShootingSettings;
use crate::backend::static_opt::StaticSettings;
use crate::backend::BackendKind;
use crate::model::energy::{LengtheningEnergy, MassLength};
use crate::model::passive::DampingVelocity;
use crate::model::system::CeDynamics;
use crate::simulate::SimulationSettings;
use crate::transcription::{NlpScaling, Scheme};

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProblemFile {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Free-text notes on the choices made.
    #[serde(default)]
    pub notes: Vec<String>,
    pub gravity_m_per_s2: f64,
    /// The subject the segments' data describe (for energies per kilogram).
    #[serde(default)]
    pub subject: Option<SubjectSpec>,
    pub linkage: LinkageSpec,
    /// One per moving segment, proximal first (hip, knee, ankle).
    pub joints: Vec<JointSpec>,
    pub muscles: Vec<MuscleSpec>,
    #[serde(default)]
    pub smoothing: SmoothingSpec,
    pub reference: ReferenceSpec,
    pub grid: GridSpec,
    #[serde(default)]
    pub initial_state: InitialStateSpec,
    pub objective: ObjectiveSpec,
    #[serde(default)]
    pub bounds: BoundsSpec,
    pub solver: SolverSpec,
    #[serde(default)]
    pub simulation: SimulationSettings,
    /// The angular velocity the joints' damping (16) acts on: `joint`
    /// (default, the relative joint velocity) or `segment` (the distal
    /// segment's absolute velocity).
    #[serde(default = "default_damping_velocity")]
    pub joint_damping_velocity: DampingVelocity,
}

fn default_damping_velocity() -> DampingVelocity {
    DampingVelocity::Joint
}

/// The subject: body mass and height.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SubjectSpec {
    pub mass_kg: f64,
    pub height_m: f64,
    #[serde(default)]
    pub source: Option<String>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkageSpec {
    /// Constant pelvis orientation about the lateral axis, rad.
    pub pelvis_tilt_rad: f64,
    pub hip_path: HipPathSpec,
    /// A pelvis prescribed as functions of time (an imported trial's own
    /// motion); when present, `pelvis_tilt_rad` is only the tilt positions
    /// are drawn at and `hip_path` is not used by the dynamics.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pelvis_motion: Option<PelvisMotionSpec>,
    /// Moving segments, proximal first (thigh, shank, foot).
    pub segments: Vec<SegmentSpec>,
    #[serde(default)]
    pub source: Option<String>,
}

/// The pelvis as functions of the problem's time t (s).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PelvisMotionSpec {
    /// Tilt about the lateral axis, rad.
    pub tilt_rad: FunctionSpec,
    /// The pelvis frame's origin in the ground frame, m.
    pub origin_x_m: FunctionSpec,
    pub origin_y_m: FunctionSpec,
    /// The hip centre in the pelvis frame, m.
    pub hip_in_pelvis_m: [f64; 2],
    #[serde(default)]
    pub source: Option<String>,
}

/// A function of one variable, as OpenSim writes it (so a problem imported
/// from an OpenSim model keeps the model's own functions, exactly).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum FunctionSpec {
    /// OpenSim `Constant`.
    Constant { value: f64 },
    /// OpenSim `LinearFunction`: slope x + intercept.
    Linear { slope: f64, intercept: f64 },
    /// OpenSim `PolynomialFunction`, coefficients in OpenSim's order.
    Polynomial { coefficients: Vec<f64> },
    /// OpenSim `SimmSpline` through the points (x, y).
    SimmSpline { x: Vec<f64>, y: Vec<f64> },
    /// OpenSim `NaturalCubicSpline` through the points (x, y).
    NaturalCubicSpline { x: Vec<f64>, y: Vec<f64> },
    /// OpenSim `MultiplierFunction`: scale times a function.
    Multiplier {
        scale: f64,
        function: Box<FunctionSpec>,
    },
}

/// Hip-centre path (18): y(t) = h sin(4 pi f t + b).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HipPathSpec {
    #[serde(default)]
    pub forward_speed_m_per_s: f64,
    pub vertical_amplitude_m: f64,
    pub stride_frequency_hz: f64,
    pub phase_rad: f64,
    #[serde(default)]
    pub source: Option<String>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentSpec {
    pub name: String,
    pub mass_kg: f64,
    /// Centre of mass in the segment frame (origin at the proximal joint), m.
    pub com_m: [f64; 2],
    /// Moment of inertia about the centre of mass, kg m^2.
    pub inertia_kg_m2: f64,
    /// Distal joint in the segment frame, m (required except for the last segment).
    #[serde(default)]
    pub distal_joint_m: Option<[f64; 2]>,
    /// The translation of this segment's proximal joint, in the previous
    /// segment's frame, as functions of this joint's angle (rad -> m),
    /// added to the previous segment's `distal_joint_m` (OpenSim's
    /// CustomJoint knee). Not for the first segment.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_translation_m: Option<TranslationSpec>,
    #[serde(default)]
    pub source: Option<String>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TranslationSpec {
    pub x: FunctionSpec,
    pub y: FunctionSpec,
}

/// A joint with its passive moment (15) and damping (16).
#[allow(non_snake_case)]
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    pub name: String,
    pub k1_N_m: f64,
    pub k2_per_rad: f64,
    pub k3_N_m: f64,
    pub k4_per_rad: f64,
    pub theta1_rad: f64,
    pub theta2_rad: f64,
    pub damping_N_m_s_per_rad: f64,
    #[serde(default)]
    pub source: Option<String>,
}

#[allow(non_snake_case)]
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MuscleSpec {
    pub name: String,
    /// b4 = P, N.
    pub max_isometric_force_N: f64,
    /// b5 = L_CE0, m.
    pub optimal_ce_length_m: f64,
    /// L_SR, m.
    pub tendon_slack_length_m: f64,
    /// L_SO - L_SR, m.
    pub tendon_stretch_at_max_force_m: f64,
    /// b1.
    pub active_state_rate: f64,
    /// b2.
    pub length_tension_width: f64,
    /// b9, 1/s.
    pub excitation_rate_per_s: f64,
    /// b11, 1/s.
    pub shortening_rate_per_s: f64,
    /// b12, 1/s.
    pub lengthening_rate_per_s: f64,
    /// b13.
    pub hill_a_over_p0: f64,
    /// F_SE/F_I at which the yielding branch is singular.
    #[serde(default = "default_yield")]
    pub yield_force_ratio: f64,
    /// k5, N.
    pub parallel_scale_N: f64,
    /// k6, 1/m.
    pub parallel_exponent_per_m: f64,
    /// L0, m.
    pub rest_length_m: f64,
    /// c, N s/m.
    pub damping_N_s_per_m: f64,
    /// A_m, m^2.
    pub cross_section_area_m2: f64,
    /// rho, kg/m^3 (muscle mass W_m = rho A_m L0).
    #[serde(default = "default_density")]
    pub density_kg_per_m3: f64,
    /// f_A, W/kg.
    pub activation_heat_W_per_kg: f64,
    /// f_m, W/kg.
    pub maintenance_heat_W_per_kg: f64,
    /// Origin, via points and insertion; empty (or absent) when the length
    /// is `path_polynomial`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub path: Vec<PathPointSpec>,
    /// The muscle-tendon length as a polynomial of joint angles (OpenSim's
    /// FunctionBasedPath with a MultivariatePolynomialFunction) instead of
    /// path points.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path_polynomial: Option<PathPolynomialSpec>,
    #[serde(default)]
    pub source: Option<String>,
}

/// L(q) = sum_i c_i prod_d q_(joints[d])^(e_i,d), m, with q in rad: the
/// exponent tuples e_i are all those of `joints.len()` entries summing to
/// at most `order`, in OpenSim's MultivariatePolynomialFunction order
/// (lexicographic, the first joint's exponent varying slowest: for joints
/// X, Y of order 2, 1, Y, Y^2, X, XY, X^2), so there are
/// C(joints + order, order) coefficients.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathPolynomialSpec {
    /// The joints whose angles are the arguments, in argument order.
    pub joints: Vec<String>,
    /// The largest sum of exponents in a term.
    pub order: usize,
    /// One per monomial, m (per rad^(sum of exponents)).
    pub coefficients: Vec<f64>,
}

fn default_yield() -> f64 {
    1.33
}
fn default_density() -> f64 {
    1000.0
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathPointSpec {
    /// `pelvis` or the name of a linkage segment.
    pub segment: String,
    /// The point in the segment's frame, m (for a moving point: where it is
    /// at the joint angle 0, for reference only).
    pub point_m: [f64; 2],
    /// The point's lateral (z) coordinate in the ground frame, m (constant
    /// in sagittal motion; a path piece is sqrt(|dxy|^2 + dz^2) long).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub lateral_m: f64,
    /// A point that moves in its segment with a joint angle (OpenSim's
    /// MovingPathPoint): x and y in the segment's frame as functions of
    /// that joint's angle (rad -> m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub moving: Option<MovingPointSpec>,
    /// A point on the path only while a joint angle is inside a range
    /// (OpenSim's ConditionalPathPoint).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub active_when: Option<ActiveRangeSpec>,
    /// Where the point came from (an OpenSim path point's element).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MovingPointSpec {
    /// The joint (name in `joints`) whose angle moves the point.
    pub joint: String,
    pub x_m: FunctionSpec,
    pub y_m: FunctionSpec,
    /// [lo, hi], rad: x and y are evaluated at the angle clamped to this
    /// range (OpenSim's MovingPathPoint clamps its coordinate to the
    /// coordinate's range), so the point stands still outside it; absent:
    /// never clamped.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range_rad: Option<[f64; 2]>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActiveRangeSpec {
    /// The joint (name in `joints`).
    pub joint: String,
    /// [lo, hi], rad: active while lo <= angle <= hi.
    pub range_rad: [f64; 2],
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SmoothingSpec {
    pub tendon_slack: f64,
    pub parallel_slack_m: f64,
    pub branch_blend: f64,
    pub yield_margin: f64,
}

impl Default for SmoothingSpec {
    fn default() -> Self {
        let s = crate::model::muscle::Smoothing::default();
        SmoothingSpec {
            tendon_slack: s.tendon_slack,
            parallel_slack_m: s.parallel_slack,
            branch_blend: s.branch_blend,
            yield_margin: s.yield_margin,
        }
    }
}

/// Measured joint angles: a table in the problem's time, which may extend
/// beyond the grid (a spline through more than the window gives better
/// end velocities).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSpec {
    pub time_s: Vec<f64>,
    /// Joint name -> angles, degrees, in the model's convention.
    #[serde(deserialize_with = "unique_keys::map")]
    pub angles_deg: BTreeMap<String, Vec<f64>>,
    #[serde(default)]
    pub source: Option<String>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    pub t0_s: f64,
    pub tf_s: f64,
    #[serde(default = "default_nodes")]
    pub nodes: usize,
}

fn default_mass_length() -> MassLength {
    MassLength::OptimalFibre
}

fn default_lengthening() -> LengtheningEnergy {
    LengtheningEnergy::PositivePart
}
fn default_positive_width() -> f64 {
    1.0
}

fn default_nodes() -> usize {
    101
}

/// Initial state (eq. (5)): angles and velocities from the reference at
/// t0; each muscle's calcium and CE length given, derived, or free. See
/// problems/README.md.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialStateSpec {
    /// null (free), a number (every muscle) or one number per muscle.
    #[serde(default)]
    pub calcium: serde_json::Value,
    /// null (free), `"equilibrium"` (the isometric equilibrium with the SE
    /// at the initial posture and calcium) or one number per muscle.
    #[serde(default)]
    pub ce_length_norm: serde_json::Value,
    /// The state static optimization's forces at t0 imply: each muscle's CE
    /// in isometric equilibrium carrying the static force (calcium and
    /// ce_length_norm must then be null).
    #[serde(default)]
    pub from_static: bool,
    /// With `from_static`: the forces at t0 share the inverse-dynamics
    /// moments minus the passive joint moments (15)-(16) there, the moments
    /// the dynamic model's muscles must make, whatever
    /// `solver.static.subtract_passive` says (false: as static optimization
    /// shares them).
    #[serde(default, skip_serializing_if = "is_false")]
    pub from_static_subtract_passive: bool,
    /// Weight of the cost of a free initial calcium, in units of its
    /// activation heat (see `InitialState::free_calcium_cost`); 0 gives it away.
    #[serde(default = "default_free_penalty")]
    pub free_penalty: f64,
}

fn is_false(b: &bool) -> bool {
    !*b
}

fn default_free_penalty() -> f64 {
    1.0
}

impl Default for InitialStateSpec {
    fn default() -> Self {
        InitialStateSpec {
            calcium: serde_json::Value::Null,
            ce_length_norm: serde_json::Value::Null,
            from_static: false,
            from_static_subtract_passive: false,
            free_penalty: default_free_penalty(),
        }
    }
}

/// Weights of eq. (1): I = z(tf)' B z(tf) + int z' H z + G E dt, z = x_d - x,
/// diagonal B and H; plus a penalty on the stimulation rate.
#[allow(non_snake_case)]
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectiveSpec {
    /// H on angle errors, per joint, 1/(rad^2 s).
    pub angle_weight: Vec<f64>,
    /// H on velocity errors, per joint, s/rad^2.
    #[serde(default)]
    pub velocity_weight: Option<Vec<f64>>,
    /// B on terminal angle errors, per joint, 1/rad^2.
    #[serde(default)]
    pub terminal_angle_weight: Option<Vec<f64>>,
    /// B on terminal velocity errors, per joint, s^2/rad^2.
    #[serde(default)]
    pub terminal_velocity_weight: Option<Vec<f64>>,
    /// G, per joule of metabolic energy.
    pub energy_weight: f64,
    /// How E counts shortening heat plus work, negative while a muscle
    /// lengthens: `positive-part` (default: a smooth max(S + W, 0), no credit
    /// for negative work) or `signed` (the paper's formula as printed).
    #[serde(default = "default_lengthening")]
    pub lengthening_energy: LengtheningEnergy,
    /// The length in the muscle mass W_m = rho A_m L (25) of the heat
    /// rates: `optimal-fibre` (default) or `rest-length` (the paper's words).
    #[serde(default = "default_mass_length")]
    pub muscle_mass_length: MassLength,
    /// Width of that smooth positive part, W.
    #[serde(default = "default_positive_width")]
    pub positive_part_width_W: f64,
    /// Weight of the integral of (ds/dt)^2 over all muscles, s.
    #[serde(default)]
    pub stimulation_rate_weight: f64,
    /// W_a on joint acceleration errors against the NERD-filtered measured
    /// accelerations (static optimization's filter), per joint, s^3/rad^2;
    /// absent: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub acceleration_weight: Option<Vec<f64>>,
    #[serde(default)]
    pub source: Option<String>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundsSpec {
    pub calcium: [f64; 2],
    pub ce_length_norm: [f64; 2],
    pub stimulation: [f64; 2],
    pub velocity_rad_per_s: [f64; 2],
}

impl Default for BoundsSpec {
    fn default() -> Self {
        BoundsSpec {
            calcium: [0.0, 1.0],
            ce_length_norm: [0.3, 2.0],
            stimulation: [0.0, 1.0],
            velocity_rad_per_s: [-50.0, 50.0],
        }
    }
}

/// The `solver` section: which back-end, and the settings of every
/// back-end (so `--solver` can swap the back-end over one file).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSpec {
    /// `ipopt`, `static` or `cg`.
    pub name: BackendKind,
    /// `trapezoidal` or `hermite-simpson`.
    #[serde(default = "default_scheme")]
    pub scheme: Scheme,
    /// Ipopt options, by name (strings and numbers).
    #[serde(default, deserialize_with = "unique_keys::map")]
    pub ipopt: BTreeMap<String, serde_json::Value>,
    /// Start stimulation for the NLP (constant).
    #[serde(default = "default_start_stimulation")]
    pub start_stimulation: f64,
    /// Where a cold collocation solve starts: `constant` (the measured
    /// kinematics, stimulations at `start_stimulation`), `static` (from
    /// static optimization's forces) or `trapezoidal` (Hermite-Simpson from
    /// the trapezoidal solution on the same grid); absent: `trapezoidal`
    /// for Hermite-Simpson, `constant` for the trapezoidal scheme.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<StartPoint>,
    /// CE dynamics in the NLP: `implicit` (default: the CE velocity is a
    /// variable and the force-velocity relation a path constraint) or
    /// `explicit` (eps' = v(F_SE/F_I) as printed).
    #[serde(default = "default_muscle_dynamics")]
    pub muscle_dynamics: CeDynamics,
    /// NLP scaling: `solver` (default: the solver's own, Ipopt's
    /// gradient-based) or `nominal` (variables and defects divided by
    /// nominal state magnitudes).
    #[serde(default = "default_nlp_scaling")]
    pub nlp_scaling: NlpScaling,
    #[serde(default, rename = "static")]
    pub static_opt: StaticSettings,
    #[serde(default)]
    pub cg: ShootingSettings,
    /// A previous solution.json to start from (relative to the problem
    /// file); `--warm-start` overrides it.
    #[serde(default)]
    pub warm_start: Option<String>,
}

fn default_scheme() -> Scheme {
    Scheme::Trapezoidal
}
fn default_nlp_scaling() -> NlpScaling {
    NlpScaling::Solver
}
fn default_muscle_dynamics() -> CeDynamics {
    CeDynamics::Implicit
}
fn default_start_stimulation() -> f64 {
    0.02
}

/// Maps of the problem file that refuse a repeated key (serde_json, like
/// most JSON readers, would keep the last one silently).
mod unique_keys {
    use std::collections::BTreeMap;
    use std::fmt;
    use std::marker::PhantomData;

    use serde::de::{Deserialize, Deserializer, Error, MapAccess, Visitor};

    pub fn map<'de, D, V>(d: D) -> Result<BTreeMap<String, V>, D::Error>
    where
        D: Deserializer<'de>,
        V: Deserialize<'de>,
    {
        struct Unique<V>(PhantomData<V>);
        impl<'de, V: Deserialize<'de>> Visitor<'de> for Unique<V> {
            type Value = BTreeMap<String, V>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an object")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut a: A) -> Result<Self::Value, A::Error> {
                let mut out = BTreeMap::new();
                while let Some(key) = a.next_key::<String>()? {
                    if out.contains_key(&key) {
                        return Err(A::Error::custom(format_args!(
                            "duplicate key `{key}` (each key may appear once)"
                        )));
                    }
                    let value = a.next_value()?;
                    out.insert(key, value);
                }
                Ok(out)
            }
        }
        d.deserialize_map(Unique(PhantomData))
    }
}
