//! OpenSim 4 model files (`.osim`): the bodies, joints, muscles (with their
//! paths), coordinate coupler constraints and other forces, as typed data.
//!
//! What is read, and OpenSim's default where a property is missing (the
//! opensim-org/opensim-core source in brackets):
//!
//! - `<OpenSimDocument Version="4xxxx">`; a 3.x document is refused (open
//!   and save it in OpenSim 4 first).
//! - Model `gravity` (0, -9.80665, 0) [`Simulation/Model/Model.cpp`],
//!   `credits`, `publications`.
//! - Bodies: `mass` (required: its default is NaN), `mass_center` 0,
//!   `inertia` 0 (Ixx Iyy Izz Ixy Ixz Iyz about the centre of mass)
//!   [`Simulation/SimbodyEngine/Body.cpp`].
//! - Joints: the parent and child frames, resolved through the joint's
//!   `<frames>` (PhysicalOffsetFrames on a body or ground) or directly a
//!   body or ground; coordinates with `default_value` 0, `range` [-10, 10],
//!   `clamped` and `locked` false [`Simulation/SimbodyEngine/Coordinate.cpp`];
//!   a CustomJoint's six TransformAxes (`rotation1..3`, `translation1..3`).
//! - Muscles of the classes Thelen2003Muscle, Millard2012EquilibriumMuscle
//!   and DeGrooteFregly2016Muscle, see [`OsimMuscle`]; a force of another
//!   class whose name ends in `Muscle` (or holds `Muscle_`) is an error;
//!   other forces are listed by class and name.
//! - CoordinateCouplerConstraints, see [`OsimCoupler`].
//!
//! Every defaulted property is listed (its element path) in
//! [`OsimModel::defaulted`] and, for a muscle, by name in
//! [`OsimMuscle::defaulted`].

mod check;
mod paths;
mod reader;
mod xml;

use std::path::Path;

use self::reader::ModelReader;
use self::xml::Cx;
use super::{opensim_tag_names, parse_xml, read_text, OsimError};

/// A model read from an `.osim` file.
#[derive(Debug, Clone)]
pub struct OsimModel {
    pub name: String,
    pub credits: String,
    pub publications: String,
    /// m/s^2, in ground.
    pub gravity: [f64; 3],
    pub bodies: Vec<OsimBody>,
    pub joints: Vec<OsimJoint>,
    pub muscles: Vec<OsimMuscle>,
    pub coupler_constraints: Vec<OsimCoupler>,
    /// Constraints of other classes: (class, name).
    pub other_constraints: Vec<(String, String)>,
    /// Forces that are not muscles: (class, name).
    pub other_forces: Vec<(String, String)>,
    /// Element paths of the properties that were missing and took OpenSim's
    /// default.
    pub defaulted: Vec<String>,
}

/// A body (`/bodyset/<name>`).
#[derive(Debug, Clone)]
pub struct OsimBody {
    pub name: String,
    /// "/bodyset/femur_r".
    pub element: String,
    /// kg.
    pub mass: f64,
    /// m, in the body frame.
    pub mass_center: [f64; 3],
    /// Ixx Iyy Izz Ixy Ixz Iyz about the centre of mass, body axes, kg m^2.
    pub inertia: [f64; 6],
}

/// The class of a joint.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum JointKind {
    Pin,
    Custom,
    Weld,
    /// Any other class, by name (BallJoint, UniversalJoint, ...).
    Other(String),
}

/// A joint frame: a body (or ground) and the frame's pose in it.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRef {
    /// "ground" or a body name.
    pub body: String,
    /// m, in the body frame.
    pub translation: [f64; 3],
    /// Body-fixed X-Y-Z rotation angles, rad (OpenSim's `orientation`).
    pub orientation: [f64; 3],
}

/// How a coordinate moves its joint, as OpenSim decides it: for a
/// CustomJoint (`Simulation/SimbodyEngine/CustomJoint.cpp`) Rotational if a
/// rotation axis is a LinearFunction of slope +-1 of it, Translational if a
/// translation axis is, else Coupled; PinJoint and the other rotational
/// joints Rotational, SliderJoint Translational, PlanarJoint and FreeJoint
/// by position. OpenSim converts a motion file's degrees to radians for the
/// Rotational coordinates only (`SimbodyEngine::scaleRotationalDofColumns`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotionType {
    Rotational,
    Translational,
    Coupled,
    /// A CustomJoint coordinate that drives no axis.
    Undefined,
}

/// A coordinate of a joint.
#[derive(Debug, Clone, PartialEq)]
pub struct OsimCoordinate {
    pub name: String,
    /// rad or m.
    pub default_value: f64,
    /// [min, max], rad or m.
    pub range: [f64; 2],
    pub locked: bool,
    pub clamped: bool,
    /// Whether it drives a rotation axis: always for a PinJoint; for a
    /// CustomJoint, whether it is among the coordinates of `rotation1..3`;
    /// for other classes, whether its position in the class's coordinate
    /// list is a rotation.
    pub rotational: bool,
    pub motion_type: MotionType,
}

/// A joint (`/jointset/<name>`).
#[derive(Debug, Clone)]
pub struct OsimJoint {
    pub name: String,
    /// "/jointset/knee_r".
    pub element: String,
    pub kind: JointKind,
    pub parent: FrameRef,
    pub child: FrameRef,
    pub coordinates: Vec<OsimCoordinate>,
    /// CustomJoint only: rotation1, rotation2, rotation3, translation1,
    /// translation2, translation3.
    pub transform: Option<Vec<TransformAxis>>,
}

/// One axis of a CustomJoint's SpatialTransform: the rotation about (or
/// translation along) `axis` is `function` of `coordinates`.
#[derive(Debug, Clone, PartialEq)]
pub struct TransformAxis {
    /// "rotation1" ... "translation3".
    pub name: String,
    /// The coordinate names (empty: the function is a constant).
    pub coordinates: Vec<String>,
    /// In the parent offset frame.
    pub axis: [f64; 3],
    pub function: OsimFunction,
}

/// An OpenSim function of one variable, as written in the file: the
/// model's own definition of a curve (`curve()` compiles it; see
/// `crate::model::function` for the semantics).
pub use crate::model::function::CurveDef as OsimFunction;

/// The function classes read.
pub const FUNCTION_CLASSES: &str = "Constant, LinearFunction, PolynomialFunction, SimmSpline, \
     NaturalCubicSpline, MultiplierFunction";

/// The muscle classes read.
pub const MUSCLE_CLASSES: [&str; 3] = [
    "Thelen2003Muscle",
    "Millard2012EquilibriumMuscle",
    "DeGrooteFregly2016Muscle",
];

/// A muscle (`/forceset/<name>`). Missing properties take the class's
/// defaults: `max_isometric_force` 1000 N, `optimal_fiber_length` 0.1 m,
/// `tendon_slack_length` 0.2 m, `pennation_angle_at_optimal` 0,
/// `max_contraction_velocity` 10 optimal fibre lengths/s
/// (`Simulation/Model/Muscle.cpp`); activation and deactivation time
/// constants 0.015 and 0.050 s for Thelen2003Muscle
/// (`Actuators/Thelen2003Muscle.cpp`), 0.010 and 0.040 s for
/// Millard2012EquilibriumMuscle (`Actuators/Millard2012EquilibriumMuscle.cpp`),
/// 0.015 and 0.060 s for DeGrooteFregly2016Muscle
/// (`Actuators/DeGrooteFregly2016Muscle.cpp`); `appliesForce` true
/// (`Simulation/Model/Force.cpp`).
#[derive(Debug, Clone)]
pub struct OsimMuscle {
    pub name: String,
    /// "/forceset/rect_fem_r".
    pub element: String,
    /// One of [`MUSCLE_CLASSES`].
    pub class: String,
    /// N.
    pub max_isometric_force: f64,
    /// m.
    pub optimal_fiber_length: f64,
    /// m.
    pub tendon_slack_length: f64,
    /// rad.
    pub pennation_angle_at_optimal: f64,
    /// Optimal fibre lengths per second.
    pub max_contraction_velocity: f64,
    /// s.
    pub activation_time_constant: Option<f64>,
    /// s.
    pub deactivation_time_constant: Option<f64>,
    /// The tendon strain at the maximum isometric force: Thelen2003Muscle's
    /// `FmaxTendonStrain` (default 0.04, `Actuators/Thelen2003Muscle.cpp`),
    /// DeGrooteFregly2016Muscle's `tendon_strain_at_one_norm_force`
    /// (default 0.049, `Actuators/DeGrooteFregly2016Muscle.h`); None for
    /// Millard2012EquilibriumMuscle, whose tendon curve is not read.
    pub fmax_tendon_strain: Option<f64>,
    pub path: OsimPath,
    /// `appliesForce`.
    pub applies: bool,
    /// The properties above that were missing and took the class default.
    pub defaulted: Vec<String>,
}

/// A muscle's path.
#[derive(Debug, Clone, PartialEq)]
pub enum OsimPath {
    /// A GeometryPath: its points in order and the names of the wrap
    /// objects of its PathWrapSet (colloc does not wrap; the import decides).
    Geometry {
        points: Vec<OsimPathPoint>,
        wrap_objects: Vec<String>,
    },
    /// A FunctionBasedPath whose `length_function` is a
    /// MultivariatePolynomialFunction of the coordinates (`coordinate_paths`,
    /// in argument order; given here by name).
    ///
    /// Coefficient i multiplies the monomial `x_0^e_0 ... x_(d-1)^e_(d-1)`
    /// whose exponents are the i-th of all tuples with sum <= `order` in
    /// lexicographic order, the first coordinate's exponent varying
    /// slowest (`MultivariatePolynomial::generateCombinations` of
    /// `Common/MultivariatePolynomialFunction.cpp`; for three coordinates
    /// X, Y, Z of order 3: 1, Z, Z^2, Z^3, Y, YZ, YZ^2, Y^2, Y^2 Z, Y^3, X,
    /// XZ, ...). [`monomial_exponents`] lists them. There are
    /// C(d + order, order) coefficients.
    FunctionBased {
        coordinates: Vec<String>,
        order: usize,
        coefficients: Vec<f64>,
        /// The path's own derivative functions that are present and not
        /// read (`moment_arm_functions`, `lengthening_speed_function`):
        /// OpenSim uses them where colloc differentiates the length.
        unread: Vec<String>,
    },
}

/// The exponents of the monomials of a MultivariatePolynomialFunction of
/// `dimension` variables and `order`, in coefficient order (see
/// [`OsimPath::FunctionBased`]).
pub fn monomial_exponents(dimension: usize, order: usize) -> Vec<Vec<usize>> {
    fn rec(cur: &mut Vec<usize>, sum: usize, d: usize, order: usize, out: &mut Vec<Vec<usize>>) {
        if cur.len() == d {
            out.push(cur.clone());
            return;
        }
        for i in 0..=order - sum {
            cur.push(i);
            rec(cur, sum + i, d, order, out);
            cur.pop();
        }
    }
    let mut out = Vec::new();
    rec(&mut Vec::new(), 0, dimension, order, &mut out);
    out
}

/// C(n, k), or None past usize.
fn binomial(n: usize, k: usize) -> Option<usize> {
    let mut r: usize = 1;
    for i in 0..k.min(n) {
        // r * (n - i) / (i + 1) is C(n, i + 1), an integer.
        r = r.checked_mul(n - i)? / (i + 1);
    }
    (k <= n).then_some(r)
}

/// A point of a GeometryPath.
#[derive(Debug, Clone, PartialEq)]
pub enum OsimPathPoint {
    /// PathPoint: fixed in `body` ("ground" or a body name), m.
    Fixed {
        name: String,
        body: String,
        location: [f64; 3],
    },
    /// ConditionalPathPoint: in the path only while `coordinate` is within
    /// `range` (OpenSim widens it by 1e-5 on each side:
    /// `ConditionalPathPoint::isActive` in
    /// `Simulation/Model/ConditionalPathPoint.cpp`; default range [0, 0]).
    Conditional {
        name: String,
        body: String,
        location: [f64; 3],
        coordinate: String,
        range: [f64; 2],
    },
    /// MovingPathPoint: each component of the location in `body` is a
    /// function of a coordinate (`Simulation/Model/MovingPathPoint.cpp`).
    Moving {
        name: String,
        body: String,
        x: PointAxis,
        y: PointAxis,
        z: PointAxis,
    },
}

/// One component of a MovingPathPoint. `MovingPathPoint::getLocation`
/// evaluates `function` at the coordinate's value clamped to the
/// coordinate's range, or at 0 when `coordinate` is None (no socket); a
/// missing `x_location` (etc.) is `Constant(0)`. OpenSim requires the three
/// components to name the same coordinate (`extendConnectToModel`).
#[derive(Debug, Clone, PartialEq)]
pub struct PointAxis {
    pub coordinate: Option<String>,
    pub function: OsimFunction,
}

/// A CoordinateCouplerConstraint: `dependent = scale_factor *
/// function(independent...)` (`CompoundFunction` in
/// `Simulation/SimbodyEngine/CoordinateCouplerConstraint.cpp`).
#[derive(Debug, Clone, PartialEq)]
pub struct OsimCoupler {
    pub name: String,
    pub dependent: String,
    pub independent: Vec<String>,
    pub function: OsimFunction,
    /// `scale_factor`, default 1.
    pub scale_factor: f64,
    /// `isEnforced`, default true.
    pub enforced: bool,
}

impl OsimModel {
    /// The body of that name.
    pub fn body(&self, name: &str) -> Option<&OsimBody> {
        self.bodies.iter().find(|b| b.name == name)
    }
    /// The joint whose child frame is on that body.
    pub fn joint_of_child(&self, body: &str) -> Option<&OsimJoint> {
        self.joints.iter().find(|j| j.child.body == body)
    }
    /// The coordinate of that name and its joint.
    pub fn coordinate(&self, name: &str) -> Option<(&OsimJoint, &OsimCoordinate)> {
        self.joints.iter().find_map(|j| {
            j.coordinates
                .iter()
                .find(|c| c.name == name)
                .map(|c| (j, c))
        })
    }
    /// The muscle of that name.
    pub fn muscle(&self, name: &str) -> Option<&OsimMuscle> {
        self.muscles.iter().find(|m| m.name == name)
    }
}

/// Reads an OpenSim 4 model file.
pub fn read_osim(path: &Path) -> Result<OsimModel, OsimError> {
    let (text, label) = read_text(path)?;
    parse_osim(&text, &label)
}

/// Parses an OpenSim 4 model; `file_label` names it in errors.
pub fn parse_osim(text: &str, file_label: &str) -> Result<OsimModel, OsimError> {
    let text = opensim_tag_names(text);
    let doc = parse_xml(&text, file_label)?;
    let cx = Cx {
        file: file_label,
        doc: &doc,
    };
    let root = doc.root_element();
    if root.tag_name().name() != "OpenSimDocument" {
        return Err(cx.err(
            root,
            &format!("/{}", root.tag_name().name()),
            "the root element is not <OpenSimDocument>: not an OpenSim model file",
        ));
    }
    let version = root.attribute("Version").unwrap_or("");
    let v: u64 = version.trim().parse().map_err(|_| {
        cx.err(
            root,
            "/OpenSimDocument",
            format!("Version=\"{version}\" is not a version number (expected e.g. \"40000\")"),
        )
    })?;
    if v < 40000 {
        return Err(cx.err(
            root,
            "/OpenSimDocument",
            format!(
                "Version=\"{version}\" is the OpenSim 3.x format, which is not read; \
                 open the model in OpenSim 4 and save it, then import the saved file"
            ),
        ));
    }
    if v >= 50000 {
        return Err(cx.err(
            root,
            "/OpenSimDocument",
            format!("Version=\"{version}\" is newer than OpenSim 4, whose format is read"),
        ));
    }
    let model = cx.required(root, "Model", "/OpenSimDocument")?;
    let mut m = ModelReader {
        cx,
        defaulted: Vec::new(),
    };
    m.model(model)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monomials_in_opensim_order() {
        // The table of MultivariatePolynomialFunction.h (3 variables, order 3).
        let e = monomial_exponents(3, 3);
        assert_eq!(e.len(), 20);
        assert_eq!(binomial(6, 3), Some(20));
        assert_eq!(binomial(5, 0), Some(1));
        assert_eq!(binomial(usize::MAX, 3), None);
        assert_eq!(e[0], vec![0, 0, 0]);
        assert_eq!(e[1], vec![0, 0, 1]);
        assert_eq!(e[3], vec![0, 0, 3]);
        assert_eq!(e[4], vec![0, 1, 0]);
        assert_eq!(e[6], vec![0, 1, 2]);
        assert_eq!(e[9], vec![0, 3, 0]);
        assert_eq!(e[10], vec![1, 0, 0]);
        assert_eq!(e[15], vec![1, 2, 0]);
        assert_eq!(e[19], vec![3, 0, 0]);
        assert_eq!(monomial_exponents(3, 5).len(), 56);
    }
}
