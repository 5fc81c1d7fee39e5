//! The problem's planar model as an OpenSim model (`model.osim`, the XML of
//! OpenSim 4.6), and the names of its coordinates and states, which the
//! `.sto` files beside a solution use so that OpenSim plays them back on it.
//!
//! The model, in colloc's frames (x anterior, y superior, angles
//! counter-clockwise about +z seen from the right; z is lateral and unused):
//!
//! - `ground`, gravity (0, -g, 0);
//! - `pelvis`, of [`PELVIS_MASS`] (1 g: a massless pelvis makes OpenSim's
//!   mass matrix singular), its origin at the hip centre, on a `PlanarJoint`
//!   `ground_pelvis` whose three coordinates are prescribed functions of
//!   time: with the paper's hip path, `pelvis_tilt` the constant tilt
//!   (`Constant`), `pelvis_tx` the constant forward speed (`LinearFunction`
//!   v t) and `pelvis_ty` the hip path (18) y = h sin(4 pi f t + b) (`Sine`,
//!   omega = 4 pi f); with a prescribed `pelvis_motion` (an imported
//!   trial's), the joint's child is the frame `pelvis_origin` on the pelvis
//!   at -hip_in_pelvis and the coordinates are the motion's own functions
//!   (`PolynomialFunction`s from `colloc import`), written number for number;
//! - one body per moving segment (thigh, shank, foot), its origin at its
//!   proximal joint, with the problem's mass, centre of mass and moment of
//!   inertia about z; each hangs on a `PinJoint` named as the problem's joint
//!   (`hip`, `knee`, `ankle`) whose coordinate `<joint>_angle` is colloc's
//!   joint angle (rotation of the distal segment about z relative to the
//!   proximal one), so the absolute segment angle is tilt plus the sum of the
//!   joint angles, as in colloc; a joint that translates with its angle
//!   (`joint_translation_m`) is a `CustomJoint` instead: rotation1 about z
//!   the coordinate (`LinearFunction` 1 0), translation1 and translation2
//!   along the parent frame's x and y the translation functions, the other
//!   axes `Constant` 0;
//! - one `DeGrooteFregly2016Muscle` per muscle, its path the problem's points in
//!   their segments' frames (pelvis points relative to the hip centre), each
//!   at z = its lateral coordinate: `PathPoint`s, `ConditionalPathPoint`s
//!   (`active_when`: the joint's coordinate and range) and
//!   `MovingPathPoint`s (`moving`: x and y the functions of the joint's
//!   coordinate, z a `Constant`).
//!
//! Every function is written from the model's
//! [`Curve::definition`](crate::model::function::Curve::definition), every
//! number by [`num`], the shortest decimal that reads back to the same f64.
//!
//! A planar model has only the z moment of inertia. OpenSim needs all three:
//! x and y get the same value as z, which keeps the body physical (the
//! triangle inequality I_xx + I_yy >= I_zz rules out two small ones); they
//! enter no planar motion.
//!
//! The muscle is for geometry, playback and inspection, not for
//! re-simulating colloc's four-element muscle: see [`DgfParams`] for what
//! maps and what `DeGrooteFregly2016Muscle` cannot represent.

mod write;

use crate::model::muscle::MuscleParams;
use crate::model::Model;

/// The exported model's ground frame.
pub const GROUND: &str = "ground";
/// Its pelvis body (colloc's segment 0).
pub const PELVIS: &str = "pelvis";
/// The joint between ground and pelvis.
pub const PELVIS_JOINT: &str = "ground_pelvis";
/// With a prescribed pelvis: the frame on the pelvis body at the OpenSim
/// pelvis origin (-hip_in_pelvis from the hip centre), which the pelvis
/// joint moves.
pub const PELVIS_ORIGIN: &str = "pelvis_origin";
/// Its coordinates: rotation about z, translations along x and y.
pub const PELVIS_COORDINATES: [&str; 3] = ["pelvis_tilt", "pelvis_tx", "pelvis_ty"];
/// The OpenSim muscle class the muscles are written as.
pub const MUSCLE_CLASS: &str = "DeGrooteFregly2016Muscle";
/// The name of the exported model beside a solution.
pub const FILE_NAME: &str = "model.osim";
/// `OpenSimDocument Version` of the XML written (OpenSim 4.6).
pub const DOCUMENT_VERSION: u32 = 40600;

/// The model to export: colloc's model and the names OpenSim needs.
#[derive(Debug, Clone)]
pub struct OsimModel {
    /// The problem's name (the model's name).
    pub name: String,
    pub model: Model,
    /// Names of the moving segments, proximal first.
    pub segment_names: Vec<String>,
}

/// The name of joint `joint`'s coordinate.
pub fn coordinate_name(joint: &str) -> String {
    format!("{joint}_angle")
}

/// The state path of joint `joint`'s coordinate (append `/value` or `/speed`).
pub fn coordinate_path(joint: &str) -> String {
    format!("/jointset/{joint}/{}", coordinate_name(joint))
}

/// The state path of pelvis coordinate `i` of [`PELVIS_COORDINATES`].
pub fn pelvis_coordinate_path(i: usize) -> String {
    format!("/jointset/{PELVIS_JOINT}/{}", PELVIS_COORDINATES[i])
}

/// The path of a muscle (its controls' column; append `/activation` or
/// `/fiber_length` for its states).
pub fn muscle_path(muscle: &str) -> String {
    format!("/forceset/{muscle}")
}

/// The pelvis body's mass, kg, and its moments of inertia about its
/// origin (the hip centre), kg m^2. colloc's pelvis is prescribed and has
/// no mass; OpenSim prescribes a coordinate with a constraint, so the
/// pelvis coordinates stay in the mass matrix, and with a massless pelvis
/// whose origin is the hip the pelvis tilt and the hip angle turn the leg
/// about the same point: the mass matrix is singular and a forward
/// integration gives NaN at t = 0. One gram with the inertia of one gram
/// at 0.1 m makes it regular; the prescribed motion makes the pelvis's
/// own mass enter no joint moment of hip, knee or ankle (only the
/// constraint forces on the pelvis coordinates).
pub const PELVIS_MASS: f64 = 1e-3;
/// See [`PELVIS_MASS`].
pub const PELVIS_INERTIA: f64 = 1e-5;

/// DeGrooteFregly2016Muscle's activation state has no lower bound but the
/// `default_activation` must be positive: colloc's q(0) = 1 - 0.995 =
/// 0.005, the active state with no calcium (7).
pub const DEFAULT_ACTIVATION: f64 = 0.005;

/// DeGrooteFregly2016Muscle's default tendon strain at one normalized
/// force, written when colloc's tendon has no slack length to divide by.
const DEFAULT_TENDON_STRAIN: f64 = 0.049;
/// DeGrooteFregly2016Muscle's passive fibre curve's shape factor kPE: its
/// passive force is (exp(kPE (l - 1) / e0) - 1) / (exp(kPE) - 1), e0 the
/// `passive_fiber_strain_at_one_norm_force`.
pub const DGF_PASSIVE_SHAPE: f64 = 4.0;

/// A `DeGrooteFregly2016Muscle`'s properties from colloc's muscle constants.
///
/// Why this class: at the flagship's Ipopt solution, its tendon curve at
/// colloc's tendon lengths (L - eps L_CE0) is closer to colloc's SE force
/// (13) than Thelen2003Muscle's for 8 of the 9 muscles (docs/opensim.md:
/// both are exponential in the strain, DGF's to the end, Thelen's only to
/// 0.61 of the strain at P, then linear), and Moco's problem of it has
/// every muscle state colloc writes (activation and tendon force).
///
/// What maps:
/// - `max_isometric_force` = P (b4), `optimal_fiber_length` = L_CE0 (b5),
///   `tendon_slack_length` = L_SR, `pennation_angle_at_optimal` = 0 (the
///   problem's lengths already include the pennation);
/// - `tendon_strain_at_one_norm_force` = (L_SO - L_SR) / L_SR: the tendon
///   carries P at the same stretch as colloc's;
/// - `max_contraction_velocity` = b11 / b13 (optimal fibre lengths per
///   second), colloc's fastest shortening;
/// - `passive_fiber_strain_at_one_norm_force` = kPE / (k6 L_CE0): DGF's
///   passive fibre force grows as colloc's PE force (17) exp(k6 (L - L0))
///   when the tendon is rigid and L0 = L_CE0 + L_SR (its scale is DGF's
///   1 / (exp(4) - 1) P, not colloc's k5); with no parallel element (k5 or
///   k6 zero), `ignore_passive_fiber_force`;
/// - `activation_time_constant` = `deactivation_time_constant` = 1 / b9;
///   `fiber_damping` 0; the tendon compliant, its dynamics explicit (the
///   state `normalized_tendon_force`, which states.sto writes as colloc's
///   F_SE / P); `min_control` 0 and `max_control` 1, colloc's bounds.
///
/// What it cannot represent: the calcium state g and the active state's
/// nonlinearity q(g) = 1 - 0.995 exp(-b1 g) (DGF's activation is one
/// first-order state; states.sto writes colloc's q(g), the factor both
/// multiply the isometric force by); colloc's Gaussian k(eps) (DGF's
/// active curve is a sum of three Gaussians); colloc's SE law (DGF's is
/// 0.2 exp(kT (l - 0.995)) - 0.25, exponential too, but not zero at slack);
/// the PE across the whole muscle-tendon unit and the damper DE = c L'
/// (DGF's passive element is in the fibre); and the force-velocity
/// relation (DGF's is its own smooth curve, colloc's the Hill branch and
/// the paper's yielding branch).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DgfParams {
    pub max_isometric_force: f64,
    pub optimal_fiber_length: f64,
    pub tendon_slack_length: f64,
    pub max_contraction_velocity: f64,
    pub tendon_strain_at_one_norm_force: f64,
    /// None: no parallel element (`ignore_passive_fiber_force`).
    pub passive_fiber_strain_at_one_norm_force: Option<f64>,
    pub activation_time_constant: f64,
    pub deactivation_time_constant: f64,
}

impl DgfParams {
    pub fn from_colloc(m: &MuscleParams) -> Self {
        let passive = (m.parallel_scale > 0.0 && m.parallel_exponent > 0.0)
            .then(|| DGF_PASSIVE_SHAPE / (m.parallel_exponent * m.optimal_ce_length));
        let tendon_strain = if m.tendon_slack_length > 0.0 {
            m.tendon_stretch_at_max_force / m.tendon_slack_length
        } else {
            DEFAULT_TENDON_STRAIN
        };
        DgfParams {
            max_isometric_force: m.max_isometric_force,
            optimal_fiber_length: m.optimal_ce_length,
            tendon_slack_length: m.tendon_slack_length,
            max_contraction_velocity: m.shortening_rate / m.hill_a,
            tendon_strain_at_one_norm_force: tendon_strain,
            passive_fiber_strain_at_one_norm_force: passive,
            activation_time_constant: 1.0 / m.excitation_rate,
            deactivation_time_constant: 1.0 / m.excitation_rate,
        }
    }
}

/// Moco's names of the Lagrange multipliers of the pelvis coordinates'
/// prescribed-motion constraints, in the order of [`PELVIS_COORDINATES`]:
/// OpenSim gives every coordinate a lock and a prescribed-motion
/// constraint, in the order of the model's coordinates, the pelvis joint's
/// first, so the prescribed ones are Simbody's constraints 1, 3 and 5
/// (checked by tests/opensim/moco_check.py against `MocoProblemRep`).
pub const MOCO_MULTIPLIERS: [&str; 3] = ["lambda_cid1_p0", "lambda_cid3_p0", "lambda_cid5_p0"];

/// Moving points of one joint clamped to different ranges: OpenSim's
/// coordinate has one range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("muscle {muscle}'s moving points clamp joint {joint}'s angle to {range:?}, another's to {other:?} (OpenSim's coordinate has one range)")]
pub struct RangeConflict {
    pub muscle: String,
    pub joint: String,
    pub range: [f64; 2],
    pub other: [f64; 2],
}

impl OsimModel {
    /// The export of `model`, named `name`, its moving segments' bodies
    /// named `segment_names` (thigh, shank, foot in the paper's model).
    pub fn new(name: String, model: Model, segment_names: Vec<String>) -> Self {
        OsimModel {
            name,
            model,
            segment_names,
        }
    }

    /// The body of colloc's segment `s` (0 the pelvis).
    pub fn body_name(&self, s: usize) -> &str {
        if s == 0 {
            PELVIS
        } else {
            &self.segment_names[s - 1]
        }
    }

    /// Values and speeds of the pelvis coordinates (tilt, tx, ty) at time t:
    /// what their prescribed functions give. With the paper's hip path (18)
    /// the pelvis joint moves the hip centre (the pelvis body's origin);
    /// with a prescribed `pelvis_motion` it moves the OpenSim pelvis origin
    /// (`origin_x`, `origin_y`), the frame [`PELVIS_ORIGIN`] on the pelvis
    /// body.
    pub fn pelvis_state(&self, t: f64) -> [(f64, f64); 3] {
        match &self.model.linkage.pelvis_motion {
            Some(m) => {
                let [a, x, y] = [&m.tilt, &m.origin_x, &m.origin_y].map(|c| c.eval(t));
                [(a[0], a[1]), (x[0], x[1]), (y[0], y[1])]
            }
            None => {
                let p = self.model.linkage.pelvis_at(t);
                [
                    (p.tilt[0], p.tilt[1]),
                    (p.hip[0][0], p.hip[1][0]),
                    (p.hip[0][1], p.hip[1][1]),
                ]
            }
        }
    }

    /// What of the model this export cannot write, or None: a path point
    /// that both moves and is conditional (OpenSim has no such point: a
    /// MovingPathPoint is always in the path), or a polynomial path.
    pub fn unexported(&self) -> Option<String> {
        for m in &self.model.muscles {
            if m.path.polynomial.is_some() {
                return Some(format!(
                    "muscle {}'s path, its length a polynomial of joint angles (this export writes no FunctionBasedPath)",
                    m.params.name
                ));
            }
            if let Some(i) = m
                .path
                .points
                .iter()
                .position(|p| p.moving.is_some() && p.active_when.is_some())
            {
                return Some(format!(
                    "muscle {}'s path point {} both moves and is conditional (OpenSim's MovingPathPoint has no range)",
                    m.params.name,
                    i + 1
                ));
            }
        }
        for j in 0..self.model.joint_names.len() {
            if let Err(e) = self.coordinate_range(j) {
                return Some(e.to_string());
            }
        }
        None
    }

    /// Joint j's coordinate range: the clamping range of its moving points
    /// (OpenSim clamps a MovingPathPoint's coordinate to it), else -pi..pi;
    /// moving points of one joint with different ranges cannot be written.
    fn coordinate_range(&self, j: usize) -> Result<Option<[f64; 2]>, RangeConflict> {
        let mut found: Option<[f64; 2]> = None;
        for m in &self.model.muscles {
            for p in &m.path.points {
                let Some(r) = p
                    .moving
                    .as_ref()
                    .filter(|mv| mv.joint == j)
                    .and_then(|mv| mv.range)
                else {
                    continue;
                };
                if let Some(other) = found.filter(|f| *f != r) {
                    return Err(RangeConflict {
                        muscle: m.params.name.clone(),
                        joint: self.model.joint_names[j].clone(),
                        range: r,
                        other,
                    });
                }
                found = Some(r);
            }
        }
        Ok(found)
    }

    /// Muscle `name`'s optimal fibre length (colloc's L_CE0), m.
    pub fn optimal_fiber_length(&self, name: &str) -> Option<f64> {
        self.model
            .muscles
            .iter()
            .find(|m| m.params.name == name)
            .map(|m| m.params.optimal_ce_length)
    }

    /// Muscle `name`'s maximum isometric force (colloc's P), N.
    pub fn max_isometric_force(&self, name: &str) -> Option<f64> {
        self.model
            .muscles
            .iter()
            .find(|m| m.params.name == name)
            .map(|m| m.params.max_isometric_force)
    }

    /// Total mass of the exported model: the moving segments' and the
    /// pelvis's [`PELVIS_MASS`], kg.
    pub fn total_mass(&self) -> f64 {
        PELVIS_MASS
            + self
                .model
                .linkage
                .segments
                .iter()
                .map(|s| s.mass)
                .sum::<f64>()
    }
}

/// An OpenSim component name from a problem's name: OpenSim refuses
/// whitespace, `/`, `\`, `*` and `+` (the problem's name, whole, is in the
/// model's credits).
pub fn model_name(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_whitespace() || matches!(c, '/' | '\\' | '*' | '+') {
                '_'
            } else {
                c
            }
        })
        .collect();
    if s.chars().all(|c| c == '.') {
        "model".into()
    } else {
        s
    }
}

/// A number as OpenSim reads it back to the same f64 (Rust's shortest
/// round-trip form, never an exponent: `{}` of f64).
pub fn num(v: f64) -> String {
    format!("{v}")
}

#[cfg(test)]
mod tests {
    use super::num;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn numbers_read_back_to_the_same_f64() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let mut values = vec![
            0.0,
            -0.0,
            1.0,
            0.1,
            -0.0724378,
            1.14724,
            std::f64::consts::PI,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
        ];
        for _ in 0..20000 {
            values.push(f64::from_bits(rng.random::<u64>()));
            let e: i32 = rng.random_range(-30..30);
            values.push(rng.random_range(-1.0..1.0) * 10f64.powi(e));
        }
        for v in values.into_iter().filter(|v| v.is_finite()) {
            let s = num(v);
            let back: f64 = s.parse().unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{v:e} written as {s}");
            assert!(!s.contains(['e', 'E']), "{s}");
        }
        // Shortest: no digit more than needed.
        assert_eq!(num(0.1), "0.1");
        assert_eq!(num(-0.0724378), "-0.0724378");
        assert_eq!(num(0.049 * 0.369759011831837), "0.018118191579760013");
    }
}
